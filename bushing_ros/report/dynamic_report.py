"""The frequency-domain report: data-sheet CSV, |K*| and delta vs frequency, hysteresis loops.

Rows are the per-test dicts of `bushing dynamic` (report units: N/mm, degrees, mm, Hz).
Figures are written with matplotlib's Agg backend (no display needed).
"""

import csv
from pathlib import Path

import numpy as np

from ..dynamic import linearised, measured
from ..files import atomic_output, output_dir, save_figure, write_text

DATASHEET_CSV = "datasheet.csv"
TESTS_CSV = "sine_tests.csv"
TEST_FIELDS = ("id", "frequency_hz", "amplitude_mm", "offset_mm", "K_abs_N_per_mm",
               "K_abs_u_N_per_mm", "delta_deg", "delta_u_deg", "cycles_used", "cycles_skipped",
               "model_K_abs_N_per_mm", "model_delta_deg")


def _key(x, digits=4):
    """A grid coordinate: `digits` significant digits, and 0 for anything below 0.1 um/mHz
    (a measured offset of 1e-17 mm is a zero preload)."""
    return float(f"{x:.{digits}g}") + 0.0 if abs(x) >= 1e-4 else 0.0


def write_tests_csv(rows, path) -> Path:
    """One line per sine test (long form)."""
    path = Path(path)
    with atomic_output(path, "CSV file", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=TEST_FIELDS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: r.get(k, "") if r.get(k) is not None else "" for k in TEST_FIELDS})
    return path


def write_datasheet_csv(rows, path) -> Path:
    """Data-sheet layout: a row per (preload, frequency), a column pair per amplitude.

    Columns: offset_mm, frequency_hz, then `K_abs_N_per_mm@A=<a>mm`, `delta_deg@A=<a>mm` for
    every amplitude measured (empty where that cell of the grid was not measured). Repeated
    tests of the same cell are averaged.
    """
    amps = sorted({_key(r["amplitude_mm"], 3) for r in rows})
    cells = {}
    for r in rows:
        key = (_key(r["offset_mm"], 3), _key(r["frequency_hz"]), _key(r["amplitude_mm"], 3))
        cells.setdefault(key, []).append(r)
    grid = sorted({k[:2] for k in cells})
    header = ["offset_mm", "frequency_hz"]
    for a in amps:
        header += [f"K_abs_N_per_mm@A={a:g}mm", f"delta_deg@A={a:g}mm"]
    path = Path(path)
    with atomic_output(path, "CSV file", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        for off, fr in grid:
            line = [f"{off:g}", f"{fr:g}"]
            for a in amps:
                got = cells.get((off, fr, a))
                if got:
                    line += [f"{np.mean([g['K_abs_N_per_mm'] for g in got]):.6g}",
                             f"{np.mean([g['delta_deg'] for g in got]):.6g}"]
                else:
                    line += ["", ""]
            w.writerow(line)
    return path


def _groups(rows):
    out = {}
    for r in rows:
        out.setdefault((_key(r["offset_mm"], 3), _key(r["amplitude_mm"], 3)), []).append(r)
    return dict(sorted(out.items()))


def plot_frequency_response(rows, path, model=None) -> Path:
    """|K*| and delta vs frequency (log axis), a colour per (preload, amplitude): measured
    points with +-2u error bars, the model's first-harmonic curves under them."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_k, ax_d) = plt.subplots(2, 1, figsize=(7.5, 7.0), sharex=True)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    freqs = [r["frequency_hz"] for r in rows]
    f_grid = np.geomspace(min(freqs) / 2.0, max(freqs) * 2.0, 60)
    for i, ((off, amp), group) in enumerate(_groups(rows).items()):
        c = colours[i % len(colours)]
        label = f"preload d0 = {off:g} mm, amplitude A = {amp:g} mm"
        if model is not None:
            fm, k = model_curve(model, f_grid, amp * 1e-3, off * 1e-3)
            ax_k.plot(fm, np.abs(k) * 1e-3, color=c, lw=1.2)
            ax_d.plot(fm, np.degrees(np.angle(k)), color=c, lw=1.2)
        group = sorted(group, key=lambda r: r["frequency_hz"])
        fr = [r["frequency_hz"] for r in group]
        ax_k.errorbar(fr, [r["K_abs_N_per_mm"] for r in group],
                      yerr=[2 * r["K_abs_u_N_per_mm"] for r in group], fmt="o", ms=4,
                      color=c, capsize=3, label=label)
        ax_d.errorbar(fr, [r["delta_deg"] for r in group],
                      yerr=[2 * r["delta_u_deg"] for r in group], fmt="o", ms=4, color=c,
                      capsize=3)
    ax_k.set_xscale("log")
    ks = [r["K_abs_N_per_mm"] for r in rows]
    if min(ks) > 0 and max(ks) / min(ks) > 10.0:  # preloaded and free tests on one axis
        ax_k.set_yscale("log")
    ax_k.set_ylabel("dynamic stiffness |K*| (N/mm)")
    ax_d.set_ylabel("loss angle δ (deg)")
    ax_d.set_xlabel("frequency (Hz)")
    ax_k.set_title("Dynamic stiffness and loss angle of the sine tests vs frequency:\nmeasured "
                   "(points, ±2 standard uncertainties)"
                   + (", model first harmonic (lines)" if model is not None else ""),
                   fontsize=10)
    for ax in (ax_k, ax_d):
        ax.grid(True, which="both", alpha=0.3)
    if model is not None:
        ax_k.plot([], [], "-", color="grey", label="model (lines)")
    ax_k.legend(fontsize=8)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)
    return Path(path)


def model_curve(model, frequencies_hz, amplitude_m, offset_m):
    """(frequencies, K* in N/m) of the model's first harmonic: the closed form on the whole
    grid, or simulation on at most 12 of its points when members without one are on."""
    f = np.asarray(frequencies_hz, dtype=float)
    if measured.prediction_method(model) == "harmonic":
        return f, linearised.harmonic_stiffness(model, f, amplitude_m, offset_m)
    f = np.geomspace(f.min(), f.max(), min(12, f.size))
    return f, np.array([measured.predict(model, x, amplitude_m, offset_m) for x in f])


def plot_amplitude_dependence(rows, path, model) -> Path:
    """|K*| and delta vs amplitude at up to 3 of the measured frequencies, a panel column per
    preload: the model's amplitude dependence (cubic hardening; friction's fall of stiffness
    where that member is on), measured points over it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    offsets = sorted({_key(r["offset_mm"], 3) for r in rows})
    freqs = sorted({_key(r["frequency_hz"]) for r in rows})
    if len(freqs) > 3:
        freqs = [freqs[0], freqs[len(freqs) // 2], freqs[-1]]
    amps = [r["amplitude_mm"] for r in rows]
    a_grid = np.geomspace(min(amps) / 3.0, max(amps) * 2.0, 16) * 1e-3
    fig, axes = plt.subplots(2, len(offsets), figsize=(4.5 * len(offsets), 6.5), squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for j, off in enumerate(offsets):
        ax_k, ax_d = axes[0, j], axes[1, j]
        for i, fr in enumerate(freqs):
            c = colours[i % len(colours)]
            k = np.array([measured.predict(model, fr, a, off * 1e-3) for a in a_grid])
            ax_k.plot(a_grid * 1e3, np.abs(k) * 1e-3, color=c, lw=1.2, label=f"{fr:g} Hz")
            ax_d.plot(a_grid * 1e3, np.degrees(np.angle(k)), color=c, lw=1.2)
            pts = [r for r in rows if _key(r["offset_mm"], 3) == off
                   and _key(r["frequency_hz"]) == fr]
            if pts:
                ax_k.errorbar([r["amplitude_mm"] for r in pts],
                              [r["K_abs_N_per_mm"] for r in pts],
                              yerr=[2 * r["K_abs_u_N_per_mm"] for r in pts], fmt="o", ms=4,
                              color=c, capsize=3)
                ax_d.errorbar([r["amplitude_mm"] for r in pts], [r["delta_deg"] for r in pts],
                              yerr=[2 * r["delta_u_deg"] for r in pts], fmt="o", ms=4,
                              color=c, capsize=3)
        ax_k.set_title(f"preload d0 = {off:g} mm", fontsize=10)
        ax_d.set_xlabel("sine amplitude A (mm)")
        for ax in (ax_k, ax_d):
            ax.set_xscale("log")
            # plain numbers on the decades, none on the minor ticks (they overlap otherwise)
            ax.xaxis.set_major_locator(LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
            ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
            ax.xaxis.set_minor_formatter(NullFormatter())
            ax.grid(True, which="both", alpha=0.3)
        ax_k.legend(fontsize=8)
    axes[0, 0].set_ylabel("dynamic stiffness |K*| (N/mm)")
    axes[1, 0].set_ylabel("loss angle δ (deg)")
    axes[0, 0].plot([], [], "o", color="grey", label="measured (±2u)")
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("Amplitude dependence of the dynamic stiffness and loss angle:\nmodel (lines, "
                 "one colour per frequency), measured sine tests (points)", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)
    return Path(path)


def plot_hysteresis_loops(loops, path) -> Path:
    """Force vs displacement over the steady cycles of a few tests, measured over model.

    loops: [(title, d_m, f_N, f_model_N or None)].
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(loops)
    cols = min(n, 2)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(5.0 * cols, 4.0 * rows), squeeze=False)
    for ax, (title, d, f, f_model) in zip(axes.flat, loops):
        ax.plot(np.asarray(d) * 1e3, f, ".", ms=2, color="tab:blue", label="measured")
        if f_model is not None:
            ax.plot(np.asarray(d) * 1e3, f_model, "-", lw=1.0, color="tab:red", label="model")
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("displacement (mm)")
        ax.set_ylabel("axial force (N)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    fig.tight_layout()
    save_figure(fig, path, dpi=110)
    plt.close(fig)
    return Path(path)


def write_markdown(rows, path, figures, by_simulation=(), params=None) -> Path:
    lines = ["# Dynamic stiffness and loss angle", ""]
    if params:
        lines += [f"Model: `{params}`" + (f" (by simulation for: {', '.join(by_simulation)})"
                                          if by_simulation else ""), ""]
    lines += ["| test | f (Hz) | A (mm) | d0 (mm) | \\|K*\\| (N/mm) | δ (deg) | model \\|K*\\| "
              "| model δ |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        mk, md = r.get("model_K_abs_N_per_mm"), r.get("model_delta_deg")
        lines.append(
            f"| {r['id']} | {r['frequency_hz']:g} | {r['amplitude_mm']:.4g} | "
            f"{r['offset_mm']:.4g} | {r['K_abs_N_per_mm']:.5g} ± {r['K_abs_u_N_per_mm']:.2g} | "
            f"{r['delta_deg']:.4g} ± {r['delta_u_deg']:.2g} | "
            f"{'' if mk is None else f'{mk:.5g}'} | {'' if md is None else f'{md:.4g}'} |")
    lines += ["", "Uncertainties are standard uncertainties of the mean over steady cycles "
              "(cycle-to-cycle scatter); error bars in the figures are ±2u.", ""]
    lines += [f"![{Path(p).stem}]({Path(p).name})" for p in figures]
    return write_text(path, "\n".join(lines) + "\n", "report")


def write_dynamic_report(out_dir, rows, loops, model=None, params=None) -> dict:
    """Figures, CSVs and dynamic.md into out_dir; returns their paths."""
    out = output_dir(out_dir)
    figures = [str(plot_frequency_response(rows, out / "dynamic_stiffness.png", model))]
    if model is not None:
        figures.append(str(plot_amplitude_dependence(rows, out / "amplitude_dependence.png",
                                                     model)))
    if loops:
        figures.append(str(plot_hysteresis_loops(loops, out / "hysteresis_loops.png")))
    sheet = write_datasheet_csv(rows, out / DATASHEET_CSV)
    tests = write_tests_csv(rows, out / TESTS_CSV)
    by_sim = linearised.by_simulation(model) if model is not None else ()
    md = write_markdown(rows, out / "dynamic.md", figures, by_sim, params)
    return {"figures": figures, "csv": str(sheet), "tests_csv": str(tests), "md": str(md)}
