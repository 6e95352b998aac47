"""mullins: softening on reloading below the largest past displacement (1-D, Ogden-Roxburgh-like).

    eta = 1 - softening * erf((d_max - |d|) / width),     F_material = eta * F_ve,

with d_max the largest |d| the specimen has seen since `reset()` (it survives across tests: a
specimen remembers). On first loading |d| = d_max, so eta = 1 exactly and the force is the
virgin model's; below d_max the material is softer, at most by the fraction `softening`; `width`
is the displacement below d_max over which the softening sets in. Ogden and Roxburgh use the
same erf with strain energy in place of |d|; |d| keeps the member independent of the other
terms. With d linear on a step, |d| peaks at an end, so d_max = max(d_max, |d1|) is exact.
"""

import math
from dataclasses import dataclass

from . import _rules

NAME = "mullins"


@dataclass(frozen=True)
class MullinsSoftening:
    softening: float
    width_m: float

    name = NAME

    def eta_scalar(self, d: float, d_max: float) -> float:
        return 1.0 - self.softening * math.erf((d_max - abs(d)) / self.width_m)

    def eta(self, d, d_max):
        """Softening factor (floats or arrays of equal shape)."""
        from scipy.special import erf
        return 1.0 - self.softening * erf((d_max - abs(d)) / self.width_m)

    def to_flat(self, units: str) -> dict:
        return {f"model.{NAME}.softening": float(self.softening),
                f"model.{NAME}.width": float(self.width_m * _rules.per_m(units))}

    @classmethod
    def from_flat(cls, flat, source, units):
        b = _rules.block(flat, source, NAME, ("softening", "width"))
        if b is None:
            return None
        per_m, _, _ = _rules.scales(units)
        soft = _rules.number(source, NAME, "softening", b["softening"], lo=0.0, hi=1.0,
                             hi_open=True)
        width = _rules.number(source, NAME, "width", b["width"], lo=0.0, lo_open=True,
                              unit=units["displacement"])
        return cls(softening=soft, width_m=width / per_m)
