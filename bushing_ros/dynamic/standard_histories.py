"""A calibrated model's force on standard histories: what a part does in the time domain, to set
beside its data-sheet stiffness and to compare across a fleet. The history is the paper's
ramp-and-hold (Table 1): a ramp from rest to d in RISE_S, held HOLD_S; the figures are the
force at the end of the ramp (the peak) and at the end of the hold (relaxed), each with its
standard uncertainty from the covariance of the model's Prony parameters
(`uncertainty.parameter_covariance`), propagated to first order by central differences (the
steps of `datasheet.numeric_gradient`). The model runs its exact recursive update
(`BushingState`) on a RATE_HZ grid with the ramp's corners on samples."""

from dataclasses import dataclass

import numpy as np

from ..model.pipkin_rogers import BushingState
from .datasheet import parameter_gradient

RISE_S = 1.0
HOLD_S = 60.0
RATE_HZ = 100.0


@dataclass
class RampHold:
    displacement_m: float
    rise_s: float
    hold_s: float
    peak_N: float
    held_N: float
    u_peak_N: float | None = None
    u_held_N: float | None = None
    outside: str = ""

    def name(self) -> str:
        return f"ramp_d{self.displacement_m * 1e3:g}mm_{self.rise_s:g}s"

    def row(self) -> dict:
        return {"history": "ramp_hold", "displacement_mm": self.displacement_m * 1e3,
                "rise_time_s": self.rise_s, "hold_s": self.hold_s,
                "peak_force_N": self.peak_N, "peak_force_u_N": self.u_peak_N,
                "held_force_N": self.held_N, "held_force_u_N": self.u_held_N,
                "in_calibrated_range": not self.outside, "outside": self.outside}


def ramp_hold_forces(model, d_m, rise_s=RISE_S, hold_s=HOLD_S, rate_hz=RATE_HZ):
    """(force at the end of the ramp, force at the end of the hold), N."""
    n_rise = max(1, int(round(rise_s * rate_hz)))
    n_hold = max(1, int(round(hold_s * rate_hz)))
    t = np.arange(n_rise + n_hold + 1) / rate_hz
    d = np.minimum(np.arange(t.size) / n_rise, 1.0) * d_m
    f = BushingState(model).simulate_ns(np.round(t * 1e9).astype(np.int64), d)
    return float(f[n_rise]), float(f[-1])


def standard_histories(model, displacements_m, covariance=None, calibrated_range=None,
                       rise_s=RISE_S, hold_s=HOLD_S) -> list:
    """A RampHold per displacement (m, != 0), with uncertainties where `covariance` is given
    (fixed parameters, NaN in it, left out) and `outside` where the displacement lies beyond
    `calibrated_range`'s."""
    out = []
    for d in displacements_m:
        if d == 0:
            continue
        peak, held = ramp_hold_forces(model, d, rise_s, hold_s)
        r = RampHold(float(d), rise_s, hold_s, peak, held)
        if covariance is not None:
            g = parameter_gradient(model, lambda m, d=d: ramp_hold_forces(m, d, rise_s,
                                                                          hold_s))
            cov = covariance.cov
            free = ~np.isnan(np.diag(cov))
            c = cov[np.ix_(free, free)]
            var = np.einsum("ij,jk,ik->i", g[:, free], c, g[:, free])
            r.u_peak_N, r.u_held_N = (float(np.sqrt(max(v, 0.0))) for v in var)
        if calibrated_range is not None:
            lo, hi = calibrated_range.d_min_m, calibrated_range.d_max_m
            if d > hi or d < lo:
                r.outside = (f"d = {d * 1e3:.4g} mm beyond the calibrated displacements "
                             f"{lo * 1e3:.4g} to {hi * 1e3:.4g} mm")
        out.append(r)
    return out
