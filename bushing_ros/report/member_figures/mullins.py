"""mullins's figure in the diagnosis report: a repeated test against its first run."""

from ...diagnosis import evidence
from .. import figures


def figure(out, fname, step, rec, base, ext, held_out=()):
    """(fname, caption) of the figure written to out / fname, or None (`FIGURES`)."""
    pairs = evidence.repeats(rec)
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
        ax.plot(t, base[w], style, color="C0", lw=0.8, label=f"paper model {tid}")
        ax.plot(t, ext[w], style, color="C1", lw=0.8, label=f"extended model {tid}")
    ax.legend(fontsize=7)
    figures.save(fig, out / fname)
    return fname, "the repeated test reads lower than the first one; the paper model cannot"
