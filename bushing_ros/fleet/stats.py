"""Fleet statistics over the results rows: each figure's spread (median, robust sigma,
range), the verdicts counted, and the parts that stand out.

A part is judged on what it does, never on the parameters a fit chose: fitted time constants and
coefficients trade off against each other from one noise seed to the next (a fleet of identical
parts spreads along that valley), so `fitted.*` is shown in the spread and never flagged. Judged
(JUDGED): the model's behaviour (the data sheet's |K*|, K' and loss angle at the standard
frequencies, amplitudes and preloads, and its force on the standard ramp-and-hold histories,
each with its own uncertainty) and the errors on the
part's own tests (one-sided: a part that is described better than the fleet is not a defect).

The robust z of a value x in a fleet is (x - median) / (1.4826 MAD) (the MAD scaled to a
normal sigma, scipy's `median_abs_deviation(scale="normal")`); where more than half the fleet
shares one value (MAD = 0) the mean absolute deviation about the median, scaled by
sqrt(pi/2), takes its place. A part is flagged on a judged figure when all of:
  - |z| > OUTLIER_Z (3.5, Iglewicz and Hoaglin's rule for the modified z-score): outside the
    fleet's spread;
  - |x - median| > OUTLIER_Z u, with u the part's own standard uncertainty of that figure
    where the row carries one (the data sheet's propagated covariance): more than its own
    record can make by chance;
  - for the behaviour, |x - median| > tolerance |median| (TOLERANCE_PCT, 1 %, `bushing batch
    --tolerance-pct`): a difference a test engineer would act on (a small fleet's MAD can be a
    tenth of that);
  - for an error, x > ERROR_FACTOR (1.5) times the median: a part described half again worse
    than the fleet (errors near the noise differ by tens of percent between identical parts,
    so a relative tolerance of the behaviour's size would flag noise).
A data-sheet cell outside the range a part was calibrated in (its `in_calibrated_range` false:
a frequency above its fastest test, a displacement beyond its largest) is an extrapolation of
the fitted modes, not a measure of the part: shown, not judged for that part. Fleets of fewer
than MIN_FLEET values flag nothing."""

import math
import re

import numpy as np

OUTLIER_Z = 3.5
MIN_FLEET = 4
TOLERANCE_PCT = 1.0
ERROR_FACTOR = 1.5

BEHAVIOUR, ERROR = "behaviour", "error"
# per command: the figures judged for outliers, (kind, regular expression over whole column
# names of the results table)
JUDGED = {
    "calibrate-paper": ((ERROR, r"E_pct\.\w+"), (ERROR, r"table3_pct\..*")),
    "calibrate-direct": ((ERROR, r"table3_pct\..*"),),
    "validate": ((ERROR, r"overall_error_pct"), (ERROR, r"heldout_error_pct")),
    "diagnose": ((ERROR, r"baseline_error_pct"), (ERROR, r"extended_error_pct")),
    "datasheet": ((BEHAVIOUR, r"cell\..*\.K_(abs|storage)_N_per_mm"),
                  (BEHAVIOUR, r"cell\..*\.loss_angle_deg"),
                  (BEHAVIOUR, r"cell\.ramp_.*\.(peak|held)_force_N")),
}
# per command: figures shown in the spread, never flagged (parameters that trade off, a
# maximum over tests, uncertainties)
SHOWN = {
    "calibrate-paper": (r"fitted\..*", r"fit_error_pct_max"),
    "calibrate-direct": (r"fitted\..*", r"fit_error_pct_max"),
    "diagnose": (r"gain_pct", r"noise_N"),
    "datasheet": (),
}


def range_column(column: str) -> str:
    """The column saying whether a data-sheet cell's figure is inside the part's calibrated
    range (cell.<name>.K_abs_N_per_mm -> cell.<name>.in_calibrated_range)."""
    return column.rsplit(".", 1)[0] + ".in_calibrated_range"


def uncertainty_column(column: str) -> str:
    """The column holding `column`'s standard uncertainty in a data-sheet row
    (K_abs_N_per_mm -> K_abs_u_N_per_mm, loss_angle_deg -> loss_angle_u_deg, peak_force_N ->
    peak_force_u_N)."""
    for unit in ("_N_per_mm", "_deg", "_N"):
        if column.endswith(unit):
            return column[: -len(unit)] + "_u" + unit
    return column + "_u"


def robust_z(values) -> np.ndarray:
    """Robust z-scores of `values` (1-D, NaN where a value is missing: left NaN, not used)."""
    from scipy.stats import median_abs_deviation

    x = np.asarray(values, dtype=float)
    z = np.full(x.shape, np.nan)
    ok = np.isfinite(x)
    if not ok.any():
        return z
    med = float(np.median(x[ok]))
    scale = float(median_abs_deviation(x[ok], scale="normal"))
    if not scale > 0:
        scale = float(np.mean(np.abs(x[ok] - med))) * math.sqrt(math.pi / 2.0)
    if scale > 0:
        z[ok] = (x[ok] - med) / scale
    else:
        z[ok] = 0.0        # every value the same
    return z


def figure_columns(command: str, rows) -> list:
    """The numeric columns of a command's rows that JUDGED or SHOWN names, in the table's
    order."""
    pats = [re.compile(p) for _k, p in JUDGED.get(command, ())]
    pats += [re.compile(p) for p in SHOWN.get(command, ())]
    cols = []
    for row in rows:
        for k, v in row.items():
            if (k not in cols and isinstance(v, (int, float)) and not isinstance(v, bool)
                    and any(p.fullmatch(k) for p in pats)):
                cols.append(k)
    return cols


def judged_kind(command: str, column: str):
    """BEHAVIOUR, ERROR or None (shown only) for a figure of a command."""
    for kind, pat in JUDGED.get(command, ()):
        if re.fullmatch(pat, column):
            return kind
    return None


def spread(command: str, rows) -> list:
    """Per figure of the command's successful rows: {column, kind (BEHAVIOUR, ERROR or None:
    shown only), n, median, robust_sigma, min, max, values (by part), u (by part: its own
    standard uncertainty, NaN where the row has none), inside (by part: False for a data-sheet
    cell outside its calibrated range), z (by part)}; values that are missing are left
    out."""
    from scipy.stats import median_abs_deviation

    ok = [r for r in rows if r.get("command") == command and r.get("status") == "ok"]
    out = []
    for col in figure_columns(command, ok):
        vals = np.array([_num(r.get(col)) for r in ok])
        have = np.isfinite(vals)
        if not have.any():
            continue
        u_col = uncertainty_column(col)
        u = np.array([_num(r.get(u_col)) for r in ok])
        inside = [_inside(r.get(range_column(col))) for r in ok]
        out.append({"command": command, "column": col, "kind": judged_kind(command, col),
                    "n": int(have.sum()), "median": float(np.median(vals[have])),
                    "robust_sigma": float(median_abs_deviation(vals[have], scale="normal")),
                    "min": float(vals[have].min()), "max": float(vals[have].max()),
                    "parts": [r["part_id"] for r in ok], "values": vals.tolist(),
                    "u": u.tolist(), "inside": inside, "z": robust_z(vals).tolist()})
    return out


def flagged(s, i, threshold: float = OUTLIER_Z, min_fleet: int = MIN_FLEET,
            tolerance_pct: float = TOLERANCE_PCT) -> bool:
    """Whether part i of the spread `s` is an outlier (the module's rule)."""
    if s.get("kind") is None or s["n"] < min_fleet or not s.get("inside", [True] * (i + 1))[i]:
        return False
    v, z, med = s["values"][i], s["z"][i], s["median"]
    u = s["u"][i] if s.get("u") else math.nan
    if not (math.isfinite(v) and math.isfinite(z)) or abs(z) <= threshold:
        return False
    dev = v - med
    if math.isfinite(u) and abs(dev) <= threshold * u:
        return False
    if s["kind"] == ERROR:
        return v > ERROR_FACTOR * med
    return abs(dev) > tolerance_pct / 100.0 * abs(med)


def outliers(spreads, threshold: float = OUTLIER_Z, min_fleet: int = MIN_FLEET,
             tolerance_pct: float = TOLERANCE_PCT) -> list:
    """[{part_id, command, column, kind, value, u, median, z}] of every flagged part and
    figure (`flagged`), largest |z| first."""
    out = []
    for s in spreads:
        for i, part in enumerate(s["parts"]):
            if flagged(s, i, threshold, min_fleet, tolerance_pct):
                u = s["u"][i] if s.get("u") else math.nan
                out.append({"part_id": part, "command": s["command"], "column": s["column"],
                            "kind": s["kind"], "value": s["values"][i],
                            "u": u if math.isfinite(u) else None, "median": s["median"],
                            "z": s["z"][i]})
    return sorted(out, key=lambda o: -abs(o["z"]))


def verdicts(rows) -> dict:
    """{verdict: number of logs} over the successful diagnose rows (a log whose verdict
    names two effects counts for each)."""
    counts = {}
    for r in rows:
        if r.get("command") != "diagnose" or r.get("status") != "ok":
            continue
        names = [v for k, v in r.items() if re.fullmatch(r"verdict\.\d+", k)]
        for name in names:
            counts[name] = counts.get(name, 0) + 1
    return dict(sorted(counts.items(), key=lambda kv: (-kv[1], kv[0])))


def _inside(v) -> bool:
    """A row's in_calibrated_range cell: False only where it says so (CSV text or bool)."""
    return not (v is False or (isinstance(v, str) and v.strip().lower() == "false"))


def _num(v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return math.nan
    return float(v)
