"""Naming causes from held-out evidence: greedy forward selection over the catalogue.

Split: a fixed calibration/validation split of the tests (chosen here unless the user gives one):
within each group of like tests (kind, sign of d, hold length) in time order, tests alternate
fit / held out; a test with no like test is fitted. Every model is run over the whole record and
fitted on the fit tests' samples only; it is scored on the held-out tests' samples.

Criterion for keeping a candidate (all three):
  1. held-out SSE falls by dSSE > 0, and dSSE is Z_MIN noise standard errors wide: with white
     load-cell noise of std sigma, two predictions a and b differ in held-out SSE by noise alone
     with std 2 sigma ||a - b||, so z = dSSE / (2 sigma ||a - b||) >= Z_MIN;
  2. it removes at least MIN_EXCESS_SHARE of the held-out excess SSE (SSE - n sigma^2) that is
     left: a real cause explains a large share of what is wrong, a stand-in only a little;
  3. it is the best such candidate of its round (greedy: add, refit, repeat).
The noise std is measured, at the samples' own rates: from the second differences of the
baseline residual in the tests and of the measured force in the rests, each over equally
spaced triples only (a robust scale, MAD); the tests' figure is used, the rests' is reported
beside it. A resolution floor of SIGMA_FLOOR_REL x the RMS force applies only where the
measured figure is below it (noise-free simulated logs), and is then reported as the source.
After the last round: `none` if nothing was added and the held-out residual is at the noise
level; `unexplained` if the residual left is still structured (RMS over AT_NOISE x sigma and
lag-1 autocorrelation over STRUCTURED_RHO).
"""

from dataclasses import dataclass, field

import numpy as np

from . import candidates as cands
from .fit import Record, evaluate, fit

Z_MIN = 5.0
MIN_EXCESS_SHARE = 0.25
AT_NOISE = 1.15            # held-out RMS / sigma below this: at the noise level
STRUCTURED_RHO = 0.3
# Resolution floor relative to the RMS force: noise-free (simulated) logs measure sigma ~ 1e-11
# N, and then any round-off-level misfit would read as "structured"; no load cell resolves
# better than 1e-4 of its range. Used only when the measurement is below it, and said so.
SIGMA_FLOOR_REL = 1e-4
MIN_TRIPLES = 20
MAX_ROUNDS = 3


@dataclass
class Step:
    name: str
    fit: object
    sse_holdout: float
    z: float
    excess_share: float
    accepted: bool
    parameters: dict = field(default_factory=dict)


@dataclass
class Selection:
    baseline: object
    final: object
    named: list                 # accepted Steps in order
    tried: list                 # every Step scored
    sigma_n: float
    sse_baseline_ho: float
    sse_final_ho: float
    n_holdout: int
    verdict: list               # effect names, or ['none'] / [..., 'unexplained']
    rho1_final: float
    rms_ratio_final: float
    noise: dict = field(default_factory=dict)   # tests_N, rests_N, floor_N, source, triples


def data_scales(rec: Record) -> cands.DataScales:
    rises = [m.get("rise_time_s") for _i, k, _s, m in rec.segments if k == "ramp_hold"]
    rises = [r for r in rises if isinstance(r, (int, float)) and r > 0]
    holds = [m.get("hold_s") for _i, k, _s, m in rec.segments if k == "ramp_hold"]
    holds = [h for h in holds if isinstance(h, (int, float)) and h > 0]
    shortest = min(rises) if rises else 10 * rec.dt
    longest = max(holds) if holds else 0.2 * rec.t[-1]
    return cands.DataScales(rec.dt, shortest, longest, float(rec.t[-1]))


def equal_triples(t_ns, mask=None) -> np.ndarray:
    """Middle indices i of triples (i-1, i, i+1) with equal steps (integer ns), all in mask."""
    t_ns = np.asarray(t_ns, dtype=np.int64)
    if t_ns.size < 3:
        return np.empty(0, dtype=int)
    ok = (t_ns[1:-1] - t_ns[:-2]) == (t_ns[2:] - t_ns[1:-1])
    if mask is not None:
        m = np.asarray(mask, dtype=bool)
        ok &= m[:-2] & m[1:-1] & m[2:]
    return np.flatnonzero(ok) + 1


def second_difference_sigma(x, t_ns, mask=None, min_triples=MIN_TRIPLES) -> float:
    """White-noise std from second differences over equally spaced triples (a smooth signal
    cancels; x[i-1] - 2 x[i] + x[i+1] of white noise has variance 6 sigma^2), robust (MAD).
    NaN when fewer than min_triples triples are available."""
    i = equal_triples(t_ns, mask)
    if i.size < min_triples:
        return float("nan")
    x = np.asarray(x, dtype=float)
    dd = x[i - 1] - 2.0 * x[i] + x[i + 1]
    mad = np.median(np.abs(dd - np.median(dd)))
    return float(1.4826 * mad / np.sqrt(6.0))


def noise_estimates(rec: Record, baseline_prediction, used) -> dict:
    """The load-cell noise measured two ways, and the sigma the criterion uses."""
    from .evidence import noise_from_rests

    tests = second_difference_sigma(rec.f - baseline_prediction, rec.t_ns, used)
    rests = noise_from_rests(rec)
    floor = SIGMA_FLOOR_REL * float(np.sqrt(np.mean(rec.f[used] ** 2)))
    if np.isfinite(tests):
        sigma, source = tests, "tests (baseline residual)"
    elif np.isfinite(rests):
        sigma, source = rests, "rests (measured force)"
    else:
        sigma, source = floor, "resolution floor (no equally spaced samples to measure it)"
    if sigma < floor:
        sigma, source = floor, (f"resolution floor {SIGMA_FLOOR_REL:g} x RMS force (the "
                                f"measured {sigma:.3g} N is below it)")
    return {"sigma_N": float(sigma), "tests_N": tests, "rests_N": rests, "floor_N": floor,
            "source": source, "triples_tests": int(equal_triples(rec.t_ns, used).size)}


def lag1(x) -> float:
    x = x - x.mean()
    den = float(x @ x)
    return float(x[1:] @ x[:-1] / den) if den > 0 else 0.0


def _best_fit(structure, rec, mask, starts, bounds, base_shapes, prescan=False):
    """Fit from every start, or (prescan) only from the start whose unrefined fit is best."""
    trials = []
    for st in starts:
        shapes = dict(base_shapes)
        shapes.update(st)
        trials.append(shapes)
    if prescan and len(trials) > 1:
        def sse(shapes):
            pred, _ = evaluate(structure, shapes, rec, mask)
            r = (pred - rec.f)[mask]
            return float(r @ r)
        trials = [min(trials, key=sse)]
    best = None
    for shapes in trials:
        f = fit(structure, rec, mask, shapes, bounds)
        if best is None or f.sse_fit < best.sse_fit:
            best = f
    return best


def select(rec: Record, fit_mask, ho_mask, candidate_list=cands.CANDIDATES,
           progress=None) -> Selection:
    scales = data_scales(rec)
    structure = cands.baseline_structure()
    bounds = cands.baseline_bounds(scales)
    base = _best_fit(structure, rec, fit_mask, cands.baseline_starts(scales), bounds, {})
    used = fit_mask | ho_mask
    noise = noise_estimates(rec, base.prediction, used)
    sigma = noise["sigma_N"]
    n_ho = int(ho_mask.sum())
    noise_sse = n_ho * sigma ** 2

    def sse_ho(f):
        r = (f.prediction - rec.f)[ho_mask]
        return float(r @ r)

    current, cur_sse = base, sse_ho(base)
    base_sse = cur_sse
    named, tried = [], []
    for _round in range(MAX_ROUNDS):
        excess = cur_sse - noise_sse
        if excess <= 0 or np.sqrt(cur_sse / n_ho) <= AT_NOISE * sigma:
            break   # nothing left above the noise for a candidate to explain
        steps = []
        for cand in candidate_list:
            if not cands.applicable(cand, current.structure):
                continue
            s2 = cand.extend(current.structure)
            b2 = dict(bounds)
            b2.update(cand.bounds(current.structure, scales))
            f2 = _best_fit(s2, rec, fit_mask, cand.starts(current.structure, scales), b2,
                           current.shapes, prescan=True)
            sse2 = sse_ho(f2)
            gain = cur_sse - sse2
            diff = (f2.prediction - current.prediction)[ho_mask]
            z = gain / (2.0 * sigma * max(float(np.sqrt(diff @ diff)), 1e-12))
            step = Step(cand.name, f2, sse2, z, gain / excess, False,
                        cand.report(f2, current.structure))
            step._bounds = b2
            steps.append(step)
            if progress:
                progress(f"  {cand.name:32s} held-out SSE {sse2:12.1f}  z {z:8.1f}  "
                         f"share {gain / excess:6.2f}")
        tried += steps
        ok = [s for s in steps if s.z >= Z_MIN and s.excess_share >= MIN_EXCESS_SHARE
              and cands.by_name(s.name).admissible(s.parameters)]
        if not ok:
            break
        best = max(ok, key=lambda s: s.excess_share)
        best.accepted = True
        named.append(best)
        current, cur_sse, bounds = best.fit, best.sse_holdout, best._bounds
    r_final = (current.prediction - rec.f)[ho_mask]
    rms_ratio = float(np.sqrt(cur_sse / n_ho) / sigma) if sigma > 0 else float("inf")
    rho = lag1(r_final)
    verdict = [s.name for s in named]
    structured = rms_ratio > AT_NOISE and rho > STRUCTURED_RHO
    if structured:
        verdict.append("unexplained")
    elif not verdict:
        verdict = ["none"]
    return Selection(base, current, named, tried, sigma, base_sse, cur_sse, n_ho, verdict,
                     rho, rms_ratio, noise)
