"""asymmetry: an even term, so that F(-d) != -F(d) (tension and compression differ).

In a parameter file: `model.basis: [d, d3, d2]` (and optionally `d_abs_d`); the diagnosis offers
a d^2 term.
"""

import numpy as np

from ..member import Member
from ._structure import ExtraElastic, hold_end_figure, negative_check


def describe(ctx):
    rec, r, who = ctx.rec, ctx.r, ctx.who
    wins = [rec.windows[s.test_id] for s in rec.segments]
    neg = [w for w in wins if len(rec.d[w]) and rec.d[w].min() < 0]
    pos = [w for w in wins if len(rec.d[w]) and rec.d[w].min() >= 0]
    ctx.add("fitted even term g_inf_d2", ctx.p["g_inf_d2_SI"], "N/m^2", "fitted model",
            "fitted d^2 term {}")
    if neg and pos:
        rn = np.concatenate([r[s] for s in neg])
        rp = np.concatenate([r[s] for s in pos])
        ctx.add("residual on negative-displacement tests, mean", np.mean(rn), "N", who,
                f"{who} on negative-displacement tests: mean {{}}")
        ctx.add("residual on positive-displacement tests, mean", np.mean(rp), "N", who,
                "on positive ones {} (opposite signs: an even term)")


MEMBER = Member(
    name="asymmetry", kind="structure",
    where="the negative-displacement tests",
    adds="an even d^2 term: force not odd in d (tension and compression differ)",
    candidate=ExtraElastic("d2"), describe=describe, check=negative_check, figure=hold_end_figure)
