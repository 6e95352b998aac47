"""mullins: softening on reloading below the largest past displacement (1-D, Ogden-Roxburgh-like).

    eta = 1 - softening * erf((d_max - |d|) / width),     F_material = eta * F_ve,

with d_max the largest |d| the specimen has seen since `reset()` (it survives across tests: a
specimen remembers). On first loading |d| = d_max, so eta = 1 exactly and the force is the
virgin model's; below d_max the material is softer, at most by the fraction `softening`; `width`
is the displacement below d_max over which the softening sets in. Ogden and Roxburgh use the
same erf with strain energy in place of |d|; |d| keeps the member independent of the other
terms. With d linear on a step, |d| peaks at an end, so d_max = max(d_max, |d1|) is exact.
"""

import math
from dataclasses import dataclass

import numpy as np

from ...units import MM
from ..member import Bound, Candidate, Member, Parameter
from ..record_rules import fresh_starts

NAME = "mullins"


@dataclass(frozen=True)
class MullinsSoftening:
    softening: float
    width_m: float

    name = NAME

    def eta_scalar(self, d: float, d_max: float) -> float:
        return 1.0 - self.softening * math.erf((d_max - abs(d)) / self.width_m)

    def eta(self, d, d_max):
        """Softening factor (floats or arrays of equal shape)."""
        from scipy.special import erf
        return 1.0 - self.softening * erf((d_max - abs(d)) / self.width_m)

    def to_flat(self, units: str) -> dict:
        return MEMBER.to_flat(self, units)

    def act(self, d_max, d0, d1, f, elapsed):
        a1 = abs(d1)
        if a1 > d_max:
            d_max = a1
        return f * (1.0 - self.softening * math.erf((d_max - a1) / self.width_m)), d_max

    def act_array(self, d_max0, d0, d1, f, elapsed):
        d_max = np.maximum.accumulate(np.concatenate(([d_max0], np.abs(d1))))[1:]
        eta = self.eta_scalar
        f = f * np.array([eta(a, b) for a, b in zip(d1.tolist(), d_max.tolist())])
        return f, float(d_max[-1])


def mullins_softness(d, width_m: float, from_rest=(0,)):
    """erf((d_max - |d|) / width), d_max = largest |d| so far since the last fresh start (the
    family's Mullins factor)."""
    from scipy.special import erf

    ad = np.abs(np.asarray(d, dtype=float))
    fresh = fresh_starts(from_rest, ad.size)
    d_max = np.empty_like(ad)
    for i0, i1 in zip(fresh, fresh[1:] + [ad.size]):
        d_max[i0:i1] = np.maximum.accumulate(ad[i0:i1])
    return erf((d_max - ad) / width_m)


class MullinsCandidate(Candidate):
    shapes = (("mullins_softening", False), ("mullins_width_m", True))

    def starts(self, s, sc):
        return [{"mullins_softening": e, "mullins_width_m": w * MM * sc.d_factor}
                for e in (0.05, 0.15) for w in (0.5, 2.0)]

    def bounds(self, s, sc):
        # the search reaches below 0 so that a stiffening fit is seen, and refused (admissible)
        k = sc.d_factor
        return {"mullins_softening": (-0.5, 0.95),
                "mullins_width_m": (0.02 * MM * k, 20 * MM * k)}

    def factor(self, rec, shapes):
        w = shapes["mullins_width_m"]
        return 1.0 - shapes["mullins_softening"] * rec.cached(
            ("m", w), lambda: mullins_softness(rec.d, w, rec.from_rest))

    def kernel_from_fit(self, amplitudes, shapes):
        return MullinsSoftening(shapes["mullins_softening"], shapes["mullins_width_m"])

    def report(self, fit, before):
        return {"softening": fit.shapes["mullins_softening"],
                "width_m": fit.shapes["mullins_width_m"]}

    def admissible(self, params):
        return params["softening"] > 0.0   # Mullins softens, it never stiffens


def describe(ctx):
    rec = ctx.rec
    ctx.add("fitted softening", 100.0 * ctx.p["softening"], "%", "fitted model",
            "fitted softening {}")
    pairs = ctx.ev.repeats(rec)
    if pairs:
        first, again = pairs[0]
        rf = np.mean(ctx.r[rec.windows[again]])
        ctx.add(f"residual on {again} (repeat of {first}), mean", rf, "N", ctx.who,
                f"{ctx.who} on the repeat {again}: mean {{}}")


DECIDE = ("a repeat of an earlier test after a larger one (same amplitude) would show whether "
          "the specimen softens (mullins)")


def check(ctx):
    """The tests repeated after a larger one read lower than the model it extends by the
    softening the fit claims there (`claimed_share` over the repeats)."""
    rec = ctx.rec
    pairs = ctx.ev.repeats(rec)
    place = np.zeros(len(rec.t), dtype=bool)
    for _first, again in pairs:
        place[rec.windows[again]] = True
    return ctx.ev.share_check(ctx, place, "tests repeated after a larger one", DECIDE)


def figure(ctx):
    figures, rec = ctx.figures, ctx.rec
    pairs = ctx.ev.repeats(rec)
    if not pairs:
        return None
    first, again = pairs[0]
    fig, ax = figures.new_figure(f"A test repeated after larger ones ({again}) against "
                                 f"its first run ({first})", "time since test start (s)",
                                 "axial force (N)")
    for tid, style in ((first, "-"), (again, "--")):
        w = rec.windows[tid]
        t = rec.t[w] - rec.t[w][0]
        ax.plot(t, rec.f[w], style, color="k", lw=1, label=f"measured {tid}")
        ax.plot(t, ctx.base[w], style, color="C0", lw=0.8, label=f"paper model {tid}")
        ax.plot(t, ctx.ext[w], style, color="C1", lw=0.8, label=f"extended model {tid}")
    ax.legend(fontsize=7)
    figures.save(fig, ctx.out / ctx.fname)
    return ctx.fname, "the repeated test reads lower than the first one; the paper model cannot"


MEMBER = Member(
    name=NAME, kind="material", kernel=MullinsSoftening, stage="scale", memory_name="d_max",
    where="tests repeated after larger ones, which read lower",
    adds="softening below the largest past displacement: 1 - s erf((d_max - |d|) / width)",
    parameters=(Parameter("softening", "softening", "", Bound(lo=0.0, hi=1.0, hi_open=True)),
                Parameter("width", "width_m", "displacement", Bound(lo=0.0, lo_open=True))),
    candidate=MullinsCandidate(), describe=describe, figure=figure, check=check)
