"""tare's figure in the diagnosis report: each test's offset, read and fitted."""

from ...diagnosis.members import tare as adapter
from .. import figures


def figure(out, fname, step, rec, base, ext, held_out=()):
    """(fname, caption) of the figure written to out / fname, or None (`FIGURES`)."""
    spans = adapter.spans_of_fit(step.fit)
    sig = adapter.signature(rec, adapter.material(step, rec), spans=spans)
    if sig is None:
        return None
    order = {tid: i for i, (tid, _a, _b) in enumerate(spans)}
    fig, ax = figures.new_figure("Force offset of each test: read at its zero-displacement "
                                 "samples vs fitted", "test (time order)",
                                 "load-cell offset (N)")
    x = [order[s[0]] for s in sig]
    ax.errorbar(x, [s[1] for s in sig], yerr=[2 * s[2] for s in sig], fmt="ko", ms=3,
                label="read at zero displacement (± 2 s.e.)")
    p = step.parameters
    ax.plot(range(len(order)), [p.get(f"offset_N[{tid}]", 0.0) for tid in order], "C1^",
            label="fitted / read offset of the extended model")
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.legend(fontsize=7)
    figures.save(fig, out / fname)
    return fname, "each test's own zero reads its own offset: a tare, not one drift"
