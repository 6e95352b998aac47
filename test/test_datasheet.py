"""The data sheet (`bushing dynamic --datasheet`): values against the closed form of a linear
Prony model, uncertainties against Monte Carlo and against the direct fit's own sigmas, the
calibrated range, and the command end to end (longer campaign -> smaller uncertainties; a
request outside the calibrated range warns)."""

import csv
import json

import numpy as np
import pytest
from matplotlib import image as mpimg

from bushing_ros.calibration.direct_method import calibrate_direct
from bushing_ros.dynamic import calibrated_range as cr
from bushing_ros.dynamic import datasheet as ds
from bushing_ros.dynamic.uncertainty import parameter_covariance, parameter_vector, with_parameters
from bushing_ros.model import paper_model
from bushing_ros.model.pipkin_rogers import BushingModel, PronySeries, ViscoelasticTerm
from bushing_ros.paths import config_path
from bushing_ros.rig.config import load_rig_config
from bushing_ros.rig.program import program_from_dict
from bushing_ros.rig.runner import CampaignRunner

NOISY_RIG = config_path("rig", "loadcell_noise.yaml")
# For the calibrated end-to-end run: at 0.5 N the linear term's slow mode (C12 d ~ 0.2 N) is
# below the noise and the two fits land on different optima; at 0.05 N both are near Table 2.
QUIET_RIG = "load_cell: {noise_sigma: 0.05 N}\n"


def ramp_holds(amplitudes_mm, rise_times_s, hold_until_s=60, rate_hz=5, rest_s=100):
    return {"name": "rh", "sample_rate": f"{rate_hz} Hz", "rest": f"{rest_s} s",
            "tests": [{"id": f"d{a:g}_T{t:g}", "kind": "ramp_hold", "amplitude": f"{a} mm",
                       "rise_time": f"{t} s", "hold_until": f"{hold_until_s} s"}
                      for a in amplitudes_mm for t in rise_times_s]}


SHORT = ramp_holds((4, 6, 8), (8, 2, 0.5))                 # 9 tests
LONG = ramp_holds((4, 5, 6, 7, 8), (8, 6, 4, 2, 1, 0.5))   # Table 1: 30 tests


def campaign(doc, model=None, seed=0):
    prog = program_from_dict(doc)
    runner = CampaignRunner(prog, load_rig_config(NOISY_RIG), seed=seed)
    return runner.run_offline(model or paper_model()).to_campaign()


def test_linear_prony_model_against_the_closed_form():
    """K*(w) = g_inf + sum g_k iw tau_k/(1 + iw tau_k), written out in real and imaginary
    parts; a linear model, so the same at every amplitude and preload."""
    g_inf, g, tau = 1.5e5, (3.0e4, 2.0e4, 1.0e4), (30.0, 2.0, 0.05)
    model = BushingModel((ViscoelasticTerm("d", PronySeries(g_inf, g, tau)),))
    freqs = np.geomspace(1e-3, 1e2, 11)
    cells = ds.datasheet(model, freqs, [1e-4, 1e-3], [0.0, 2e-3])
    assert len(cells) == 44
    for c in cells:
        w = 2 * np.pi * c.frequency_hz
        storage = g_inf + sum(gk * (w * tk) ** 2 / (1 + (w * tk) ** 2) for gk, tk in zip(g, tau))
        loss = sum(gk * w * tk / (1 + (w * tk) ** 2) for gk, tk in zip(g, tau))
        r = c.row()
        assert r["K_storage_N_per_mm"] == pytest.approx(storage * 1e-3, rel=1e-12)
        assert r["K_loss_N_per_mm"] == pytest.approx(loss * 1e-3, rel=1e-12)
        assert r["K_abs_N_per_mm"] == pytest.approx(np.hypot(storage, loss) * 1e-3, rel=1e-12)
        assert r["loss_angle_deg"] == pytest.approx(np.degrees(np.arctan2(loss, storage)),
                                                    rel=1e-12)
        assert np.isnan(r["K_abs_u_N_per_mm"]) and r["in_calibrated_range"]


@pytest.fixture(scope="module")
def short_cov():
    camp = campaign(SHORT)
    return camp, parameter_covariance(paper_model(), camp)


def test_closed_form_gradient_equals_finite_differences():
    model = paper_model()
    for f, a, d0 in ((0.01, 1e-3, 0.0), (0.3, 5e-4, 4e-3), (5.0, 1e-4, 2e-3)):
        exact = ds.harmonic_gradient(model, f, a, d0)
        # small steps: the closed form has no settling error, truncation is O(1e-12)
        numeric = ds.numeric_gradient(model, f, a, d0, step_g=1e-6, step_log_tau=1e-6)
        scale = np.abs(exact).max()
        assert np.abs(exact - numeric).max() < 1e-7 * scale


def test_first_order_propagation_matches_monte_carlo(short_cov):
    """Parameters drawn from N(theta, cov/1e4) (small, so first order holds): the spread of
    the model's own K*, |K*|, delta matches the propagated u within the MC error (4000 draws:
    ~1.1 % on a standard deviation; 5 % allowed)."""
    _, cov = short_cov
    model = paper_model()
    _, theta = parameter_vector(model)
    c = np.nan_to_num(cov.cov) / 1e4
    draws = np.random.default_rng(7).multivariate_normal(theta, c, size=4000,
                                                         method="eigh")
    small = type(cov)(cov.names, cov.values, cov.cov / 1e4, cov.free, cov.n_rows, cov.s2,
                      cov.tests)
    for f, a, d0 in ((0.03, 1e-3, 0.0), (0.3, 5e-4, 4e-3)):
        cell = ds.datasheet(model, [f], [a], [d0], small)[0]
        ks = np.array([ds.stiffness(with_parameters(model, th), f, a, d0) for th in draws])
        for got, u in ((ks.real.std(), cell.u_storage), (ks.imag.std(), cell.u_loss),
                       (np.abs(ks).std(), cell.u_abs), (np.angle(ks).std(), cell.u_delta)):
            assert got == pytest.approx(u, rel=0.05)


def test_covariance_diagonal_is_the_direct_fits_sigma(short_cov):
    """At the direct fit's optimum, the full covariance's diagonal gives the 1-sigma values
    calibration/direct_method.py reports (its own Jacobian, another implementation)."""
    camp, _ = short_cov
    fit = calibrate_direct([camp], modes=2)
    cov = parameter_covariance(fit.model, camp)
    sig = dict(zip(cov.names, cov.sigma()))
    for term in fit.model.terms:
        b, s = term.basis_name, fit.sigma[term.basis_name]
        assert sig[f"{b}.g_inf"] == pytest.approx(s["g_inf"], rel=1e-3)
        for k, tk in enumerate(term.relaxation.tau):
            if np.isnan(s["g"][k]):
                assert not np.isfinite(sig[f"{b}.g[{k}]"])
                continue
            assert sig[f"{b}.g[{k}]"] == pytest.approx(s["g"][k], rel=1e-3)
            assert sig[f"{b}.log_tau[{k}]"] * tk == pytest.approx(s["tau"][k], rel=1e-3)


def test_uncertainty_shrinks_with_a_longer_campaign(short_cov):
    _, short = short_cov
    long = parameter_covariance(paper_model(), campaign(LONG))
    model = paper_model()
    grid = ([0.01, 0.1, 1.0], [1e-4, 1e-3], [0.0, 4e-3])
    for a, b in zip(ds.datasheet(model, *grid, short), ds.datasheet(model, *grid, long)):
        for attr in ("u_storage", "u_loss", "u_abs", "u_delta"):
            assert 0 < getattr(b, attr) < 0.9 * getattr(a, attr)


def test_fastest_move_of_a_ramp_a_sine_and_a_noisy_hold():
    t = np.arange(0, 20, 0.001)
    ramp = np.clip(t - 2.0, 0, 0.5) / 0.5 * 8e-3                      # T* = 0.5 s, then held
    rng = np.random.default_rng(3)
    noisy = ramp + rng.normal(0, 2e-6, t.size)                          # 2 um of sensor noise
    for d in (ramp, noisy):
        f = cr.fastest_half_cycle_hz(t, d)
        assert f == pytest.approx(cr.SINE_10_90_RAD / (2 * np.pi * 0.8 * 0.5), rel=2e-3)
    sine = 4e-3 + 0.2e-3 * np.sin(2 * np.pi * 3.0 * t)                  # about a preload
    assert cr.fastest_half_cycle_hz(t, sine) == pytest.approx(3.0, rel=1e-4)
    assert cr.fastest_half_cycle_hz(t, np.zeros_like(t)) == 0.0


def test_calibrated_range_from_the_tests():
    doc = {"name": "r", "sample_rate": "100 Hz", "rest": "20 s", "tests": [
        {"id": "rh", "kind": "ramp_hold", "amplitude": "6 mm", "rise_time": "0.5 s",
         "hold": "30 s"},
        {"id": "neg", "kind": "ramp_hold", "amplitude": "-2 mm", "rise_time": "2 s",
         "hold": "5 s"},
        {"id": "sine", "kind": "sine", "amplitude": "1 mm", "frequency": "2 Hz", "cycles": 4,
         "offset": "3 mm", "preload_rise_time": "1 s", "preload_hold": "5 s"}]}
    rng = cr.CalibratedRange.from_campaign(campaign(doc))
    assert rng.d_min_m == pytest.approx(-2e-3, abs=1e-12)
    assert rng.d_max_m == pytest.approx(6e-3, abs=1e-12)
    # the sine's own frequency: the fastest excitation (the 0.5 s ramp reads 0.369/0.5 s =
    # 0.74 Hz, the 1 s preload ramp 0.37 Hz); sampled 50 times a cycle, so 1e-3 close
    assert rng.f_max_hz == pytest.approx(2.0, rel=1e-3)
    longest = max(t.t[-1] - t.t[0] for t in campaign(doc).tests)
    assert rng.f_min_hz == pytest.approx(1 / (2 * np.pi * longest), rel=1e-12)
    assert rng.outside(1.0, 1e-3, 3e-3) == []
    kinds = [k for k, _ in rng.outside(5.0, 2e-3, 5e-3)]
    assert kinds == ["displacement_above", "frequency_above"]
    kinds = [k for k, _ in rng.outside(1e-4, 1e-3, -1.5e-3)]
    assert kinds == ["displacement_below", "frequency_below"]


# ---------------------------------------------------------------- the command, end to end

def _run(processes, *args, timeout=300):
    proc = processes.python("bushing_ros", *map(str, args))
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err


@pytest.fixture(scope="module")
def sheets(tmp_path_factory):
    """short and long campaigns, each calibrated by the direct method, and their data sheets."""
    import yaml
    from conftest import ProcessGroup

    tmp = tmp_path_factory.mktemp("sheet")
    (tmp / "rig.yaml").write_text(QUIET_RIG)
    group = ProcessGroup()
    out = {}
    try:
        for name, doc in (("short", SHORT), ("long", LONG)):
            (tmp / f"{name}.yaml").write_text(yaml.safe_dump(doc))
            log, params = tmp / f"{name}.mcap", tmp / f"{name}_params.yaml"
            rc, _, err = _run(group, "simulate", "--program", tmp / f"{name}.yaml", "--rig",
                              tmp / "rig.yaml", "-o", log)
            assert rc == 0, err
            rc, _, err = _run(group, "calibrate", log, "--method", "direct", "--modes", "2",
                              "-o", params)
            assert rc == 0, err
            # the calibration logs come from the params file (calibration.source)
            rc, stdout, err = _run(group, "dynamic", "--params", params, "--datasheet",
                                   tmp / f"sheet_{name}", "--json")
            assert rc == 0, err
            out[name] = (json.loads(stdout.strip().splitlines()[-1]), err, log, params)
    finally:
        group.close()
    return tmp, out


def _csv(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_datasheet_files_and_longer_campaign_smaller_uncertainty(sheets):
    tmp, out = sheets
    rows = {}
    for name in ("short", "long"):
        summary = out[name][0]["datasheet"]
        assert summary["cells"] == 63                       # the default 7 x 3 x 3 grid
        rows[name] = _csv(summary["csv"])
        doc = json.loads(open(summary["json"]).read())
        assert len(doc["cells"]) == 63 and doc["units"]["stiffness"] == "N/mm"
        assert doc["calibrated_range"]["displacement_mm"] == pytest.approx([0.0, 8.0])
        md = open(summary["md"]).read()
        assert "![" in md and "](datasheet.png)" in md     # relative: renders beside the file
    ratios = []
    for a, b in zip(rows["short"], rows["long"]):
        assert (a["frequency_hz"], a["amplitude_mm"], a["preload_mm"]) == (
            b["frequency_hz"], b["amplitude_mm"], b["preload_mm"])
        for key in ("K_abs_u_N_per_mm", "K_storage_u_N_per_mm", "K_loss_u_N_per_mm",
                    "loss_angle_u_deg"):
            assert 0 < float(b[key]) < float(a[key]), (key, a, b)
            ratios.append(float(b[key]) / float(a[key]))
    # 30 tests against 9: about sqrt(9/30) = 0.55 for the same information per test
    assert 0.4 < np.median(ratios) < 0.7
    assert "calibration logs from" in out["long"][1] and "(calibration.source)" in out["long"][1]


def test_outside_the_calibrated_range_is_marked_and_warned(sheets):
    tmp, out = sheets
    summary, err, log, params = out["long"]
    # Table 1 ramps: 0..8 mm, the fastest 0.369/0.5 s = 0.74 Hz (sampled at 5 Hz, the 0.5 s
    # ramp is 2.5 samples: what was applied moves a little faster): 1, 3, 10 Hz and d0 = 0 out
    f_max = summary["datasheet"]["calibrated_range"]["frequency_hz"][1]
    assert 0.7 < f_max < 1.0
    assert f"warning: 27 of 63 data-sheet cells outside the calibrated range: frequency above " \
        f"{f_max:.3g} Hz" in err and "(1, 3, 10 Hz)" in err
    assert "warning: 21 of 63 data-sheet cells outside the calibrated range: d0 - A below 0 mm" \
        in err
    rows = _csv(summary["datasheet"]["csv"])
    for r in rows:
        inside = float(r["frequency_hz"]) < f_max and float(r["preload_mm"]) >= float(
            r["amplitude_mm"])
        assert r["in_calibrated_range"] == ("true" if inside else "false"), r
        assert (r["outside"] == "") == inside
    assert summary["datasheet"]["outside_calibrated_range"] == sum(
        r["in_calibrated_range"] == "false" for r in rows)


def test_request_inside_the_range_does_not_warn(processes, sheets, tmp_path):
    tmp, out = sheets
    _, _, log, params = out["long"]
    rc, stdout, err = _run(processes, "dynamic", "--params", params, "--datasheet", tmp_path,
                           "--calibration", log, "--frequencies", "0.05,0.2", "--amplitudes",
                           "0.5", "--preloads", "4", "--json")
    assert rc == 0, err
    assert "warning" not in err
    rows = _csv(tmp_path / "datasheet.csv")
    assert len(rows) == 2 and all(r["in_calibrated_range"] == "true" for r in rows)


def test_datasheet_png_is_a_real_figure(sheets):
    tmp, out = sheets
    img = mpimg.imread(out["long"][0]["datasheet"]["figure"])
    assert img.shape[0] > 600 and img.shape[1] > 800
    rgb = img[..., :3].reshape(-1, 3)
    assert rgb.std() > 0.05 and len(np.unique((rgb * 255).astype(int), axis=0)) > 100


def test_without_calibration_logs_it_says_what_is_missing(processes, tmp_path):
    from bushing_ros.paths import default_params

    # Table 2 from the paper: no calibration record in the file, none given
    rc, stdout, err = _run(processes, "dynamic", "--params", default_params(), "--datasheet",
                           tmp_path,
                           "--frequencies", "1", "--amplitudes", "1", "--preloads", "0,8",
                           "--json")
    assert rc == 0, err
    assert "no --calibration logs: no uncertainties" in err
    rows = _csv(tmp_path / "datasheet.csv")
    assert rows[0]["K_abs_u_N_per_mm"] == ""
    # the params file's calibrated_range (8 mm, symmetric): d0 = 8 mm +- 1 mm leaves it
    assert [r["in_calibrated_range"] for r in rows] == ["true", "false"]


@pytest.mark.parametrize("args, says", [
    (["--datasheet", "DIR"], "--datasheet: needs --params"),
    (["--params", "P", "--datasheet", "DIR", "--frequencies", "0,1"],
     "--frequencies: 0 is not a finite number > 0"),
    (["--params", "P", "--datasheet", "DIR", "--amplitudes", "a"],
     "--amplitudes: expected comma-separated numbers, got 'a'"),
    (["--params", "P", "--datasheet", "DIR", "--preloads", "-1"],
     "--preloads: -1 is not a finite number >= 0"),
    ([], "give LOG... (sine tests to analyse) and/or --datasheet DIR --params P"),
])
def test_bad_requests_are_one_line_exit_2(processes, tmp_path, args, says):
    from bushing_ros.paths import default_params

    args = [str(default_params()) if a == "P" else str(tmp_path) if a == "DIR" else a
            for a in args]
    rc, out, err = _run(processes, "dynamic", *args)
    assert rc == 2 and err.strip().count("\n") == 0 and "Traceback" not in err
    assert says in err
