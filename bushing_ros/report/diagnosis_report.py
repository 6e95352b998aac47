"""Figures and report.md of `bushing diagnose`: residuals, loops, the gain per held-out test."""

from pathlib import Path

import numpy as np


def write_report(diag, out_dir) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rec, sel, s = diag.record, diag.selection, diag.summary
    base, ext = sel.baseline.prediction, sel.final.prediction
    fig, ax = plt.subplots(2, 1, figsize=(11, 6), sharex=True)
    ax[0].plot(rec.t, rec.f - base, lw=0.5, label="paper model")
    ax[0].plot(rec.t, rec.f - ext, lw=0.5, label="extended model")
    ax[0].set_ylabel("residual (N)")
    ax[0].legend()
    ax[1].plot(rec.t, rec.d * 1e3, lw=0.7)
    ax[1].set_ylabel("d (mm)")
    ax[1].set_xlabel("t (s)")
    fig.savefig(out / "residual_vs_time.png", dpi=90)
    plt.close(fig)
    tri = [(tid, sl) for tid, k, sl, _m in rec.segments if k == "triangle"]
    if tri:
        fig, ax = plt.subplots(1, len(tri), figsize=(4 * len(tri), 3.5), squeeze=False)
        for a, (tid, _sl) in zip(ax[0], tri):
            w = rec.windows[tid]
            a.plot(rec.d[w] * 1e3, rec.f[w], "k.", ms=1, label="measured")
            a.plot(rec.d[w] * 1e3, base[w], lw=0.8, label="paper")
            a.plot(rec.d[w] * 1e3, ext[w], lw=0.8, label="extended")
            a.set_title(tid, fontsize=8)
            a.set_xlabel("d (mm)")
        ax[0][0].set_ylabel("F (N)")
        ax[0][0].legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(out / "hysteresis_loops.png", dpi=90)
        plt.close(fig)
    lines = ["# bushing diagnose", "", f"- split: {s['split']}", f"- method: {s['method']}",
             f"- criterion: {s['criterion']}",
             f"- noise: {s['noise_N']:.3g} N (rests: {s['noise_from_rests_N']:.3g} N); "
             f"force at rest {s['force_at_rest_N']:+.3g} N", "", "## Named causes", ""]
    for e in s["effects"]:
        lines.append(f"- **{e['name']}**: {e['evidence']} Parameters: {e['parameters']}")
    lines += ["", "## Held-out error (Eq. 20)", "", "| test | paper % | extended % |",
              "|---|---|---|"]
    for row in s["per_test"]:
        lines.append(f"| {row['id']} | {row['paper_pct']:.3f} | {row['extended_pct']:.3f} |")
    lines.append(f"| overall | {s['baseline_error_pct']:.3f} | {s['extended_error_pct']:.3f} |")
    lines += ["", "![residuals](residual_vs_time.png)", "", "![loops](hysteresis_loops.png)", ""]
    path = out / "report.md"
    path.write_text("\n".join(lines), encoding="utf-8")
    return path


assert np
