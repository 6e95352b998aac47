"""Dynamic stiffness K* and loss angle delta of the model, in closed form.

Derivation (small oscillation about a fully relaxed static displacement d0). The model is

    F(t) = sum_n [ g_n_inf f_n(d(t)) + sum_k g_nk h_nk(t) ],
    h_nk(t) = int_-inf^t exp(-(t-s)/tau_nk) d/ds f_n(d(s)) ds.

Hold d = d0 long enough that every h_nk has decayed (t >> max tau), then add d(t) = d0 + x(t)
with x small: f_n(d0 + x) = f_n(d0) + f_n'(d0) x + O(x^2), so d/ds f_n(d(s)) = f_n'(d0) x'(s)
to first order and the force about its static value F0 = sum_n g_n_inf f_n(d0) is

    F - F0 = sum_n f_n'(d0) [ g_n_inf x(t) + sum_k g_nk int exp(-(t-s)/tau_nk) x'(s) ds ].

For x = Re(X e^{iwt}) the integral is Re(X iw tau/(1 + iw tau) e^{iwt}) (the steady part: the
start transient decays with exp(-t/tau)), hence F - F0 = Re(K* X e^{iwt}) with

    K*(w; d0) = sum_n f_n'(d0) G_n*(w),   G_n*(w) = g_n_inf + sum_k g_nk iw tau_nk/(1 + iw tau_nk),

the complex modulus of each relaxation function (its Carson transform). |K*| is the dynamic
stiffness, delta = arg K* the loss angle. f_n'(d0) = 0 for f = d^3 at d0 = 0, so the cubic term
only stiffens with preload.

Beyond first order. The separable model is a Hammerstein system (a static nonlinearity f_n
followed by the linear filter G_n), so for a finite sine d = d0 + A sin(wt) the first harmonic
of the steady force is exactly sum_n N_n(A, d0) G_n*(w), with N_n the describing-function gain
of f_n (`describing_gain`: 3 d0^2 + 3/4 A^2 for d^3). That is the model's own amplitude
dependence; it tends to K* as A -> 0.

Extension members of the model family say themselves whether this covers them
(`Member.linearised`, model/members/): an instrument offset has no first harmonic in steady
state, and a member that sets the material clock a(d) (stage `clock`) linearises to time
constants a(d0) tau (in `dynamic_stiffness`; the finite-amplitude `harmonic_stiffness` holds for
the viscoelastic terms alone, so `measured.predict` simulates once any material member is on).
The others (a rate-independent element not differentiable at a reversal, a softening with a
kink at the largest past displacement, which the oscillation itself moves) have no
linearisation and are treated by simulation (`simulated.py`); `by_simulation(model)` names
them.

Everything is SI inside (N/m, rad, rad/s); `*_N_per_mm` / `*_deg` helpers are for reports.
"""

import numpy as np
from scipy.optimize import brentq

from ..model import family
from ..model.pipkin_rogers import BushingModel, PronySeries


def complex_modulus(relaxation: PronySeries, omega):
    """G*(w) = g_inf + sum_k g_k iw tau_k / (1 + iw tau_k) for angular frequency w (rad/s)."""
    omega = np.asarray(omega, dtype=float)
    out = relaxation.g_inf + 0j * omega
    for gk, tk in zip(relaxation.g, relaxation.tau):
        iwt = 1j * omega * tk
        out = out + gk * iwt / (1.0 + iwt)
    return out


def sampled_complex_modulus(relaxation: PronySeries, omega, dt_s: float, k_max: int = 4000):
    """G* as seen at the samples of a sampled sine that is linearly interpolated between samples.

    The rig (and the exact recursive model) apply the piecewise-linear interpolant of the samples
    of e^{iwt}, which is sum_k sinc^2((w + k ws) dt/2) e^{i(w + k ws) t}, ws = 2 pi/dt; at the
    sample times every component aliases back onto w, so the first harmonic of the sampled
    force is sum_k sinc^2(...) G*(w + k ws). The weights sum to 1, so with G* = G_inst -
    sum_j g_j/(1 + iw tau_j) the truncated tail is O(1/k_max^2) of a term that itself falls
    like 1/k.
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=float))
    k = np.arange(-k_max, k_max + 1)
    nu = omega[:, None] + k[None, :] * (2.0 * np.pi / dt_s)
    half = nu * dt_s / 2.0
    w = np.sinc(half / np.pi) ** 2  # numpy's sinc is sin(pi x)/(pi x)
    out = relaxation.instantaneous + 0j * omega
    for gj, tj in zip(relaxation.g, relaxation.tau):
        out = out - gj * np.sum(w / (1.0 + 1j * nu * tj), axis=1)
    return out


def describing_gain(basis, d0_m: float, amplitude_m: float):
    """N(A, d0) = (1/(pi A)) int_0^2pi f(d0 + A sin t) sin t dt, the first-harmonic gain of f.

    Exact for the polynomial bases (a uniform grid integrates trigonometric polynomials of
    degree below its size exactly); f'(d0) at A = 0.
    """
    if amplitude_m == 0.0:
        return float(basis.derivative(float(d0_m)))
    theta = 2.0 * np.pi * np.arange(64) / 64
    s = np.sin(theta)
    return float(np.mean(basis.value(d0_m + amplitude_m * s) * s) * 2.0 / amplitude_m)


def dynamic_stiffness(model: BushingModel, frequency_hz, d0_m: float = 0.0):
    """Linearised K*(w; d0) in N/m (complex, broadcast over frequency_hz).

    A shift factor a(d) (reduced time dpsi = dt/a(d)) linearises to time constants a(d0) tau:
    its modulation by the oscillation multiplies a first-order increment, so it is second order.
    """
    omega = 2.0 * np.pi * np.asarray(frequency_hz, dtype=float)
    clocks = family.on(model, "clock")
    scale = float(clocks[0][1].a(float(d0_m))) if clocks else 1.0
    out = 0j * omega
    for term in model.terms:
        r = term.relaxation
        if scale != 1.0:
            r = PronySeries(r.g_inf, r.g, tuple(scale * t for t in r.tau))
        out = out + float(term.basis.derivative(float(d0_m))) * complex_modulus(r, omega)
    return out


def harmonic_stiffness(model: BushingModel, frequency_hz, amplitude_m: float,
                       d0_m: float = 0.0, dt_s: float | None = None):
    """First-harmonic stiffness F1/D1 of the steady response to d0 + A sin(wt) (N/m).

    Exact for the viscoelastic terms of a continuous sine (Hammerstein structure, see the module
    docstring). With dt_s, the sine is taken as the rig applies it: sampled every dt_s and
    linear in between (`sampled_complex_modulus`); the cross effect of sampling and the cubic
    nonlinearity is left out (relative size ~ (w dt)^2/12 * A^2/(4 d0^2 + A^2)).
    """
    omega = 2.0 * np.pi * np.asarray(frequency_hz, dtype=float)
    out = 0j * omega
    for term in model.terms:
        gain = describing_gain(term.basis, d0_m, amplitude_m)
        if dt_s is None:
            g_star = complex_modulus(term.relaxation, omega)
        else:
            g_star = sampled_complex_modulus(term.relaxation, omega, dt_s).reshape(omega.shape)
        out = out + gain * g_star
    return out


def by_simulation(model: BushingModel) -> list:
    """Names of the model's extension members that `dynamic_stiffness` does not cover."""
    return sorted(k for k in model.extensions if not family.get(k).linearised)


def _tan_delta_slope(model: BushingModel, d0_m: float, omega: float) -> float:
    """Numerator of d delta/dw = (Re K Im K' - Im K Re K')/|K|^2, from closed-form derivatives."""
    re = im = dre = dim = 0.0
    for term in model.terms:
        c = float(term.basis.derivative(float(d0_m)))
        r = term.relaxation
        re += c * r.g_inf
        for gk, tk in zip(r.g, r.tau):
            x = omega * tk
            den = 1.0 + x * x
            re += c * gk * x * x / den
            im += c * gk * x / den
            dre += c * gk * 2.0 * omega * tk * tk / den ** 2
            dim += c * gk * tk * (1.0 - x * x) / den ** 2
    return re * dim - im * dre


def loss_peak_frequencies(model: BushingModel, d0_m: float = 0.0, f_min_hz: float = 1e-5,
                          f_max_hz: float = 1e4, grid: int = 2000) -> list:
    """Frequencies (Hz) where the loss angle has a local maximum: roots of d delta/dw = 0.

    The sign of the slope is scanned on a log grid, and each + to - change refined by Brent's
    method on the closed-form derivative (no simulation involved).
    """
    omegas = 2.0 * np.pi * np.geomspace(f_min_hz, f_max_hz, grid)
    slope = np.array([_tan_delta_slope(model, d0_m, w) for w in omegas])
    peaks = []
    for i in np.nonzero((slope[:-1] > 0) & (slope[1:] <= 0))[0]:
        w = brentq(lambda w: _tan_delta_slope(model, d0_m, w), omegas[i], omegas[i + 1],
                   xtol=1e-14, rtol=1e-13)
        peaks.append(w / (2.0 * np.pi))
    return peaks


def relaxation_frequencies_hz(model: BushingModel) -> list:
    """1/(2 pi tau) of every Prony mode, ascending."""
    return sorted(1.0 / (2.0 * np.pi * t) for term in model.terms for t in term.relaxation.tau)
