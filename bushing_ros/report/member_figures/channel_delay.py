"""channel_delay's figure in the diagnosis report: the fastest sine's loop with and without the
delay."""

from ...diagnosis.members import channel_delay as adapter
from .. import figures


def figure(out, fname, step, rec, base, ext):
    """(fname, caption) of the figure written to out / fname, or None (`FIGURES`)."""
    undelayed = step.fit.prediction_with(rec, delay_s=0.0)
    sig = adapter.signature(rec, undelayed)
    if sig is None:
        return None
    tid = max(sig, key=lambda s: s[1])[0]
    w = rec.windows[tid]
    fig, ax = figures.new_figure(f"Force vs displacement in the sine test {tid}",
                                 "displacement (mm)", "axial force (N)")
    d = rec.d[w] * 1e3
    ax.plot(d, rec.f[w], "k.", ms=2, label="measured")
    ax.plot(d, undelayed[w], "-", lw=0.8, label="extended model without the delay")
    ax.plot(d, ext[w], "--", lw=0.8, label="extended model (channels dt apart)")
    ax.legend(fontsize=7)
    figures.save(fig, out / fname)
    return fname, "the measured loop is wider (or narrower) than the material's by ω·Δt"
