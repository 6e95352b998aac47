"""Regressor columns of the model family over one continuous record with a constant step.

Every member of the family the diagnosis fits is linear in its amplitudes once its few
"shape" parameters are fixed (time constants, the shift factor, the friction element's yield
displacement, the Mullins softening): force = X(shape) @ amplitudes. This module builds the
columns of X; `fit.py` solves for the amplitudes (variable projection) and searches the shapes.

- hereditary column of basis f with time constant tau: h(t) = int exp(-(t-s)/tau) df(d(s)),
  exact for piecewise-linear d (the same kernels as the core), optionally in a material time
  whose clock runs 1/a(d) times faster (amplitude-dependent relaxation, a Schapery-type shift);
- elastic column f(d);
- friction column: a Jenkins element (spring in series with a slider), normalised to +-1,
  which is rate independent: the loop width it adds does not shrink at slow rates;
- Mullins softening multiplies the material columns by 1 - eta (1 - |d| / max_past |d|);
- drift columns 1 and t (an instrument offset and a linear drift).
"""

import numpy as np
from scipy.signal import lfilter

from ..model.basis import get_basis
from ..model.exact_kernels import decay

D_REF_M = 8e-3          # reference displacement of the shift factor (the paper's largest d)
_BLOCK = 48             # block length of the time-varying first-order scan


def shift_factor(d, beta: float):
    """a(d) = exp(-beta (d / D_REF)^2): relaxation times become tau a(d) (beta > 0: faster)."""
    return np.exp(-beta * (np.asarray(d, dtype=float) / D_REF_M) ** 2)


def hereditary_column(basis_name: str, tau: float, dt: float, d, d0: float = 0.0,
                      beta: float | None = None):
    """h_k over the record (m, s): the state of one Prony mode of basis f driven by d.

    The specimen is at rest at d0 = 0 before the first sample, so the first sample is a step.
    With `beta` the step's kernel argument is dt / (tau a(d_mid)) (material time).
    """
    basis = get_basis(basis_name)
    d = np.asarray(d, dtype=float)
    dprev = np.concatenate(([d0], d[:-1]))
    if beta is None or beta == 0.0:
        x = dt / tau
        w = [float(c) for c in basis.increment_coefficients(np.asarray(x))]
        a = float(decay(x))
        inc = basis.increment(dprev, d, w)
        inc[0] = basis.value(d[0]) - basis.value(d0)   # the initial step
        h = lfilter([1.0], [1.0, -a], inc)
        return h
    x = dt / (tau * shift_factor(0.5 * (dprev + d), beta))
    w = basis.increment_coefficients(x)
    inc = basis.increment(dprev, d, w)
    inc[0] = basis.value(d[0]) - basis.value(d0)
    return scan(decay(x), inc)


def scan(a, u):
    """h[i] = a[i] h[i-1] + u[i], h[-1] = 0, vectorised in short blocks (a in (0, 1])."""
    n = len(u)
    out = np.empty(n)
    h = 0.0
    if n and float(np.min(a)) < 0.5:   # steep decays: the plain loop cannot underflow
        for i, (ai, ui) in enumerate(zip(a.tolist(), u.tolist())):
            h = ai * h + ui
            out[i] = h
        return out
    for i0 in range(0, n, _BLOCK):
        ab = a[i0:i0 + _BLOCK]
        ub = u[i0:i0 + _BLOCK]
        logp = np.cumsum(np.log(np.maximum(ab, 1e-300)))
        # h_i = P_i (h + sum_{j<=i} u_j / P_j); P_j >= exp(-BLOCK * max x) stays representable
        p = np.exp(logp)
        hb = p * (h + np.cumsum(ub / p))
        out[i0:i0 + len(ub)] = hb
        h = hb[-1]
    return out


def friction_column(d, yield_m: float):
    """Normalised Jenkins element: z_i = clip(z_{i-1} + (d_i - d_{i-1}) / yield, -1, 1)."""
    d = np.asarray(d, dtype=float)
    steps = (np.diff(d, prepend=0.0) / yield_m).tolist()
    out = np.empty(len(steps))
    z = 0.0
    for i, s in enumerate(steps):
        z += s
        if z > 1.0:
            z = 1.0
        elif z < -1.0:
            z = -1.0
        out[i] = z
    return out


def mullins_softness(d):
    """1 - |d| / max_past |d| (0 on virgin loading, up to 1 far below the largest past |d|)."""
    ad = np.abs(np.asarray(d, dtype=float))
    peak = np.maximum.accumulate(ad)
    out = np.zeros_like(ad)
    loaded = peak > 1e-5
    out[loaded] = 1.0 - ad[loaded] / peak[loaded]
    return out
