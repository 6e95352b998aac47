"""`bushing dynamic`: |K*| and loss angle of every sine test in logs, beside the model's."""

from pathlib import Path

import numpy as np

from .log_input import add_log_options, read_input_logs

HELP = ("dynamic stiffness |K*| and loss angle of the sine tests in logs (first harmonic over "
        "steady cycles), beside the model's prediction with --params")

MAX_LOOPS = 4


def add_arguments(p):
    p.add_argument("logs", nargs="+", type=Path, metavar="LOG", help="MCAP or CSV logs")
    add_log_options(p)
    p.add_argument("--params", type=Path, default=None,
                   help="bushing parameter file: add the model's |K*|, delta for each test")
    p.add_argument("--report", type=Path, default=None, metavar="DIR",
                   help="write figures, data-sheet CSV and dynamic.md into DIR")
    p.add_argument("--csv", type=Path, default=None,
                   help="data-sheet CSV (frequency x amplitude; default DIR/datasheet.csv "
                        "with --report)")
    p.add_argument("--skip-cycles", type=int, default=None, metavar="N",
                   help="start-up cycles left out of each test (default: a fifth, >= 1)")


def run(args) -> dict:
    from ..dynamic import linearised, measured
    from ..errors import BadInput

    if args.skip_cycles is not None and args.skip_cycles < 0:
        raise BadInput(f"--skip-cycles: must be >= 0, got {args.skip_cycles}")
    campaign = read_input_logs(args)
    results = measured.analyse_tests(campaign.tests, source=campaign.source or str(args.logs[0]),
                                     skip_cycles=args.skip_cycles)
    model = None
    if args.params is not None:
        from ..model.joint_params import load_joint_model

        model = load_joint_model(args.params, args.joint_name)
    rows = []
    for rec, est in results:
        row = {"id": rec.id, **est.summary()}
        if model is not None:
            k = measured.predict(model, est.frequency_hz, est.amplitude_m, est.offset_m,
                                 measured.sample_period_s(rec))
            row["model_K_abs_N_per_mm"] = float(abs(k) * 1e-3)
            row["model_delta_deg"] = float(np.degrees(np.angle(k)))
        rows.append(row)
    _print_table(rows)
    summary = {"tests": rows, "logs": [str(p) for p in args.logs],
               "params": str(args.params) if args.params else None,
               "prediction": measured.prediction_method(model) if model is not None else None,
               "by_simulation": linearised.by_simulation(model) if model is not None else [],
               "csv": None, "report": None, "figures": []}
    if args.report is not None:
        from ..report.dynamic_report import write_dynamic_report

        loops = _loops(campaign, results, model)
        out = write_dynamic_report(args.report, rows, loops, model,
                                   str(args.params) if args.params else None)
        summary.update(report=str(args.report), figures=out["figures"], csv=out["csv"],
                       tests_csv=out["tests_csv"], markdown=out["md"])
    if args.csv is not None:
        from ..report.dynamic_report import write_datasheet_csv

        summary["csv"] = str(write_datasheet_csv(rows, args.csv))
    return summary


def _print_table(rows):
    print(f"{'test':<24} {'f/Hz':>8} {'A/mm':>7} {'d0/mm':>7} {'|K*| N/mm':>18} "
          f"{'delta/deg':>16} {'model':>18}")
    for r in rows:
        model = ""
        if "model_K_abs_N_per_mm" in r:
            model = f"{r['model_K_abs_N_per_mm']:.5g} {r['model_delta_deg']:.4g}"
        print(f"{r['id']:<24} {r['frequency_hz']:>8.4g} {r['amplitude_mm']:>7.4g} "
              f"{r['offset_mm']:>7.4g} {r['K_abs_N_per_mm']:>10.5g} ±{r['K_abs_u_N_per_mm']:<7.2g}"
              f"{r['delta_deg']:>8.4g} ±{r['delta_u_deg']:<7.2g} {model:>18}")


def _loops(campaign, results, model):
    """Steady cycles of a few tests (spread over the list), with the model run over the same
    history (the whole campaign, so that memory of earlier tests is the real one)."""
    from ..dynamic.harmonic import cycle_windows
    from ..dynamic.measured import locate_sine
    from ..model.pipkin_rogers import BushingState

    f_model = None
    if model is not None:
        dt = np.diff(campaign.t_ns).astype(float) * 1e-9
        f_model = BushingState(model).simulate_dt(np.concatenate(([0.0], dt)), campaign.d)
    pick = np.unique(np.linspace(0, len(results) - 1, min(MAX_LOOPS, len(results))).round())
    loops = []
    for i in pick.astype(int):
        rec, est = results[i]
        lay = locate_sine(rec)
        wins = cycle_windows(rec.t, lay.t_start_s, lay.frequency_hz, lay.cycles)
        wins = wins[est.cycles_skipped:]
        sl = slice(wins[0].start, wins[-1].stop)
        fm = None
        if f_model is not None:
            cs = campaign.slice_of(rec)
            fm = f_model[cs][sl]
        title = (f"{rec.id}: {est.frequency_hz:g} Hz, A = {est.amplitude_m * 1e3:.3g} mm, "
                 f"d0 = {round(est.offset_m * 1e3, 6) + 0.0:.3g} mm")
        loops.append((title, rec.d[sl], rec.f[sl], fm))
    return loops

