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


def method_note(rec) -> str:
    """The paper's extrapolation needs several rise times per amplitude (Eq. 7-11)."""
    by_amp = {}
    for _tid, kind, _sl, meta in rec.segments:
        if kind == "ramp_hold" and isinstance(meta.get("rise_time_s"), (int, float)):
            by_amp.setdefault(round(float(meta.get("amplitude_m", 0.0)), 5), set()).add(
                round(float(meta["rise_time_s"]), 3))
    ok = [a for a, r in by_amp.items() if len(r) >= 3]
    if len(ok) >= 2:
        return (f"paper method applicable ({len(ok)} amplitudes with >= 3 rise times); the "
                "baseline compared here is the paper's model structure (d, d^3, two Prony "
                "modes each) fitted by the direct method on the fit tests")
    return ("paper method not applicable (it needs >= 3 rise times at >= 2 amplitudes): only "
            "the direct method is used")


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
        "method": method_note(rec),
        "criterion": (f"held-out SSE gain >= {selection.Z_MIN:g} noise standard errors "
                      f"(2 sigma ||delta prediction||) and >= {selection.MIN_EXCESS_SHARE:.0%} "
                      "of the held-out SSE above the noise; physically admissible values"),
        "noise_N": sel.sigma_n,
        "noise_from_rests_N": evidence.noise_from_rests(rec),
        "force_at_rest_N": rest_mean,
        "per_test": evidence.per_test_errors(rec, base_pred, ext_pred, ho_ids),
        "phase_rms_N": {"paper": evidence.phase_rms(rec, rec.f - base_pred),
                        "extended": evidence.phase_rms(rec, rec.f - ext_pred)},
        "tried": [{"name": s.name, "z": s.z, "excess_share": s.excess_share,
                   "accepted": s.accepted} for s in sel.tried],
        "analysis_rate_hz": 1.0 / rec.dt,
    }
    model = evidence.family_model(sel.final)
    return Diagnosis(rec, sel, fit_ids, ho_ids, split, summary["method"], summary, model)



