"""First harmonics of sampled signals, and K*, delta from them with a cycle-to-cycle uncertainty.

Convention: a signal x(t) ~ Re(X1 e^{iwt}), so d = A sin(wt) has D1 = -iA, and the stiffness
is K* = F1 / D1 (delta = arg K*, positive when force leads displacement).
"""

from dataclasses import dataclass, field

import numpy as np

from ..errors import BadInput


def dft_first_harmonic(x, samples_per_cycle: int):
    """X1 = (2/M) sum x_i e^{-2 pi i i/N} over M samples (whole cycles, N per cycle, uniform).

    Exact projection: every other harmonic below the Nyquist frequency and the mean drop out.
    """
    x = np.asarray(x, dtype=float)
    n = int(samples_per_cycle)
    if x.size % n:
        raise ValueError(f"{x.size} samples is not a whole number of {n}-sample cycles")
    phase = np.exp(-2j * np.pi * (np.arange(x.size) % n) / n)
    return 2.0 * np.dot(x, phase) / x.size


def _design(t, omega, drift_order, harmonics):
    tc = t - 0.5 * (t[0] + t[-1])
    span = max(abs(tc[0]), abs(tc[-1]), 1e-300)
    h = min(harmonics, (t.size - (drift_order + 1) - 1) // 2)
    if h < 1:
        raise ValueError(f"{t.size} samples are too few for a first-harmonic fit")
    cols = [(tc / span) ** p for p in range(drift_order + 1)]
    for k in range(1, h + 1):
        cols += [np.cos(k * omega * t), np.sin(k * omega * t)]
    return np.column_stack(cols)


def fit_first_harmonic(t, x, omega: float, drift_order: int = 0, harmonics: int = 5):
    """X1 from a least-squares fit over one window: polynomial drift + harmonics 1..H of w.

    The higher harmonics are in the basis because, unlike the mean, they are not orthogonal to
    drift polynomials and would otherwise leak into the first harmonic. Over a single cycle
    keep drift_order <= 1: a parabola looks like cos(wt) there, and fitting both inflates the
    variance of the loss component ~25 fold (drift is taken out over many cycles instead,
    `fit_drift`).
    """
    t = np.asarray(t, dtype=float)
    coef, *_ = np.linalg.lstsq(_design(t, omega, drift_order, harmonics),
                               np.asarray(x, dtype=float), rcond=None)
    a, b = coef[drift_order + 1], coef[drift_order + 2]
    return complex(a, -b)


def fit_drift(t, x, omega: float, drift_order: int = 3, harmonics: int = 5):
    """The slow polynomial part of x over a window of several cycles (relaxation transients,
    a drifting force offset), fitted together with the harmonics of w."""
    t = np.asarray(t, dtype=float)
    a = _design(t, omega, drift_order, harmonics)
    coef, *_ = np.linalg.lstsq(a, np.asarray(x, dtype=float), rcond=None)
    return a[:, :drift_order + 1] @ coef[:drift_order + 1]


@dataclass
class StiffnessEstimate:
    """|K*| and delta of one sine test from its steady cycles (SI: N/m, rad, m, Hz)."""

    frequency_hz: float
    amplitude_m: float
    offset_m: float
    k_abs: float
    k_abs_u: float          # standard uncertainty of the mean over cycles (N/m)
    delta: float            # rad
    delta_u: float          # rad
    cycles_used: int
    cycles_skipped: int
    per_cycle: np.ndarray = field(repr=False, default=None)  # complex K* of each steady cycle

    @property
    def k_star(self) -> complex:
        return self.k_abs * np.exp(1j * self.delta)

    def summary(self) -> dict:
        """The JSON/CSV figures in report units (N/mm, degrees, mm)."""
        return {
            "frequency_hz": self.frequency_hz,
            "amplitude_mm": self.amplitude_m * 1e3,
            "offset_mm": self.offset_m * 1e3,
            "K_abs_N_per_mm": self.k_abs * 1e-3,
            "K_abs_u_N_per_mm": self.k_abs_u * 1e-3,
            "delta_deg": float(np.degrees(self.delta)),
            "delta_u_deg": float(np.degrees(self.delta_u)),
            "cycles_used": self.cycles_used,
            "cycles_skipped": self.cycles_skipped,
        }


def cycle_windows(t, t_start: float, frequency_hz: float, cycles: int):
    """Index slices of whole cycles [t_start + jT, t_start + (j+1)T) that lie inside the record."""
    t = np.asarray(t, dtype=float)
    period = 1.0 / frequency_hz
    half = 0.5 * float(np.median(np.diff(t))) if t.size > 1 else 0.0
    out = []
    for j in range(int(cycles)):
        a = t_start + j * period
        b = a + period
        if b - half > t[-1] + half:
            break
        i0 = int(np.searchsorted(t, a - half))
        i1 = int(np.searchsorted(t, b - half))
        out.append(slice(i0, i1))
    return out


def estimate_stiffness(t, d, f, frequency_hz: float, t_start: float, cycles: int,
                       skip_cycles: int, name: str = "sine test",
                       t_f=None) -> StiffnessEstimate:
    """K* from each whole steady cycle; the estimate is their mean, u its standard error.

    t (s), d (m) and f (N) are the test's samples; `t_f` (s), when given, the force's own
    stamps (two clocks: f at t_f, d at t): each channel's cycles are then fitted at its own
    samples. The first `skip_cycles` cycles are start-up transient and not used. Fewer than 2
    steady cycles leave no scatter to judge the estimate by: BadInput naming the test.
    """
    t = np.asarray(t, dtype=float)
    d = np.asarray(d, dtype=float)
    f = np.asarray(f, dtype=float)
    tf = t if t_f is None else np.asarray(t_f, dtype=float)
    windows = cycle_windows(t, t_start, frequency_hz, cycles)[skip_cycles:]
    f_windows = windows if t_f is None else cycle_windows(tf, t_start, frequency_hz,
                                                          cycles)[skip_cycles:]
    if min(len(windows), len(f_windows)) < 2:
        n = min(len(windows), len(f_windows))
        raise BadInput(f"{name}: {n} steady cycle(s) at {frequency_hz:g} Hz after "
                       f"skipping {skip_cycles} start-up cycle(s); at least 2 are needed")
    windows = windows[:len(f_windows)]
    f_windows = f_windows[:len(windows)]
    omega = 2.0 * np.pi * frequency_hz
    for w in windows + (f_windows if t_f is not None else []):
        if w.stop - w.start < 8:
            raise BadInput(f"{name}: {w.stop - w.start} samples per cycle at {frequency_hz:g} "
                           f"Hz; at least 8 are needed for a first-harmonic fit")
    # Slow drift (the relaxation left from the ramp to d0, start-up transients of slow modes)
    # out over all steady cycles at once, a cubic at most; then each cycle on its own (mean
    # and harmonics only: nearly orthogonal, so no variance is lost to drift terms).
    whole = slice(windows[0].start, windows[-1].stop)
    f_whole = slice(f_windows[0].start, f_windows[-1].stop)
    order = min(3, len(windows) - 1)
    d_steady = d[whole] - fit_drift(t[whole], d[whole], omega, order)
    f_steady = f[f_whole] - fit_drift(tf[f_whole], f[f_whole], omega, order)
    ks, amps, means = [], [], []
    for w, wf in zip(windows, f_windows):
        loc = slice(w.start - whole.start, w.stop - whole.start)
        f_loc = slice(wf.start - f_whole.start, wf.stop - f_whole.start)
        d1 = fit_first_harmonic(t[w], d_steady[loc], omega)
        f1 = fit_first_harmonic(tf[wf], f_steady[f_loc], omega)
        if d1 == 0:
            raise BadInput(f"{name}: no displacement oscillation at {frequency_hz:g} Hz")
        ks.append(f1 / d1)
        amps.append(abs(d1))
        means.append(float(np.mean(d[w])))
    ks = np.array(ks)
    n = len(ks)
    # Mean of the complex per-cycle K*: unbiased under noise (a mean of |K_j| is not). Its
    # scatter splits into a radial part (|K*|) and a tangential part (delta).
    k_mean = complex(np.mean(ks))
    rot = ks * (abs(k_mean) / k_mean)
    u_radial = float(np.std(rot.real, ddof=1) / np.sqrt(n))
    u_tangential = float(np.std(rot.imag, ddof=1) / np.sqrt(n))
    return StiffnessEstimate(
        frequency_hz=float(frequency_hz), amplitude_m=float(np.mean(amps)),
        offset_m=float(np.mean(means)), k_abs=abs(k_mean), k_abs_u=u_radial,
        delta=float(np.angle(k_mean)), delta_u=u_tangential / abs(k_mean), cycles_used=n,
        cycles_skipped=int(skip_cycles), per_cycle=ks)
