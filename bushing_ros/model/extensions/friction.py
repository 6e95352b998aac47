"""friction: a Dahl element in parallel with the viscoelastic terms (rate-independent hysteresis).

    dF/dd = (F_c / slip) (1 - sgn(d') F / F_c)

F_c (`force`) is the sliding force the element saturates at, `slip` the displacement over which
it builds up (initial stiffness F_c / slip). It depends on the path of d only, not on its rate,
so its loop width (~2 F_c) stays at slow rates where the viscoelastic loop closes. For d linear
on a step (fixed sign s of the motion) the law integrates exactly:

    F1 = s F_c + (F0 - s F_c) exp(-|d1 - d0| / slip),

which keeps |F| <= F_c and dissipates F_c-bounded energy on every reversal.
"""

import math
from dataclasses import dataclass

from . import _rules

NAME = "friction"


@dataclass(frozen=True)
class DahlFriction:
    force_N: float
    slip_m: float

    name = NAME

    def advance(self, f0: float, d0: float, d1: float) -> float:
        """Friction force (N) after a linear step from d0 to d1 with force f0 before it."""
        delta = d1 - d0
        if delta > 0.0:
            s = self.force_N
        elif delta < 0.0:
            s = -self.force_N
            delta = -delta
        else:
            return f0
        return s + (f0 - s) * math.exp(-delta / self.slip_m)

    def to_flat(self, units: str) -> dict:
        return {f"model.{NAME}.force": float(self.force_N),
                f"model.{NAME}.slip": float(self.slip_m * _rules.per_m(units))}

    @classmethod
    def from_flat(cls, flat, source, units):
        b = _rules.block(flat, source, NAME, ("force", "slip"))
        if b is None:
            return None
        per_m, n_per, _ = _rules.scales(units)
        force = _rules.number(source, NAME, "force", b["force"], lo=0.0, lo_open=True,
                              unit=units["force"])
        slip = _rules.number(source, NAME, "slip", b["slip"], lo=0.0, lo_open=True,
                             unit=units["displacement"])
        return cls(force_N=force * n_per, slip_m=slip / per_m)
