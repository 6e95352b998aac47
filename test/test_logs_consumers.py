"""Each consumer on the same campaign as labs record it: metadata-rich single file, a bag
directory of 3 split files, a log without test records, a mixed-rate log without records.
The answers agree (identically for the bag; within the noise for the others)."""

import json

import numpy as np
import pytest
from mixed_rate import mixed_rate

from bushing_ros.cli import main
from bushing_ros.logs.bag_dirs import write_bag
from bushing_ros.logs.mcap_io import write_campaign_file
from bushing_ros.model import paper_model
from bushing_ros.paths import default_params
from bushing_ros.rig.config import RigConfig
from bushing_ros.rig.program import program_from_dict
from bushing_ros.rig.runner import simulate_campaign

PROGRAM = {"name": "labs", "sample_rate": "50 Hz", "rest": "60 s", "tests": [
    {"id": "up", "kind": "ramp_hold", "amplitude": "4 mm", "rise_time": "1 s", "hold": "30 s"},
    {"id": "tri", "kind": "triangle", "amplitude": "-3 mm", "rate": "3 mm/s", "cycles": 2},
    {"id": "free", "kind": "sine", "amplitude": "1 mm", "frequency": "1 Hz", "cycles": 8},
    {"id": "pre", "kind": "sine", "amplitude": "0.5 mm", "frequency": "2 Hz", "cycles": 10,
     "offset": "3 mm", "preload_rise_time": "2 s", "preload_hold": "20 s"}]}


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("consumers")
    r = simulate_campaign(program_from_dict(PROGRAM), paper_model(),
                          RigConfig(noise_sigma_N=0.5), seed=9)
    c = r.to_campaign()
    paths = {"records": tmp / "records.mcap", "bag": tmp / "bag", "bare": tmp / "bare.mcap",
             "mixed": tmp / "mixed.mcap"}
    write_campaign_file(paths["records"], c, windows=r.windows, meta=r.campaign_meta())
    assert len(write_bag(paths["bag"], c, r.windows, split_tests=2,
                         meta=r.campaign_meta())) == 2
    write_campaign_file(paths["bare"], c, windows=[])
    write_campaign_file(paths["mixed"], mixed_rate(c, r.windows, 1.0), windows=[])
    return paths


def _json(capsys, *argv):
    assert main([str(a) for a in argv] + ["--json"]) == 0
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_dynamic_on_every_record_layout(logs, capsys):
    ref = _json(capsys, "dynamic", logs["records"])["tests"]
    assert [t["id"] for t in ref] == ["free", "pre"]
    bag = _json(capsys, "dynamic", logs["bag"])["tests"]
    assert bag == ref
    for name in ("bare", "mixed"):
        got = _json(capsys, "dynamic", logs[name])["tests"]
        assert len(got) == 2, name
        for a, b in zip(got, ref):
            assert a["frequency_hz"] == pytest.approx(b["frequency_hz"], rel=1e-9)
            assert a["offset_mm"] == pytest.approx(b["offset_mm"], abs=1e-9)
            assert a["cycles_used"] == b["cycles_used"]
            # the same samples: the same K* (the sine is found where the program put it)
            assert a["K_abs_N_per_mm"] == pytest.approx(b["K_abs_N_per_mm"], rel=1e-9)
            assert a["delta_deg"] == pytest.approx(b["delta_deg"], abs=1e-9)


def test_validate_on_every_record_layout(logs, capsys):
    params = default_params()
    ref = _json(capsys, "validate", logs["records"], "--params", params)
    bag = _json(capsys, "validate", logs["bag"], "--params", params)
    assert bag["tests"] == ref["tests"] and bag["overall_error_pct"] == ref["overall_error_pct"]
    bare = _json(capsys, "validate", logs["bare"], "--params", params)
    assert [t["kind"] for t in bare["tests"]] == [t["kind"] for t in ref["tests"]]
    np.testing.assert_allclose([t["error_pct"] for t in bare["tests"]],
                               [t["error_pct"] for t in ref["tests"]], rtol=1e-9)


def _params(path):
    from bushing_ros.model.params import load_model

    m = load_model(path)
    return {t.basis_name: (t.relaxation.g_inf, t.relaxation.g, t.relaxation.tau)
            for t in m.terms}


def test_direct_calibration_on_every_record_layout(logs, capsys, tmp_path):
    """The direct fit sees the same samples in the bag and in the bare log (records change
    only the test list, which it does not use); the mixed-rate log keeps 1 rest sample in 50,
    so its parameters agree within the fit's own uncertainty."""
    got = {}
    for name in ("records", "bag", "bare", "mixed"):
        out = tmp_path / f"{name}.yaml"
        s = _json(capsys, "calibrate", logs[name], "--method", "direct", "-o", out)
        got[name] = (s, _params(out))
    assert got["bag"][1] == got["records"][1]
    assert got["bare"][1] == got["records"][1]
    ref = got["records"][1]
    for basis, (g_inf, g, _tau) in got["mixed"][1].items():
        assert g_inf == pytest.approx(ref[basis][0], rel=0.02), basis
        assert len(g) == len(ref[basis][1]), basis


def test_diagnosis_on_every_record_layout(logs, capsys, tmp_path):
    """A Table-2 bushing with 0.5 N of load-cell noise: no effect named, whatever the layout;
    the noise is measured from the samples as recorded (0.5 N within 10 %)."""
    for name in ("records", "bag", "bare", "mixed"):
        s = _json(capsys, "diagnose", logs[name], "-o", tmp_path / f"{name}.yaml", "--quiet")
        named = [e["name"] for e in s["effects"]
                 if e["name"] not in ("none", "inconclusive", "unexplained")]
        assert named == [], (name, s["verdict"])
        assert s["noise_from_tests_N"] == pytest.approx(0.5, rel=0.1), name
