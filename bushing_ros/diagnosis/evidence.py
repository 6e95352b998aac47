"""Evidence from residuals: errors per test and phase, noise, force at rest, and the fitted
model turned back into a family model (so it can be written as a params file)."""

import numpy as np

from ..model.extensions import (
    DahlFriction,
    MullinsSoftening,
    SensorDrift,
    ShiftFactor,
    with_member,
)
from ..model.pipkin_rogers import BushingModel, PronySeries, ViscoelasticTerm
from .columns import D_REF_M

WHERE = {  # design.md: where each entry shows
    "fast_relaxation": "peaks after the fastest ramps",
    "slow_relaxation": "force still falling late in the long holds",
    "elastic_nonlinearity": "the long-time force versus d, largest at the ends of the d range",
    "asymmetry": "the negative-displacement tests",
    "amplitude_dependent_relaxation": "relaxation curves at different d that do not collapse",
    "friction": "load-unload loops whose width does not shrink at slow rates",
    "mullins": "tests repeated after larger ones, which read lower",
    "sensor_drift": "non-zero force at rest between tests",
}


def relative_error_pct(pred, meas) -> float:
    """Eq. 20: relative L2 error in %."""
    den = float(np.sqrt(meas @ meas))
    return 100.0 * float(np.sqrt((pred - meas) @ (pred - meas))) / den if den > 0 else 0.0


def phases(d, t, tol_m_per_s=1e-5):
    """Per sample: 'rest' (d ~ 0, still), 'hold' (still), 'ramp' (|d| rising), 'unload'.
    t: the samples' times (s; any spacing) or a constant step."""
    v = np.gradient(d, t)
    out = np.full(len(d), "hold", dtype=object)
    still = np.abs(v) < tol_m_per_s
    out[still & (np.abs(d) < 1e-6)] = "rest"
    moving = ~still
    rising = moving & (v * np.sign(d) > 0)
    out[rising] = "ramp"
    out[moving & ~rising] = "unload"
    return out


def per_test_errors(rec, pred_a, pred_b, ids):
    rows = []
    for tid in ids:
        sl = rec.windows[tid]
        rows.append({"id": tid, "paper_pct": relative_error_pct(pred_a[sl], rec.f[sl]),
                     "extended_pct": relative_error_pct(pred_b[sl], rec.f[sl])})
    return rows


def pooled_error_pct(rec, pred, ids) -> float:
    sl = [rec.windows[t] for t in ids]
    p = np.concatenate([pred[s] for s in sl])
    m = np.concatenate([rec.f[s] for s in sl])
    return relative_error_pct(p, m)


def phase_rms(rec, residual):
    ph = phases(rec.d, rec.t)
    return {name: float(np.sqrt(np.mean(residual[ph == name] ** 2)))
            for name in ("ramp", "hold", "unload", "rest") if np.any(ph == name)}


def force_at_rest(rec):
    """Mean and spread of the measured force where d = 0 and still, late in each rest."""
    ph = phases(rec.d, rec.t)
    rest = ph == "rest"
    return (float(np.mean(rec.f[rest])), float(np.std(rec.f[rest]))) if rest.any() else (0., 0.)


def noise_from_rests(rec) -> float:
    """Load-cell noise from the measured force at rest, at the rests' own rate (no model)."""
    from .selection import second_difference_sigma

    return second_difference_sigma(rec.f, rec.t_ns, phases(rec.d, rec.t) == "rest")


def _aligned(d, f, amplitude_m):
    """Displacement and force turned so that the test's amplitude is positive."""
    sgn = 1.0 if amplitude_m >= 0 else -1.0
    return sgn * d, sgn * f


def loop_widths(rec, preds=()):
    """Triangle tests: [(id, rate m/s, width measured N, [width of each prediction])].

    Width = loading minus unloading force at d = amplitude / 2 on the last cycle: a viscous
    loop shrinks at slow rates, a friction loop keeps about twice the sliding force.
    """
    rows = []
    for tid, kind, _sl, meta in rec.segments:
        a = meta.get("amplitude_m")
        if kind != "triangle" or not isinstance(a, (int, float)) or a == 0:
            continue
        w = rec.windows[tid]
        x, _ = _aligned(rec.d[w], rec.d[w], a)
        peaks = np.flatnonzero(x >= 0.999 * abs(a))
        if not len(peaks):
            continue
        ip = int(peaks[-1])
        zeros = np.flatnonzero(x[:ip] <= 1e-3 * abs(a))
        i0 = int(zeros[-1]) if len(zeros) else 0
        widths = [_width_at_half(x, _aligned(rec.d[w], force[w], a)[1], i0, ip, abs(a))
                  for force in (rec.f, *preds)]
        rows.append((tid, float(meta.get("rate_m_per_s", float("nan"))), widths[0],
                     widths[1:]))
    return sorted(rows, key=lambda r: r[1])


def _width_at_half(x, y, i0, ip, amplitude_m):
    """Loading minus unloading force at the measured samples nearest to d = A/2 (no force
    is interpolated; at the loop's rates the samples are ~0.01 mm apart)."""
    half = 0.5 * amplitude_m
    up = i0 + int(np.argmin(np.abs(x[i0:ip + 1] - half)))
    down = ip + int(np.argmin(np.abs(x[ip:] - half)))
    return float(y[up] - y[down])


def repeats(rec):
    """(first, repeat) test id pairs: same kind and amplitude, a larger test in between."""
    pairs = []
    seen = []
    for tid, kind, _sl, meta in rec.segments:
        a = meta.get("amplitude_m")
        if not isinstance(a, (int, float)):
            continue
        for first, k0, a0, i in seen:
            larger = any(abs(x[2]) > abs(a) + 1e-6 for x in seen[i + 1:])
            if k0 == kind and abs(a0 - a) < 1e-6 and larger:
                pairs.append((first, tid))
                break
        seen.append((tid, kind, a, len(seen)))
    return pairs


def peak_force(rec, tid, force=None):
    f = rec.f if force is None else force
    w = rec.windows[tid]
    return float(np.max(np.abs(f[w])))


def rest_trend(rec, force=None):
    """Force at rest: (t of rest samples, force there, fitted offset N, slope N/s)."""
    rest = phases(rec.d, rec.t) == "rest"
    f = (rec.f if force is None else force)[rest]
    t = rec.t[rest]
    if len(t) < 2:
        return t, f, 0.0, 0.0
    slope, offset = np.polyfit(t, f, 1)
    return t, f, float(offset), float(slope)


def figure(what, value, unit, source) -> dict:
    """One number of the evidence: what it is, its value (signed, in `unit`), where from."""
    return {"what": what, "value": float(value), "unit": unit, "source": source}


def fmt(fig) -> str:
    """How a figure is written in the evidence text (the test reads it back)."""
    v = fig["value"]
    body = f"{v:+.3g}" if fig["unit"] not in ("%", "s") else f"{v:.3g}"
    return f"{body} {fig['unit']}"


def _rest_trend(rec, residual):
    """Residual at rest: mean (N) and its straight-line slope (N/s) over the record."""
    t, r, _off, slope = rest_trend(rec, residual)
    return (float(np.mean(r)) if len(r) else 0.0), slope


def describe(name, step, rec, baseline_pred, base_label="paper model"):
    """(sentence, figures): every number of the sentence is one of the figures, computed from
    the fitted extension (step.parameters) or from the residual of the model it names."""
    r = rec.f - baseline_pred
    who = f"the {base_label} residual"
    figs, parts = [], []

    def add(what, value, unit, source, text, same_clause=False):
        figs.append(figure(what, value, unit, source))
        if same_clause:
            parts[-1] += " " + text.format(fmt(figs[-1]))
        else:
            parts.append(text.format(fmt(figs[-1])))

    p = step.parameters
    if name == "sensor_drift":
        # what the load cell reads at rest once the fitted material force is taken away: its
        # trend is the drift the data show (the baseline's residual is not: the baseline's
        # longest mode takes up part of a drift, and may even turn its trend's sign)
        material = step.fit.prediction - (p["offset_N"] + p["rate_N_per_s"] * rec.t)
        mean_r, slope_r = _rest_trend(rec, rec.f - material)
        src = "measured minus the extended model's material force"
        add("fitted offset", p["offset_N"], "N", "fitted model", "fitted offset {}")
        add("fitted drift", 60.0 * p["rate_N_per_s"], "N/min", "fitted model",
            "fitted drift {}")
        add("force at rest minus material force, mean", mean_r, "N", src,
            f"{src}, at rest: mean {{}}")
        add("force at rest minus material force, trend", 60.0 * slope_r, "N/min", src,
            "trend {}", same_clause=True)
    elif name == "asymmetry":
        neg = [rec.windows[t] for t, _k, _s, _m in rec.segments
               if len(rec.d[rec.windows[t]]) and rec.d[rec.windows[t]].min() < 0]
        pos = [rec.windows[t] for t, _k, _s, _m in rec.segments
               if len(rec.d[rec.windows[t]]) and rec.d[rec.windows[t]].min() >= 0]
        add("fitted even term g_inf_d2", p["g_inf_d2_SI"], "N/m^2", "fitted model",
            "fitted d^2 term {}")
        if neg and pos:
            rn = np.concatenate([r[s] for s in neg])
            rp = np.concatenate([r[s] for s in pos])
            add("residual on negative-displacement tests, mean", np.mean(rn), "N", who,
                f"{who} on negative-displacement tests: mean {{}}")
            add("residual on positive-displacement tests, mean", np.mean(rp), "N", who,
                "on positive ones {} (opposite signs: an even term)")
    elif name == "elastic_nonlinearity":
        add("fitted d^5 term g_inf_d5", p["g_inf_d5_SI"], "N/m^5", "fitted model",
            "fitted d^5 term {}")
    elif name == "friction":
        add("fitted friction force", p["force_N"], "N", "fitted model", "fitted friction {}")
        rows = loop_widths(rec, (baseline_pred, step.fit.prediction))
        if len(rows) >= 2:
            (t0, v0, w0, (b0, _e0)), (t1, v1, w1, _pair1) = rows[0], rows[-1]
            add(f"measured loop width at {v0 * 1e3:.3g} mm/s ({t0})", w0, "N", "measured",
                f"loop width at {v0 * 1e3:.3g} mm/s {{}}")
            add(f"measured loop width at {v1 * 1e3:.3g} mm/s ({t1})", w1, "N", "measured",
                f"at {v1 * 1e3:.3g} mm/s {{}}")
            add(f"{base_label} loop width at {v0 * 1e3:.3g} mm/s ({t0})", b0, "N",
                base_label, f"the {base_label} gives {{}} at the slow rate")
    elif name == "mullins":
        add("fitted softening", 100.0 * p["softening"], "%", "fitted model",
            "fitted softening {}")
        pairs = repeats(rec)
        if pairs:
            first, again = pairs[0]
            rf = np.mean(r[rec.windows[again]])
            add(f"residual on {again} (repeat of {first}), mean", rf, "N", who,
                f"{who} on the repeat {again}: mean {{}}")
    elif name in ("fast_relaxation", "slow_relaxation"):
        add("fitted extra mode tau", p["tau_s"], "s", "fitted model", "extra mode tau {}")
    elif name == "amplitude_dependent_relaxation":
        add("fitted shift-factor constant c", p["c"], "", "fitted model", "fitted c {}")
    add("held-out SSE removed, share of the excess over noise", 100.0 * step.excess_share, "%",
        "held-out residuals", "it removes {} of the held-out SSE above the noise")
    add("held-out gain in noise standard errors", step.z, "sigma", "held-out residuals",
        "({} wide)", same_clause=True)
    for rival, z in step.separation.items():
        add(f"held-out margin over {rival}", z, "sigma", "held-out residuals",
            f"and beats {rival} by {{}}", same_clause=True)
    text = (f"The {base_label} misses {WHERE.get(name, name)}: " + "; ".join(parts) + ".")
    return text, figs


def sentence(name, step, rec, baseline_pred, ho_ids=None, base_label="paper model") -> str:
    return describe(name, step, rec, baseline_pred, base_label)[0]


def family_model(fit, calibrated_range_m=8e-3) -> BushingModel:
    """The fitted structure and values as a model of the family (SI)."""
    s, a, sh = fit.structure, fit.amplitudes, fit.shapes
    per_basis = {b: [a[f"{b}.g_inf"], [], []] for b in s.elastic}
    for gi, group in enumerate(s.modes):
        for b in group:
            per_basis.setdefault(b, [0.0, [], []])
            per_basis[b][1].append(a[f"{b}.g@tau[{gi}]"])
            per_basis[b][2].append(sh[f"tau[{gi}]"])
    model = BushingModel(terms=tuple(ViscoelasticTerm(b, PronySeries(v[0], tuple(v[1]),
                                                                     tuple(v[2])))
                                     for b, v in per_basis.items()),
                         calibrated_range_m=calibrated_range_m)
    if s.shift:
        model = with_member(model, "amplitude_dependent_relaxation",
                            ShiftFactor(sh["shift_c"], D_REF_M))
    if s.friction:
        model = with_member(model, "friction", DahlFriction(a["friction.force_N"],
                                                            sh["friction_slip_m"]))
    if s.mullins:
        model = with_member(model, "mullins", MullinsSoftening(sh["mullins_softening"],
                                                               sh["mullins_width_m"]))
    if s.drift:
        model = with_member(model, "sensor_drift", SensorDrift(a["drift.offset_N"],
                                                               a["drift.rate_N_per_s"]))
    return model
