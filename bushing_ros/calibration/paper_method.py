"""The paper's calibration method (Sections 2, 4, 5), one function per step.

1. Eq. 7-11  `extrapolate_step_response`: for each amplitude d_i and each t-hat, fit
   C1 + C2 (1 - exp(-T*/tau)) / (T*/tau) over the rise times; R(d_i, t-hat) = C1 + C2.
2. Eq. 14-15 `fit_basis_coefficients`: G_n(t_a) by least squares over the amplitudes.
3. Eq. 16    `fit_prony_series`: G_n(t) ~ C_n1 + sum_k C_nk exp(-t / tau_nk).
4. Eq. 17    `relative_fit_error`: E_n of the Prony fit to the G_n data.
5. Eq. 20    `relative_error` (validation.py) and `table3_errors`: model vs measured.

Everything here is SI (m, N, s). t-hat = 0 is the instant the hold starts, found from the
recorded displacement (ramp_hold.py), not from the program's nominal rise time.
"""

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares, nnls

from ..errors import BadInput
from ..model.basis import BASES, PAPER_BASIS
from ..model.pipkin_rogers import BushingModel, PronySeries, ViscoelasticTerm
from .ramp_hold import ramp_hold_timing
from .validation import model_forces, relative_error, window_slice

PAPER_THAT_GRID_S = np.round(np.arange(601) * 0.1, 10)   # t-hat = 0 .. 60 s by 0.1 s
PAPER_WINDOW_S = 60.0                                     # Table 3: 0 .. 60 s after the start
_GOLDEN = (np.sqrt(5.0) - 1.0) / 2.0
EQ10_TAU_BELOW_SHORTEST_RISE = 2.0     # Eq. 10: tau >= shortest rise time / this
PRONY_MIN_TAU_RATIO = 2.0              # Eq. 16: neighbouring tau's at least this far apart
PRONY_CANCEL_FACTOR = 3.0              # Eq. 16: sum |C| above this x max |G| = cancelling terms


def _phi(x):
    """(1 - exp(-x)) / x without cancellation at small x."""
    x = np.asarray(x, dtype=float)
    small = x < 1e-6
    xs = np.where(small, 1.0, x)
    return np.where(small, 1.0 - x / 2.0 + x * x / 6.0, -np.expm1(-xs) / xs)


def _dphi(x):
    """d/dx of (1 - exp(-x)) / x."""
    x = np.asarray(x, dtype=float)
    small = x < 1e-4
    xs = np.where(small, 1.0, x)
    return np.where(small, -0.5 + x / 3.0, (xs * np.exp(-xs) + np.expm1(-xs)) / (xs * xs))


def _projected_rss(u, y, sign=1.0):
    """Per column: residual sum of squares of y ~ C1 + C2 u and the coefficients (closed form).

    u, y: (n_T, n_cols). The 2-parameter linear fit is done with centred sums, vectorised.
    sign * C2 >= 0 (sign: that of the amplitude).
    """
    um, ym = u.mean(axis=0), y.mean(axis=0)
    du, dy = u - um, y - ym
    suu = np.einsum("ij,ij->j", du, du)
    suy = np.einsum("ij,ij->j", du, dy)
    syy = np.einsum("ij,ij->j", dy, dy)
    c2 = np.where(suu > 0, suy / np.where(suu > 0, suu, 1.0), 0.0)
    # sign C2 >= 0: a faster ramp never reads less at the same t-hat when the relaxation
    # function decreases (the paper's premise). Noise that says otherwise: a constant.
    c2 = sign * np.maximum(sign * c2, 0.0)
    c1 = ym - c2 * um
    return np.maximum(syy - c2 * suy, 0.0), c1, c2


@dataclass
class ExtrapolationFit:
    """Eq. 9-11 over a t-hat grid for one amplitude: arrays of shape (n_that,)."""

    C1: np.ndarray
    C2: np.ndarray
    tau: np.ndarray
    rms_residual: np.ndarray
    at_bound: np.ndarray          # tau stuck at a search bound (extrapolation ill-determined)

    @property
    def R(self):
        return self.C1 + self.C2     # Eq. 11


def extrapolate_step_response(rise_times_s, forces, tau_bounds_s=None, grid=160,
                              iterations=60, sign=1.0) -> ExtrapolationFit:
    """Eq. 9-11: fit C1 + C2 (1 - e^{-T*/tau})/(T*/tau) to forces over the rise times.

    rise_times_s: (n_T,); forces: (n_T,) or (n_T, n_that), the force at T*_j + t-hat.
    Variable projection: for fixed tau the fit is linear in C1, C2 (closed form), so tau is
    found per column by a log-spaced grid then a golden-section refinement, all vectorised.
    sign: the amplitude's; sign * C2 >= 0 (a decreasing relaxation function).
    """
    T = np.asarray(rise_times_s, dtype=float)
    y = np.asarray(forces, dtype=float)
    y = y[:, None] if y.ndim == 1 else y
    if len(np.unique(np.round(T, 9))) < 3:
        raise BadInput(f"Eq. 10 needs at least 3 distinct rise times, got {sorted(set(T))}")
    if y.shape[0] != T.size:
        raise BadInput("extrapolation: one force per rise time is needed")
    # tau well below the shortest rise time turns Eq. 11 into a hyperbolic extrapolation
    # (R = C1 + C2 with C2 ~ 1/tau) that blows load-cell noise up without bound; the data cannot
    # see such a mode anyway. tau far above the longest rise time is harmless: R tends to the
    # straight-line extrapolation to T* = 0.
    lo, hi = tau_bounds_s or (T.min() / EQ10_TAU_BELOW_SHORTEST_RISE, T.max() * 100.0)
    log_grid = np.linspace(np.log(lo), np.log(hi), grid)
    sign = 1.0 if sign >= 0 else -1.0
    rss_grid = np.stack([_projected_rss(np.broadcast_to(_phi(T / np.exp(g))[:, None], y.shape),
                                        y, sign)[0] for g in log_grid])
    best = np.argmin(rss_grid, axis=0)
    a = log_grid[np.maximum(best - 1, 0)]
    b = log_grid[np.minimum(best + 1, grid - 1)]

    def rss_at(logtau):
        return _projected_rss(_phi(T[:, None] / np.exp(logtau)[None, :]), y, sign)

    for _ in range(iterations):    # golden section on the bracket around the grid minimum
        x1, x2 = b - _GOLDEN * (b - a), a + _GOLDEN * (b - a)
        left = rss_at(x1)[0] <= rss_at(x2)[0]
        a, b = np.where(left, a, x1), np.where(left, x2, b)
    logtau = 0.5 * (a + b)
    # Golden section finds the minimum of a flat RSS only to ~sqrt(eps); a few Gauss-Newton
    # steps on (C1, C2, log tau), batched over the columns, take it to full precision.
    _, c1, c2 = rss_at(logtau)
    for _ in range(3):
        x = T[:, None] / np.exp(logtau)[None, :]
        r = c1 + c2 * _phi(x) - y
        J = np.stack([np.ones_like(x), _phi(x), -c2 * x * _dphi(x)], axis=-1)   # (n_T, n, 3)
        JtJ = np.einsum("jnk,jnl->nkl", J, J)
        Jtr = np.einsum("jnk,jn->nk", J, r)
        ok = np.abs(np.linalg.det(JtJ)) > 1e-300
        step = np.zeros_like(Jtr)
        step[ok] = np.linalg.solve(JtJ[ok], Jtr[ok][..., None])[..., 0]
        trial = np.clip(logtau - step[:, 2], log_grid[0], log_grid[-1])
        better = rss_at(trial)[0] <= rss_at(logtau)[0]
        logtau = np.where(better, trial, logtau)
        _, c1, c2 = rss_at(logtau)
    rss, c1, c2 = rss_at(logtau)
    at_bound = (best == 0) | (best == grid - 1)
    return ExtrapolationFit(c1, c2, np.exp(logtau), np.sqrt(rss / T.size), at_bound)


def _design(basis_names, amplitudes_m):
    """Columns f_n(d_gamma), each scaled to unit max so that d and d^3 (SI) condition alike."""
    X = np.stack([BASES[n].value(np.asarray(amplitudes_m, dtype=float)) for n in basis_names],
                 axis=1)
    scale = np.max(np.abs(X), axis=0)
    return X / scale, scale


def fit_basis_coefficients(amplitudes_m, R, basis_names=PAPER_BASIS):
    """Eq. 14-15: G_n(t_a) minimising sum_gamma (R(d_gamma, t_a) - sum_n f_n(d_gamma) G_n)^2.

    R: (n_d, n_t). Returns G: (n_basis, n_t), in N per unit of f_n (SI).
    """
    R = np.asarray(R, dtype=float)
    R = R[:, None] if R.ndim == 1 else R
    if len(amplitudes_m) < len(basis_names):
        raise BadInput(f"Eq. 15: {len(basis_names)} basis functions need at least as many "
                       f"amplitudes, got {len(amplitudes_m)}")
    X, scale = _design(basis_names, amplitudes_m)
    G, *_ = np.linalg.lstsq(X, R, rcond=None)
    return G / scale[:, None]


@dataclass
class PronyFit:
    series: PronySeries
    sigma_g_inf: float
    sigma_g: tuple
    sigma_tau: tuple
    converged: bool
    rms_residual: float
    warnings: list = field(default_factory=list)   # cancelling terms: the fit is not physical
    notes: list = field(default_factory=list)      # tau's at a bound, surplus modes


def _prony_columns(t, tau):
    return np.column_stack([np.ones_like(t)] + [np.exp(-t / tk) for tk in tau])


def _prony_coefficients(X, y):
    """C_1 free, C_k >= 0 for the exponentials: NNLS with C_1 split into C_1+ - C_1-."""
    A = np.column_stack([X[:, :1], -X[:, :1], X[:, 1:]])
    x, _ = nnls(A, y, maxiter=50 * A.shape[1])
    return np.concatenate([[x[0] - x[1]], x[2:]])


def _taus_from_theta(theta, hi):
    """theta = (log tau_fastest, log tau_2/tau_1, ...): ordered tau's, their ratios bounded."""
    return np.minimum(np.exp(np.cumsum(theta)), hi)


def fit_prony_series(t_s, G, n_terms=3, tau_bounds_s=None, starts=None,
                     min_tau_ratio=PRONY_MIN_TAU_RATIO) -> PronyFit:
    """Eq. 16: G(t) ~ C_1 + sum_{k=2}^{n_terms} C_k exp(-t / tau_k), nonlinear least squares.

    The paper's relaxation function decreases monotonically, so C_k >= 0 for the exponential
    terms (NNLS inside the variable projection). The tau's are ordered, neighbours at least
    `min_tau_ratio` apart, and bounded to the data's time scales (grid step .. 10 x span): two
    nearly equal tau's with huge opposite C's fit noise, not relaxation. log tau's by
    `least_squares` on the projected residual from several starts; the best fit wins.
    Uncertainties are from the Jacobian of the full residual (C's and log tau's) at the optimum.
    """
    t = np.asarray(t_s, dtype=float)
    G = np.asarray(G, dtype=float)
    n_exp = int(n_terms) - 1
    if n_exp < 0:
        raise BadInput(f"Eq. 16: number of terms must be >= 1, got {n_terms}")
    if t.size < 2 * n_terms + 1:
        raise BadInput(f"Eq. 16: {n_terms} terms need more than {t.size} points")
    scale = float(np.max(np.abs(G))) or 1.0
    y = G / scale
    if n_exp == 0:
        c = float(np.mean(y))
        r = y - c
        s = float(np.sqrt(np.sum(r**2) / max(t.size - 1, 1)))
        return PronyFit(PronySeries(c * scale), s / np.sqrt(t.size) * scale, (), (), True,
                        float(np.sqrt(np.mean(r**2)) * scale))
    dt = float(np.min(np.diff(t))) if t.size > 1 else 1.0
    lo, hi = tau_bounds_s or (max(dt, 1e-6), max(t.max(), dt) * 10.0)
    log_r = np.log(float(min_tau_ratio))
    if log_r * (n_exp - 1) >= np.log(hi / lo):
        raise BadInput(f"Eq. 16: {n_exp} modes at least {min_tau_ratio} apart do not fit in "
                       f"tau = {lo:.3g} .. {hi:.3g} s")
    lb = np.array([np.log(lo)] + [log_r] * (n_exp - 1))
    ub = np.array([np.log(hi) - log_r * (n_exp - 1)] + [np.log(hi / lo)] * (n_exp - 1))

    def resid(theta):
        X = _prony_columns(t, _taus_from_theta(theta, hi))
        return X @ _prony_coefficients(X, y) - y

    if starts is None:
        span = np.geomspace(max(lo * 10, dt), t.max(), 4 * n_exp)
        starts = [np.geomspace(span[0], span[-1], n_exp + 2)[1:-1]]
        starts += [np.sort(np.random.default_rng(k).choice(span, n_exp, replace=False))
                   for k in range(4)]
    best = None
    for s0 in starts:
        lt = np.log(np.sort(np.asarray(s0, dtype=float)))
        x0 = np.clip(np.concatenate([lt[:1], np.diff(lt)]), lb + 1e-9, ub - 1e-9)
        sol = least_squares(resid, x0, bounds=(lb, ub), x_scale=1.0,
                            xtol=1e-14, ftol=1e-14, gtol=1e-14, max_nfev=2000)
        if best is None or sol.cost < best.cost:
            best = sol
    tau = _taus_from_theta(best.x, hi)[::-1]        # slowest mode first, as in Table 2
    X = _prony_columns(t, tau)
    c = _prony_coefficients(X, y)
    r = X @ c - y
    # Full Jacobian: d r / d c_k = X[:, k]; d r / d log tau_k = c_k exp(-t/tau_k) t / tau_k.
    J = np.column_stack([X] + [c[k + 1] * X[:, k + 1] * t / tau[k] for k in range(n_exp)])
    dof = max(t.size - J.shape[1], 1)
    s2 = float(np.sum(r**2)) / dof
    try:
        cov = np.linalg.inv(J.T @ J) * s2
        sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
    except np.linalg.LinAlgError:
        sd = np.full(J.shape[1], np.inf)
    warnings, notes = [], []
    if np.sum(np.abs(c)) > PRONY_CANCEL_FACTOR * np.max(np.abs(y)):
        warnings.append(f"terms cancel: sum |C| = {np.sum(np.abs(c)) * scale:.4g} against "
                        f"max |G| = {scale:.4g}")
    eps = 1e-6
    if tau[-1] <= lo * (1 + eps) or tau[0] >= hi * (1 - eps):
        notes.append(f"a relaxation time is at its bound ({lo:.3g} .. {hi:.3g} s)")
    if n_exp > 1 and np.min(tau[:-1] / tau[1:]) <= min_tau_ratio * (1 + eps):
        notes.append(f"two relaxation times are at the minimum ratio {min_tau_ratio:g}: "
                     "fewer modes would do")
    if np.any(c[1:] == 0.0):
        notes.append(f"{int(np.sum(c[1:] == 0.0))} mode(s) with C = 0 (NNLS): fewer modes "
                     "would do")
    series = PronySeries(float(c[0] * scale), tuple(float(x * scale) for x in c[1:]),
                         tuple(float(x) for x in tau))
    return PronyFit(series, float(sd[0] * scale), tuple(float(x * scale) for x in sd[1:n_terms]),
                    tuple(float(tau[k] * sd[n_terms + k]) for k in range(n_exp)),
                    bool(best.success), float(np.sqrt(np.mean(r**2)) * scale), warnings,
                    notes)


def relative_fit_error(G_fit, G_data) -> float:
    """Eq. 17: E_i = ||G~_i(t_a) - G_i(t_a)||_2 / ||G_i(t_a)||_2 x 100 (%)."""
    G_fit, G_data = np.asarray(G_fit, dtype=float), np.asarray(G_data, dtype=float)
    return float(np.linalg.norm(G_fit - G_data) / np.linalg.norm(G_data) * 100.0)


def noise_fit_error(G_data) -> float:
    """The part of Eq. 17 that scatter alone explains: point-to-point noise of the G data
    (white noise has var(second difference) = 6 sigma^2), as a relative L2 error (%).

    A smooth G gives ~0; a Prony fit cannot do better than this on noisy G data, so an E near
    it says the data are noisy, not that the model does not fit."""
    g = np.asarray(G_data, dtype=float)
    if g.size < 4 or not np.linalg.norm(g) > 0:
        return 0.0
    sigma = np.sqrt(np.mean(np.diff(g, 2) ** 2) / 6.0)
    return float(sigma * np.sqrt(g.size) / np.linalg.norm(g) * 100.0)


@dataclass
class RampHoldTest:
    campaign: int
    test: object
    amplitude_m: float
    rise_time_s: float
    hold_start_s: float
    ramp_start_s: float
    nominal_rise_time_s: float | None


@dataclass
class AmplitudeGroup:
    amplitude_m: float
    tests: list                        # RampHoldTest, sorted by rise time (longest first)
    forces: np.ndarray = None          # (n_T, n_that): F(T*_j + t-hat)
    fit: ExtrapolationFit = None


def ramp_hold_tests(campaigns, ids=None):
    """Every ramp-hold test with its rise time and hold start measured from the displacement."""
    out = []
    for ci, camp in enumerate(campaigns):
        for test in camp.tests:
            if test.kind != "ramp_hold" or (ids is not None and test.id not in ids):
                continue
            if test.aborted:
                continue
            tm = ramp_hold_timing(test)
            nominal = test.meta.get("rise_time_s")
            out.append(RampHoldTest(ci, test, tm.amplitude_m, tm.rise_time_s, tm.hold_start_s,
                                    tm.ramp_start_s,
                                    float(nominal) if isinstance(nominal, (int, float)) else None))
    return out


def group_by_amplitude(tests, rel_tol=0.02):
    """Tests whose measured amplitudes agree within rel_tol form one d_i."""
    groups = []
    for rt in sorted(tests, key=lambda x: x.amplitude_m):
        if groups and abs(rt.amplitude_m - groups[-1].amplitude_m) <= rel_tol * abs(
                groups[-1].amplitude_m):
            groups[-1].tests.append(rt)
            groups[-1].amplitude_m = float(np.mean([x.amplitude_m for x in groups[-1].tests]))
        else:
            groups.append(AmplitudeGroup(rt.amplitude_m, [rt]))
    for g in groups:
        g.tests.sort(key=lambda x: -x.rise_time_s)
    return groups


def _rise_key(rt, seen, rel_tol=0.02):
    """A test's T* as the program named it; measured, matched to an earlier key within
    rel_tol, when the log does not say (logs recorded without the test records)."""
    if rt.nominal_rise_time_s:
        return round(rt.nominal_rise_time_s, 9)
    for key in seen:
        if abs(rt.rise_time_s - key) <= rel_tol * key:
            return key
    return rt.rise_time_s


def select_matrix(rh_tests, min_rise_times=3):
    """The paper's test matrix (Table 1) out of a campaign's ramp-holds: (groups, skipped).

    - one sign: the paper's d_i > 0. Negative ramp-holds are left out (unless no positive
      amplitude qualifies: then the negative ones form the matrix and the positive are left out);
      Eq. 15 with odd basis functions would otherwise assume a symmetry the data may not have.
    - each (d_i, T*) once, the first in the campaign: a later repeat (after larger tests, or a
      long-hold test that starts like a matrix test) is another specimen state, and entering it
      twice would weight that T* double in Eq. 10.
    - only amplitudes with `min_rise_times` distinct rise times (Eq. 10 fits 3 constants).
    skipped: [(test id, why)], in campaign order.
    """
    order = {id(rt): i for i, rt in enumerate(rh_tests)}
    by_sign, why = {}, {}
    for sign in (1.0, -1.0):
        ok = []
        for g in group_by_amplitude([rt for rt in rh_tests if sign * rt.amplitude_m > 0]):
            first = {}
            for rt in sorted(g.tests, key=lambda x: order[id(x)]):
                key = _rise_key(rt, first)
                if key in first:
                    why[id(rt)] = (f"repeat of {first[key].test.id} (same d and T* "
                                   f"{key:.4g} s, later in the campaign): the paper's matrix "
                                   "takes each (d_i, T*) once, the first")
                else:
                    first[key] = rt
            kept = list(first.values())
            if len(kept) < min_rise_times:
                for rt in kept:
                    why[id(rt)] = (f"amplitude {g.amplitude_m * 1e3:.4g} mm has only "
                                   f"{len(kept)} rise time(s), Eq. 10 needs {min_rise_times}")
                continue
            ok.append(AmplitudeGroup(float(np.mean([x.amplitude_m for x in kept])),
                                     sorted(kept, key=lambda x: -x.rise_time_s)))
        by_sign[sign] = ok
    sign = 1.0 if by_sign[1.0] or not by_sign[-1.0] else -1.0
    other = "negative" if sign > 0 else "positive"
    for rt in rh_tests:
        if sign * rt.amplitude_m < 0:
            why[id(rt)] = (f"{other} amplitude {rt.amplitude_m * 1e3:.4g} mm: the paper's matrix "
                           f"takes one sign (d_i {'> 0' if sign > 0 else '< 0: no positive one'}"
                           "); --method direct and `bushing diagnose` (asymmetry) use it")
    skipped = [(rt.test.id, why[id(rt)]) for rt in rh_tests if id(rt) in why]
    return by_sign[sign], skipped


def step_response_data(group, that_grid_s):
    """F(T*_j + t-hat) for each test of a group on the t-hat grid: the measured sample
    nearest to each time (no force is interpolated; on a rig whose corners fall on samples
    the sample is the one at that time)."""
    rows = []
    for rt in group.tests:
        t_ns, f = rt.test.force_samples()   # two clocks: the force's own samples
        t = (t_ns - rt.test.t_ns[0]) * 1e-9
        want = rt.hold_start_s + that_grid_s
        if want[-1] > t[-1] + 1e-9:
            raise BadInput(f"{rt.test.source}: test '{rt.test.id}': hold is "
                           f"{t[-1] - rt.hold_start_s:.3g} s, the t-hat grid needs "
                           f"{that_grid_s[-1]:.3g} s")
        i = np.clip(np.searchsorted(t, want), 1, len(t) - 1)
        i = np.where(np.abs(t[i - 1] - want) <= np.abs(t[i] - want), i - 1, i)
        rows.append(np.asarray(f, dtype=float)[i])
    return np.array(rows)


def table3_errors(model, campaigns, rh_tests, window_s=PAPER_WINDOW_S, forces=None):
    """Eq. 20 per ramp-hold test on 0..window_s after its start: {(d_m, T*_s): error %}."""
    forces = forces or [model_forces(model, c) for c in campaigns]
    out = {}
    for rt in rh_tests:
        camp = campaigns[rt.campaign]
        sl = camp.measured(window_slice(camp, rt.test, window_s, start_offset_s=0.0))
        key = (rt.amplitude_m, rt.nominal_rise_time_s or rt.rise_time_s)
        out[key] = relative_error(forces[rt.campaign][sl], camp.f[sl])
    return out


@dataclass
class PaperCalibration:
    model: BushingModel
    basis: tuple
    that_grid_s: np.ndarray
    groups: list                       # AmplitudeGroup with forces and fit
    amplitudes_m: np.ndarray
    R: np.ndarray                      # (n_d, n_that), Eq. 11
    G: np.ndarray                      # (n_basis, n_that), Eq. 15
    prony: dict                        # basis -> PronyFit
    E_pct: dict                        # basis -> Eq. 17
    table3_pct: dict                   # (d_m, T*_s) -> Eq. 20
    tests_used: list
    skipped: list = field(default_factory=list)       # (test id, why)
    timing_notes: list = field(default_factory=list)  # measured vs nominal rise times
    E_noise_pct: dict = field(default_factory=dict)   # basis -> the scatter part of Eq. 17


def calibrate_paper(campaigns, basis=PAPER_BASIS, n_terms=3, that_grid_s=PAPER_THAT_GRID_S,
                    window_s=PAPER_WINDOW_S, ids=None, rise_tol=0.01) -> PaperCalibration:
    """The paper's method end to end on the ramp-hold tests of `campaigns`."""
    basis = tuple(basis)
    for name in basis:
        if name not in BASES:
            raise BadInput(f"--basis: unknown basis {name!r} (known: {', '.join(BASES)})")
    that = np.asarray(that_grid_s, dtype=float)
    rh = ramp_hold_tests(campaigns, ids)
    if not rh:
        raise BadInput("--method paper needs ramp-hold tests (kind 'ramp_hold'); the logs have "
                       "none")
    notes = []
    for rt in rh:
        if rt.nominal_rise_time_s and abs(rt.rise_time_s - rt.nominal_rise_time_s) > max(
                rise_tol * rt.nominal_rise_time_s, 1e-6):
            notes.append(f"{rt.test.id}: measured rise time {rt.rise_time_s:.4g} s, "
                         f"nominal {rt.nominal_rise_time_s:.4g} s")
    groups, skipped = select_matrix(rh)
    for g in groups:
        g.forces = step_response_data(g, that)
        g.fit = extrapolate_step_response([x.rise_time_s for x in g.tests], g.forces,
                                          sign=np.sign(g.amplitude_m))
    if not groups:
        raise BadInput("--method paper: no amplitude has ramp-holds at 3 or more rise times "
                       "(Eq. 10 fits 3 constants)")
    if len(groups) < len(basis):
        raise BadInput(f"--method paper: {len(groups)} amplitude(s) with 3+ rise times, the "
                       f"basis {list(basis)} needs at least {len(basis)}")
    amps = np.array([g.amplitude_m for g in groups])
    R = np.array([g.fit.R for g in groups])
    G = fit_basis_coefficients(amps, R, basis)
    prony, E, E_noise, terms = {}, {}, {}, []
    for i, name in enumerate(basis):
        pf = fit_prony_series(that, G[i], n_terms)
        if not pf.converged:
            raise BadInput(f"Eq. 16: the Prony fit of G for basis '{name}' did not converge")
        prony[name] = pf
        E[name] = relative_fit_error(pf.series(that), G[i])
        E_noise[name] = noise_fit_error(G[i])
        terms.append(ViscoelasticTerm(name, pf.series))
    model = BushingModel(tuple(terms), calibrated_range_m=float(np.max(np.abs(amps))))
    used = [x for g in groups for x in g.tests]
    t3 = table3_errors(model, campaigns, used, window_s)
    return PaperCalibration(model, basis, that, groups, amps, R, G, prony, E, t3,
                            [x.test.id for x in used], skipped, notes, E_noise)
