"""The data sheet of a calibrated bushing: per frequency x amplitude x preload, the dynamic
stiffness |K*|, storage stiffness K' = Re K*, loss stiffness K'' = Im K* and loss angle
delta = arg K*, with standard uncertainties propagated from the calibration, and every cell
checked against what the calibration's tests excited.

Values: the model's first-harmonic stiffness of the steady response to d0 + A sin(wt)
(`linearised.harmonic_stiffness`, the closed form, for the viscoelastic terms; by simulation,
`measured.predict`, when members without a closed form are on). A continuous sine: the data
sheet is the specimen's, not one rig's sampling.

Uncertainty: u(y)^2 = j^T cov(theta) j for each output y, with cov(theta) the Prony parameters'
covariance (`uncertainty.parameter_covariance`) and j = dy/dtheta: in closed form for the
harmonic case (dK*/dg_inf = N, dK*/dg_k = N iwt/(1 + iwt), dK*/dlog tau_k = N g_k iwt/(1 + iwt)^2,
N the describing gain of the basis), by central differences when simulated. First-order
propagation (GUM); the figures draw +-2u (coverage about 95 %).

Cells outside the calibration's range (`calibrated_range.py`) are kept, marked
(`in_calibrated_range` false, `outside` says why) and warned about.
"""

from dataclasses import dataclass, field

import numpy as np

from . import linearised, measured
from .uncertainty import parameter_vector, term_scale, with_parameters

# Simulated K* is settled to ~1e-7 of the force amplitude (simulated.SETTLE_TOLERANCE): steps
# well above that, the truncation error of a central difference is O(step^2).
FD_STEP_G, FD_STEP_LOG_TAU = 1e-3, 1e-2


@dataclass
class Cell:
    frequency_hz: float
    amplitude_m: float
    preload_m: float
    k_star: complex                       # N/m
    u_storage: float = float("nan")       # standard uncertainties (N/m, N/m, N/m, rad)
    u_loss: float = float("nan")
    u_abs: float = float("nan")
    u_delta: float = float("nan")
    outside: list = field(default_factory=list)     # [(kind, why)]: CalibratedRange.outside

    def row(self) -> dict:
        """Report units: Hz, mm, N/mm, degrees."""
        k = self.k_star
        return {"frequency_hz": self.frequency_hz, "amplitude_mm": self.amplitude_m * 1e3,
                "preload_mm": self.preload_m * 1e3,
                "K_abs_N_per_mm": abs(k) * 1e-3, "K_abs_u_N_per_mm": self.u_abs * 1e-3,
                "K_storage_N_per_mm": k.real * 1e-3, "K_storage_u_N_per_mm": self.u_storage * 1e-3,
                "K_loss_N_per_mm": k.imag * 1e-3, "K_loss_u_N_per_mm": self.u_loss * 1e-3,
                "loss_angle_deg": float(np.degrees(np.angle(k))),
                "loss_angle_u_deg": float(np.degrees(self.u_delta)),
                "in_calibrated_range": not self.outside,
                "outside": "; ".join(why for _, why in self.outside)}


def stiffness(model, frequency_hz, amplitude_m, preload_m) -> complex:
    """The model's first-harmonic K* (N/m) for a continuous sine d0 + A sin(wt)."""
    return complex(measured.predict(model, frequency_hz, amplitude_m, preload_m))


def harmonic_gradient(model, frequency_hz, amplitude_m, preload_m) -> np.ndarray:
    """dK*/dtheta (complex, N/m per parameter) of the closed form, theta as
    `uncertainty.parameter_vector` orders it."""
    w = 2.0 * np.pi * frequency_hz
    out = []
    for term in model.terms:
        gain = linearised.describing_gain(term.basis, preload_m, amplitude_m)
        out.append(gain + 0j)
        for gk, tk in zip(term.relaxation.g, term.relaxation.tau):
            iwt = 1j * w * tk
            out += [gain * iwt / (1.0 + iwt), gain * gk * iwt / (1.0 + iwt) ** 2]
    return np.array(out)


def parameter_gradient(model, value, step_g=FD_STEP_G, step_log_tau=FD_STEP_LOG_TAU):
    """d value(model) / dtheta by central differences, theta as `uncertainty.parameter_vector`
    orders it: an array of value's shape per parameter (last axis), value a number or an
    array (any member of the family)."""
    names, theta = parameter_vector(model)
    cols = []
    for i in range(theta.size):
        h = (step_log_tau if ".log_tau[" in names[i]
             else step_g * max(abs(theta[i]), term_scale(names, theta, i)))
        up, dn = theta.copy(), theta.copy()
        up[i] += h
        dn[i] -= h
        cols.append((np.asarray(value(with_parameters(model, up)))
                     - np.asarray(value(with_parameters(model, dn)))) / (2 * h))
    return np.stack(cols, axis=-1) if cols else np.zeros(0)


def numeric_gradient(model, frequency_hz, amplitude_m, preload_m, step_g=FD_STEP_G,
                     step_log_tau=FD_STEP_LOG_TAU) -> np.ndarray:
    """dK*/dtheta by central differences of `stiffness` (any member of the family)."""
    return parameter_gradient(
        model, lambda m: stiffness(m, frequency_hz, amplitude_m, preload_m), step_g,
        step_log_tau).astype(complex)


def propagate(k_star: complex, grad: np.ndarray, cov: np.ndarray):
    """(u K', u K'', u |K*|, u delta) from dK*/dtheta and cov(theta) (fixed parameters: NaN
    rows in cov are left out)."""
    free = ~np.isnan(np.diag(cov))
    c = cov[np.ix_(free, free)]
    g = grad[free]
    mag = abs(k_star)
    jac = np.vstack([g.real, g.imag, (np.conj(k_star) * g).real / mag,
                     (np.conj(k_star) * g).imag / mag ** 2])
    var = np.einsum("ij,jk,ik->i", jac, c, jac)
    return tuple(float(np.sqrt(max(v, 0.0))) for v in var)


def datasheet(model, frequencies_hz, amplitudes_m, preloads_m, covariance=None,
              calibrated_range=None) -> list:
    """Cells in preload, amplitude, frequency order."""
    closed = measured.prediction_method(model) == "harmonic"
    cells = []
    for d0 in preloads_m:
        for a in amplitudes_m:
            for f in frequencies_hz:
                k = stiffness(model, f, a, d0)
                cell = Cell(float(f), float(a), float(d0), k)
                if covariance is not None:
                    grad = (harmonic_gradient(model, f, a, d0) if closed
                            else numeric_gradient(model, f, a, d0))
                    (cell.u_storage, cell.u_loss, cell.u_abs,
                     cell.u_delta) = propagate(k, grad, covariance.cov)
                if calibrated_range is not None:
                    cell.outside = calibrated_range.outside(f, a, d0)
                cells.append(cell)
    return cells
