"""The paper's method (`calibration/paper_method`) on real-looking data: a bushing with friction
under a load cell with noise, a campaign with negative ramps and repeats. The matrix takes each
(d_i, T*) once and one sign, Eq. 10 and Eq. 16 stay physical (C >= 0, tau's apart), and a model
whose own errors are huge is written but announced loudly."""

import itertools
import json
from pathlib import Path

import numpy as np
import pytest

from bushing_ros.calibration import paper_method as pm
from bushing_ros.model.params import load_model, read_ros_params_yaml
from bushing_ros.model.pipkin_rogers import PronySeries

ROOT = Path(__file__).resolve().parent.parent
RISE = np.array([8.0, 6.0, 4.0, 2.0, 1.0, 0.5])
FRICTION_N = 10.0            # config/examples/friction.yaml: Dahl sliding force
TABLE1_IDS = [f"d{d}mm_T{t}s" for d in (4, 5, 6, 7, 8)
              for t in ("8", "6", "4", "2", "1", "0p5")]

# The default campaign's validation histories that touch the paper's matrix: a repeat of
# d4mm_T2s right after Table 1, negative ramps, triangles, a long hold that starts like
# d6mm_T1s, and the repeat of d4mm_T2s after the larger tests.
EXTRA_TESTS = """
  - {id: v_ramp_4mm_T2s, kind: ramp_hold, amplitude: 4 mm, rise_time: 2 s, hold_until: 120 s}
  - {id: v_ramp_neg4mm_T2s, kind: ramp_hold, amplitude: -4 mm, rise_time: 2 s, hold_until: 120 s}
  - {id: v_ramp_neg8mm_T1s, kind: ramp_hold, amplitude: -8 mm, rise_time: 1 s, hold_until: 120 s}
  - {id: v_tri_3mm_mid, kind: triangle, amplitude: 3 mm, rate: 1 mm/s, cycles: 3}
  - {id: v_tri_7mm_mid, kind: triangle, amplitude: 7 mm, rate: 1 mm/s, cycles: 3}
  - {id: v_hold_600s, kind: ramp_hold, amplitude: 6 mm, rise_time: 1 s, hold: 600 s}
  - {id: v_repeat_4mm_T2s, kind: ramp_hold, amplitude: 4 mm, rise_time: 2 s, hold_until: 120 s}
"""
SKIPPED = {"v_ramp_4mm_T2s": "repeat of d4mm_T2s", "v_repeat_4mm_T2s": "repeat of d4mm_T2s",
           "v_hold_600s": "repeat of d6mm_T1s", "v_ramp_neg4mm_T2s": "negative amplitude",
           "v_ramp_neg8mm_T1s": "negative amplitude"}


def _main(capsys, *args):
    from bushing_ros.cli import main

    capsys.readouterr()
    rc = main([str(a) for a in args])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def _program(path, extra=EXTRA_TESTS, include=True):
    inc = f"include: [{ROOT / 'config' / 'programs' / 'paper_table1.yaml'}]\n" if include else ""
    path.write_text(f"name: robust\nsample_rate: 20 Hz\nrest: 300 s\nlead_in: 1 s\n{inc}"
                    f"tests:{extra}")
    return path


@pytest.fixture(scope="module")
def friction_mcap(tmp_path_factory):
    """The lead's reproduction at 20 Hz: friction bushing, noisy load cell, real MCAP."""
    from bushing_ros.cli import main

    d = tmp_path_factory.mktemp("robust")
    out = d / "friction.mcap"
    rc = main(["simulate", "--params", str(ROOT / "config" / "examples" / "friction.yaml"),
               "--rig", str(ROOT / "config" / "rig" / "loadcell_noise.yaml"),
               "--program", str(_program(d / "program.yaml")), "-o", str(out)])
    assert rc == 0
    return out


def test_friction_campaign_gives_a_physical_model_at_the_friction_level(capsys, friction_mcap,
                                                                        tmp_path):
    params = tmp_path / "p.yaml"
    rc, out, err = _main(capsys, "calibrate", friction_mcap, "-o", params, "--method", "paper",
                         "--json")
    assert rc == 0, err
    s = json.loads(out.strip().splitlines()[-1])
    # the matrix: Table 1 once, in campaign order; repeats and negatives left out, said why
    assert s["tests_used"] == TABLE1_IDS
    skipped = dict(x.split(": ", 1) for x in s["skipped"])
    assert set(skipped) == set(SKIPPED)
    for test_id, why in SKIPPED.items():
        assert why in skipped[test_id]
    # the relaxation functions decrease: every exponential C >= 0, tau's ordered, apart
    model = load_model(params)
    for term in model.terms:
        r = term.relaxation
        assert all(g >= 0 for g in r.g), (term.basis_name, r)
        assert all(a >= pm.PRONY_MIN_TAU_RATIO * b * (1 - 1e-9)
                   for a, b in zip(r.tau, r.tau[1:])), r
        assert max(r.tau) <= 10 * 60.0 * (1 + 1e-9)
        t = np.linspace(0, 600, 601)
        assert np.all(np.diff(r(t)) <= 0)
    # Table 3 at the level of the friction force against the test's own peak force
    peak = {}
    from bushing_ros.logs import read_logs

    camp = read_logs([friction_mcap])
    for test in camp.tests:
        peak[test.id] = float(np.max(np.abs(test.f)))
    cells = s["table3_pct"]
    assert len([v for row in cells.values() for v in row.values()]) == 30
    for d_mm, row in cells.items():
        bound = 100.0 * FRICTION_N / peak[f"d{d_mm}mm_T8s"]
        for t_s, err_pct in row.items():
            assert err_pct < bound, (d_mm, t_s, err_pct, bound)
    assert max(v for row in cells.values() for v in row.values()) < 3.0
    assert s["E1_pct"] < 10.0 and s["E3_pct"] < 10.0
    assert not any("does not fit" in w for w in s["warnings"])
    # validate: the d4mm_T2s cell is the first test's, the repeats are listed on their own
    rc, out, err = _main(capsys, "validate", "--params", params, friction_mcap, "--json")
    assert rc == 0, err
    v = json.loads(out.strip().splitlines()[-1])
    assert v["table3_pct"]["4"]["2"] == pytest.approx(cells["4"]["2"], rel=1e-9)
    in_fit = {t["id"]: t["in_fit"] for t in v["tests"]}
    assert in_fit["v_repeat_4mm_T2s"] is False and in_fit["d4mm_T2s"] is True
    assert "v_repeat_4mm_T2s" in out and "v_hold_600s" in out


def test_a_model_that_does_not_fit_is_written_and_announced(capsys, tmp_path):
    """Load-cell noise far above the force: the file is written, stderr and JSON say so."""
    from bushing_ros.cli import main

    rig = tmp_path / "rig.yaml"
    rig.write_text("load_cell: {noise_sigma: 200 N, resolution: 0.01 N}\n")
    tests = "".join(f"\n  - {{id: d{a}_T{r}, kind: ramp_hold, amplitude: {a} mm, rise_time: "
                    f"{r} s, hold_until: 70 s}}" for a, r in itertools.product((4, 6, 8),
                                                                               (4, 2, 1)))
    log = tmp_path / "noisy.mcap"
    assert main(["simulate", "--program", str(_program(tmp_path / "p.yaml", tests, False)),
                 "--rig", str(rig), "--rate", "10", "-o", str(log)]) == 0
    params = tmp_path / "bad.yaml"
    rc, out, err = _main(capsys, "calibrate", log, "-o", params, "--json")
    assert rc == 0, err
    assert params.exists() and load_model(params) is not None
    s = json.loads(out.strip().splitlines()[-1])
    gate = [w for w in s["warnings"] if "does not fit these data" in w]
    assert len(gate) == 1 and "bushing diagnose" in gate[0]
    assert "WARNING: the paper's model does not fit these data" in err
    assert read_ros_params_yaml(params)["calibration.method"] == "paper"


def test_eq10_keeps_c2_non_negative():
    # forces that grow with the rise time contradict a decreasing relaxation function:
    # the constrained fit is the constant C1 = mean, C2 = 0
    y = 100.0 + 0.3 * RISE
    fit = pm.extrapolate_step_response(RISE, y)
    assert fit.C2[0] == 0.0
    assert fit.C1[0] == pytest.approx(np.mean(y), rel=1e-14)
    assert fit.R[0] == pytest.approx(np.mean(y), rel=1e-14)


def test_eq10_noise_gain_is_bounded_by_the_steepest_admissible_extrapolation():
    """Eq. 11 on noisy points: the rms error of R stays below the noise gain of the linear
    fit at the smallest admissible tau (the most hyperbolic extrapolation allowed)."""
    rng = np.random.default_rng(7)
    lo = RISE.min() / pm.EQ10_TAU_BELOW_SHORTEST_RISE
    A = np.column_stack([np.ones(RISE.size), pm._phi(RISE / lo)])
    gain = float(np.sqrt(np.ones(2) @ np.linalg.inv(A.T @ A) @ np.ones(2)))
    sigma = 0.5
    for tau, C2 in ((3.0, 20.0), (30.0, 5.0), (60.0, 1.0)):
        x = RISE / tau
        y0 = 150.0 + C2 * (1 - np.exp(-x)) / x
        fit = pm.extrapolate_step_response(RISE, y0[:, None] + rng.normal(0, sigma, (6, 1000)))
        rms = float(np.sqrt(np.mean((fit.R - (150.0 + C2)) ** 2)))
        assert rms < gain * sigma, (tau, rms / sigma, gain)
        assert np.all(fit.C2 >= 0) and np.all(fit.tau >= lo * (1 - 1e-12))


def test_eq16_coefficients_equal_brute_force_over_active_sets():
    """NNLS inside the variable projection = the best feasible least-squares fit over every
    subset of free exponential coefficients (C_1 always free)."""
    rng = np.random.default_rng(3)
    t = np.arange(601) * 0.1
    for _ in range(6):
        tau = np.sort(rng.uniform(0.5, 80, 3))[::-1]
        X = pm._prony_columns(t, tau)
        y = X @ rng.normal(0, 1, 4) + rng.normal(0, 0.05, t.size)
        best = None
        for mask in itertools.product((0, 1), repeat=3):
            cols = [0] + [k + 1 for k in range(3) if mask[k]]
            c, *_ = np.linalg.lstsq(X[:, cols], y, rcond=None)
            if np.any(c[1:] < 0):
                continue
            full = np.zeros(4)
            full[cols] = c
            rss = float(np.sum((X @ full - y) ** 2))
            if best is None or rss < best[0]:
                best = (rss, full)
        got = pm._prony_coefficients(X, y)
        assert np.all(got[1:] >= 0)
        np.testing.assert_allclose(got, best[1], rtol=1e-8, atol=1e-10)


def test_eq16_on_noisy_one_mode_data_does_not_cancel():
    """Three terms asked of a one-mode G plus noise: no huge opposite C's, the residual is the
    noise (not less: no fitting of noise by cancelling modes), the curve is the truth's."""
    t = np.arange(601) * 0.1
    truth = PronySeries(1.6, (0.4,), (5.0,))
    sigma = 0.01
    G = truth(t) + np.random.default_rng(11).normal(0, sigma, t.size)
    pf = pm.fit_prony_series(t, G, n_terms=3)
    r = pf.series
    assert all(g >= 0 for g in r.g)
    assert r.g_inf + sum(r.g) == pytest.approx(2.0, abs=0.05)
    assert abs(r.g_inf) + sum(abs(g) for g in r.g) < pm.PRONY_CANCEL_FACTOR * np.max(np.abs(G))
    assert r.tau[0] >= pm.PRONY_MIN_TAU_RATIO * r.tau[1] * (1 - 1e-9)
    assert 0.9 * sigma < pf.rms_residual < 1.1 * sigma
    assert np.max(np.abs(r(t) - truth(t))) < 5 * sigma


def test_noise_part_of_eq17_is_the_scatter_of_the_data():
    t = np.arange(601) * 0.1
    smooth = 2.0 + 0.5 * np.exp(-t / 3.0)
    sigma = 0.02
    noisy = smooth + np.random.default_rng(5).normal(0, sigma, t.size)
    expect = sigma * np.sqrt(t.size) / np.linalg.norm(smooth) * 100.0
    # a smooth G: only its curvature on the grid step, far below any noise that matters
    assert pm.noise_fit_error(smooth) < 0.01 * expect
    assert pm.noise_fit_error(noisy) == pytest.approx(expect, rel=0.1)
    # and Eq. 17 of the truth against the noisy data is that same figure
    assert pm.relative_fit_error(smooth, noisy) == pytest.approx(expect, rel=0.1)


def test_noisy_load_cell_on_a_paper_bushing_is_not_called_a_misfit(capsys, tmp_path):
    """0.5 N noise on the Table 2 bushing: E1 is large (G1 is a small part of the force and
    Eq. 11 extrapolates), but the G data's own scatter explains it; Table 3 is at the noise."""
    from bushing_ros.cli import main

    log = tmp_path / "noisy.mcap"
    assert main(["simulate", "--program", str(ROOT / "config" / "programs" / "paper_table1.yaml"),
                 "--rig", str(ROOT / "config" / "rig" / "loadcell_noise.yaml"), "--rate", "20",
                 "-o", str(log)]) == 0
    rc, out, err = _main(capsys, "calibrate", log, "-o", tmp_path / "p.yaml", "--json")
    assert rc == 0, err
    s = json.loads(out.strip().splitlines()[-1])
    assert s["E1_pct"] <= 2.0 * s["E_noise_pct"]["d"]
    assert not any("does not fit" in w for w in s["warnings"]) and "WARNING" not in err
    assert max(v for row in s["table3_pct"].values() for v in row.values()) < 1.0
    model = load_model(tmp_path / "p.yaml")
    assert all(g >= 0 for term in model.terms for g in term.relaxation.g)


def test_matrix_of_one_sign_and_repeats_found_without_nominal_rise_times():
    """A compression-only matrix is used as such (the positive test is the one left out), and a
    log without the program's records still finds the repeat from the measured rise times."""
    from bushing_ros.model.pipkin_rogers import paper_model
    from bushing_ros.synth import TestSpec, build_campaign, ramp_hold_points

    def rh(tid, a, r):
        return TestSpec(tid, "ramp_hold", ramp_hold_points(a, r, 70.0), {})

    specs = [rh(f"n{a}_{r}", -a * 1e-3, r) for a in (4, 6, 8) for r in (4.0, 2.0, 1.0)]
    specs += [rh("pos", 6e-3, 2.0), rh("again", -6e-3, 2.0)]
    camp = build_campaign(paper_model(), specs, sample_rate_hz=10.0, rest_s=300.0)
    res = pm.calibrate_paper([camp])
    assert sorted(res.tests_used) == sorted(s.id for s in specs[:9])
    why = dict(res.skipped)
    assert set(why) == {"pos", "again"}
    assert "positive amplitude" in why["pos"] and "repeat of n6_2.0" in why["again"]
    assert all(a < 0 for a in res.amplitudes_m)
    # the model is odd in d: the compression matrix gives what the mirrored tension one gives
    mirror = [TestSpec(s.id, s.kind, [(t, -d) for t, d in s.waypoints], s.meta)
              for s in specs[:9]]
    pos = pm.calibrate_paper([build_campaign(paper_model(), mirror, sample_rate_hz=10.0,
                                             rest_s=300.0)])
    for neg_term, pos_term in zip(res.model.terms, pos.model.terms):
        a, b = neg_term.relaxation, pos_term.relaxation
        assert a.g_inf == pytest.approx(b.g_inf, rel=1e-9)
        np.testing.assert_allclose(a.g, b.g, rtol=1e-6)
        np.testing.assert_allclose(a.tau, b.tau, rtol=1e-6)
    for (d_m, t_s), err in res.table3_pct.items():
        assert err == pytest.approx(pos.table3_pct[(-d_m, t_s)], rel=1e-6, abs=1e-9)


def test_eq16_flags_terms_that_cancel():
    """A G that falls in a straight line over the window (a mode far slower than the data) can
    only be fitted by a slow mode and a negative C_1 that cancel: flagged, and the flag reaches
    the calibrate warnings."""
    from bushing_ros.cli.calibrate import fit_warnings

    t = np.arange(601) * 0.1
    pf = pm.fit_prony_series(t, 1.0 - 0.5 * t / 60.0, n_terms=3)
    assert len(pf.warnings) == 1 and pf.warnings[0].startswith("terms cancel")
    assert pf.series.g_inf < 0 and max(pf.series.tau) == pytest.approx(600.0)

    class Res:
        prony = {"d": pf}

    assert fit_warnings("paper", Res, {}) == [f"Eq. 16, basis d: {pf.warnings[0]}"]
    # a clean Table 2 curve: nothing to flag
    ok = pm.fit_prony_series(t, PronySeries(1.6222, (0.0586, 0.1860), (33.9885, 2.8163))(t))
    assert ok.warnings == [] and ok.notes == []
