"""Records logged as labs log them: tests at the test rate, rests at 1 Hz. Every consumer gives
the same answers as on the constant-rate log of the same campaign; the diagnosis analyses
measured samples only (no grid, no interpolation). The noise measured on such records:
test_selection.py."""

from dataclasses import replace

import numpy as np
import pytest

from bushing_ros import synth
from bushing_ros.calibration.direct_method import calibrate_direct
from bushing_ros.calibration.paper_method import calibrate_paper
from bushing_ros.calibration.validation import model_forces, per_test_errors
from bushing_ros.diagnosis import dataset, diagnose
from bushing_ros.dynamic import measured
from bushing_ros.errors import BadInput
from bushing_ros.model import BushingState, paper_model
from bushing_ros.rig.config import RigConfig
from bushing_ros.rig.program import load_program
from bushing_ros.rig.runner import CampaignRunner
from bushing_ros.rig.timeline import render
from bushing_ros.synth import build_campaign, fast_history_specs, table1_specs

SPECS = table1_specs(amplitudes_m=(4e-3, 8e-3), rise_times_s=(2.0, 0.5)) + fast_history_specs()


def perturbed(model, factor=1.05):
    """The truth with its d-term's long-time stiffness 5 % off: a model with a smooth error."""
    t = model.terms
    r = t[0].relaxation
    return replace(model, terms=(replace(t[0], relaxation=replace(r, g_inf=r.g_inf * factor)),)
                   + t[1:])


def pair(noise_n=0.0, seed=11, rate_hz=50.0, specs=SPECS, rest_s=300.0):
    const = build_campaign(paper_model(), specs, sample_rate_hz=rate_hz, rest_s=rest_s,
                           noise_n=noise_n, seed=seed)
    mixed = build_campaign(paper_model(), specs, sample_rate_hz=rate_hz, rest_s=rest_s,
                           noise_n=noise_n, seed=seed, rest_rate_hz=1.0)
    return const, mixed


def test_diagnosis_record_holds_measured_samples_only():
    _const, mixed = pair(noise_n=0.5)
    rec = dataset.to_record(mixed, max_rate_hz=20.0)
    pos = np.searchsorted(mixed.t_ns, rec.t_ns)
    assert np.array_equal(mixed.t_ns[pos], rec.t_ns)           # every stamp was measured
    assert np.array_equal(mixed.f[pos], rec.f) and np.array_equal(mixed.d[pos], rec.d)
    rates = {r["rate_hz"]: r for r in rec.decimation if r["rate_hz"]}
    assert rates[50.0]["factor"] == 2 and rates[50.0]["analysed_hz"] == 25.0
    assert rates[1.0]["factor"] == 1 and rates[1.0]["analysed"] == rates[1.0]["samples"]
    # decimated only inside runs of one step: every analysed step is k x a logged step
    logged = set(np.diff(mixed.t_ns).tolist())
    for step in set(np.diff(rec.t_ns).tolist()):
        assert step in logged or (step % 20_000_000 == 0 and step <= 40_000_000)
    for test in mixed.tests:                        # each test whole: first and last sample
        w = rec.windows[test.id]
        assert rec.t_ns[w.start] == test.t_ns[0] and rec.t_ns[w.stop - 1] == test.t_ns[-1]


def test_stamps_that_repeat_or_go_back_are_named():
    _const, mixed = pair()
    bad = replace(mixed, t_ns=mixed.t_ns.copy())
    bad.t_ns[500] = bad.t_ns[499]
    with pytest.raises(BadInput, match="sample 500 .* repeats"):
        dataset.to_record(bad)
    bad.t_ns[500] = bad.t_ns[499] - 5
    with pytest.raises(BadInput, match="sample 500 .* goes backwards"):
        dataset.to_record(bad)


def test_validate_is_the_same_on_both_logs():
    const, mixed = pair()
    model = perturbed(paper_model())
    ec = {e.id: e.error_pct for e in per_test_errors(model, [const])}
    em = {e.id: e.error_pct for e in per_test_errors(model, [mixed])}
    assert ec.keys() == em.keys() and len(ec) == len(SPECS)
    for k in ec:
        assert em[k] == pytest.approx(ec[k], rel=1e-9)
        assert ec[k] > 0.01


def test_calibrate_paper_and_direct_agree_on_both_logs():
    specs = table1_specs(amplitudes_m=(4e-3, 6e-3, 8e-3), rise_times_s=(8.0, 2.0, 0.5))
    const, mixed = pair(noise_n=0.5, seed=3, rate_hz=10.0, specs=specs)
    assert len(mixed.t_ns) < 0.6 * len(const.t_ns)
    win = np.zeros(len(const.t_ns), dtype=bool)
    for t in const.tests:
        win[const.slice_of(t)] = True
    ft = model_forces(paper_model(), const)
    for cal in (calibrate_paper, lambda c: calibrate_direct(c, modes=2)):
        mc, mm = cal([const]).model, cal([mixed]).model
        # the tests' samples (noise included) are the same in both logs, and the memory
        # through the rests is exact at 1 Hz: the two fits are the same to far below the noise
        fc, fm = model_forces(mc, const), model_forces(mm, const)
        assert np.sqrt(np.mean((fc - fm)[win] ** 2)) < 1e-3 * 0.5
        # and each reproduces the truth's forces within the noise
        assert np.sqrt(np.mean((fm - ft)[win] ** 2)) < 0.5


def test_direct_fit_on_mixed_steps_is_filter_fast():
    """Mode columns of a mixed-rate record are filtered run by run: the direct fit's forward
    evaluations cost about what the constant-rate ones do (no per-sample Python loop)."""
    const, mixed = pair(rate_hz=10.0)
    fc, fm = calibrate_direct([const], modes=2), calibrate_direct([mixed], modes=2)
    per_c = fc.forward_time_s / len(const.t_ns)
    per_m = fm.forward_time_s / len(mixed.t_ns)
    assert per_m < 20 * per_c     # a per-sample loop is ~100x; not a timing target
    assert fm.modes == fc.modes


def test_dynamic_stiffness_is_the_same_on_both_logs():
    const, _ = synth.generate([], seed=2, rate_hz=20.0, noise_n=0.0)
    mixed, _ = synth.generate([], seed=2, rate_hz=20.0, noise_n=0.0, rest_rate_hz=1.0)
    assert len(mixed.t_ns) < 0.8 * len(const.t_ns)
    kc = measured.analyse_tests(const.tests)
    km = measured.analyse_tests(mixed.tests)
    assert len(kc) == len(km) >= 1
    for (_ra, a), (_rb, b) in zip(kc, km):
        assert b.k_star == pytest.approx(a.k_star, rel=1e-9)


def test_diagnose_gives_the_same_answer_on_both_logs():
    out = {}
    for rr in (None, 1.0):
        camp, _truth = synth.generate([], seed=4, rate_hz=20.0, noise_n=0.5,
                                          rest_rate_hz=rr)
        out[rr] = diagnose.run(camp).summary
    a, b = out[None], out[1.0]
    assert [e["name"] for e in a["effects"]] == [e["name"] for e in b["effects"]] == ["none"]
    assert b["noise_from_tests_N"] == pytest.approx(0.5, rel=0.10)
    assert a["noise_from_tests_N"] == pytest.approx(0.5, rel=0.10)
    assert b["baseline_error_pct"] == pytest.approx(a["baseline_error_pct"], rel=0.2)
    assert any(r["rate_hz"] == 1.0 for r in b["decimation"])


def test_program_rest_rate_logs_rests_slowly(tmp_path):
    prog = tmp_path / "p.yaml"
    prog.write_text("name: mixed\nsample_rate: 50 Hz\nrest: 30 s\nrest_rate: 1 Hz\nlead_in: 2 s\n"
                    "tests:\n  - {id: a, kind: ramp_hold, amplitude: 6 mm, rise_time: 1 s, "
                    "hold: 10 s}\n  - {id: b, kind: triangle, amplitude: -4 mm, rate: 2 mm/s, "
                    "cycles: 1}\n")
    program = load_program(prog)
    assert program.rest_rate_hz == 1.0
    tl = render(program)
    full = render(replace(program, rest_rate_hz=None))
    assert np.array_equal(tl.t_ns, full.t_ns) and full.logged is None
    camp = CampaignRunner(program, RigConfig(), seed=0).run_offline(paper_model()).to_campaign()
    steps = np.diff(camp.t_ns)
    assert set(steps.tolist()) >= {20_000_000, 1_000_000_000}
    assert camp.meta["rest_rate_hz"] == "1.0"
    for t in camp.tests:                                   # tests at the full rate
        assert np.all(np.diff(t.t_ns) == 20_000_000)
    assert len(camp.t_ns) < 0.5 * len(full.t_ns)
    # the model over the logged samples alone gives the recorded forces (exact at any step)
    f = BushingState(paper_model()).simulate_ns(camp.t_ns, camp.d)
    np.testing.assert_allclose(f, camp.f, rtol=1e-9, atol=1e-9 * np.max(np.abs(camp.f)))
    with pytest.raises(BadInput, match="rest_rate"):
        program.with_rest_rate(100.0)
