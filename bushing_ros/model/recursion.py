"""The reference step of the Pipkin-Rogers model: one sample of the exact recursive update.

The paper's force (docs/paper.md, Eq. 2 with Eq. 13 and 16, i.e. Eq. 18-19) written with one
state h_nk per basis function f_n and Prony mode (g_nk, tau_nk) of G_n:

    F(t)    = sum_n [ g_n_inf f_n(d(t)) + sum_k g_nk h_nk(t) ]                    (13, 16, 18)
    h_nk(t) = int_0^t exp(-(t - s)/tau_nk) d/ds f_n(d(s)) ds                        (18, 19)

Over one step t0 -> t1 = t0 + dt with d linear from d0 to d1, x = dt / tau_nk:

    h_nk(t1) = exp(-x) h_nk(t0) + I_n(d0, d1, x)

with I_n the exact increment of `basis.py` (phi_j(x) of `exact_kernels.py` for polynomials).
A specimen at rest at d = 0 that jumps to d has h_nk = f_n(d): the step response R(d, 0).

`step` is that, on plain floats and lists, and nothing else: `BushingState._advance` is
`advance_modes` and `force` with its cached coefficients, and every faster writing (the
batch filters, the joint bank, its compiled kernel, the fit columns) is tested against
`step` in test/test_recursion.py. The family's members (model/members/) act on the force
this returns; a member that sets the material clock replaces dt by its reduced step.
Units: m, N, s.
"""

import numpy as np

from .exact_kernels import decay


def mode_coefficients(model, dt):
    """(decays, weights) of every mode for a step dt (s): decays[n][k] = exp(-dt/tau_nk),
    weights[n][k] the increment weights of basis n at x = dt/tau_nk. Floats for a float dt,
    arrays (one per step) for an array."""
    scalar = np.ndim(dt) == 0
    decays, weights = [], []
    for term in model.terms:
        tdec, tw = [], []
        for tau in term.relaxation.tau:
            x = np.asarray(dt, dtype=float) / tau
            a = decay(x)
            w = term.basis.increment_coefficients(x)
            if scalar:
                a = float(a)
                w = [float(c) for c in w]
            tdec.append(a)
            tw.append(w)
        decays.append(tdec)
        weights.append(tw)
    return decays, weights


def advance_modes(h, bases, d0: float, d1: float, decays, weights):
    """h_nk(t1) = exp(-x) h_nk(t0) + I_n(d0, d1, x) for every mode (Eq. 19 over one linear
    step), in place: h[n][k] floats, bases[n] the basis of term n, decays / weights as
    `mode_coefficients` gives them for the step."""
    for f_n, h_n, a_n, w_n in zip(bases, h, decays, weights):
        for k in range(len(h_n)):
            h_n[k] = a_n[k] * h_n[k] + f_n.increment(d0, d1, w_n[k])


def force(plan, d, h):
    """F = sum_n [g_n_inf f_n(d) + sum_k g_nk h_nk] (Eq. 13, 16, 18), summed in this order.

    plan: per term (g_n_inf, basis f_n, (g_nk, ...)); d and h floats or arrays alike."""
    f = 0.0 * d
    for (g_inf, f_n, g_n), h_n in zip(plan, h):
        f = f + g_inf * f_n.value(d)
        for g_k, h_k in zip(g_n, h_n):
            f = f + g_k * h_k
    return f


def force_plan(model):
    """Per term (g_n_inf, basis, (g_nk, ...)): what `force` reads of a model."""
    return [(t.relaxation.g_inf, t.basis, t.relaxation.g) for t in model.terms]


def start(model, d: float):
    """A jump from rest at d = 0 to d (the first sample of a history): (h, F), h_nk = f_n(d)."""
    h = [[term.basis.value(d) for _ in term.relaxation.tau] for term in model.terms]
    return h, force(force_plan(model), d, h)


def step(model, h, d0: float, d1: float, dt: float):
    """The reference step: state h at t0 (per term, per mode: floats), displacement d0 -> d1
    (m, linear on the step), dt = t1 - t0 > 0 (s) -> (h at t1, F(t1) in N). Pure: h is not
    changed."""
    h1 = [list(h_n) for h_n in h]
    advance_modes(h1, [t.basis for t in model.terms], d0, d1, *mode_coefficients(model, dt))
    return h1, force(force_plan(model), d1, h1)
