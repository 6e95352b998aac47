"""Measured K*, delta of sine tests: a simulated campaign with load-cell noise, read back."""

import dataclasses

import numpy as np
import pytest
from scipy import stats

from bushing_ros.dynamic import linearised as lin
from bushing_ros.dynamic import measured
from bushing_ros.errors import BadInput
from bushing_ros.model import paper_model
from bushing_ros.rig.config import RigConfig
from bushing_ros.rig.program import program_from_dict
from bushing_ros.rig.runner import simulate_campaign

NOISE_N = 0.05


def _program(tests, rate="200 Hz"):
    return program_from_dict({"name": "dyn", "sample_rate": rate, "rest": "100 s",
                              "tests": tests})


@pytest.fixture(scope="module")
def model():
    return paper_model()


@pytest.fixture(scope="module")
def campaign(model):
    prog = _program([
        {"id": "free", "kind": "sine", "amplitude": ["0.2 mm", "1 mm"],
         "frequency": ["0.2 Hz", "1 Hz", "5 Hz"], "cycles": 10},
        {"id": "pre", "kind": "sine", "amplitude": ["0.1 mm", "0.5 mm"],
         "frequency": ["0.2 Hz", "1 Hz", "5 Hz"], "cycles": 10, "offset": "4 mm",
         "preload_rise_time": "2 s", "preload_hold": "200 s"},
        {"id": "ramp", "kind": "ramp_hold", "amplitude": "2 mm", "rise_time": "1 s",
         "hold": "5 s"}])
    return simulate_campaign(prog, model, RigConfig(noise_sigma_N=NOISE_N), seed=7).to_campaign()


def _z_scores(model, results):
    zs = []
    for rec, est in results:
        k = lin.harmonic_stiffness(model, est.frequency_hz, est.amplitude_m, est.offset_m,
                                   dt_s=measured.sample_period_s(rec))
        zs.append(((est.k_abs - abs(k)) / est.k_abs_u,
                   (est.delta - np.angle(k)) / est.delta_u, est.cycles_used))
    return zs


def test_recovered_within_reported_uncertainty(model, campaign):
    results = measured.analyse_tests(campaign.tests)
    assert [r.id for r, _ in results] == [t.id for t in campaign.tests if t.kind == "sine"]
    zs = _z_scores(model, results)
    for (rec, est), (zk, zd, n) in zip(results, zs):
        assert est.cycles_used == 8 and est.cycles_skipped == 2
        assert est.frequency_hz == rec.meta["frequency_hz"]
        assert est.amplitude_m == pytest.approx(rec.meta["amplitude_m"], rel=1e-3)
        assert est.offset_m == pytest.approx(rec.meta["offset_m"], abs=1e-7)
        # expanded uncertainty: Student t at 99 % for n - 1 degrees of freedom
        k99 = stats.t.ppf(0.995, n - 1)
        assert abs(zk) < k99 and abs(zd) < k99, (rec.id, zk, zd)
    # the uncertainties are honest, neither inflated nor too small (t with 7 dof: rms 1.18)
    rms = np.sqrt(np.mean(np.array([z[:2] for z in zs]) ** 2))
    assert 0.5 < rms < 2.0
    pre = [est for rec, est in results if rec.meta["offset_m"] > 0]
    assert all(e.k_abs_u / e.k_abs < 2e-3 for e in pre)
    # and near what white noise alone allows: sigma sqrt(2/N) per cycle over |F1| (a fit that
    # is nearly collinear, e.g. a parabola beside cos(wt) over one cycle, inflates it ~25x)
    for rec, est in results:
        per_cycle = 1.0 / (est.frequency_hz * measured.sample_period_s(rec))
        ideal = NOISE_N * np.sqrt(2.0 / per_cycle) / (est.k_abs * est.amplitude_m)
        ideal /= np.sqrt(est.cycles_used)
        assert 0.3 < est.delta_u / ideal < 3.0, (rec.id, est.delta_u / ideal)
        assert 0.3 < est.k_abs_u / est.k_abs / ideal < 3.0, rec.id


def test_sine_found_without_metadata(model, campaign):
    """A log without test records: the sine located from the displacement signal alone."""
    bare = [dataclasses.replace(t, meta={}) for t in campaign.tests if t.kind == "sine"]
    for rec, est in zip(bare, [measured.analyse_test(r) for r in bare]):
        full = campaign.test(rec.id)
        assert est.frequency_hz == pytest.approx(full.meta["frequency_hz"], rel=1e-3)
        lay = measured.locate_sine(rec)
        assert lay.t_start_s == pytest.approx(full.meta["sine_start_s"],
                                              abs=0.02 / est.frequency_hz)
        assert lay.cycles == 10
    zs = _z_scores(model, list(zip(bare, [measured.analyse_test(r) for r in bare])))
    for zk, zd, n in zs:
        k99 = stats.t.ppf(0.995, n - 1)
        assert abs(zk) < k99 and abs(zd) < k99


def test_prediction_beside_measurement(model, campaign):
    rec = campaign.test("pre_04")
    est = measured.analyse_test(rec)
    k = measured.predict(model, est.frequency_hz, est.amplitude_m, est.offset_m,
                         measured.sample_period_s(rec))
    assert abs(abs(k) - est.k_abs) < 4 * est.k_abs_u
    assert measured.prediction_method(model) == "harmonic"


def test_too_few_steady_cycles(model):
    prog = _program([{"id": "short", "kind": "sine", "amplitude": "1 mm",
                      "frequency": "1 Hz", "cycles": 2}], rate="100 Hz")
    camp = simulate_campaign(prog, model).to_campaign(source="short.mcap")
    with pytest.raises(BadInput, match=r"short\.mcap: test short: 1 steady cycle"):
        measured.analyse_tests(camp.tests, source="short.mcap")
    # with no start-up cycle skipped, 2 steady cycles are enough
    assert measured.analyse_tests(camp.tests, skip_cycles=0)[0][1].cycles_used == 2


def test_log_without_sine_tests(model, campaign):
    ramps = [t for t in campaign.tests if t.kind != "sine"]
    with pytest.raises(BadInput, match=r"camp\.mcap: no sine tests \(kinds found: ramp_hold\)"):
        measured.analyse_tests(ramps, source="camp.mcap")
