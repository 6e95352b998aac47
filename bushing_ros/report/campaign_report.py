"""The campaign report (`bushing report`): a campaign against a model, as a test engineer files it.

Figures (PNG): the whole campaign, force against time per kind of test with the model over the
measurement, force-displacement loops of the cyclic tests, and the Eq. 20 error of every test;
`report.md` ties them together with the per-test table. Numbers come from the callers
(`calibration.validation`); this module only draws and writes.
"""

from pathlib import Path

import numpy as np

from ..files import output_dir, write_text
from .figures import new_figure, plt, save, thin

MAX_PANELS = 12
KIND_NAMES = {"ramp_hold": "Ramp-and-hold", "triangle": "Triangle (load-unload)",
              "sine": "Sine", "staircase": "Staircase", "hold": "Hold"}


def _panels(n, height):
    """A grid of n small panels, three a row; the spare cells hidden. Returns fig, flat axes."""
    cols = min(3, n)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, height * rows), dpi=100,
                             squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    return fig, list(axes.flat)


def _measured_and_model(ax, title, xlabel, lw, x, measured, model):
    """One small panel: measured force in black, the model dashed red over it."""
    ax.plot(x, measured, color="k", lw=lw, label="measured")
    ax.plot(x, model, color="tab:red", lw=lw, ls="--", label="model")
    ax.set_title(title, fontsize=9)
    ax.set_xlabel(xlabel, fontsize=8)
    ax.set_ylabel("axial force (N)", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(True, alpha=0.3)


def _overview(out, campaign, fm):
    t = (campaign.t_ns - campaign.t_ns[0]) * 1e-9
    fig, (ax_d, ax_f) = plt.subplots(2, 1, figsize=(11, 6), dpi=100, sharex=True)
    own = slice(None) if campaign.d_measured is None else campaign.d_measured
    td, dd = thin(t[own], campaign.d[own] * 1e3, max_points=20000)
    ax_d.plot(td, dd, lw=0.6, color="tab:blue")
    ax_d.set_ylabel("displacement (mm)")
    ax_d.set_title(f"Campaign {Path(campaign.source).name or 'log'}: displacement and axial "
                   "force vs time, measured and model")
    at = campaign.measured(slice(0, len(t)))   # two clocks: the force's own stamps
    tf, ff, mf = thin(t[at], campaign.f[at], fm[at], max_points=20000)
    ax_f.plot(tf, ff, lw=0.6, color="k", label="measured")
    ax_f.plot(tf, mf, lw=0.6, color="tab:red", alpha=0.8, label="model")
    ax_f.set_ylabel("axial force (N)")
    ax_f.set_xlabel("time since campaign start (s)")
    ax_f.legend(loc="upper right")
    for ax in (ax_d, ax_f):
        ax.grid(True, alpha=0.3)
    return save(fig, out / "campaign_overview.png")


def _kind_figure(out, campaign, fm, kind, tests):
    shown = tests[:MAX_PANELS]
    fig, axes = _panels(len(shown), height=2.8)
    for ax, test in zip(axes, shown):
        whole = campaign.slice_of(test)
        sl = campaign.measured(whole)   # two clocks: the force's own stamps
        t = (campaign.t_ns[sl] - campaign.t_ns[whole.start]) * 1e-9
        _measured_and_model(ax, test.id, "time in test (s)", 0.8,
                            *thin(t, campaign.f[sl], fm[sl]))
    axes[0].legend(fontsize=7)
    more = f" (first {MAX_PANELS} of {len(tests)})" if len(tests) > MAX_PANELS else ""
    fig.suptitle(f"{KIND_NAMES.get(kind, kind)} tests: axial force vs time, measured and "
                 f"model{more}")
    return save(fig, out / f"force_{kind}.png")


def _loops(out, campaign, fm, tests):
    shown = tests[:MAX_PANELS]
    if not shown:
        return None
    fig, axes = _panels(len(shown), height=3.2)
    for ax, test in zip(axes, shown):
        sl = campaign.measured(campaign.slice_of(test))   # two clocks: the force's stamps
        _measured_and_model(ax, test.id, "displacement (mm)", 0.7,
                            *thin(campaign.d[sl] * 1e3, campaign.f[sl], fm[sl]))
    axes[0].legend(fontsize=7)
    fig.suptitle("Force-displacement loops of the cyclic tests (triangles, sines), measured "
                 "and model")
    return save(fig, out / "hysteresis_loops.png")


def _error_bars(out, errors):
    fig, ax = new_figure("Relative error of the model force per test (Eq. 20)", "test",
                         "relative L2 error of the model force (%)",
                         size=(max(8, 0.3 * len(errors)), 4.5))
    ids = [e.id for e in errors]
    vals = [e.error_pct for e in errors]
    ax.bar(range(len(ids)), vals, color="tab:blue")
    ax.set_xticks(range(len(ids)), ids, rotation=90, fontsize=7)
    return save(fig, out / "errors_per_test.png")


def write_campaign_report(out_dir, campaign, forces, errors, overall_pct, params, logs) -> dict:
    """Figures and report.md for `campaign` against model forces `forces` (continuous record)."""
    out = output_dir(out_dir)
    figs = [_overview(out, campaign, forces)]
    kinds = {}
    for test in campaign.tests:
        kinds.setdefault(test.kind, []).append(test)
    for kind, tests in kinds.items():
        figs.append(_kind_figure(out, campaign, forces, kind, tests))
    loop = _loops(out, campaign, forces,
                  [t for t in campaign.tests if t.kind in ("triangle", "sine")])
    if loop is not None:
        figs.append(loop)
    if errors:
        figs.append(_error_bars(out, errors))
    lines = [
        "# Campaign test report",
        "",
        f"- logs: {', '.join(str(p) for p in logs)}",
        f"- model: `{params}`",
        f"- tests: {len(campaign.tests)}; samples: {len(campaign.t_ns)}",
        f"- overall Eq. 20 error: {overall_pct:.4g} %" if overall_pct is not None else
        "- overall Eq. 20 error: n/a",
        "",
        "Eq. 20: ||F_model - F_measured||_2 / ||F_measured||_2 over the test's window "
        "(ramp-holds: 0..60 s after the start, as the paper's Table 3; other tests: the whole "
        "test). The model is run over the whole record, rests included.",
        "",
        "| test | kind | error (%) |",
        "|---|---|---|",
    ]
    lines += [f"| {e.id} | {e.kind} | {e.error_pct:.4g} |" for e in errors]
    lines += ["", "## Figures", ""]
    lines += [f"![{Path(f).stem}]({Path(f).name})" for f in figs]
    md = out / "report.md"
    write_text(md, "\n".join(lines) + "\n", "report")
    return {"report": str(md), "figures": [str(f) for f in figs]}
