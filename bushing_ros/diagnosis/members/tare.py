"""tare's diagnosis: an offset column per test span, held-out offsets read from the span's own
zero-displacement samples; the signature and check from those samples."""

import numpy as np

from ...model.members import tare as member
from ..candidate import CONTRADICTED, NO_PLACE, SHOWN, Adapter, Candidate
from ..record_rows import (
    beyond_one_line,
    spans_of,
    steps_about_one_line,
    too_few_zero_spans,
    unfitted_spans,
    zero_rows_of_spans,
)

NAME = member.MEMBER.name


MIN_ZERO_SAMPLES = 3     # fewer zero-displacement samples than this read no offset


SHOWN_Z = 5.0            # per-test offsets beyond one line in time, in chi-square sigma


def column_name(tid) -> str:
    return f"tare.offset_N[{tid}]"


class TareCandidate(Candidate):
    def refusal(self, rec, scales):
        return too_few_zero_spans(rec, MIN_ZERO_SAMPLES, "its offset")

    def columns(self, rec, shapes):
        def make():
            out = []
            for tid, i0, i1 in spans_of(rec):
                col = np.zeros(len(rec.t))
                col[i0:i1] = 1.0
                out.append((column_name(tid), col))
            return out
        return rec.cached(("tare_columns",), make)

    def read(self, rec, x, names, coef, mask):
        """Offsets of the spans the fit rows do not see: read from the span's own
        zero-displacement samples (measured minus the rest of the model there), else 0."""
        coef = np.array(coef, dtype=float)
        index = {n: i for i, n in enumerate(names)}
        for tid, rows in unfitted_spans(rec, mask):     # the others: fitted with the material
            j = index[column_name(tid)]
            coef[j] = 0.0
            if rows.size >= MIN_ZERO_SAMPLES:
                coef[j] = float(np.mean(rec.f[rows] - x[rows] @ coef))
        return coef

    def report(self, fit, before):
        offs = {k[len("tare.offset_N["):-1]: v for k, v in fit.amplitudes.items()
                if k.startswith("tare.offset_N[")}
        vals = np.array(list(offs.values()) or [0.0])
        out = {"tests": float(len(offs)), "mean_N": float(np.mean(vals)),
               "spread_N": float(np.std(vals)), "beyond_one_line_z": float("nan"),
               "steps_rms_N": float("nan"), "zero_noise_N": float("nan")}
        rec = fit.record
        if rec is not None:
            material = np.array(fit.prediction, dtype=float)
            for tid, i0, i1 in spans_of(rec):
                material[i0:i1] -= fit.amplitudes.get(column_name(tid), 0.0)
            z = beyond_one_line(rec, rec.f - material, base_per_span=False, extra=None)
            out["beyond_one_line_z"] = float("nan") if z is None else z
            st = steps_about_one_line(rec, rec.f - material)
            if st is not None:
                out["steps_rms_N"], out["zero_noise_N"] = st
        out.update({f"offset_N[{k}]": float(v) for k, v in offs.items()})
        return out

    def admissible(self, params):
        # the zero-displacement samples must show offsets stepping from test to test beyond
        # one offset and drift of the whole campaign (that is sensor_drift's claim)
        # (significant), by more than one sample's noise (a zero set to within the cell's
        # noise is no tare: the per-test misfit of the material at rests is below it)
        z = params["beyond_one_line_z"]
        return (params["tests"] >= 2 and params["spread_N"] > 0.0 and z >= SHOWN_Z
                and params["steps_rms_N"] > params["zero_noise_N"])


def signature(rec, material, ids=None):
    """The offset each test's own zero-displacement samples read: [(test_id, mean of measured
    minus `material` (N), its standard error (N), samples)] over the tests (`ids`, or all)
    whose span has at least MIN_ZERO_SAMPLES of them; None when none has (the record cannot
    show a tare)."""
    rows_out = []
    for tid, _i0, rows in zero_rows_of_spans(rec, MIN_ZERO_SAMPLES, ids):
        r = rec.f[rows] - material[rows]
        rows_out.append((tid, float(np.mean(r)), float(np.std(r, ddof=1) / np.sqrt(r.size)),
                         int(r.size)))
    return rows_out or None


def material(step, rec):
    """The extended model's force without the offsets (what the specimen carries), N per
    sample of rec; step: the fitted selection step."""
    a = step.fit.amplitudes
    out = np.array(step.fit.prediction, dtype=float)
    for tid, i0, i1 in spans_of(rec):
        out[i0:i1] -= a.get(column_name(tid), 0.0)
    return out


def describe(ctx):
    p = ctx.p
    ctx.add("fitted offsets, spread over the tests", p["spread_N"], "N", "fitted model",
            "fitted offsets: spread {}")
    ctx.add("fitted offsets, mean", p["mean_N"], "N", "fitted model", "mean {}",
            same_clause=True)
    sig = signature(ctx.rec, material(ctx.step, ctx.rec))
    if sig is None:
        ctx.parts.append("no zero-displacement samples in this record: no test's offset can "
                         "be read from it")
        return
    src0 = "measured minus the extended model's material force, zero-displacement samples"
    ctx.add("per-test offsets beyond one offset and drift of the campaign",
            p["beyond_one_line_z"], "sigma", src0,
            "offsets that step from test to test beyond one line in time by {}")
    ctx.add("RMS step of the per-test offsets about that line", p["steps_rms_N"], "N", src0,
            "(RMS {}", same_clause=True)
    ctx.add("load-cell noise of one sample at zero displacement", p["zero_noise_N"], "N",
            src0, "against a noise of {})", same_clause=True)
    read = np.array([s[1] for s in sig])
    src = "measured minus the extended model's material force, zero-displacement samples"
    ctx.add("tests whose own zero-displacement samples read an offset", len(sig), "tests", src,
            "{} read their own zero")
    ctx.add("offsets read at zero displacement, spread", float(np.std(read)), "N", src,
            "spread {}", same_clause=True)
    fitted = [(p.get(f"offset_N[{tid}]", 0.0) - m) / max(se, 1e-12) for tid, m, se, _n in sig]
    ctx.add("largest fitted-minus-read offset in standard errors", float(np.max(np.abs(
        fitted))), "sigma", src, "fitted and read offsets differ by at most {}",
        same_clause=True)


DECIDE = ("zero-displacement samples before each held-out test (the load cell read at rest "
          "for a few seconds before the displacement moves) would show each test's own "
          "offset (tare)")


def check(ctx):
    """Each test's own zero-displacement samples read its offset (`signature`); a tare is shown
    where those offsets step from test to test beyond one offset and drift of the campaign
    (SHOWN_Z) and by more than one sample's noise, contradicted where they do not, and the
    record has no place for it without such samples."""
    p = ctx.p
    sig = signature(ctx.rec, material(ctx.step, ctx.rec))
    if sig is None:
        ctx.parts.append("no test has zero-displacement samples of its own: no offset per "
                         "test can be read from this record")
        return ctx.result(NO_PLACE, DECIDE)
    z, steps, noise = p["beyond_one_line_z"], p["steps_rms_N"], p["zero_noise_N"]
    ctx.parts.append(f"{len(sig)} tests read their own zero; their offsets step beyond one "
                     f"line in time by {z:.3g} sigma (RMS {steps:.3g} N against a noise of "
                     f"{noise:.3g} N)")
    if not (z >= SHOWN_Z and steps > noise):
        return ctx.result(CONTRADICTED, DECIDE, "one offset of the campaign, not one per test")
    drift = _drift_within_tests(ctx.rec, ctx.rec.f - material(ctx.step, ctx.rec))
    if drift is not None:
        tid, change, tz = drift
        ctx.parts.append(f"but the force at zero displacement before {tid} changes by "
                         f"{change:.3g} N within that one place ({tz:.3g} standard errors)")
        if tz >= SHOWN_Z and change > steps:
            # a tare is constant within a test: a level that moves at rest is the specimen
            # still recovering (or a drift), not a zero set per test
            return ctx.result(CONTRADICTED, DECIDE, "a level that moves at rest, not a tare")
    return ctx.result(SHOWN)


MIN_DRIFT_SAMPLES = 8


def _drift_within_tests(rec, r):
    """(test id, change of r over the place (N), its slope in standard errors) of the test
    whose own zero-displacement samples show the largest change of r by a straight line in
    time, over tests with at least MIN_DRIFT_SAMPLES of them; None when no test has."""
    best = None
    for tid, _i0, rows in zero_rows_of_spans(rec, MIN_DRIFT_SAMPLES):
        t = np.asarray(rec.t, dtype=float)[rows]
        tc = t - t.mean()
        sxx = float(tc @ tc)
        if sxx <= 0.0:
            continue
        y = r[rows]
        slope = float(tc @ (y - y.mean())) / sxx
        res = y - y.mean() - slope * tc
        se = float(np.sqrt(float(res @ res) / (rows.size - 2) / sxx))
        change = abs(slope) * float(t[-1] - t[0])
        tz = abs(slope) / se if se > 0 else float("inf")
        if best is None or change > best[1]:
            best = (tid, change, tz)
    return best


ADAPTER = Adapter(TareCandidate(), describe=describe, check=check, signature=signature,
                  decide_with=DECIDE)
