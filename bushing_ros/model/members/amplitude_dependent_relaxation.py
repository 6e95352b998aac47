"""amplitude_dependent_relaxation: a Schapery-type shift factor on the material clock.

    log10 a(d) = -c (d / d_ref)^2,      dpsi = dt / a(d(t)),

and every Prony mode relaxes in the reduced time psi: h(psi + dpsi) = e^{-dpsi/tau} h + I.
Why this form: one material clock for all modes (time-strain separability, as in Schapery's and
the WLF/TTS tradition), even in d so tension and compression relax alike, a(0) = 1 so small
displacements relax as the fitted linear model, and one parameter c sets how much faster
(c > 0) or slower (c < 0) the relaxation gets at |d| = d_ref (a factor 10^c). Elastic parts
(g_inf) are untouched, so the long-time force-displacement curve is unchanged.

Numerics: dpsi over a step by Simpson's rule on 1/a along the linear d; exact when a is constant
on the step (in particular c = 0, where dpsi == dt exactly and the model is the paper's). The
increment then takes d as linear in psi, which is second order in the step when a varies.
Linearised about d0 (dynamic stiffness), the clock scales every time constant by a(d0).
"""

import math
from dataclasses import dataclass

import numpy as np

from ..member import CONTRADICTED, NO_PLACE, Bound, Candidate, Member, Parameter

NAME = "amplitude_dependent_relaxation"
_LN10 = math.log(10.0)
D_REF_M = 8e-3          # d_ref the diagnosis fits with: the paper's largest d


@dataclass(frozen=True)
class ShiftFactor:
    c: float
    d_ref_m: float

    name = NAME

    def a(self, d):
        """Shift factor a(d) (dimensionless; floats or arrays)."""
        return 10.0 ** (-self.c * (d / self.d_ref_m) ** 2)

    def inverse(self, d: float) -> float:
        """1 / a(d) for a float."""
        q = d / self.d_ref_m
        return math.exp(_LN10 * self.c * (q * q))

    def reduced_step(self, dt: float, d0: float, d1: float) -> float:
        """dpsi = int dt / a(d(t)) over a step with linear d (Simpson)."""
        w = self.inverse(d0) + 4.0 * self.inverse(0.5 * (d0 + d1)) + self.inverse(d1)
        return dt * (w / 6.0)

    def to_flat(self, units: str) -> dict:
        return MEMBER.to_flat(self, units)


def inverse_shift(d, c: float):
    """1 / a(d) of the family's shift factor, log10 a(d) = -c (d / D_REF)^2."""
    return np.exp(np.log(10.0) * c * (np.asarray(d, dtype=float) / D_REF_M) ** 2)


class ShiftCandidate(Candidate):
    shapes = (("shift_c", False),)

    def starts(self, s, sc):
        return [{"shift_c": c / sc.d_factor ** 2} for c in (-0.4, 0.2, 0.5)]

    def bounds(self, s, sc):
        return {"shift_c": (-1.5 / sc.d_factor ** 2, 1.5 / sc.d_factor ** 2)}

    def inverse_clock(self, shapes):
        c = shapes["shift_c"]
        if c is None or c == 0.0:
            return None
        return lambda d: inverse_shift(d, c)

    def kernel_from_fit(self, amplitudes, shapes):
        return ShiftFactor(shapes["shift_c"], D_REF_M)

    def report(self, fit, before):
        return {"c": fit.shapes["shift_c"], "d_ref_m": D_REF_M}


def describe(ctx):
    ctx.add("fitted shift-factor constant c", ctx.p["c"], "", "fitted model", "fitted c {}")


DECIDE = ("ramp-holds at two or more amplitudes, one rise time, held 60 s or more, would show "
          "whether the relaxation's shape depends on the amplitude")


def check(ctx):
    """The relaxation's shape differing between amplitudes, measured: the holds of the
    ramp-holds at one rise time and two or more amplitudes, aligned from each hold's start,
    each divided by its force at the start (the model it extends) and its own level removed;
    the shape common to all amplitudes at each instant is removed too. What is left, measured
    minus the model it extends, is set against the same contrast of the change the fitted
    shift factor claims: the share of it the record shows (1: all), standard error from the
    noise. A shift factor that takes up another cause's force elsewhere, or a shape common to
    every amplitude, claims a contrast the holds do not show."""
    rec, cur = ctx.rec, ctx.current
    groups = {}
    for seg in rec.segments:
        tid, kind, meta = seg.test_id, seg.kind, seg.meta
        a, rise = meta.get("amplitude_m"), meta.get("rise_time_s")
        if kind != "ramp_hold" or not isinstance(a, (int, float)) or a == 0:
            continue
        w = rec.windows[tid]
        held = w.start + np.flatnonzero(np.abs(rec.d[w] - a) <= 1e-6 * abs(a))
        if len(held) >= 3:
            groups.setdefault(round(float(rise or 0.0), 6), []).append((abs(a), held))
    num = den = var = 0.0
    n = 0
    for rows in groups.values():
        if len({round(a, 9) for a, _h in rows}) < 2:
            continue
        m = min(len(h) for _a, h in rows)
        idx = np.array([h[:m] for _a, h in rows])
        f0 = np.abs(cur[idx[:, 0]])[:, None]
        f0[f0 == 0.0] = 1.0
        r, e = ctx.r[idx] / f0, ctx.e[idx] / f0
        r = r - r.mean(axis=1, keepdims=True)
        e = e - e.mean(axis=1, keepdims=True)
        r, e = r - r.mean(axis=0), e - e.mean(axis=0)
        num += float(np.sum(r * e))
        den += float(np.sum(e * e))
        var += float(np.sum((e / f0) ** 2)) * ctx.sigma ** 2
        n += idx.size
    where = "holds of ramp-holds at one rise time and two or more amplitudes"
    if not n:
        ctx.parts.append(f"no {where} in this record")
        return ctx.result(NO_PLACE, DECIDE)
    ctx.add(f"samples of the {where}", n, "samples", "measured", f"at the {where} ({{}})")
    if den <= 0.0:
        ctx.parts.append("the fit claims no difference in shape between the amplitudes")
        return ctx.result(CONTRADICTED)
    k, se = num / den, float(np.sqrt(var)) / den
    ctx.add("share of the claimed amplitude contrast in relaxation shape the holds show",
            100.0 * k, "%", "measured minus the model it extends, normalised per hold, "
            "common shape removed", "the holds show {} of the difference in relaxation shape "
            "between amplitudes that the fit claims", same_clause=True)
    ctx.add("standard error of that share", 100.0 * se, "%", "noise / size of the claim",
            "(standard error {})", same_clause=True)
    return ctx.result(ctx.ev.judge(k, 1.0, se))


def figure(ctx):
    figures = ctx.figures
    rise, meas = ctx.relaxation_curves(ctx.rec, ctx.rec.f)
    _, model = ctx.relaxation_curves(ctx.rec, ctx.ext)
    if len(meas) < 2:
        return None
    title = (f"Normalised force relaxation during the hold, rise time {rise:g} s (T*):\n"
             "measured and extended model")
    figures.relaxation_overlay(ctx.out / ctx.fname, title, meas, model, "extended model")
    return ctx.fname, "curves that do not collapse, and the shift factor that makes them fit"


MEMBER = Member(
    name=NAME, kind="material", kernel=ShiftFactor, stage="clock", linearised=True,
    where="relaxation curves at different d that do not collapse",
    adds="a shift factor log10 a(d) = -c (d / 8 mm)^2 on every relaxation time",
    parameters=(Parameter("c", "c", "", Bound(lo=-4.0, hi=4.0)),
                Parameter("d_ref", "d_ref_m", "displacement", Bound(lo=0.0, lo_open=True),
                          fitted=False)),
    candidate=ShiftCandidate(), describe=describe, figure=figure, check=check)
