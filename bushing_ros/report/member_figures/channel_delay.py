"""channel_delay's figure in the diagnosis report: the lead of the measured force over the
extended model without its delay, against frequency, at every periodic test of the record
(sines, and triangles at rate / (2 amplitude); fit and held-out drawn apart), beside the fitted
delay's ω·Δt (a straight line through zero in frequency: what a delay shows and a relaxation
mode, whose loss peaks at ωτ = 1, does not)."""

import numpy as np

from ...diagnosis import separation
from .. import figures


def figure(out, fname, step, rec, base, ext, held_out=()):
    """(fname, caption) of the figure written to out / fname, or None (`FIGURES`)."""
    undelayed = step.fit.prediction_with(rec, delay_s=0.0)
    rows = []
    for tid, fhz, idx in separation.periodic_tests(rec):
        t = rec.t[idx] - rec.t[idx[0]]
        om = 2.0 * np.pi * fhz
        h = separation.first_harmonic(t, rec.f[idx], om)
        u = separation.first_harmonic(t, undelayed[idx], om)
        if abs(h) == 0 or abs(u) == 0:
            continue
        resid = rec.f[idx] - undelayed[idx]
        a = np.column_stack([np.sin(om * t), np.cos(om * t), np.ones_like(t)])
        c, *_ = np.linalg.lstsq(a, resid, rcond=None)
        s = float(np.std(resid - a @ c, ddof=3)) if t.size > 3 else 0.0
        se = s / (abs(h) * np.sqrt(t.size / 2.0))
        rows.append((tid, fhz, float(np.angle(h / u)), se))
    if not rows:
        return None
    dt = float(step.parameters.get("delay_s", 0.0))
    f = np.array([r[1] for r in rows])
    lead = np.degrees([r[2] for r in rows])
    se = np.degrees([r[3] for r in rows])
    ho = np.array([r[0] in held_out for r in rows], bool)
    fig, ax = figures.new_figure("Lead of the measured force over the extended model without "
                                 "its delay, first harmonic of every periodic test",
                                 "frequency (Hz)", "phase lead (deg)")
    ax.errorbar(f[~ho], lead[~ho], yerr=se[~ho], fmt="ko", ms=4, label="measured, fit tests")
    if ho.any():
        ax.errorbar(f[ho], lead[ho], yerr=se[ho], fmt="o", mfc="none", mec="k", ecolor="k",
                    ms=7, label="measured, held-out tests")
    grid = np.linspace(0.0, float(f.max()) * 1.1, 50)
    ax.plot(grid, np.degrees(2 * np.pi * grid * dt), "r-", lw=1,
            label=f"fitted delay: ω·Δt, Δt = {1e3 * dt:.3g} ms")
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.legend(fontsize=7)
    figures.save(fig, out / fname)
    return fname, (f"the lead over the undelayed model at {len(rows)} periodic tests "
                   f"({f.min():g}-{f.max():g} Hz; open: held out) against the delay's ω·Δt")
