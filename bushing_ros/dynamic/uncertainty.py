"""Covariance of a calibrated model's Prony parameters, from the records it was calibrated on.

The parameters are, per viscoelastic term n: g_n_inf, and for each mode k: g_nk and log tau_nk
(log, as the direct fit searches them). At the calibrated values, the residual of the whole
record (inside every test, rests excluded, each test weighted by 1/rms force as the direct fit's
default `relative` weighting) is linearised:

    r(theta + d) ~ r + J d,   cov(theta) = s^2 (J^T J)^-1,   s^2 = r^T r / (n - p),

the Gauss-Newton covariance that `calibration/direct_method.py` takes its 1-sigma values from
(`_jacobian_sigma`, whose diagonal this full matrix reproduces), here with the off-diagonal terms
kept: g's and tau's of one basis are strongly correlated, and K* depends on them jointly. A mode
whose coefficient is 0 (held there by the fit's g >= 0 bound) is fixed, not free. Everything is
computed at the given model, whichever method produced it (paper or direct), so it says how well
THESE records determine THESE parameters. More records (a longer campaign) give a larger J^T J and
smaller variances.

The record's memory is the real one: every column comes from the exact recursive model run over
the whole continuous record, rests included. Extension members of the family (friction, Mullins,
...) stay at their values: their force is in the residual and in every column, their own
parameters are not in theta.
"""

from dataclasses import dataclass, replace

import numpy as np

from ..calibration.validation import model_forces, window_slice
from ..errors import BadInput
from ..model.pipkin_rogers import BushingModel, PronySeries

LOG_TAU_STEP = 1e-5    # central difference in log tau (as the direct fit's Jacobian)
G_STEP = 1e-6         # relative step for the coefficients (the force is linear in them)


@dataclass
class ParameterCovariance:
    names: list              # "d.g_inf", "d.g[0]", "d.log_tau[0]", ... (SI; tau in log s)
    values: np.ndarray       # theta at the model
    cov: np.ndarray          # p x p; NaN rows/columns for fixed parameters
    free: np.ndarray         # bool per parameter
    n_rows: int              # residuals compared
    s2: float                # residual variance (weighted units)
    tests: list              # test ids used

    def sigma(self) -> np.ndarray:
        return np.sqrt(np.clip(np.diag(self.cov), 0.0, None))


def parameter_vector(model: BushingModel):
    """(names, theta) of the model's Prony parameters, in the order `with_parameters` reads."""
    names, values = [], []
    for term in model.terms:
        r, b = term.relaxation, term.basis_name
        names.append(f"{b}.g_inf")
        values.append(r.g_inf)
        for k, (gk, tk) in enumerate(zip(r.g, r.tau)):
            names += [f"{b}.g[{k}]", f"{b}.log_tau[{k}]"]
            values += [gk, np.log(tk)]
    return names, np.asarray(values, dtype=float)


def with_parameters(model: BushingModel, theta) -> BushingModel:
    """The model with its Prony parameters replaced by theta (extensions and laws kept)."""
    theta = list(map(float, theta))
    terms, j = [], 0
    for term in model.terms:
        n = len(term.relaxation.g)
        g_inf, rest = theta[j], theta[j + 1: j + 1 + 2 * n]
        j += 1 + 2 * n
        relaxation = PronySeries(g_inf, tuple(rest[0::2]), tuple(np.exp(rest[1::2]).tolist()))
        terms.append(replace(term, relaxation=relaxation))
    return replace(model, terms=tuple(terms))


def parameter_covariance(model: BushingModel, campaign, ids=None) -> ParameterCovariance:
    """Gauss-Newton covariance of the Prony parameters at `model` from the tests of `campaign`
    (all of them that are not aborted, or those in `ids`)."""
    tests = [t for t in campaign.tests if not t.aborted and (ids is None or t.id in ids)]
    rows, weights = [], []
    for test in tests:
        sl = window_slice(campaign, test)
        sel = campaign.measured(sl)   # two clocks: the force's own samples
        f = np.asarray(campaign.f[sel], dtype=float)
        rms = float(np.sqrt(np.mean(f ** 2))) if f.size else 0.0
        if rms > 0:
            rows.append(np.arange(sl.start, sl.stop) if sel is sl else sel)
            weights.append(np.full(f.size, 1.0 / rms))
    if not rows:
        raise BadInput(f"{campaign.source}: no test with non-zero force to take the "
                       "calibration's uncertainty from")
    rows, w = np.concatenate(rows), np.concatenate(weights)
    f_model = model_forces(model, campaign)[rows]
    residual = (f_model - np.asarray(campaign.f)[rows]) * w
    names, theta = parameter_vector(model)
    # Differences through the model's own forward run over the whole record, so that any member
    # of the family that is on is in the columns (a shift factor changes what tau does): one
    # forward step for a g (the force is linear in it: exact to rounding), central in log tau
    # (O(step^2)).
    free = np.array([not (n.split(".")[1].startswith(("g[", "log_tau["))
                         and theta[_g_index(names, i)] <= 0) for i, n in enumerate(names)])
    cols = []
    for i, name in enumerate(names):
        if not free[i]:
            cols.append(np.zeros(rows.size))
            continue
        if ".log_tau[" in name:
            step = LOG_TAU_STEP
        else:
            step = G_STEP * max(abs(theta[i]), term_scale(names, theta, i))
        up = theta.copy()
        up[i] += step
        f_up = model_forces(with_parameters(model, up), campaign)[rows]
        if ".log_tau[" not in name:
            cols.append((f_up - f_model) / step * w)
            continue
        dn = theta.copy()
        dn[i] -= step
        f_dn = model_forces(with_parameters(model, dn), campaign)[rows]
        cols.append((f_up - f_dn) / (2 * step) * w)
    J = np.column_stack(cols)
    n, p = J.shape[0], int(free.sum())
    if n <= p:
        raise BadInput(f"{campaign.source}: {n} samples are too few for the uncertainty of "
                       f"{p} parameters")
    s2 = float(residual @ residual) / (n - p)
    Jf = J[:, free]
    scale = np.linalg.norm(Jf, axis=0)
    scale[scale == 0] = 1.0
    cov = np.full((J.shape[1], J.shape[1]), np.nan)
    inner = np.linalg.pinv((Jf / scale).T @ (Jf / scale)) * s2
    cov[np.ix_(free, free)] = inner / np.outer(scale, scale)
    return ParameterCovariance(names, theta, cov, free, n, s2, [t.id for t in tests])


def _g_index(names, i):
    """Index of the coefficient g_nk that parameter i belongs to (itself for a g)."""
    return i - 1 if ".log_tau[" in names[i] else i


def term_scale(names, theta, i):
    """|g_inf| + sum |g| of parameter i's term: a step size where the parameter itself is 0."""
    basis = names[i].split(".")[0]
    return sum(abs(v) for n, v in zip(names, theta)
               if n.startswith(basis + ".") and ".log_tau[" not in n) or 1.0
