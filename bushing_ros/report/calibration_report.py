"""The calibration report: PNG figures and a report.md that ties them to the tables.

Figures follow the paper: force vs time per amplitude with the model over it (Fig. 5/8/9), the
extrapolation fits at a few t-hat (Fig. 3), R(d, t) (Fig. 6), G_n data with the Prony fit
(Fig. 7), residuals vs time per test, and the Table 3 errors as a heat map. Numerics stay in
bushing_ros.calibration; this module only draws and writes.
"""

import datetime

import numpy as np

from ..calibration.paper_method import PaperCalibration, ramp_hold_tests
from ..calibration.validation import model_forces
from ..files import output_dir, write_text
from .figures import heat_map, new_figure, save, thin

MAX_AMPLITUDE_FIGURES = 8
UNIT_LABEL = {"d": "N/mm", "d2": "N/mm²", "d3": "N/mm³", "d5": "N/mm⁵", "d7": "N/mm⁷"}


def _coefficient_name(basis):
    """'linear coefficient (G1)' for d, 'cubic ... (G3)' for d3; the basis itself otherwise."""
    words = {"d": ("linear", "G1"), "d2": ("quadratic", "G2"), "d3": ("cubic", "G3"),
             "d5": ("fifth-power", "G5"), "d7": ("seventh-power", "G7")}
    if basis in words:
        return f"{words[basis][0]} coefficient ({words[basis][1]})"
    return f"coefficient of {basis} (G[{basis}])"


def _mm_scale(name):
    from ..model.basis import BASES

    return BASES[name].unit_scale(1000.0)


def write_calibration_report(out_dir, args, campaigns, res, model, summary, errs):
    """Write every figure and report.md into out_dir; returns the report.md path."""
    out = output_dir(out_dir)
    forces = [model_forces(model, c) for c in campaigns]
    figs = []                                       # (file name, caption)
    rh = ramp_hold_tests(campaigns, set(summary["tests_used"]))
    figs += _force_figures(out, campaigns, forces, rh)
    if isinstance(res, PaperCalibration):
        figs.append(_extrapolation_figure(out, res))
        figs.append(_relaxation_figure(out, model, res.amplitudes_m, res.that_grid_s, res.R))
        figs.append(_g_figure(out, model, res.that_grid_s, res.G, res.basis))
    else:
        amps = sorted({round(rt.amplitude_m, 6) for rt in rh}) or [model.calibrated_range_m]
        figs.append(_relaxation_figure(out, model, np.array(amps), np.arange(601) * 0.1, None))
        figs.append(_g_figure(out, model, np.arange(601) * 0.1, None,
                              [t.basis_name for t in model.terms]))
    figs.append(_residual_figure(out, campaigns, forces, summary["tests_used"]))
    if summary.get("table3_pct"):
        figs.append(_table3_figure(out, summary["table3_pct"]))
    path = out / "report.md"
    write_text(path, _markdown(args, res, model, summary, errs, figs), "report")
    return path


def _force_figures(out, campaigns, forces, rh):
    by_amp = {}
    for rt in rh:
        by_amp.setdefault(round(rt.amplitude_m * 1e3, 3), []).append(rt)
    figs = []
    for amp in sorted(by_amp)[:MAX_AMPLITUDE_FIGURES]:
        fig, ax = new_figure(f"Axial force after a ramp to {amp:g} mm, one colour per rise "
                             "time: measured and model", "time since test start (s)",
                             "axial force (N)")
        for rt in sorted(by_amp[amp], key=lambda r: -r.rise_time_s):
            camp = campaigns[rt.campaign]
            whole = camp.slice_of(rt.test)
            sl = camp.measured(whole)   # two clocks: the force's own stamps
            t = (camp.t_ns[sl] - camp.t_ns[whole.start]) * 1e-9
            tt, fm, fp = thin(t, camp.f[sl], forces[rt.campaign][sl])
            line, = ax.plot(tt, fm, lw=1.2, label=f"rise time {rt.rise_time_s:.3g} s (T*)")
            ax.plot(tt, fp, "--", lw=1.0, color=line.get_color())
        ax.plot([], [], "-", color="grey", label="measured (solid)")
        ax.plot([], [], "--", color="grey", label="model (dashed)")
        ax.legend(fontsize=8)
        name = "force_d" + f"{amp:g}".replace(".", "p") + "mm.png"
        save(fig, out / name)
        figs.append((name, f"Force vs time for d = {amp:g} mm at every rise time, measured and "
                           "model (paper Fig. 5/8/9)"))
    return figs


def _extrapolation_figure(out, res):
    g = res.groups[-1]
    T = np.array([x.rise_time_s for x in g.tests])
    Tc = np.linspace(0.0, T.max() * 1.05, 200)
    amp_mm = g.amplitude_m * 1e3
    fig, ax = new_figure(f"Force at fixed times after the ramp vs rise time, extrapolated to "
                         f"an instant step\n(paper Eq. 9-11), ramp to {amp_mm:.3g} mm",
                         "ramp rise time (T*), s", "axial force at a fixed time after the ramp "
                         "(N)")
    for that in (0.0, 1.0, 10.0, 60.0):
        k = int(np.argmin(np.abs(res.that_grid_s - that)))
        if abs(res.that_grid_s[k] - that) > 1e-6 and that != 0.0:
            continue
        c1, c2, tau = g.fit.C1[k], g.fit.C2[k], g.fit.tau[k]
        x = np.maximum(Tc / tau, 1e-12)
        line, = ax.plot(T, g.forces[:, k], "o",
                        label=f"{res.that_grid_s[k]:g} s after the ramp (t̂)")
        ax.plot(Tc, c1 + c2 * (-np.expm1(-x)) / x, "-", color=line.get_color(), lw=1)
        ax.plot([0.0], [c1 + c2], "*", ms=12, color=line.get_color())
    ax.legend(fontsize=8, title="measured (dots), fit (lines),\nstep force C1 + C2 (stars)",
              title_fontsize=8)
    name = "fig3_extrapolation.png"
    save(fig, out / name)
    return name, "Eq. 9-11 fits at a few t̂ for the largest amplitude (paper Fig. 3)"


def _relaxation_figure(out, model, amps, t, R):
    fig, ax = new_figure("Force relaxation after a step displacement (R(d, t))" +
                         (": extrapolated from the tests (dots), model (lines)" if R is not None
                          else " of the fitted model"), "time since the step (s)",
                         "relaxation force (R), N")
    for i, a in enumerate(amps):
        line, = ax.plot(t, model.relaxation_function(a, t), lw=1.2,
                        label=f"step of {a * 1e3:.3g} mm (d)")
        if R is not None:
            tt, rr = thin(t, R[i], max_points=60)
            ax.plot(tt, rr, "o", ms=3, color=line.get_color())
    ax.legend(fontsize=8)
    name = "fig6_relaxation.png"
    save(fig, out / name)
    return name, "R(d, t) at the tested amplitudes (paper Fig. 6)"


def _g_figure(out, model, t, G, basis):
    import matplotlib.pyplot as plt

    n = len(model.terms)
    fig, axes = plt.subplots(n, 1, figsize=(8, 2.6 * n + 0.6), dpi=100, squeeze=False)
    fig.suptitle("Stiffness coefficients of the relaxation function vs time (G_n(t)): from the "
                 "tests (dots, Eq. 15),\nfitted Prony series (line, Eq. 16)" if G is not None
                 else "Stiffness coefficients of the fitted model's relaxation function vs "
                 "time (G_n(t))")
    for i, term in enumerate(model.terms):
        ax = axes[i, 0]
        s = _mm_scale(term.basis_name)
        ax.plot(t, term.relaxation(t) / s, lw=1.2, label="fitted Prony series (Eq. 16)")
        if G is not None:
            tt, gg = thin(t, G[i], max_points=120)
            ax.plot(tt, gg / s, "o", ms=3, label="from the extrapolated relaxation (Eq. 15)")
        ax.set_ylabel(f"{_coefficient_name(term.basis_name)}\n"
                      f"{UNIT_LABEL.get(term.basis_name, '')}", fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    axes[-1, 0].set_xlabel("time since the step (t), s")
    name = "fig7_coefficients.png"
    save(fig, out / name)
    return name, "G_n data and the Prony fit (paper Fig. 7)"


def _residual_figure(out, campaigns, forces, used):
    fig, ax = new_figure("Force residual (model minus measured) in every test",
                         "time since test start (s)", "force residual, model − measured (N)")
    used = set(used)
    for ci, camp in enumerate(campaigns):
        for test in camp.tests:
            whole = camp.slice_of(test)
            sl = camp.measured(whole)   # two clocks: the force's own stamps
            t = (camp.t_ns[sl] - camp.t_ns[whole.start]) * 1e-9
            tt, rr = thin(t, forces[ci][sl] - camp.f[sl], max_points=1500)
            ax.plot(tt, rr, lw=0.8, ls="-" if test.id in used else ":",
                    label=test.id if len(camp.tests) <= 12 else None)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=7)
    ax.text(0.01, 0.01, "solid: tests in the fit, dotted: held out", transform=ax.transAxes,
            fontsize=8)
    name = "residuals.png"
    save(fig, out / name)
    return name, "Residuals vs time for every test"


def _table3_figure(out, table):
    rows = sorted(table, key=float)
    cols = sorted({c for r in table.values() for c in r}, key=float)
    m = np.array([[table[r].get(c, np.nan) for c in cols] for r in rows])
    name = "table3_heatmap.png"
    heat_map(out / name, "Relative error of the model force per ramp-hold test, 0-60 s "
             "(Eq. 20, Table 3 layout)", m, [f"{r} mm" for r in rows],
             [f"{c} s" for c in cols], "ramp rise time (T*)", "step amplitude (d)")
    return name, "Table 3: Eq. 20 error of the model per ramp-hold test, 0..60 s after start"


def _markdown(args, res, model, summary, errs, figs):
    L = ["# Calibration report", ""]
    L += [f"- Date: {datetime.datetime.now(datetime.UTC).strftime('%Y-%m-%d %H:%M UTC')}",
          f"- Data source: {', '.join(str(p) for p in args.logs)}",
          f"- Tests used ({len(summary['tests_used'])}): {', '.join(summary['tests_used'])}",
          f"- Method: `{args.method}`; basis {args.basis}; modes {summary.get('modes')}; "
          f"window {args.window if args.window else 'default'}; t̂ grid {args.that_grid}; "
          f"weights {args.weights}",
          f"- Parameter file: `{summary['params']}`; fit time {summary['fit_time_s']:.3g} s", ""]
    L += ["## Parameters (Table 2 layout; mm, N, s)", ""]
    nmax = max(len(t.relaxation.tau) for t in model.terms)
    L.append("| basis | C_1 (g_inf) | " + " | ".join(f"C_{k + 2}" for k in range(nmax)) + " | "
             + " | ".join(f"tau_{k + 2} (s)" for k in range(nmax)) + " |")
    L.append("|---" * (2 + 2 * nmax) + "|")
    unc = summary.get("uncertainty", {})
    for term in model.terms:
        r, s, u = term.relaxation, _mm_scale(term.basis_name), unc.get(term.basis_name, {})
        gs = [f"{g / s:.5g}" for g in r.g] + [""] * (nmax - len(r.g))
        ts = [f"{x:.5g}" for x in r.tau] + [""] * (nmax - len(r.tau))
        L.append(f"| {term.basis_name} | {r.g_inf / s:.5g} | " + " | ".join(gs) + " | "
                 + " | ".join(ts) + " |")
        if u:
            def fmt(v, sc=1.0):
                return "" if v is None or not np.isfinite(v) else f"±{v / sc:.2g}"
            L.append(f"| ±1σ | {fmt(u.get('g_inf'), s)} | "
                     + " | ".join([fmt(v, s) for v in u.get("g", [])]
                                  + [""] * (nmax - len(u.get("g", [])))) + " | "
                     + " | ".join([fmt(v) for v in u.get("tau", [])]
                                  + [""] * (nmax - len(u.get("tau", [])))) + " |")
    L.append("")
    if summary.get("E_pct"):
        L += ["## Fit of the Prony series (Eq. 17)", ""]
        L += [f"- E[{b}] = {e:.4g} %" for b, e in summary["E_pct"].items()] + [""]
    if summary.get("table3_pct"):
        t3 = summary["table3_pct"]
        cols = sorted({c for r in t3.values() for c in r}, key=float)
        L += ["## Relative errors, Eq. 20 (Table 3 layout, %)", "",
              "| d (mm) \\ T* (s) | " + " | ".join(cols) + " |", "|---" * (len(cols) + 1) + "|"]
        for d in sorted(t3, key=float):
            L.append(f"| {d} | " + " | ".join(f"{t3[d][c]:.3g}" if c in t3[d] else "-"
                                             for c in cols) + " |")
        L.append("")
    others = [e for e in errs if e.kind != "ramp_hold"]
    if others:
        L += ["## Other tests (Eq. 20, whole test)", "", "| test | kind | error (%) | in fit |",
              "|---|---|---|---|"]
        L += [f"| {e.id} | {e.kind} | {e.error_pct:.4g} | {'yes' if e.in_fit else 'no'} |"
              for e in others] + [""]
    notes = summary.get("rise_time_notes") or []
    L += ["## Rise times", "",
          ("Measured from the recorded displacement; where they differ from the program's "
           "nominal values:" if notes else
           "Measured from the recorded displacement; all agree with the nominal values "
           "(within 1 %).")]
    L += [f"- {n}" for n in notes] + [""]
    if summary.get("skipped"):
        L += ["## Tests not used", ""] + [f"- {s}" for s in summary["skipped"]] + [""]
    if summary.get("warnings"):
        L += ["## Warnings", ""] + [f"- **{w}**" for w in summary["warnings"]] + [""]
    if summary.get("candidates"):
        L += ["## Mode choice (BIC, lower is better)", "", "| modes | BIC | weighted rms |",
              "|---|---|---|"]
        L += [f"| {c['modes']} | {c['bic']:.6g} | {c['rms_weighted']:.3g} |"
              for c in summary["candidates"]] + [""]
    L += ["## Figures", ""]
    for name, caption in figs:
        L += [f"### {caption}", "", f"![{caption}]({name})", ""]
    return "\n".join(L)
