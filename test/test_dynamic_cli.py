"""End to end: `bushing simulate` a sine campaign into MCAP, then `bushing dynamic` on the file."""

import csv
import json

import numpy as np
import pytest
from matplotlib import image as mpimg

from bushing_ros.dynamic import linearised as lin
from bushing_ros.model import paper_model
from bushing_ros.paths import default_params

PROGRAM = """\
name: dyn_e2e
sample_rate: 100 Hz
rest: 40 s
tests:
  - {id: free, kind: sine, amplitude: 1 mm, frequency: [0.5 Hz, 2 Hz], cycles: 6}
  - {id: pre, kind: sine, amplitude: [0.2 mm, 0.5 mm], frequency: [0.5 Hz, 2 Hz], cycles: 6,
     offset: 4 mm, preload_rise_time: 2 s, preload_hold: 120 s}
  - {id: ramp, kind: ramp_hold, amplitude: 2 mm, rise_time: 1 s, hold: 2 s}
"""
RIG = "load_cell: {noise_sigma: 0.02 N}\n"


def _run(processes, *args, timeout=120):
    proc = processes.python("bushing_ros", *map(str, args))
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err


def _simulate(processes, tmp_path, program, name, rig=None):
    prog = tmp_path / f"{name}.yaml"
    prog.write_text(program)
    log = tmp_path / f"{name}.mcap"
    extra = []
    if rig:
        (tmp_path / "rig.yaml").write_text(rig)
        extra = ["--rig", tmp_path / "rig.yaml"]
    rc, out, err = _run(processes, "simulate", "--program", prog, "-o", log, *extra)
    assert rc == 0, err
    return log


@pytest.fixture(scope="module")
def e2e(tmp_path_factory):
    from conftest import ProcessGroup

    group = ProcessGroup()
    tmp = tmp_path_factory.mktemp("dyn")
    try:
        log = _simulate(group, tmp, PROGRAM, "campaign", RIG)
        report = tmp / "report"
        rc, out, err = _run(group, "dynamic", log, "--params", default_params(),
                            "--json", "--report", report)
    finally:
        group.close()
    return rc, out, err, report, log


def test_dynamic_json_against_model(e2e):
    rc, out, err, report, log = e2e
    assert rc == 0, err
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["prediction"] == "harmonic" and summary["by_simulation"] == []
    rows = summary["tests"]
    assert [r["id"] for r in rows] == ["free_01", "free_02", "pre_01", "pre_02", "pre_03",
                                       "pre_04"]
    model = paper_model()
    for r in rows:
        assert r["cycles_used"] == 4 and r["cycles_skipped"] == 2
        k = lin.harmonic_stiffness(model, r["frequency_hz"], r["amplitude_mm"] * 1e-3,
                                   r["offset_mm"] * 1e-3, dt_s=0.01)
        assert r["model_K_abs_N_per_mm"] == pytest.approx(abs(k) * 1e-3, rel=1e-9)
        # 99 % Student-t factor for 3 degrees of freedom: 5.84
        assert abs(r["K_abs_N_per_mm"] - abs(k) * 1e-3) < 5.84 * r["K_abs_u_N_per_mm"]
        assert abs(r["delta_deg"] - np.degrees(np.angle(k))) < 5.84 * r["delta_u_deg"]
    assert "pre_04" in out.split("{")[0]  # the human table precedes the JSON line


def test_datasheet_csv(e2e):
    rc, out, err, report, log = e2e
    summary = json.loads(out.strip().splitlines()[-1])
    with open(summary["csv"], newline="") as fh:
        table = list(csv.DictReader(fh))
    assert [(r["offset_mm"], r["frequency_hz"]) for r in table] == [
        ("0", "0.5"), ("0", "2"), ("4", "0.5"), ("4", "2")]
    by_id = {r["id"]: r for r in summary["tests"]}
    assert float(table[3]["K_abs_N_per_mm@A=0.5mm"]) == pytest.approx(
        by_id["pre_04"]["K_abs_N_per_mm"], rel=1e-5)
    assert float(table[1]["delta_deg@A=1mm"]) == pytest.approx(
        by_id["free_02"]["delta_deg"], rel=1e-5)
    assert table[0]["K_abs_N_per_mm@A=0.2mm"] == ""  # no free test at 0.2 mm
    with open(summary["tests_csv"], newline="") as fh:
        assert len(list(csv.DictReader(fh))) == 6


def test_report_pngs_valid_and_not_blank(e2e):
    rc, out, err, report, log = e2e
    summary = json.loads(out.strip().splitlines()[-1])
    assert {p.rsplit("/", 1)[-1] for p in summary["figures"]} == {
        "dynamic_stiffness.png", "amplitude_dependence.png", "hysteresis_loops.png"}
    for path in summary["figures"]:
        with open(path, "rb") as fh:
            assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
        img = mpimg.imread(path)
        assert img.shape[0] > 300 and img.shape[1] > 300
        rgb = img[..., :3].reshape(-1, 3)
        assert rgb.std() > 0.05                                 # not a blank canvas
        assert len(np.unique((rgb * 255).astype(int), axis=0)) > 50  # lines, markers, text
    assert (report / "dynamic.md").read_text().count("| pre_0") == 4


def test_bad_input_messages(processes, tmp_path):
    ramps = _simulate(processes, tmp_path, "name: r\nsample_rate: 20 Hz\nrest: 1 s\ntests:\n"
                      "  - {id: r1, kind: ramp_hold, amplitude: 1 mm, rise_time: 1 s, "
                      "hold: 1 s}\n", "ramps")
    rc, out, err = _run(processes, "dynamic", ramps)
    assert rc == 2
    assert err.strip().count("\n") == 0 and "Traceback" not in err
    assert f"{ramps}: no sine tests" in err
    short = _simulate(processes, tmp_path, "name: s\nsample_rate: 50 Hz\nrest: 1 s\ntests:\n"
                      "  - {id: s1, kind: sine, amplitude: 1 mm, frequency: 1 Hz, cycles: 2}\n",
                      "short")
    rc, out, err = _run(processes, "dynamic", short)
    assert rc == 2 and err.strip().count("\n") == 0
    assert "test s1: 1 steady cycle(s)" in err and "at least 2" in err
    rc, out, err = _run(processes, "dynamic", short, "--skip-cycles", "0", "--json")
    assert rc == 0, err
    assert json.loads(out.strip().splitlines()[-1])["tests"][0]["cycles_used"] == 2
