"""The data sheet as files: datasheet.csv (one row per cell), datasheet.json (the same cells
with the calibrated range and where the uncertainty came from), datasheet.png and report.md.

Units in the files: Hz, mm, N/mm, degrees; `*_u_*` columns are standard uncertainties (k = 1),
the figure draws ±2u bands.
"""

import csv
import json
import math
from pathlib import Path

import numpy as np

FIELDS = ("frequency_hz", "amplitude_mm", "preload_mm", "K_abs_N_per_mm", "K_abs_u_N_per_mm",
          "K_storage_N_per_mm", "K_storage_u_N_per_mm", "K_loss_N_per_mm",
          "K_loss_u_N_per_mm", "loss_angle_deg", "loss_angle_u_deg", "in_calibrated_range",
          "outside")


def _cell_text(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.6g}"
    return v


def write_csv(rows, path) -> Path:
    """The data sheet's rows (dicts with the FIELDS keys, report units) as CSV at `path` (NaN as an
    empty cell); returns the path."""
    path = Path(path)
    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.DictWriter(fh, fieldnames=FIELDS)
        w.writeheader()
        for r in rows:
            w.writerow({k: _cell_text(r[k]) for k in FIELDS})
    return path


def write_json(rows, info, path) -> Path:
    """The rows and `info` (params, method, uncertainty, calibrated range) as JSON at `path`, with
    the units of each quantity (Hz, mm, N/mm, deg) and NaN as null; returns the path."""
    def clean(v):
        return None if isinstance(v, float) and math.isnan(v) else v
    doc = dict(info, units={"frequency": "Hz", "amplitude": "mm", "preload": "mm",
                            "stiffness": "N/mm", "angle": "deg",
                            "uncertainty": "standard (k = 1)"},
               cells=[{k: clean(r[k]) for k in FIELDS} for r in rows])
    Path(path).write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    return Path(path)


PANELS = (("K_abs_N_per_mm", "dynamic stiffness |K*| (N/mm)", "dynamic stiffness"),
          ("loss_angle_deg", "loss angle δ (deg)", "loss angle"),
          ("K_storage_N_per_mm", "storage stiffness K′ (N/mm)", "storage stiffness"),
          ("K_loss_N_per_mm", "loss stiffness K″ (N/mm)", "loss stiffness"))


def plot(rows, path, title) -> Path:
    """Four panels against frequency, a colour per (preload, amplitude), ±2u bands; cells
    outside the calibrated range drawn as open markers."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D

    groups = {}
    for r in rows:
        groups.setdefault((r["preload_mm"], r["amplitude_mm"]), []).append(r)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    fig, axes = plt.subplots(2, 2, figsize=(11, 8), sharex=True)
    handles = []
    for i, ((d0, a), group) in enumerate(sorted(groups.items())):
        c = colours[i % len(colours)]
        group = sorted(group, key=lambda r: r["frequency_hz"])
        f = np.array([r["frequency_hz"] for r in group])
        inside = np.array([r["in_calibrated_range"] for r in group])
        for ax, (key, _, _) in zip(axes.flat, PANELS):
            y = np.array([r[key] for r in group])
            u = np.array([r[key.replace("_N_per_mm", "_u_N_per_mm").replace("_deg", "_u_deg")]
                          for r in group], dtype=float)
            ax.plot(f, y, "-", color=c, lw=1.2)
            if np.any(np.isfinite(u)):
                ax.fill_between(f, y - 2 * u, y + 2 * u, color=c, alpha=0.2, lw=0)
            ax.plot(f[inside], y[inside], "o", color=c, ms=5)
            ax.plot(f[~inside], y[~inside], "o", mfc="white", mec=c, ms=5)
        handles.append(Line2D([], [], color=c, marker="o",
                              label=f"preload d0 = {d0:g} mm, amplitude A = {a:g} mm"))
    handles += [Line2D([], [], ls="", marker="o", color="grey", label="inside the calibrated "
                       "range"),
                Line2D([], [], ls="", marker="o", mfc="white", mec="grey",
                       label="outside the calibrated range")]
    if any(np.isfinite(r["K_abs_u_N_per_mm"]) for r in rows):
        from matplotlib.patches import Patch

        handles.append(Patch(color="grey", alpha=0.3, label="±2 standard uncertainties "
                             "(calibration)"))
    for ax, (key, ylabel, name) in zip(axes.flat, PANELS):
        ax.set_xscale("log")
        ax.set_ylabel(ylabel)
        ax.set_title(f"{name} vs frequency", fontsize=10)
        ax.grid(True, which="both", alpha=0.3)
        ks = [r[key] for r in rows]
        if key.startswith("K_abs") and min(ks) > 0 and max(ks) / min(ks) > 10.0:
            ax.set_yscale("log")
    for ax in axes[1]:
        ax.set_xlabel("frequency (Hz)")
    fig.suptitle(title, fontsize=11)
    fig.legend(handles=handles, loc="lower center", ncol=2, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.02 + 0.022 * ((len(handles) + 1) // 2), 1, 0.97))
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return Path(path)


def _num(v, fmt):
    return "" if isinstance(v, float) and math.isnan(v) else format(v, fmt)


def write_markdown(rows, info, figure, path) -> Path:
    """report.md of the data sheet at `path`: the model, the method, the uncertainty, the
    calibrated range and the cells outside it, the figure `figure`, a table row per cell (±
    one standard uncertainty); returns the path."""
    lines = ["# Data sheet: dynamic stiffness of the bushing", "",
             f"Model: `{info['params']}`. {info['method']}", "",
             f"Uncertainty: {info['uncertainty']}.", "",
             f"Calibrated range ({info['calibrated_range']['from']}): displacement "
             f"{_range(info['calibrated_range']['displacement_mm'], 'mm')}, frequency "
             f"{_range(info['calibrated_range']['frequency_hz'], 'Hz')}.", ""]
    if info["warnings"]:
        lines += ["**Outside the calibrated range** (marked ✗ below; extrapolations of the "
                  "model, not backed by the calibration's tests):", ""]
        lines += [f"- {w}" for w in info["warnings"]] + [""]
    lines += [f"![the data sheet: dynamic, storage and loss stiffness and loss angle vs "
              f"frequency]({Path(figure).name})", "",
              "| preload (mm) | amplitude (mm) | frequency (Hz) | \\|K*\\| (N/mm) | K′ storage "
              "(N/mm) | K″ loss (N/mm) | loss angle (deg) | in range |",
              "|---|---|---|---|---|---|---|---|"]
    def pm(r, key, ukey, fmt):
        u = r[ukey]
        return _num(r[key], fmt) + ("" if u is None or (isinstance(u, float) and math.isnan(u))
                                    else f" ± {u:.2g}")

    for r in rows:
        lines.append(f"| {r['preload_mm']:g} | {r['amplitude_mm']:g} | {r['frequency_hz']:g} | "
                     f"{pm(r, 'K_abs_N_per_mm', 'K_abs_u_N_per_mm', '.5g')} | "
                     f"{pm(r, 'K_storage_N_per_mm', 'K_storage_u_N_per_mm', '.5g')} | "
                     f"{pm(r, 'K_loss_N_per_mm', 'K_loss_u_N_per_mm', '.4g')} | "
                     f"{pm(r, 'loss_angle_deg', 'loss_angle_u_deg', '.4g')} | "
                     f"{'✓' if r['in_calibrated_range'] else '✗'} |")
    hist = info.get("histories") or []
    if hist:
        lines += ["", "## Standard histories (ramp and hold, Table 1)", "",
                  "| step (mm) | rise (s) | hold (s) | peak force (N) | force after the hold (N) "
                  "| in calibrated range |", "|---|---|---|---|---|---|"]
        lines += [f"| {h['displacement_mm']:.4g} | {h['rise_time_s']:g} | {h['hold_s']:g} | "
                  f"{pm(h, 'peak_force_N', 'peak_force_u_N', '.5g')} | "
                  f"{pm(h, 'held_force_N', 'held_force_u_N', '.5g')} | "
                  f"{'✓' if h['in_calibrated_range'] else '✗'} |" for h in hist]
    lines += ["", "Values ± one standard uncertainty (k = 1). Files: `datasheet.csv`, "
              "`datasheet.json`."]
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")
    return Path(path)


def _range(pair, unit):
    lo, hi = pair
    if lo is None or hi is None:
        return "unknown (no calibration logs given)"
    return f"{lo:.4g} to {hi:.4g} {unit}"


def write_datasheet(out_dir, rows, info) -> dict:
    """Every data-sheet file in `out_dir` (CSV, JSON, PNG, report.md) from the rows and `info`;
    returns {"csv", "json", "figure", "md": path as str}."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    title = (f"Data sheet of {Path(info['params']).name}: dynamic stiffness vs frequency by "
             "preload and amplitude (model" + (", ±2u from the calibration)"
                                              if info["covariance"] else ")"))
    png = plot(rows, out / "datasheet.png", title)
    return {"csv": str(write_csv(rows, out / "datasheet.csv")),
            "json": str(write_json(rows, info, out / "datasheet.json")),
            "figure": str(png), "md": str(write_markdown(rows, info, png, out / "report.md"))}
