"""friction's figure in the diagnosis report: loop width against rate."""

from ...diagnosis import evidence
from ...units import MM
from .. import figures


def figure(out, fname, step, rec, base, ext):
    """(fname, caption) of the figure written to out / fname, or None (`FIGURES`)."""
    rows = evidence.loop_widths(rec, (base, ext))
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
    figures.save(fig, out / fname)
    return fname, "loop width vs rate: a friction loop does not close at slow rates"
