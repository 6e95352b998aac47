"""`bushing calibrate` and `bushing validate` end to end on real MCAP campaigns written by
`bushing simulate`, the report files, exit codes, and the calibrated file run in bushing_node
over DDS."""

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import LAB_CSV_COLUMNS, LAB_CSV_UNITS, ProcessGroup, write_lab_csv

from bushing_ros.model.params import load_model, read_ros_params_yaml
from bushing_ros.model.pipkin_rogers import BushingState, paper_model

ROOT = Path(__file__).resolve().parent.parent
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _run(processes, *args, timeout=300):
    """The `bushing` tool as a process of its own."""
    proc = processes.python("bushing_ros", *map(str, args))
    out, err = proc.communicate(timeout=timeout)
    return proc.returncode, out, err


def _main(capsys, *args):
    """The same entry point in this process (saves an interpreter start per call)."""
    from bushing_ros.cli import main

    capsys.readouterr()
    rc = main([str(a) for a in args])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


@pytest.fixture(scope="module")
def table1_mcap(tmp_path_factory):
    path = tmp_path_factory.mktemp("logs") / "table1.mcap"
    group = ProcessGroup()
    try:
        proc = group.python("bushing_ros", "simulate", "--program",
                            str(ROOT / "config" / "programs" / "paper_table1.yaml"),
                            "--rate", "20", "-o", str(path), "--json")
        out, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err
    finally:
        group.close()
    return path


def test_paper_cli_round_trip_params_file_and_report(processes, table1_mcap, tmp_path):
    params, rep = tmp_path / "paper.yaml", tmp_path / "report"
    rc, out, err = _run(processes, "calibrate", table1_mcap, "-o", params, "--method", "paper",
                        "--report", rep, "--json")
    assert rc == 0, err
    s = json.loads(out.strip().splitlines()[-1])
    for key in ("params", "method", "tests_used", "E1_pct", "E3_pct", "table3_pct", "modes"):
        assert key in s
    assert s["method"] == "paper" and len(s["tests_used"]) == 30
    assert s["E1_pct"] < 0.1 and s["E3_pct"] < 0.1
    cells = [v for row in s["table3_pct"].values() for v in row.values()]
    assert len(cells) == 30 and max(cells) < 0.5
    assert set(s["table3_pct"]) == {"4", "5", "6", "7", "8"}
    assert s["modes"] == {"d": 2, "d3": 2}
    # the file loads, carries its provenance, and is Table 2 (g within 1 %, tau within 2 %)
    text = params.read_text()
    assert text.startswith("# Calibrated by `bushing calibrate --method paper`")
    assert read_ros_params_yaml(params)["calibration.tests_used"] == s["tests_used"]
    model = load_model(params)
    for fit, true in zip(model.terms, paper_model().terms):
        np.testing.assert_allclose(fit.relaxation.g, true.relaxation.g, rtol=0.01)
        np.testing.assert_allclose(fit.relaxation.tau, true.relaxation.tau, rtol=0.02)
    # report: every figure a real, non-blank PNG, and named in report.md
    import matplotlib.image as mpimg

    pngs = sorted(rep.glob("*.png"))
    names = {p.name for p in pngs}
    assert {"fig3_extrapolation.png", "fig6_relaxation.png", "fig7_coefficients.png",
            "residuals.png", "table3_heatmap.png", "force_d8mm.png"} <= names
    md = (rep / "report.md").read_text()
    for p in pngs:
        assert p.read_bytes()[:8] == PNG_MAGIC
        img = mpimg.imread(p)
        assert img.shape[0] > 200 and img.shape[1] > 300
        assert float(np.std(img[..., :3])) > 0.02          # not a blank canvas
        assert f"({p.name})" in md
    assert "Table 3" in md and "d4mm_T8s" in md and str(table1_mcap) in md


def test_direct_cli_held_out_and_validate(capsys, table1_mcap, tmp_path):
    params = tmp_path / "direct.yaml"
    fit_ids = [f"d{d}mm_T{t}s" for d in (4, 5, 6, 7, 8) for t in ("8", "4", "1", "0p5")]
    rc, out, err = _main(capsys, "calibrate", table1_mcap, "-o", params, "--method",
                         "direct", "--modes", "2", "--tests", ",".join(fit_ids), "--json")
    assert rc == 0, err
    s = json.loads(out.strip().splitlines()[-1])
    assert s["method"] == "direct" and s["modes"] == {"d": 2, "d3": 2}
    assert sorted(s["tests_used"]) == sorted(fit_ids)
    assert s["forward_time_s"] > 0
    model = load_model(params)
    for fit, true in zip(model.terms, paper_model().terms):
        assert fit.relaxation.g_inf == pytest.approx(true.relaxation.g_inf, rel=1e-3)
        np.testing.assert_allclose(fit.relaxation.g, true.relaxation.g, rtol=1e-3)
        np.testing.assert_allclose(fit.relaxation.tau, true.relaxation.tau, rtol=5e-3)

    rc, out, err = _main(capsys, "validate", "--params", params, table1_mcap, "--json")
    assert rc == 0, err
    v = json.loads(out.strip().splitlines()[-1])
    assert v["overall_error_pct"] < 0.01
    assert v["heldout_error_pct"] is not None and v["heldout_error_pct"] < 0.01
    assert len(v["tests"]) == 30
    in_fit = {t["id"] for t in v["tests"] if t["in_fit"]}
    assert in_fit == set(fit_ids)
    assert all(set(t) >= {"id", "kind", "error_pct", "in_fit"} for t in v["tests"])
    # --fit-tests overrides what the file says
    rc, out, _ = _main(capsys, "validate", "--params", ROOT / "config" / "table2_axial.yaml",
                       table1_mcap, "--fit-tests", "d4mm_T8s", "--json")
    v = json.loads(out.strip().splitlines()[-1])
    assert rc == 0 and v["heldout_error_pct"] < 1e-6 and v["overall_error_pct"] < 1e-6


def test_bad_input_exits_2_saying_what_is_missing(processes, capsys, table1_mcap, tmp_path):
    out_p = tmp_path / "x.yaml"
    two_rise = ",".join(f"d{d}mm_T{t}s" for d in (4, 8) for t in ("8", "4"))
    cases = [
        (["calibrate", table1_mcap, "-o", out_p, "--tests", two_rise], "3 or more rise times"),
        (["calibrate", tmp_path / "missing.mcap", "-o", out_p], "missing.mcap"),
        (["calibrate", table1_mcap, "-o", out_p, "--that-grid", "0:60"], "--that-grid"),
        (["calibrate", table1_mcap, "-o", out_p, "--basis", "d,q9"], "unknown basis"),
        (["validate", "--params", tmp_path / "nope.yaml", table1_mcap], "nope.yaml"),
    ]
    for i, (args, needle) in enumerate(cases):
        # the first as a real process (exit status), the rest through the same entry point
        rc, out, err = _run(processes, *args) if i == 0 else _main(capsys, *args)
        assert rc == 2, (args, err)
        assert needle in err and "Traceback" not in err
        assert len(err.strip().splitlines()) == 1
    assert not out_p.exists()


def test_calibrate_and_validate_a_csv_as_the_mcap(capsys, table1_mcap, tmp_path):
    # the same campaign as CSV, rests as rows without a test id: in SI the calibration is the
    # MCAP's bit for bit; as another lab's CSV (own columns, ';', ms/mm/kN) the tests and their
    # ramp-hold timing come out the same and the parameters to the fit's conditioning
    from bushing_ros.logs import read_logs

    mcap = read_logs([table1_mcap])
    si = write_lab_csv(mcap, tmp_path / "si.csv", si=True)
    lab = write_lab_csv(mcap, tmp_path / "lab.csv")
    opts = ["--columns", LAB_CSV_COLUMNS, "--units", LAB_CSV_UNITS]
    from_csv = read_logs([lab], columns=LAB_CSV_COLUMNS, units=LAB_CSV_UNITS)
    assert [t.id for t in from_csv.tests] == [t.id for t in mcap.tests]
    np.testing.assert_array_equal(from_csv.t_ns - from_csv.t_ns[0], mcap.t_ns - mcap.t_ns[0])
    np.testing.assert_allclose(from_csv.d, mcap.d, rtol=1e-15, atol=0)
    np.testing.assert_allclose(from_csv.f, mcap.f, rtol=1e-15, atol=1e-15)
    for a, b in zip(from_csv.tests, mcap.tests):
        assert a.kind == b.kind == "ramp_hold" and a.meta["found_from_signal"]
        for key in ("amplitude_m", "rise_time_s", "hold_s"):
            assert a.meta[key] == pytest.approx(b.meta[key], rel=1e-12), (a.id, key)

    summaries, models = {}, {}
    for name, log, extra in (("mcap", table1_mcap, []), ("si", si, []), ("lab", lab, opts)):
        rc, out, err = _main(capsys, "calibrate", log, *extra, "-o", tmp_path / f"{name}.yaml",
                             "--json")
        assert rc == 0, err
        summaries[name] = json.loads(out.strip().splitlines()[-1])
        models[name] = load_model(tmp_path / f"{name}.yaml")
    for key in ("tests_used", "E1_pct", "E3_pct", "table3_pct", "modes"):
        assert summaries["si"][key] == summaries["mcap"][key], key
    assert models["si"].terms == models["mcap"].terms
    # mm and kN round d and f by an ulp, which moves measured hold starts by an ulp (18 of the
    # 30 tests) and the sample window edges with them; the exponential fit amplifies that to
    # ~1e-8 relative in g and tau (measured 2.6e-8)
    assert summaries["lab"]["tests_used"] == summaries["mcap"]["tests_used"]
    for a, b in zip(models["lab"].terms, models["mcap"].terms):
        np.testing.assert_allclose(a.relaxation.g, b.relaxation.g, rtol=1e-6)
        np.testing.assert_allclose(a.relaxation.tau, b.relaxation.tau, rtol=1e-6)
        assert a.relaxation.g_inf == pytest.approx(b.relaxation.g_inf, rel=1e-6)
    rc, out, err = _main(capsys, "validate", lab, *opts, "--params", tmp_path / "lab.yaml",
                         "--json")
    assert rc == 0, err
    s = json.loads(out.strip().splitlines()[-1])
    assert len(s["tests"]) == 30 and s["overall_error_pct"] < 0.1


def test_calibrated_params_run_in_bushing_node_over_dds(processes, capsys, table1_mcap,
                                                        tmp_path):
    pytest.importorskip("rclpy")
    from ros_peer import Peer, private_context

    params = tmp_path / "paper.yaml"
    rc, _, err = _main(capsys, "calibrate", table1_mcap, "-o", params)
    assert rc == 0, err
    model = load_model(params)
    node = processes.start([sys.executable, "-m", "bushing_ros.nodes.bushing_node",
                            "--ros-args", "--params-file", str(params)])
    t0 = 1_700_000_000 * 10**9
    stamps = [t0 + i * 50_000_000 for i in range(60)]          # 20 Hz, 3 s
    ds = [min(i * 0.05 / 0.5, 1.0) * 6e-3 for i in range(60)]    # 6 mm ramp in 0.5 s
    with private_context() as context:
        peer = Peer(context, depth=200)
        try:
            peer.connect()
            got = [peer.exchange(s, d) for s, d in zip(stamps, ds)]
        finally:
            peer.close()
    state = BushingState(model)
    ref = [state.step_dt(0.0 if i == 0 else (stamps[i] - stamps[i - 1]) * 1e-9, d)
           for i, d in enumerate(ds)]
    np.testing.assert_array_equal(got, ref)   # the calibrated forces
    assert max(abs(f) for f in got) > 500.0
    assert node.poll() is None
