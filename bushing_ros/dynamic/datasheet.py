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

Calibrated range (`CalibratedRange.from_campaign`), from the calibration's tests:
- displacement: the lowest and highest displacement reached; a cell needs d0 - A and d0 + A in it;
- frequency: from 1/(2 pi T) with T the longest test (slower than that, no test saw the
  relaxation finish) up to the fastest excitation (`fastest_half_cycle_hz`): the signal is cut
  into monotone moves at its reversals, and each move's 10-90 % transition time is read as that
  of a sine's half cycle (f exactly for a sine, 0.369/T* for a ramp of rise time T*, the
  fundamental for a triangle; a preload ramp before a sine is a slower move of its own).
Cells outside are kept, marked (`in_calibrated_range` false, `outside` says why) and warned about.
"""

from dataclasses import dataclass, field

import numpy as np

from . import linearised, measured
from .uncertainty import parameter_vector, term_scale, with_parameters

# Simulated K* is settled to ~1e-7 of the force amplitude (simulated.SETTLE_TOLERANCE): steps
# well above that, the truncation error of a central difference is O(step^2).
FD_STEP_G, FD_STEP_LOG_TAU = 1e-3, 1e-2
OUTSIDE_KINDS = ("displacement_above", "displacement_below", "frequency_above",
                 "frequency_below")


# A move must reverse by this fraction of the test's displacement span, and by NOISE_BAND times
# the median |second difference| of d (1.65 sigma for white noise, ~0 on a smooth signal: 16
# sigma clears the spread of noise about a hold), to count as a reversal.
REVERSAL_FRACTION = 1e-3
NOISE_BAND = 10.0
# Phase a sine's half cycle (-cos, 0..pi) spends between 10 % and 90 % of its excursion.
SINE_10_90_RAD = np.pi - 2.0 * np.arccos(0.8)


def reversals(d, band):
    """Indices of the turning points of d (each the last sample of its extreme) with a hysteresis
    band: a reversal counts once d has come back by more than `band`. Starts with 0; ends with
    the last extreme."""
    turns, direction, ext = [0], 0, 0
    for i in range(1, len(d)):
        x = d[i]
        if direction == 0:
            if abs(x - d[0]) > band:
                direction, ext = (1 if x > d[0] else -1), i
        elif direction * (x - d[ext]) >= 0:
            ext = i
        elif direction * (d[ext] - x) > band:
            turns.append(ext)
            direction, ext = -direction, i
    if direction != 0:
        turns.append(ext)
    return turns


def _crossing_time(t, d, i0, i1, level, sign):
    seg = sign * (d[i0:i1 + 1] - level)
    k = int(np.argmax(seg >= 0))
    if k == 0:
        return float(t[i0])
    a, b = seg[k - 1], seg[k]   # a < 0 <= b: linear interpolation between the two samples
    return float(t[i0 + k - 1] + (t[i0 + k] - t[i0 + k - 1]) * (-a) / (b - a))


def fastest_half_cycle_hz(t, d) -> float:
    """The frequency of the sine whose half cycle moves as fast (10-90 %) as the fastest
    monotone move of the record (0 for a record that does not move). Moves between two
    reversals count where there are any (oscillations); else the whole record's (a ramp)."""
    t, d = np.asarray(t, dtype=float), np.asarray(d, dtype=float)
    span = float(d.max() - d.min()) if d.size else 0.0
    if not span > 0:
        return 0.0
    band = REVERSAL_FRACTION * span
    if d.size > 2:
        band = max(band, NOISE_BAND * float(np.median(np.abs(np.diff(d, 2)))))
    turns = reversals(d, band)
    moves = list(zip(turns[:-1], turns[1:]))
    if len(moves) > 2:
        # the first and last moves may be cut short (a sine starting at its mean): moves
        # between two reversals say it exactly
        moves = moves[1:-1]
    best = 0.0
    for i0, i1 in moves:
        d0, d1 = d[i0], d[i1]
        sign = 1.0 if d1 > d0 else -1.0
        t10 = _crossing_time(t, d, i0, i1, d0 + 0.1 * (d1 - d0), sign)
        t90 = _crossing_time(t, d, i0, i1, d0 + 0.9 * (d1 - d0), sign)
        if t90 > t10:
            best = max(best, SINE_10_90_RAD / (2.0 * np.pi * (t90 - t10)))
    return best


@dataclass
class CalibratedRange:
    d_min_m: float
    d_max_m: float
    f_min_hz: float | None = None
    f_max_hz: float | None = None
    source: str = ""

    @classmethod
    def from_model(cls, model):
        """What the params file says (|d| <= calibrated_range); no frequency band."""
        r = float(model.calibrated_range_m)
        return cls(-r, r, None, None, "the params file's calibrated_range")

    @classmethod
    def from_campaign(cls, campaign, ids=None):
        tests = [t for t in campaign.tests if not t.aborted and (ids is None or t.id in ids)]
        if not tests:
            return None
        d_lo, d_hi, longest, fastest = np.inf, -np.inf, 0.0, 0.0
        for t in tests:
            d, ts = np.asarray(t.d, dtype=float), t.t
            d_lo, d_hi = min(d_lo, float(d.min())), max(d_hi, float(d.max()))
            longest = max(longest, float(ts[-1] - ts[0]))
            fastest = max(fastest, fastest_half_cycle_hz(ts, d))
        return cls(float(d_lo), float(d_hi),
                   float(1.0 / (2.0 * np.pi * longest)) if longest > 0 else None,
                   float(fastest) or None, f"{len(tests)} calibration tests")

    def outside(self, frequency_hz, amplitude_m, preload_m) -> list:
        """[(kind, why)] for a cell outside the range (empty when it is inside); kind is one
        of OUTSIDE_KINDS."""
        why = []
        lo, hi = preload_m - amplitude_m, preload_m + amplitude_m
        tol = 1e-9 * max(abs(self.d_min_m), abs(self.d_max_m), 1e-3)
        if hi > self.d_max_m + tol:
            why.append(("displacement_above", f"d0 + A = {hi * 1e3:.4g} mm above the largest "
                        f"calibrated displacement {self.d_max_m * 1e3:.4g} mm"))
        if lo < self.d_min_m - tol:
            why.append(("displacement_below", f"d0 - A = {lo * 1e3:.4g} mm below the smallest "
                        f"calibrated displacement {self.d_min_m * 1e3:.4g} mm"))
        if self.f_max_hz is not None and frequency_hz > self.f_max_hz * (1 + 1e-9):
            why.append(("frequency_above", f"{frequency_hz:g} Hz above the fastest calibration "
                        f"excitation {self.f_max_hz:.3g} Hz"))
        if self.f_min_hz is not None and frequency_hz < self.f_min_hz * (1 - 1e-9):
            why.append(("frequency_below", f"{frequency_hz:g} Hz below 1/(2 pi x longest "
                        f"calibration test) = {self.f_min_hz:.3g} Hz"))
        return why

    def as_dict(self):
        return {"displacement_mm": [self.d_min_m * 1e3, self.d_max_m * 1e3],
                "frequency_hz": [self.f_min_hz, self.f_max_hz], "from": self.source}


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


def numeric_gradient(model, frequency_hz, amplitude_m, preload_m, step_g=FD_STEP_G,
                     step_log_tau=FD_STEP_LOG_TAU) -> np.ndarray:
    """dK*/dtheta by central differences of `stiffness` (any member of the family)."""
    names, theta = parameter_vector(model)
    out = np.zeros(theta.size, dtype=complex)
    for i in range(theta.size):
        h = (step_log_tau if ".log_tau[" in names[i]
             else step_g * max(abs(theta[i]), term_scale(names, theta, i)))
        up, dn = theta.copy(), theta.copy()
        up[i] += h
        dn[i] -= h
        out[i] = (stiffness(with_parameters(model, up), frequency_hz, amplitude_m, preload_m)
                  - stiffness(with_parameters(model, dn), frequency_hz, amplitude_m,
                              preload_m)) / (2 * h)
    return out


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


def range_warnings(cells, calibrated_range) -> list:
    """One line per kind of excursion: how many cells, the range, which values."""
    out = []
    n = len(cells)
    for kind in OUTSIDE_KINDS:
        hit = [c for c in cells if any(k == kind for k, _ in c.outside)]
        if not hit:
            continue
        r = calibrated_range
        if kind.startswith("frequency"):
            vals = sorted({c.frequency_hz for c in hit})
            what = (f"frequency above {r.f_max_hz:.3g} Hz, the fastest calibration excitation"
                    if kind == "frequency_above" else
                    f"frequency below {r.f_min_hz:.3g} Hz, 1/(2 pi x the longest calibration "
                    "test)")
            which = ", ".join(f"{v:g}" for v in vals) + " Hz"
        else:
            vals = sorted({(c.preload_m * 1e3, c.amplitude_m * 1e3) for c in hit})
            what = (f"d0 + A above {r.d_max_m * 1e3:.4g} mm" if kind == "displacement_above"
                    else f"d0 - A below {r.d_min_m * 1e3:.4g} mm") + \
                ", outside the displacements the calibration reached"
            which = ", ".join(f"d0 = {d:g} mm A = {a:g} mm" for d, a in vals)
        out.append(f"{len(hit)} of {n} data-sheet cells outside the calibrated range: {what} "
                   f"({which})")
    return out
