"""slack's figure in the diagnosis report: force against displacement in the tests where the
floor holds the force."""

import numpy as np

from ...units import MM
from .. import figures

MAX_TESTS = 4     # the tests where the floor changes the force most


def figure(out, fname, step, rec, base, ext, held_out=()):
    """(fname, caption) of the figure written to out / fname, or None (`FIGURES`)."""
    scored = []
    for tid, w in rec.windows.items():
        change = np.abs(ext[w] - base[w])
        if change.size and float(change.max()) > 0.0:
            scored.append((float(np.sum(change ** 2)), tid, w))
    if not scored:
        return None
    fig, ax = figures.new_figure("Force vs displacement where the specimen goes slack",
                                 "displacement (mm)", "axial force (N)")
    for _s, tid, w in sorted(scored, reverse=True)[:MAX_TESTS]:
        line, = ax.plot(rec.d[w] / MM, rec.f[w], ".", ms=1, label=f"{tid} measured")
        ax.plot(rec.d[w] / MM, base[w], "--", lw=0.8, color=line.get_color())
        ax.plot(rec.d[w] / MM, ext[w], "-", lw=0.8, color=line.get_color())
    ax.axhline(-step.parameters["buckling_force_N"], color="k", lw=0.5)
    ax.legend(markerscale=8, fontsize=7)
    figures.save(fig, out / fname)
    return fname, ("force vs displacement (dots measured, dashed the paper model, solid the "
                   "extended): the force stays on its floor while the grips move back")
