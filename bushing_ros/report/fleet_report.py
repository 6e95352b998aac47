"""The fleet report of `bushing batch`: the spread of every figure over the fleet (one strip
plot per command, the robust band drawn, each part's own uncertainty as its error bar), the
verdicts counted, the parts that stand out on what they do (fleet/stats.py's rule), and the
error rows; report.md, the figures (PNG) and outliers.csv / spread.csv in one folder."""

import csv
import io
from pathlib import Path

import numpy as np

from ..files import output_dir, write_text
from ..fleet import stats
from ..fleet.table import RECOVERED
from . import figures

MAX_PANELS = 24          # figures of one command shown; the rest are in spread.csv
MAX_ERRORS_LISTED = 50


def _strips(out: Path, command, spreads, tolerance_pct):
    shown = spreads[:MAX_PANELS]
    n = len(shown)
    cols = min(4, n)
    rows = -(-n // cols)
    fig, axes = figures.plt.subplots(rows, cols, figsize=(3.2 * cols, 2.6 * rows),
                                     squeeze=False)
    for ax, s in zip(axes.flat, shown):
        v = np.asarray(s["values"], float)
        u = np.asarray(s["u"], float)
        jitter = np.linspace(-0.25, 0.25, len(v)) if len(v) > 1 else np.zeros(1)
        flag = np.array([stats.flagged(s, i, tolerance_pct=tolerance_pct)
                         for i in range(len(v))], bool)
        ax.errorbar(jitter[~flag], v[~flag], yerr=np.nan_to_num(u[~flag]), fmt="o", ms=4,
                    alpha=0.7)
        if flag.any():
            ax.errorbar(jitter[flag], v[flag], yerr=np.nan_to_num(u[flag]), fmt="o", ms=6,
                        color="tab:red")
        for x, y, part in zip(jitter[flag], v[flag], np.asarray(s["parts"])[flag]):
            ax.annotate(str(part), (x, y), fontsize=7, xytext=(4, 2),
                        textcoords="offset points")
        ax.axhline(s["median"], color="k", lw=0.8)
        if s["robust_sigma"] > 0:
            for sign in (-1, 1):
                ax.axhline(s["median"] + sign * stats.OUTLIER_Z * s["robust_sigma"],
                           color="k", lw=0.6, ls="--")
        ax.set_title(s["column"] + ("" if s["kind"] else " (shown, not judged)"), fontsize=8)
        ax.set_xticks([])
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[n:]:
        ax.set_visible(False)
    fig.suptitle(f"{command}: one point per log; line: fleet median; dashed: ±{stats.OUTLIER_Z:g} "
                 "robust sigma; bars: the part's own uncertainty; red: outlier", fontsize=9)
    name = f"{command}.png"
    figures.save(fig, out / name)
    return name


def _verdicts_figure(out: Path, counts):
    fig, ax = figures.new_figure("diagnose verdicts over the fleet", "verdict", "logs",
                                 size=(7, 4))
    ax.bar(range(len(counts)), list(counts.values()))
    ax.set_xticks(range(len(counts)), list(counts), rotation=30, ha="right", fontsize=8)
    figures.save(fig, out / "verdicts.png")
    return "verdicts.png"


def _csv(rows, cols) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow([r.get(c) for c in cols])
    return buf.getvalue()


def _recovery_note(row) -> str:
    return next((n for n in str(row.get("notes", "")).split(" | ") if RECOVERED in n), "")


def write_fleet_report(directory, rows, tolerance_pct=stats.TOLERANCE_PCT) -> dict:
    """Report of a batch's result rows (fleet/table.py's rows) into `directory`: {"md",
    "figures", "outliers" (stats.outliers), "verdicts" (stats.verdicts)}."""
    out = output_dir(directory)
    commands = list(dict.fromkeys(r["command"] for r in rows))
    spreads = {c: stats.spread(c, rows) for c in commands}
    flat = [s for c in commands for s in spreads[c]]
    outl = stats.outliers(flat, tolerance_pct=tolerance_pct)
    counts = stats.verdicts(rows)
    figs = []
    for c in commands:
        if spreads[c]:
            figs.append((_strips(out, c, spreads[c], tolerance_pct),
                         f"{c}: the spread of its figures"))
    if counts:
        figs.append((_verdicts_figure(out, counts), "diagnose: the verdicts counted"))
    write_text(out / "spread.csv", _csv(flat, ["command", "column", "kind", "n", "median",
                                               "robust_sigma", "min", "max"]), "spread table")
    write_text(out / "outliers.csv", _csv(outl, ["part_id", "command", "column", "kind",
                                                 "value", "u", "median", "z"]),
               "outlier table")
    logs = sorted({r["log"] for r in rows})
    md = ["# Fleet report", "",
          f"{len(logs)} logs, {len(rows)} jobs. A part is judged on what it does (the data "
          "sheet's |K*|, K' and loss angle; the errors on its own tests), never on fitted "
          "parameters, which trade off against each other from one noise seed to the next "
          "(shown in the spread, not judged). An outlier is outside the fleet's spread "
          f"(|robust z| > {stats.OUTLIER_Z:g}: median and MAD-based sigma), farther from the "
          f"median than {stats.OUTLIER_Z:g} times its own uncertainty (where it has one), by "
          f"more than {tolerance_pct:g} % of the median, and, for an error, worse than the "
          f"fleet; figures with fewer than {stats.MIN_FLEET} values flag nothing.", "",
          "| command | ok | error rows | lost | recovered logs | rows with notes |",
          "|---|---|---|---|---|---|"]
    for c in commands:
        rs = [r for r in rows if r["command"] == c]
        md.append(f"| {c} | {sum(r['status'] == 'ok' for r in rs)} | "
                  f"{sum(r['status'] == 'error' for r in rs)} | "
                  f"{sum(r['status'] == 'lost' for r in rs)} | "
                  f"{sum(bool(r.get('recovered')) for r in rs)} | "
                  f"{sum(bool(r.get('notes_count')) for r in rs)} |")
    recovered = [r for r in rows if r.get("recovered")]
    if recovered:
        md += ["", "## Recovered logs (figures from an unfinished file: a cut recording)", "",
               "| part | command | log | note |", "|---|---|---|---|"]
        md += [f"| {r['part_id']} | {r['command']} | {r['log']} | "
               f"{_recovery_note(r).replace('|', '/')} |" for r in recovered]
    if counts:
        md += ["", "## Verdicts (diagnose)", "", "| verdict | logs |", "|---|---|"]
        md += [f"| {k} | {v} |" for k, v in counts.items()]
    md += ["", "## Outliers", ""]
    if outl:
        md += ["| part | command | figure | value | its uncertainty | fleet median | "
               "robust z |", "|---|---|---|---|---|---|---|"]
        md += [f"| {o['part_id']} | {o['command']} | {o['column']} | {o['value']:.6g} | "
               f"{'' if o['u'] is None else format(o['u'], '.2g')} | {o['median']:.6g} | "
               f"{o['z']:+.2f} |" for o in outl]
    else:
        md.append("none")
    md += ["", "## Spread", "", "| command | figure | judged | n | median | robust sigma | "
           "min | max |", "|---|---|---|---|---|---|---|---|"]
    md += [f"| {s['command']} | {s['column']} | {s['kind'] or 'shown'} | {s['n']} | "
           f"{s['median']:.6g} | {s['robust_sigma']:.3g} | {s['min']:.6g} | {s['max']:.6g} |"
           for s in flat]
    bad = [r for r in rows if r["status"] != "ok"]
    if bad:
        md += ["", "## Error rows", "", "| part | command | error |", "|---|---|---|"]
        md += [f"| {r['part_id']} | {r['command']} | {str(r['error']).replace('|', '/')} |"
               for r in bad[:MAX_ERRORS_LISTED]]
        if len(bad) > MAX_ERRORS_LISTED:
            md.append(f"\n... {len(bad) - MAX_ERRORS_LISTED} more in results.csv")
    for name, what in figs:
        md += ["", f"![{what}]({name})", "", what]
    md_path = write_text(out / "report.md", "\n".join(md) + "\n", "fleet report")
    return {"md": md_path, "figures": [str(out / n) for n, _ in figs], "outliers": outl,
            "verdicts": counts}
