"""channel_delay: force and displacement stamped Δt apart (record level, not material).

    F_measured(t) = F_material(t + Δt)

Δt > 0: the displacement channel is stamped Δt after the force it belongs to (a logger that
reads the force first and the displacement Δt later under one stamp, a filter or a slow
transducer on the displacement channel): the force at stamp t is the material's answer to the
displacement logged at t + Δt. Δt < 0: the force channel is the late one. At a sine of angular
frequency ω the measured force then leads the measured displacement by ω·Δt more than the
material's does: **a delay Δt adds ω·Δt (rad) to the apparent loss angle at ω** (tan δ rises;
at 1 Hz a 75 ms delay adds 0.47 rad, 27°); a negative Δt takes it away. It does not change
with the amplitude and grows linearly with ω, where a relaxation mode's loss peaks at ω τ = 1
and falls again.

The model is evaluated at t + Δt: the exact recursive update takes d as piecewise linear
between its samples, so it is stepped to that instant from the sample before it (a partial
step; `diagnosis/columns.ShiftedRecord`); no measured force is interpolated. Within each run
from rest the instant is kept inside the run's stamps.

Record level: no parameter-file block; the node runs the material without it (it answers each
displacement sample at its own stamp).
"""

from dataclasses import dataclass

import numpy as np

from ..member import NO_PLACE, Bound, Candidate, Member, Parameter
from ..record_rules import fresh_starts

NAME = "channel_delay"
MAX_DELAY_S = 1.0          # the declared bound: a longer lag is a broken record, not a delay


@dataclass(frozen=True)
class ChannelDelay:
    """The record kernel: the displacement channel Δt (s) late (the force Δt early)."""

    delay_s: float

    name = NAME

    def apply(self, run, t_ns, d, from_rest=(0,)):
        """Measured force (N) at the stamps t_ns (int ns) of a record with displacement d (m).
        run(t_ns, d) -> force: the material from rest over given stamps (e.g.
        `BushingState(model).simulate_ns`, a fresh state per call), run over the record's
        stamps and the instants t + Δt merged, d linear between its samples, and read at
        t + Δt (kept inside each run from rest)."""
        t_ns = np.asarray(t_ns, dtype=np.int64)
        d = np.asarray(d, dtype=float)
        n = t_ns.size
        fresh = fresh_starts(from_rest, n)
        out = np.empty(n)
        shift = int(round(self.delay_s * 1e9))
        for i0, i1 in zip(fresh, fresh[1:] + [n]):
            t, x = t_ns[i0:i1], d[i0:i1]
            s = np.clip(t + shift, t[0], t[-1])
            grid = np.union1d(t, s)
            xg = np.interp((grid - t[0]) * 1e-9, (t - t[0]) * 1e-9, x)
            xg[np.searchsorted(grid, t)] = x          # the record's own samples exactly
            fg = run(grid, xg)
            out[i0:i1] = fg[np.searchsorted(grid, s)]
        return out


class DelayCandidate(Candidate):
    shapes = (("delay_s", False),)

    def _reach(self, sc):
        return min(MAX_DELAY_S, max(0.2, 5.0 * sc.dt))

    def starts(self, s, sc):
        return [{"delay_s": v * sc.dt} for v in (-0.5, 0.5)]

    def bounds(self, s, sc):
        r = self._reach(sc)
        return {"delay_s": (-r, r)}

    def delay_s(self, shapes):
        return float(shapes["delay_s"])

    def columns(self, rec, shapes):
        return []

    def report(self, fit, before):
        return {"delay_s": fit.shapes["delay_s"]}


def _sine_phase(t, y, omega):
    """Phase (rad) and amplitude of y's first harmonic at omega (least squares on sin, cos,
    a constant), and the residual's standard deviation."""
    a = np.column_stack([np.sin(omega * t), np.cos(omega * t), np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    r = y - a @ coef
    return float(np.arctan2(coef[1], coef[0])), float(np.hypot(coef[0], coef[1])), \
        float(np.std(r, ddof=3)) if t.size > 3 else 0.0


def signature(rec, model_force, ids=None):
    """The lead of the measured force over `model_force` (the model without any delay) at
    each sine test: [(test_id, frequency Hz, lead s, standard error s)], lead = (phase
    measured - phase of the model) / ω of the first harmonic over whole cycles (the delay
    the record shows, in the member's sign); the standard error
    from the measured force's scatter about its harmonic (sigma / (A sqrt(m / 2)) / ω).
    None when the record has no sine test (nothing to measure a lag at)."""
    rows = []
    for seg in rec.segments:
        tid, kind, meta = seg.test_id, seg.kind, seg.meta
        fhz = meta.get("frequency_hz")
        if kind != "sine" or not isinstance(fhz, (int, float)) or fhz <= 0:
            continue
        if ids is not None and tid not in ids:
            continue
        w = rec.windows[tid]
        t = np.asarray(rec.t[w], dtype=float)
        omega = 2.0 * np.pi * float(fhz)
        cycles = np.floor((t[-1] - t[0]) * fhz) if t.size else 0
        if cycles < 1 or t.size < 8:
            continue
        keep = t <= t[0] + cycles / fhz
        tt = t[keep] - t[0]
        pm, am, sm = _sine_phase(tt, np.asarray(rec.f[w], float)[keep], omega)
        pe, _ae, _se = _sine_phase(tt, np.asarray(model_force[w], float)[keep], omega)
        lag = float(np.angle(np.exp(1j * (pm - pe)))) / omega
        se = sm / max(am * np.sqrt(tt.size / 2.0), 1e-300) / omega
        rows.append((tid, float(fhz), lag, float(se)))
    return rows or None


def describe(ctx):
    dt = ctx.p["delay_s"]
    ctx.add("fitted delay of the displacement channel", 1e3 * dt, "ms", "fitted model",
            "fitted delay of the displacement channel behind the force {}")
    undelayed = ctx.ev.prediction_with(ctx.step.fit, ctx.rec, delay_s=0.0)
    sig = signature(ctx.rec, undelayed)
    if sig is None:
        ctx.parts.append("no sine test in this record: the lag cannot be measured from it")
        return
    tid, fhz, lag, se = max(sig, key=lambda s: s[1])
    src = "measured minus the extended model without its delay, first harmonic"
    ctx.add(f"lead of the measured force at {fhz:g} Hz ({tid})", 1e3 * lag, "ms", src,
            f"the measured force leads the model at {fhz:g} Hz by {{}}")
    ctx.add(f"its standard error ({tid})", 1e3 * se, "ms", src, "(s.e. {})", same_clause=True)
    ctx.add(f"apparent loss angle added at {fhz:g} Hz", np.degrees(2 * np.pi * fhz * dt),
            "deg", "fitted model", "the delay adds {} to the loss angle there")


def figure(ctx):
    undelayed = ctx.ev.prediction_with(ctx.step.fit, ctx.rec, delay_s=0.0)
    sig = signature(ctx.rec, undelayed)
    if sig is None:
        return None
    tid = max(sig, key=lambda s: s[1])[0]
    w = ctx.rec.windows[tid]
    figures = ctx.figures
    fig, ax = figures.new_figure(f"Force vs displacement in the sine test {tid}",
                                 "displacement (mm)", "axial force (N)")
    d = ctx.rec.d[w] * 1e3
    ax.plot(d, ctx.rec.f[w], "k.", ms=2, label="measured")
    ax.plot(d, undelayed[w], "-", lw=0.8, label="extended model without the delay")
    ax.plot(d, ctx.ext[w], "--", lw=0.8, label="extended model (channels dt apart)")
    ax.legend(fontsize=7)
    figures.save(fig, ctx.out / ctx.fname)
    return ctx.fname, "the measured loop is wider (or narrower) than the material's by ω·Δt"


DECIDE = ("a sine test (1-5 Hz) would measure the lag between the force and the displacement "
          "channel (channel_delay)")


def check(ctx):
    """The lead of the measured force over the model without its delay at the fastest sine
    test (`signature`) against the fitted delay: shown where it has the delay's sign and size
    within its standard error (`evidence.judge`); no sine test, no place."""
    undelayed = ctx.ev.prediction_with(ctx.step.fit, ctx.rec, delay_s=0.0)
    sig = signature(ctx.rec, undelayed)
    if sig is None:
        ctx.parts.append("no sine test in this record: the lag cannot be measured from it")
        return ctx.result(NO_PLACE, DECIDE)
    _tid, fhz, lag, se = max(sig, key=lambda s: s[1])
    claimed = ctx.p["delay_s"]
    ctx.parts.append(f"the measured force leads the undelayed model at {fhz:g} Hz by "
                     f"{1e3 * lag:.3g} +- {1e3 * se:.2g} ms where the fit claims "
                     f"{1e3 * claimed:.3g} ms")
    return ctx.result(ctx.ev.judge(lag, claimed, se))


MEMBER = Member(
    name=NAME, kind="record", stage="record", record_kernel=ChannelDelay, linearised=True,
    where="a lag between the force and the displacement channel (loops opened by ω·Δt)",
    adds="the displacement channel stamped Δt after the force: F(t + Δt); adds ω·Δt to the "
         "apparent loss angle (record level: the node runs the material without it)",
    parameters=(Parameter("delay", "delay_s", "time",
                          Bound(lo=-MAX_DELAY_S, hi=MAX_DELAY_S)),),
    candidate=DelayCandidate(), describe=describe, figure=figure,
    signature=signature, check=check)
