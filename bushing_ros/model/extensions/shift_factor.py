"""amplitude_dependent_relaxation: a Schapery-type shift factor on the material clock.

    log10 a(d) = -c (d / d_ref)^2,      dpsi = dt / a(d(t)),

and every Prony mode relaxes in the reduced time psi: h(psi + dpsi) = e^{-dpsi/tau} h + I.
Why this form: one material clock for all modes (time-strain separability, as in Schapery's and
the WLF/TTS tradition), even in d so tension and compression relax alike, a(0) = 1 so small
displacements relax as the fitted linear model, and one parameter c sets how much faster
(c > 0) or slower (c < 0) the relaxation gets at |d| = d_ref (a factor 10^c). Elastic parts
(g_inf) are untouched, so the long-time force-displacement curve is unchanged.

Numerics: dpsi over a step by Simpson's rule on 1/a along the linear d; exact when a is constant
on the step (in particular c = 0, where dpsi == dt exactly and the model is the paper's). The
increment then takes d as linear in psi, which is second order in the step when a varies.
"""

import math
from dataclasses import dataclass

from . import _rules

NAME = "amplitude_dependent_relaxation"
_LN10 = math.log(10.0)


@dataclass(frozen=True)
class ShiftFactor:
    c: float
    d_ref_m: float

    name = NAME

    def a(self, d):
        """Shift factor a(d) (dimensionless; floats or arrays)."""
        return 10.0 ** (-self.c * (d / self.d_ref_m) ** 2)

    def inverse(self, d: float) -> float:
        """1 / a(d) for a float."""
        q = d / self.d_ref_m
        return math.exp(_LN10 * self.c * (q * q))

    def reduced_step(self, dt: float, d0: float, d1: float) -> float:
        """dpsi = int dt / a(d(t)) over a step with linear d (Simpson)."""
        w = self.inverse(d0) + 4.0 * self.inverse(0.5 * (d0 + d1)) + self.inverse(d1)
        return dt * (w / 6.0)

    def to_flat(self, units: str) -> dict:
        return {f"model.{NAME}.c": float(self.c),
                f"model.{NAME}.d_ref": float(self.d_ref_m * _rules.per_m(units))}

    @classmethod
    def from_flat(cls, flat, source, units):
        b = _rules.block(flat, source, NAME, ("c", "d_ref"))
        if b is None:
            return None
        per_m, _, _ = _rules.scales(units)
        c = _rules.number(source, NAME, "c", b["c"], lo=-4.0, hi=4.0)
        d_ref = _rules.number(source, NAME, "d_ref", b["d_ref"], lo=0.0, lo_open=True,
                              unit=units["displacement"])
        return cls(c=c, d_ref_m=d_ref / per_m)
