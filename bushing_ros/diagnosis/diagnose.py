"""`diagnose` end to end on a read campaign: split, baseline, selection, gain, extended model."""

from dataclasses import dataclass

from ..errors import BadInput
from . import dataset, evidence, selection


@dataclass
class Diagnosis:
    record: object
    selection: object
    fit_ids: list
    holdout_ids: list
    split: str
    method_note: str
    summary: dict
    extended_model: object
    paper_prediction: object = None     # the paper method's forces, where it applies


def paper_method_check(campaign, rec, baseline_pred, ho_ids) -> dict:
    """The paper's own calibration (Eq. 7-17) where the data allow it, scored beside the
    direct-method baseline on the held-out tests it did not use.

    The paper's extrapolation needs every rise time at an amplitude, so it is calibrated on the
    Table-1-like ramp-holds (hold >= its 60 s window, one per amplitude and rise time), not on
    the alternating fit split; tests it used are left out of its score.
    """
    from ..calibration.paper_method import PAPER_WINDOW_S, calibrate_paper
    from ..model.pipkin_rogers import BushingState

    seen, ids = set(), []
    for t in campaign.tests:
        m = t.meta
        hold, a, r = m.get("hold_s"), m.get("amplitude_m"), m.get("rise_time_s")
        if t.kind != "ramp_hold" or not all(isinstance(v, (int, float)) for v in (hold, a, r)):
            continue
        key = (round(float(a), 6), round(float(r), 3))
        if hold >= PAPER_WINDOW_S - 1e-6 and key not in seen:
            seen.add(key)
            ids.append(t.id)
    try:
        cal = calibrate_paper([campaign], ids=ids)
    except (BadInput, ValueError, FloatingPointError) as exc:
        # a side-by-side figure: when the paper's steps fail on these data, say so and go on
        return {"applicable": False, "why": str(exc).splitlines()[0] if str(exc) else
                type(exc).__name__}
    pred = BushingState(cal.model).simulate_ns(rec.t_ns, rec.d, rec.from_rest)
    scored = [t for t in ho_ids if t not in cal.tests_used]
    if not scored:
        return {"applicable": False, "why": "every held-out test was used by the paper method"}
    return {"applicable": True, "tests_used": list(cal.tests_used), "heldout_tests": scored,
            "heldout_error_pct": evidence.pooled_error_pct(rec, pred, scored),
            "direct_baseline_error_pct": evidence.pooled_error_pct(rec, baseline_pred, scored),
            "prediction": pred}


def run(campaign, fit=None, holdout=None, max_rate_hz=dataset.DEFAULT_MAX_RATE_HZ,
        progress=None) -> Diagnosis:
    rec = dataset.to_record(campaign, max_rate_hz)
    if fit or holdout:
        all_ids = [s[0] for s in rec.segments]
        fit_ids = dataset.resolve(fit, rec, "fit") if fit else None
        ho_ids = dataset.resolve(holdout, rec, "holdout") if holdout else None
        if fit_ids is None:
            fit_ids = [t for t in all_ids if t not in ho_ids]
        if ho_ids is None:
            ho_ids = [t for t in all_ids if t not in fit_ids]
        split = "user split (--fit/--holdout)"
    else:
        fit_ids, ho_ids = dataset.default_split(rec)
        split = ("fixed calibration/validation split: like tests (kind, sign, hold) alternate "
                 "fit / held out; lone tests are fitted")
    if not fit_ids or not ho_ids:
        raise BadInput("diagnose needs at least one test to fit and one to hold out "
                       f"(fit: {len(fit_ids)}, held out: {len(ho_ids)})")
    if set(fit_ids) & set(ho_ids):
        raise BadInput("--fit and --holdout name the same test(s): "
                       f"{sorted(set(fit_ids) & set(ho_ids))}")
    sel = selection.select(rec, rec.mask_of(fit_ids), rec.mask_of(ho_ids), progress=progress)
    base_pred, ext_pred = sel.baseline.prediction, sel.final.prediction
    effects = []
    for step in sel.named:
        effects.append({"name": step.name,
                        "evidence": evidence.sentence(step.name, step, rec, base_pred, ho_ids),
                        "parameters": step.parameters})
    for name in sel.verdict:
        if name in ("none", "unexplained"):
            why = ("held-out residual at the noise level" if name == "none" else
                   f"held-out residual RMS {sel.rms_ratio_final:.2f} x noise, lag-1 "
                   f"autocorrelation {sel.rho1_final:.2f}: structured, and no catalogue "
                   "entry explains it")
            effects.append({"name": name, "evidence": why, "parameters": {}})
    base_err = evidence.pooled_error_pct(rec, base_pred, ho_ids)
    ext_err = evidence.pooled_error_pct(rec, ext_pred, ho_ids)
    rest_mean, _ = evidence.force_at_rest(rec)
    summary = {
        "effects": effects,
        "baseline_error_pct": base_err,
        "extended_error_pct": ext_err,
        "gain_pct": 100.0 * (base_err - ext_err) / base_err if base_err > 0 else 0.0,
        "heldout_tests": ho_ids,
        "fit_tests": fit_ids,
        "split": split,
        "criterion": (f"held-out SSE gain >= {selection.Z_MIN:g} noise standard errors "
                      f"(2 sigma ||delta prediction||) and >= {selection.MIN_EXCESS_SHARE:.0%} "
                      "of the held-out SSE above the noise; physically admissible values"),
        "noise_N": sel.sigma_n,
        "noise_source": sel.noise["source"],
        "noise_from_tests_N": sel.noise["tests_N"],
        "noise_from_rests_N": sel.noise["rests_N"],
        "noise_floor_N": sel.noise["floor_N"],
        "force_at_rest_N": rest_mean,
        "per_test": evidence.per_test_errors(rec, base_pred, ext_pred, ho_ids),
        "phase_rms_N": {"paper": evidence.phase_rms(rec, rec.f - base_pred),
                        "extended": evidence.phase_rms(rec, rec.f - ext_pred)},
        "tried": [{"name": s.name, "z": s.z, "excess_share": s.excess_share,
                   "accepted": s.accepted} for s in sel.tried],
        "analysis_rate_hz": max((r["analysed_hz"] for r in rec.decimation if r["analysed_hz"]),
                                default=1.0 / rec.dt),
        "decimation": rec.decimation,
        "samples_analysed": len(rec.t),
    }
    paper = paper_method_check(campaign, rec, base_pred, ho_ids)
    summary["paper_method"] = {k: v for k, v in paper.items() if k != "prediction"}
    if paper["applicable"]:
        summary["method"] = (
            f"paper method applied (Eq. 7-17 on {len(paper['tests_used'])} ramp-holds): "
            f"held-out error {paper['heldout_error_pct']:.3f}% on the "
            f"{len(paper['heldout_tests'])} held-out tests it did not use, vs "
            f"{paper['direct_baseline_error_pct']:.3f}% for the direct method (same structure "
            "d, d^3, two Prony modes each, fitted to the fit tests), which is the baseline "
            "the candidates are scored against")
    else:
        summary["method"] = ("paper method not applicable (" + paper["why"] + "): only the "
                             "direct method is used")
    model = evidence.family_model(sel.final)
    return Diagnosis(rec, sel, fit_ids, ho_ids, split, summary["method"], summary, model,
                     paper.get("prediction"))
