"""specimen's figure in the diagnosis report: each specimen's factor, fitted and from like
tests."""

from ...diagnosis.members import specimen as adapter
from .. import figures


def figure(out, fname, step, rec, base, ext, held_out=()):
    """(fname, caption) of the figure written to out / fname, or None (`FIGURES`)."""
    p = step.parameters
    labs = [k[len("factor["):-1] for k in p if k.startswith("factor[")]
    sig = adapter.signature(rec) or []
    fig, ax = figures.new_figure("Stiffness of each specimen relative to the first",
                                 "specimen", "stiffness factor")
    ax.plot(range(len(labs)), [p[f"factor[{lab}]"] for lab in labs], "C1^",
            label="fitted factor")
    for _kind, _a, lab, _ref, ratio, se in sig:
        if lab in labs:
            ax.errorbar([labs.index(lab)], [ratio], yerr=[2 * se], fmt="ko", ms=3)
    ax.set_xticks(range(len(labs)), labs)
    ax.axhline(1.0, color="0.6", lw=0.8)
    ax.legend(fontsize=7)
    figures.save(fig, out / fname)
    return fname, "each specimen's stiffness factor (points: like tests' force ratios)"
