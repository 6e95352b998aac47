"""Regressor columns of the model family over one continuous record, at its own stamps.

Every member of the family the diagnosis fits is linear in its amplitudes once its few
"shape" parameters are fixed (time constants, the shift factor, the friction element's yield
displacement, the Mullins softening): force = X(shape) @ amplitudes. This module builds the
columns of X; `fit.py` solves for the amplitudes (variable projection) and searches the shapes.

The forms are those of the model family (docs/model_family.md), so a fitted member is written
to a params file that `bushing_node` runs as it was fitted; the code is this module's own
(vectorised), and the tests hold it to the core's `BushingState`.
- hereditary column of basis f with time constant tau: h(t) = int exp(-(t-s)/tau) df(d(s)),
  exact for piecewise-linear d, optionally in reduced time dpsi = dt / a(d) (Schapery-type
  shift, amplitude-dependent relaxation);
- elastic column f(d);
- friction column: a Dahl element normalised to +-1, rate independent: the loop width it adds
  does not shrink at slow rates;
- Mullins softening multiplies the material columns by 1 - softening erf((d_max - |d|)/width);
- drift columns 1 and t (an instrument offset and a linear drift).
"""

import numpy as np
from scipy.special import erf

from ..model.basis import get_basis
from ..model.exact_kernels import decay
from ..model.mode_columns import RecordSteps

D_REF_M = 8e-3          # d_ref of the shift factor: the paper's largest d
_BLOCK = 48             # block length of the time-varying first-order scan


def inverse_shift(d, c: float):
    """1 / a(d) of the family's shift factor, log10 a(d) = -c (d / D_REF)^2."""
    return np.exp(np.log(10.0) * c * (np.asarray(d, dtype=float) / D_REF_M) ** 2)


def hereditary_column(basis_name: str, tau: float, dt, d, from_rest=(0,),
                      shift_c: float | None = None, steps: RecordSteps | None = None):
    """h_k over the record (m, s): the state of one Prony mode of basis f driven by d.

    dt: the step ending at each sample (an array; a number means a constant step). The
    specimen is at rest at d = 0 before the first sample and every `from_rest` sample, so
    those samples are steps from zero. Without a shift factor this is the core's own unit mode
    (`model.mode_columns`, shared with the direct calibration; `steps` caches its tau-free
    parts). With `shift_c` each step lasts dpsi = int dt / a(d) in reduced time (Simpson on the
    linear step, as the family's `ShiftFactor.reduced_step`).
    """
    d = np.asarray(d, dtype=float)
    dt = np.broadcast_to(np.asarray(dt, dtype=float), d.shape)
    if shift_c is None or shift_c == 0.0:
        steps = RecordSteps(dt, d, from_rest) if steps is None else steps
        return steps.column(basis_name, tau)
    basis = get_basis(basis_name)
    fresh = sorted({0, *(int(i) for i in from_rest if 0 <= int(i) < d.size)})
    dprev = np.concatenate(([0.0], d[:-1]))
    dprev[fresh] = 0.0
    dpsi = dt * (inverse_shift(dprev, shift_c) + 4.0 * inverse_shift(0.5 * (dprev + d), shift_c)
                 + inverse_shift(d, shift_c)) / 6.0
    x = dpsi / tau
    w = basis.increment_coefficients(x)
    inc = basis.increment_array(dprev, d, w)
    inc[fresh] = basis.value(d[fresh])
    out = np.empty(d.size)
    for i0, i1 in zip(fresh, fresh[1:] + [d.size]):   # each segment from rest
        out[i0:i1] = scan(decay(x[i0:i1]), inc[i0:i1])
    return out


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


def _fresh(n, from_rest):
    return sorted({0, *(int(i) for i in from_rest if 0 <= int(i) < n)})


def friction_column(d, slip_m: float, from_rest=(0,)):
    """Dahl element normalised to +-1: z1 = s + (z0 - s) exp(-|dd| / slip), s = sgn(dd);
    z = 0 and d = 0 before the first sample and every from_rest sample."""
    d = np.asarray(d, dtype=float)
    fresh = _fresh(d.size, from_rest)
    prev = np.concatenate(([0.0], d[:-1]))
    prev[fresh] = 0.0
    steps = d - prev
    sgn = np.sign(steps).tolist()
    dec = np.exp(-np.abs(steps) / slip_m).tolist()
    out = np.empty(len(d))
    starts = set(fresh)
    z = 0.0
    for i, (s, e) in enumerate(zip(sgn, dec)):
        if i in starts:
            z = 0.0
        if s != 0.0:
            z = s + (z - s) * e
        out[i] = z
    return out


def mullins_softness(d, width_m: float, from_rest=(0,)):
    """erf((d_max - |d|) / width), d_max = largest |d| so far since the last fresh start (the
    family's Mullins factor)."""
    ad = np.abs(np.asarray(d, dtype=float))
    fresh = _fresh(ad.size, from_rest)
    d_max = np.empty_like(ad)
    for i0, i1 in zip(fresh, fresh[1:] + [ad.size]):
        d_max[i0:i1] = np.maximum.accumulate(ad[i0:i1])
    return erf((d_max - ad) / width_m)
