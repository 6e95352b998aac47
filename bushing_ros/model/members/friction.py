"""friction: a Dahl element in parallel with the viscoelastic terms (rate-independent hysteresis).

    dF/dd = (F_c / slip) (1 - sgn(d') F / F_c)

F_c (`force`) is the sliding force the element saturates at, `slip` the displacement over which
it builds up (initial stiffness F_c / slip). It depends on the path of d only, not on its rate,
so its loop width (~2 F_c) stays at slow rates where the viscoelastic loop closes. For d linear
on a step (fixed sign s of the motion) the law integrates exactly:

    F1 = s F_c + (F0 - s F_c) exp(-|d1 - d0| / slip),

which keeps |F| <= F_c and dissipates F_c-bounded energy on every reversal.
"""

import math
from dataclasses import dataclass

import numpy as np

from ...units import MM
from ..member import NO_PLACE, Bound, Candidate, Member, Parameter
from ..record_rules import fresh_starts

NAME = "friction"


def dahl(z0: float, direction: float, decay: float, z_max: float) -> float:
    """The Dahl law over one linear step, the one writing of it: z1 = c + (z0 - c) decay with
    c = direction z_max the level it saturates at; direction = sgn(d1 - d0) (1.0, -1.0; 0.0,
    a hold, keeps z0), decay = exp(-|d1 - d0| / slip). z in N with z_max = F_c, or normalised
    (z_max = 1.0)."""
    if direction == 0.0:
        return z0
    c = direction * z_max
    return c + (z0 - c) * decay


@dataclass(frozen=True)
class DahlFriction:
    force_N: float
    slip_m: float

    name = NAME

    def advance(self, f0: float, d0: float, d1: float) -> float:
        """Friction force (N) after a linear step from d0 to d1 with force f0 before it."""
        delta = d1 - d0
        direction = 1.0 if delta > 0.0 else -1.0 if delta < 0.0 else 0.0
        return dahl(f0, direction, math.exp(-abs(delta) / self.slip_m), self.force_N)

    def to_flat(self, units: str) -> dict:
        return MEMBER.to_flat(self, units)

    def act(self, ff, d0, d1, f, elapsed):
        ff = self.advance(ff, d0, d1)
        return f + ff, ff

    def act_array(self, ff, d0, d1, f, elapsed):
        advance = self.advance
        out = []
        for a, b in zip(d0.tolist(), d1.tolist()):
            ff = advance(ff, a, b)
            out.append(ff)
        return f + np.array(out), ff


def friction_column(d, slip_m: float, from_rest=(0,)):
    """Dahl element normalised to +-1 (`dahl` with z_max = 1), decays vectorised;
    z = 0 and d = 0 before the first sample and every from_rest sample."""
    d = np.asarray(d, dtype=float)
    fresh = fresh_starts(from_rest, d.size)
    prev = np.concatenate(([0.0], d[:-1]))
    prev[fresh] = 0.0
    steps = d - prev
    sgn = np.sign(steps).tolist()
    dec = np.exp(-np.abs(steps) / slip_m).tolist()
    out = np.empty(len(d))
    starts = set(fresh)
    z = 0.0
    for i, (s, e) in enumerate(zip(sgn, dec)):
        if i in starts:
            z = 0.0
        z = dahl(z, s, e, 1.0)
        out[i] = z
    return out


class FrictionCandidate(Candidate):
    shapes = (("friction_slip_m", True),)

    def starts(self, s, sc):
        return [{"friction_slip_m": y * MM * sc.d_factor} for y in (0.03, 0.1, 0.3)]

    def bounds(self, s, sc):
        return {"friction_slip_m": (0.003 * MM * sc.d_factor, 2.0 * MM * sc.d_factor)}

    def columns(self, rec, shapes):
        y = shapes["friction_slip_m"]
        return [("friction.force_N", rec.cached(("fr", y), lambda: friction_column(
            rec.d, y, rec.from_rest)))]

    def kernel_from_fit(self, amplitudes, shapes):
        return DahlFriction(amplitudes["friction.force_N"], shapes["friction_slip_m"])

    def report(self, fit, before):
        return {"force_N": fit.amplitudes["friction.force_N"],
                "slip_m": fit.shapes["friction_slip_m"]}

    def admissible(self, params):
        return params["force_N"] > 0.0   # a slider dissipates


def describe(ctx):
    p, rec, base_label = ctx.p, ctx.rec, ctx.base_label
    ctx.add("fitted friction force", p["force_N"], "N", "fitted model", "fitted friction {}")
    rows = ctx.ev.loop_widths(rec, (ctx.baseline_pred, ctx.step.fit.prediction))
    if len(rows) >= 2:
        (t0, v0, w0, (b0, _e0)), (t1, v1, w1, _pair1) = rows[0], rows[-1]
        ctx.add(f"measured loop width at {v0 * 1e3:.3g} mm/s ({t0})", w0, "N", "measured",
                f"loop width at {v0 * 1e3:.3g} mm/s {{}}")
        ctx.add(f"measured loop width at {v1 * 1e3:.3g} mm/s ({t1})", w1, "N", "measured",
                f"at {v1 * 1e3:.3g} mm/s {{}}")
        ctx.add(f"{base_label} loop width at {v0 * 1e3:.3g} mm/s ({t0})", b0, "N",
                base_label, f"the {base_label} gives {{}} at the slow rate")


DECIDE = ("load-unload triangles at rates 10x apart would show whether the loop width is kept "
          "at slow rates (friction)")


def check(ctx):
    """The loop width at half amplitude of the slowest load-unload test: measured minus the
    model it extends, against the extended model's minus the same (the width friction adds
    where a viscous loop has closed). One measured width is two samples: se sqrt(2) sigma."""
    rows = ctx.ev.loop_widths(ctx.rec, (ctx.current, ctx.step.fit.prediction))
    if not rows:
        ctx.parts.append("no load-unload loops in this record")
        return ctx.result(NO_PLACE, DECIDE)
    tid, v, w_meas, (w_cur, w_ext) = rows[0]
    se = math.sqrt(2.0) * ctx.sigma
    at = f"{v * 1e3:.3g} mm/s ({tid})"
    ctx.add(f"measured loop width minus the {ctx.label}'s at {at}", w_meas - w_cur, "N",
            "measured", f"the slowest loop, at {at}, is {{}} wider than the {ctx.label} "
            "gives")
    ctx.add(f"standard error of a measured loop width at {at}", se, "N", "noise",
            "(+- {})", same_clause=True)
    ctx.add(f"extended minus {ctx.label} loop width at {at}", w_ext - w_cur, "N",
            "fitted model", "where the fit claims {}", same_clause=True)
    return ctx.result(ctx.ev.judge(w_meas - w_cur, w_ext - w_cur, se))


def figure(ctx):
    figures = ctx.figures
    rows = ctx.ev.loop_widths(ctx.rec, (ctx.base, ctx.ext))
    if not rows:
        return None
    rate = [r[1] / MM for r in rows]
    fig, ax = figures.new_figure("Load-unload loop width at half the amplitude vs "
                                 "displacement rate", "displacement rate (mm/s)",
                                 "loading − unloading force at half amplitude (N)")
    ax.plot(rate, [r[2] for r in rows], "ko-", label="measured")
    ax.plot(rate, [r[3][0] for r in rows], "s--", label="paper model")
    ax.plot(rate, [r[3][1] for r in rows], "^--", label="extended model")
    ax.set_xscale("log")
    ax.set_ylim(bottom=0)
    ax.legend()
    figures.save(fig, ctx.out / ctx.fname)
    return ctx.fname, "loop width vs rate: a friction loop does not close at slow rates"


MEMBER = Member(
    name=NAME, kind="material", kernel=DahlFriction, stage="parallel",
    memory_name="friction_force",
    where="load-unload loops whose width does not shrink at slow rates",
    adds="a rate-independent friction element (Dahl) in parallel",
    parameters=(Parameter("force", "force_N", "force", Bound(lo=0.0, lo_open=True)),
                Parameter("slip", "slip_m", "displacement", Bound(lo=0.0, lo_open=True))),
    candidate=FrictionCandidate(), describe=describe, figure=figure, check=check)
