"""What the data can decide: the excitation each candidate needs, whether two rival candidates
are told apart by the held-out data, and the tests that would decide (`inconclusive`).

A candidate is named only when the tests excite what it changes. Without that, a candidate
that passes the held-out criterion may be standing in for another cause, so the verdict is
`inconclusive` with the test that would decide:
  fast_relaxation  a sine at or above FAST_SINE_HZ, or a ramp (rise, or half a triangle cycle)
                   no longer than FAST_SCALE x its tau (the mode then carries >= ~tau / ramp of the
                   ramp's force change: measurable);
  mullins          a test repeated after a larger one (same kind and amplitude);
  asymmetry        a negative-displacement test held out (an even term shows only there);
  friction         load-unload loops at two rates RATE_SPREAD x apart (a friction loop keeps its
                   width at slow rates, a viscous one does not);
  tare             a held-out test with zero-displacement samples of its own (the rest before
                   it, its first samples): only there can its own offset be read;
  channel_delay    a sine test (a lag is measured on its first harmonic).
Two candidates that both pass are told apart when the held-out SSE of the better is below the
other's by Z_MIN noise standard errors of their difference (2 sigma ||p_a - p_b||), as for a
candidate against the model it extends.
"""

import numpy as np

from . import adapters
from .record_rows import spans_of, zero_rows

FAST_SINE_HZ = 1.0
FAST_SCALE = 10.0
RATE_SPREAD = 3.0
NEGATIVE_SHARE = 0.2       # a test is negative when min d < -this x the largest |d| of the record

DECIDE = {
    "fast_relaxation": "a 2-5 Hz sine (or ramps faster than {scale:.2g} s) would separate "
                       "fast_relaxation from the paper model",
    "mullins": "a repeat of an earlier test after a larger one (same amplitude) would show "
               "whether the bushing softens (mullins)",
    "asymmetry": "a held-out negative-displacement ramp-hold (e.g. the largest amplitude "
                 "with the sign reversed) would separate asymmetry (even term) from an odd "
                 "elastic nonlinearity",
    "friction": "load-unload triangles at rates 10x apart would separate friction (loop "
                "width kept at slow rates) from a fast relaxation mode (width shrinks)",
    # the record members say it once, beside their checks (their adapters' decide_with)
    "tare": adapters.get("tare").decide_with,
    "channel_delay": adapters.get("channel_delay").decide_with,
}
PAIRS = {
    frozenset(("asymmetry", "elastic_nonlinearity")): DECIDE["asymmetry"],
    frozenset(("friction", "fast_relaxation")): DECIDE["friction"],
    frozenset(("tare", "sensor_drift")): "rests before the held-out tests, each test's own "
    "zero, spread over the campaign would separate a tare per test from one offset and drift "
    "of the whole campaign (sensor_drift)",
    frozenset(("tare", "unrecovered_start")): "longer zero-displacement samples before each "
    "test (a rest of a few times the longest time constant) would separate a decaying initial "
    "force (unrecovered_start) from a constant offset (tare)",
    frozenset(("channel_delay", "fast_relaxation")): "sines at two frequencies 4x apart would "
    "separate a channel delay (loss angle + omega dt, growing with omega) from a fast "
    "relaxation mode (its loss peaks at omega tau = 1)",
}
MIN_ZERO_SAMPLES = 3


def _num(meta, key):
    v = meta.get(key)
    return float(v) if isinstance(v, (int, float)) and np.isfinite(v) else None


def time_scale_s(kind, meta):
    """The fastest change in a test: rise time, half a triangle cycle, 1 / (2 pi f)."""
    if kind == "ramp_hold":
        return _num(meta, "rise_time_s")
    if kind == "sine":
        f = _num(meta, "frequency_hz")
        return 1.0 / (2 * np.pi * f) if f else None
    a, v = _num(meta, "amplitude_m"), _num(meta, "rate_m_per_s")
    return abs(a) / abs(v) if a and v else None


def facts(rec, ids, repeat_pairs) -> dict:
    """What the tests `ids` of the record excite."""
    wanted = set(ids)
    dmax = float(np.max(np.abs(rec.d))) if len(rec.d) else 0.0
    out = {"n": 0, "negative": [], "sine_hz": [], "scales_s": [], "loop_rates": [],
           "repeats": [p for p in repeat_pairs if p[1] in wanted],
           "zero_starts": [tid for tid in zero_starts(rec) if tid in wanted]}
    for seg in rec.segments:
        tid, kind, meta = seg.test_id, seg.kind, seg.meta
        if tid not in wanted:
            continue
        out["n"] += 1
        w = rec.windows[tid]
        if len(rec.d[w]) and float(np.min(rec.d[w])) < -NEGATIVE_SHARE * dmax:
            out["negative"].append(tid)
        if kind == "sine" and _num(meta, "frequency_hz"):
            out["sine_hz"].append(_num(meta, "frequency_hz"))
        s = time_scale_s(kind, meta)
        if s:
            out["scales_s"].append(s)
        if kind in ("triangle", "sine"):
            a = _num(meta, "amplitude_m")
            rate = _num(meta, "rate_m_per_s") or (
                4 * abs(a) * _num(meta, "frequency_hz") if a and _num(meta, "frequency_hz")
                else None)
            if rate:
                out["loop_rates"].append(abs(rate))
    return out


def zero_starts(rec) -> list:
    """Tests with zero-displacement samples of their own (at least MIN_ZERO_SAMPLES, d = 0
    and still): in the rest before them or before their displacement moves."""

    zero = zero_rows(rec)
    return [tid for tid, i0, i1 in spans_of(rec)
            if int(np.count_nonzero(zero[i0:i1])) >= MIN_ZERO_SAMPLES]


def missing_excitation(name, params, fit_facts, ho_facts):
    """None if the tests excite what `name` changes, else the sentence of what would decide."""
    both = (fit_facts, ho_facts)
    if name == "fast_relaxation":
        tau = float(params.get("tau_s", 0.0))
        scale = max(FAST_SCALE * tau, 1.0 / (2 * np.pi * FAST_SINE_HZ))
        ok = all(any(f >= FAST_SINE_HZ for f in x["sine_hz"])
                 or any(s <= scale for s in x["scales_s"]) for x in both)
        return None if ok else DECIDE[name].format(scale=scale)
    if name == "mullins":
        return None if (fit_facts["repeats"] or ho_facts["repeats"]) else DECIDE[name]
    if name == "asymmetry":
        return None if ho_facts["negative"] else DECIDE[name]
    if name == "friction":
        rates = fit_facts["loop_rates"] + ho_facts["loop_rates"]
        spread = max(rates) / min(rates) if rates else 1.0
        return None if spread >= RATE_SPREAD else DECIDE[name]
    if name == "tare":
        return None if ho_facts.get("zero_starts") else DECIDE[name]
    if name == "channel_delay":
        return None if (fit_facts["sine_hz"] or ho_facts["sine_hz"]) else DECIDE[name]
    return None


def separation_z(pred_a, pred_b, f, ho_mask, sigma) -> float:
    """Noise standard errors by which a's held-out SSE is below b's."""
    ra, rb = (pred_a - f)[ho_mask], (pred_b - f)[ho_mask]
    diff = (pred_a - pred_b)[ho_mask]
    return float((rb @ rb - ra @ ra) / (2.0 * sigma * max(float(np.sqrt(diff @ diff)), 1e-12)))


def what_separates(a, b) -> str:
    return PAIRS.get(frozenset((a, b)),
                     f"a test that excites {a} and {b} differently would separate them")
