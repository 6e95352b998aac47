"""Campaign programs and the rig: shapes against hand values, units, errors, timing, actuator,
load cell, limits."""

import numpy as np
import pytest
import yaml

from bushing_ros.errors import BadInput
from bushing_ros.model import BushingState, paper_model
from bushing_ros.rig.actuator import SecondOrderActuator
from bushing_ros.rig.config import RigConfig, rig_config_from_dict
from bushing_ros.rig.program import load_program, program_from_dict
from bushing_ros.rig.runner import CampaignRunner
from bushing_ros.rig.timeline import render


def prog(tests, rate="10 Hz", rest="2 s", **kw):
    return program_from_dict({"name": "t", "sample_rate": rate, "rest": rest,
                              "lead_in": "1 s", "tests": tests, **kw}, source="p.yaml")


def window_d(tl, k=0):
    w = tl.windows[k]
    return tl.d_command[w.start_index:w.end_index + 1]


def test_ramp_hold_shape_and_hold_until():
    tl = render(prog([{"kind": "ramp_hold", "amplitude": "4 mm", "rise_time": "0.5 s",
                       "hold_until": "2 s"}]))
    d = window_d(tl)
    want = np.r_[np.arange(6) * 0.8e-3, np.full(15, 4e-3)]   # corner at sample 5 = 0.5 s
    np.testing.assert_allclose(d, want, rtol=0, atol=1e-18)
    w = tl.windows[0]
    assert w.meta == {"amplitude_m": 0.004, "rise_time_s": 0.5, "hold_s": 1.5,
                      "hold_until_s": 2.0}
    assert w.end_ns - w.start_ns == 2_000_000_000
    # return to zero over the rise time (5 samples), then rest at zero
    after = tl.d_command[w.end_index + 1:w.end_index + 7]
    np.testing.assert_allclose(after, [3.2e-3, 2.4e-3, 1.6e-3, 0.8e-3, 0, 0], atol=1e-18)


def test_rise_time_rounds_to_samples_and_records_actual():
    tl = render(prog([{"kind": "ramp_hold", "amplitude": -2, "rise_time": 0.26, "hold": 1}],
                     units={"displacement": "mm"}))
    w = tl.windows[0]
    assert w.meta["rise_time_s"] == pytest.approx(0.3) and w.meta["amplitude_m"] == -0.002
    assert window_d(tl)[3] == -0.002 and window_d(tl)[2] > -0.002


def test_triangle_sine_staircase_shapes():
    tl = render(prog([
        {"id": "tri", "kind": "triangle", "amplitude": "-1 mm", "rate": "5 mm/s",
         "cycles": 2},
        {"id": "sym", "kind": "triangle", "amplitude": "1 mm", "rate": "5 mm/s",
         "symmetric": True},
        {"id": "sin", "kind": "sine", "amplitude": "1 mm", "frequency": "0.5 Hz",
         "cycles": 1, "offset": "2 mm", "preload_rise_time": "1 s", "preload_hold": "1 s"},
        {"id": "st", "kind": "staircase", "levels": ["1 mm", "3 mm"], "rise_time": "0.2 s",
         "dwell": "0.3 s"}]))
    leg = [0, -0.5e-3, -1e-3, -0.5e-3, 0]
    np.testing.assert_allclose(window_d(tl, 0), leg + leg[1:], atol=1e-18)
    assert tl.windows[0].meta["rate_m_per_s"] == pytest.approx(5e-3)
    np.testing.assert_allclose(window_d(tl, 1), [0, .5e-3, 1e-3, .5e-3, 0, -.5e-3, -1e-3,
                                                 -.5e-3, 0], atol=1e-18)
    d = window_d(tl, 2)
    k = np.arange(1, 21)
    want = np.r_[0, np.arange(1, 11) * 0.2e-3, np.full(10, 2e-3),
                 2e-3 + 1e-3 * np.sin(2 * np.pi * 0.5 * 0.1 * k)]
    np.testing.assert_allclose(d, want, atol=1e-15)
    assert tl.windows[2].meta["sine_start_s"] == pytest.approx(2.0)
    np.testing.assert_allclose(window_d(tl, 3), [0, .5e-3, 1e-3, 1e-3, 1e-3, 1e-3, 2e-3,
                                                 3e-3, 3e-3, 3e-3, 3e-3], atol=1e-18)


def test_sine_lists_expand_to_blocks():
    p = prog([{"id": "s", "kind": "sine", "amplitude": ["1 mm", "2 mm"],
               "frequency": ["0.1 Hz", "1 Hz"], "cycles": 2}])
    assert [t.id for t in p.tests] == ["s_01", "s_02", "s_03", "s_04"]
    assert [(t.fields["frequency_hz"], t.fields["amplitude_m"]) for t in p.tests] == [
        (0.1, 0.001), (0.1, 0.002), (1.0, 0.001), (1.0, 0.002)]


def test_samples_kind_from_csv(tmp_path):
    (tmp_path / "h.csv").write_text("t,x\n0,0\n1,2\n2,0\n")
    (tmp_path / "p.yaml").write_text(yaml.safe_dump({
        "sample_rate": "4 Hz", "rest": "1 s", "tests": [
            {"kind": "samples", "file": "h.csv", "columns": {"time": "t", "displacement": "x"},
             "units": {"displacement": "mm"}}]}))
    tl = render(load_program(tmp_path / "p.yaml"))
    np.testing.assert_allclose(window_d(tl), np.r_[np.arange(5), np.arange(3, -1, -1)] * 0.5e-3,
                               atol=1e-18)


def test_timing_is_exact_integer_ns_and_rate_override():
    p = load_program("config/programs/smoke.yaml", sample_rate_hz=30.0)
    tl = render(p)
    assert tl.period_ns == 33_333_333 and tl.t_ns.dtype == np.int64
    assert np.all(np.diff(tl.t_ns) == tl.period_ns)
    dt = np.diff(tl.t_ns) * 1e-9
    assert np.all(dt == dt[0]) and dt[0] == tl.period_ns * 1e-9
    for w in tl.windows:
        assert tl.t_ns[w.start_index] == w.start_ns and tl.t_ns[w.end_index] == w.end_ns
        assert tl.d_command[w.start_index] == 0.0
        assert np.all(tl.test_index[w.start_index:w.end_index + 1] == w.index)
    assert np.all(tl.d_command[tl.test_index == -1][:10] == 0.0)


def test_shipped_programs():
    t1 = load_program("config/programs/paper_table1.yaml")
    assert len(t1.tests) == 30
    amps = sorted({t.fields["amplitude_m"] for t in t1.tests})
    rises = sorted({t.fields["rise_time_s"] for t in t1.tests})
    assert amps == [0.004, 0.005, 0.006, 0.007, 0.008] and rises == [0.5, 1, 2, 4, 6, 8]
    assert all(t.fields["hold_until_s"] == 120.0 and t.rest_s >= 150 for t in t1.tests)
    camp = load_program("config/programs/campaign.yaml")
    kinds = {t.kind for t in camp.tests}
    assert {"ramp_hold", "triangle", "sine", "staircase"} <= kinds and len(camp.tests) > 30
    tri_rates = {t.fields["rate_m_per_s"] for t in camp.tests if t.kind == "triangle"}
    sine_f = {t.fields["frequency_hz"] for t in camp.tests if t.kind == "sine"}
    assert len(tri_rates) >= 3 and min(sine_f) <= 0.05 and max(sine_f) >= 5
    assert any(t.kind == "ramp_hold" and t.fields["amplitude_m"] < 0 for t in camp.tests)
    assert any(t.fields.get("hold_s", 0) >= 600 for t in camp.tests)


@pytest.mark.parametrize("test,field", [
    ({"kind": "ramp_hold", "amplitude": "4 mm", "rise_time": "0 s", "hold": "1 s"},
     "rise_time"),
    ({"kind": "ramp_hold", "amplitude": "4 furlongs", "rise_time": "1 s", "hold": "1 s"},
     "amplitude"),
    ({"kind": "ramp_hold", "amplitude": "4 mm", "rise_time": "1 s"}, "hold"),
    ({"kind": "ramp_hold", "amplitude": "4 mm", "rise_time": "3 s", "hold_until": "2 s"},
     "hold_until"),
    ({"kind": "ramp_hold", "rise_time": "1 s", "hold": "1 s"}, "amplitude"),
    ({"kind": "ramp_hold", "amplitude": "4 mm", "rise_time": "1 s", "hold": "1 s",
      "colour": 3}, "colour"),
    ({"kind": "triangle", "amplitude": "1 mm", "rate": "-1 mm/s"}, "rate"),
    ({"kind": "triangle", "amplitude": "1 mm", "rate": "1 mm/s", "cycles": 1.5}, "cycles"),
    ({"kind": "sine", "amplitude": "1 mm", "frequency": "0 Hz", "cycles": 1}, "frequency"),
    ({"kind": "sine", "amplitude": [], "frequency": "1 Hz", "cycles": 1}, "amplitude"),
    ({"kind": "staircase", "levels": ["1 mm"], "rise_time": "1 s"}, "dwell"),
    ({"kind": "samples", "file": "missing.csv"}, "file"),
    ({"kind": "wobble"}, "kind"),
])
def test_invalid_fields_name_file_test_and_field(test, field):
    with pytest.raises(BadInput) as err:
        prog([{"kind": "ramp_hold", "amplitude": 1e-3, "rise_time": 1, "hold": 1},
              dict(test, id="bad")])
    msg = str(err.value)
    assert "p.yaml" in msg and "test #2 (bad)" in msg and f"'{field}" in msg
    assert "\n" not in msg


def test_invalid_program_level_and_render_errors(tmp_path):
    with pytest.raises(BadInput, match="sample_rate"):
        prog([], rate="-1 Hz")
    with pytest.raises(BadInput, match="samples per cycle"):
        render(prog([{"id": "fast", "kind": "sine", "amplitude": "1 mm",
                      "frequency": "5 Hz", "cycles": 1}]))
    (tmp_path / "x.yaml").write_text("tests: [1, 2\n")
    with pytest.raises(BadInput, match="not valid YAML"):
        load_program(tmp_path / "x.yaml")
    (tmp_path / "d.yaml").write_text(yaml.safe_dump({"tests": [
        {"id": "a", "kind": "ramp_hold", "amplitude": 1e-3, "rise_time": 1, "hold": 1}] * 2}))
    with pytest.raises(BadInput, match="unique"):
        load_program(tmp_path / "d.yaml")


def _ramp_response(t, wn, z):
    """Unit-ramp response of wn^2/(s^2 + 2 z wn s + wn^2), z < 1 (textbook closed form)."""
    t = np.maximum(t, 0.0)
    wd = wn * np.sqrt(1 - z * z)
    return (t - 2 * z / wn + np.exp(-z * wn * t) * (2 * z / wn * np.cos(wd * t)
            + (2 * z * z - 1) / wd * np.sin(wd * t)))


def test_actuator_matches_analytic_second_order_response():
    rate, T, A = 200.0, 0.1, 4e-3
    p = prog([{"kind": "ramp_hold", "amplitude": A, "rise_time": T, "hold": 1.0}],
             rate=rate)
    rig = RigConfig(actuator_natural_frequency_hz=8.0, actuator_damping_ratio=0.4)
    r = CampaignRunner(p, rig)
    w = r.windows[0]
    t = (r.t_ns - r.t_ns[w.start_index]) * 1e-9
    wn = 2 * np.pi * 8.0
    want = A / T * (_ramp_response(t, wn, 0.4) - _ramp_response(t - T, wn, 0.4))
    sl = slice(w.start_index, w.end_index + 1)
    np.testing.assert_allclose(r.d_actual[sl], want[sl], rtol=0, atol=1e-12 * A)
    assert r.d_actual[w.start_index + 20] < r.d_command[w.start_index + 20]  # it lags
    assert r.d_actual[sl].max() > A  # and overshoots at zeta = 0.4


def test_actuator_resumes_from_its_past_exactly():
    act = SecondOrderActuator(5.0, 0.7)
    u = np.sin(np.linspace(0, 7, 400))
    full = act.respond(u, 0.01)
    tail = act.respond(u[150:], 0.01, u[:150], full[:150])
    np.testing.assert_allclose(tail, full[150:], rtol=0, atol=1e-13)


def test_load_cell_noise_statistics_and_resolution():
    p = prog([{"kind": "ramp_hold", "amplitude": 1e-3, "rise_time": 1, "hold": 2000}],
             rate="10 Hz")
    r = CampaignRunner(p, RigConfig(noise_sigma_N=0.5), seed=7).run_offline(paper_model())
    e = r.f_measured - r.f_true
    n = len(e)
    assert abs(e.mean()) < 4 * 0.5 / np.sqrt(n)
    assert abs(e.std() / 0.5 - 1) < 4 / np.sqrt(2 * n)
    assert abs(np.corrcoef(e[1:], e[:-1])[0, 1]) < 4 / np.sqrt(n)
    again = CampaignRunner(p, RigConfig(noise_sigma_N=0.5), seed=7).run_offline(paper_model())
    assert np.array_equal(again.f_measured, r.f_measured)
    q = CampaignRunner(p, RigConfig(resolution_N=0.25)).run_offline(paper_model())
    np.testing.assert_array_equal(q.f_measured, 0.25 * np.round(q.f_true / 0.25))
    assert np.max(np.abs(q.f_measured - q.f_true)) <= 0.125


def test_stroke_limit_refuses_before_running():
    p = prog([{"id": "ok", "kind": "ramp_hold", "amplitude": "4 mm", "rise_time": 1, "hold": 1},
              {"id": "too_far", "kind": "triangle", "amplitude": "-9 mm", "rate": "9 mm/s"}])
    with pytest.raises(BadInput, match="test too_far.*stroke limit"):
        CampaignRunner(p, RigConfig(stroke_limit_m=8.5e-3))


def test_force_limit_aborts_one_test_and_the_campaign_goes_on():
    p = prog([{"id": "small", "kind": "ramp_hold", "amplitude": "2 mm", "rise_time": 1,
               "hold": 5},
              {"id": "big", "kind": "ramp_hold", "amplitude": "8 mm", "rise_time": 2,
               "hold": 5},
              {"id": "after", "kind": "ramp_hold", "amplitude": "2 mm", "rise_time": 1,
               "hold": 5}], rest="60 s")
    model = paper_model()
    rig = RigConfig(force_limit_N=60.0, abort_return_time_s=0.5)
    offline = CampaignRunner(p, rig).run_offline(model)
    # the same campaign pulled sample by sample, as the DDS rig does, with 3 in flight
    pulled = CampaignRunner(p, rig)
    state, last, pending = BushingState(model), None, []
    for s in pulled:
        dt = 0.0 if last is None else (s.t_ns - last) * 1e-9
        last = s.t_ns
        pending.append((s, state.step_dt(dt, s.d_actual)))
        if len(pending) > 3:
            pulled.record(*pending.pop(0))
    for item in pending:
        pulled.record(*item)
    for r in (offline, pulled):
        small, big, after = r.windows
        assert not small.aborted and big.aborted and not after.aborted
        assert "force limit" in big.abort_reason
        i = big.end_index
        assert abs(r.f_measured[i]) > 60 and np.all(np.abs(r.f_measured[big.start_index:i]) <= 60)
        assert r.d_command[i] < 8e-3  # aborted during the ramp
        assert after.end_index - after.start_index == 60  # ran in full
        assert np.all(r.d_command[after.start_index - 5:after.start_index] == 0.0)
        assert r.done
    # the offline abort takes effect at once, the pulled one 3 samples late
    i = offline.windows[1].end_index
    assert pulled.windows[1].end_index == i
    assert offline.d_command[i + 1] < offline.d_command[i]
    assert np.array_equal(pulled.d_command[i + 1:i + 4], offline.timeline.d_command[i + 1:i + 4])
    c = offline.to_campaign()
    assert [t.id for t in c.tests] == ["small", "big", "after"] and c.tests[1].aborted


def test_rig_config_file_fields():
    rig = rig_config_from_dict({"actuator": {"natural_frequency": "15 Hz",
                                             "damping_ratio": 0.6},
                                "load_cell": {"noise_sigma": "0.2 N", "resolution": "10 mN"},
                                "limits": {"stroke": "25 mm", "force": "1.5 kN"}})
    assert (rig.actuator_natural_frequency_hz, rig.actuator_damping_ratio) == (15.0, 0.6)
    assert (rig.noise_sigma_N, rig.resolution_N) == (0.2, 0.01)
    assert (rig.stroke_limit_m, rig.force_limit_N) == (0.025, 1500.0)
    with pytest.raises(BadInput, match="limits.force"):
        rig_config_from_dict({"limits": {"force": "-1 N"}}, "rig.yaml")
    assert RigConfig().actuator is None and RigConfig().load_cell.ideal


def test_offline_blocks_equal_one_vectorised_pass():
    tl = render(load_program("config/programs/smoke.yaml"))
    model = paper_model()
    dt = np.r_[0.0, np.diff(tl.t_ns) * 1e-9]
    whole = BushingState(model).simulate_dt(dt, tl.d_command)
    for block in (7, 100, 10_000):
        r = CampaignRunner(tl).run_offline(model, block=block)
        assert np.array_equal(r.f_measured, whole)
