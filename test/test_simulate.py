"""`bushing simulate` and `bushing replay` as processes: forces equal the core bit for bit,
replay differences, JSON summaries, exit codes."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
from conftest import CONTRACT_CHECKER, LAB_CSV_COLUMNS, LAB_CSV_UNITS, write_lab_csv
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from bushing_ros.logs.mcap_io import read_campaign
from bushing_ros.model import BushingState, paper_model
from bushing_ros.model.params import load_model, write_params_file
from bushing_ros.rig.program import load_program
from bushing_ros.rig.timeline import render

ROOT = Path(__file__).resolve().parent.parent
SMOKE = ROOT / "config/programs/smoke.yaml"


def bushing(*args, env=None):
    out = subprocess.run([sys.executable, "-m", "bushing_ros", *map(str, args)],
                         capture_output=True, text=True, cwd=str(ROOT), timeout=300,
                         env=env)
    return out


def decoded_forces(path, topic="/force"):
    out = []
    with open(path, "rb") as fh:
        for _, _, msg, dec in make_reader(fh, decoder_factories=[DecoderFactory()]
                                          ).iter_decoded_messages(topics=[topic]):
            out.append((msg.log_time, dec.wrench.force.x))
    return np.array([t for t, _ in out], dtype=np.int64), np.array([f for _, f in out])


def test_simulate_forces_equal_the_core_sample_by_sample(tmp_path):
    out_path = tmp_path / "sim.mcap"
    res = bushing("simulate", "--program", SMOKE, "--rate", 40, "-o", out_path, "--json")
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout.strip().splitlines()[-1])
    tl = render(load_program(SMOKE, sample_rate_hz=40))
    assert summary["output"] == str(out_path) and summary["samples"] == len(tl)
    assert summary["tests"] == 3
    # the reference: the core's scalar step_dt with dt from integer stamps, as the node does
    model = load_model(ROOT / "config/table2_axial.yaml")
    state, last, ref = BushingState(model), None, []
    for t_ns, d in zip(tl.t_ns.tolist(), tl.d_command.tolist()):
        ref.append(state.step_dt(0.0 if last is None else (t_ns - last) * 1e-9, d))
        last = t_ns
    t, f = decoded_forces(out_path)
    assert np.array_equal(t, tl.t_ns)
    assert np.array_equal(f, np.array(ref))  # bit for bit
    # and the core's vectorised path over the whole timeline
    dt = np.r_[0.0, np.diff(tl.t_ns) * 1e-9]
    assert np.array_equal(f, BushingState(model).simulate_dt(dt, tl.d_command))
    check = subprocess.run([sys.executable, str(CONTRACT_CHECKER),
                            str(out_path), "--require-test-records"], capture_output=True,
                           text=True, timeout=60)
    assert check.returncode == 0, check.stdout


def test_replay_difference_zero_for_same_params_and_positive_for_changed(tmp_path):
    sim = tmp_path / "sim.mcap"
    assert bushing("simulate", "--program", SMOKE, "-o", sim).returncode == 0
    same = bushing("replay", sim, "-o", tmp_path / "same.mcap", "--json")
    assert same.returncode == 0, same.stderr
    s = json.loads(same.stdout.strip().splitlines()[-1])
    assert s["max_abs_diff_N"] == 0.0 and s["samples"] == 623 and s["tests"] == 3
    base = paper_model()
    t0 = base.terms[0]
    stiffer = type(base)(terms=(type(t0)(t0.basis_name, type(t0.relaxation)(
        t0.relaxation.g_inf * 1.01, t0.relaxation.g, t0.relaxation.tau)),) + base.terms[1:])
    params = write_params_file(stiffer, tmp_path / "stiffer.yaml")
    changed = bushing("replay", sim, "--params", params, "-o", tmp_path / "ch.mcap", "--json")
    assert changed.returncode == 0, changed.stderr
    c = json.loads(changed.stdout.strip().splitlines()[-1])
    # independent figure: 1% more g1_inf adds 0.01 g1_inf |d| at most, at |d| = 4 mm
    want = 0.01 * t0.relaxation.g_inf * 4e-3
    assert abs(c["max_abs_diff_N"] - want) < 1e-9 * want
    log = read_campaign(tmp_path / "ch.mcap", extra_force_topics=("/force_recorded",))
    orig = read_campaign(sim)
    assert np.array_equal(log.extra_forces["/force_recorded"], orig.f)
    assert [t.id for t in log.tests] == [t.id for t in orig.tests]


def test_every_log_reader_takes_the_log_input_options():
    from bushing_ros.cli import build_parser

    parser = build_parser()
    opts = ["--columns", "time=t", "--units", "ms", "--encoding", "latin-1",
            "--displacement-topic", "/x", "--force-topic", "/F", "--joint-name", "j"]
    for cmd in ("replay", "calibrate", "validate", "diagnose", "dynamic", "report"):
        extra = {"replay": ["-o", "o.mcap"], "calibrate": ["-o", "p.yaml"],
                 "validate": ["--params", "p.yaml"], "report": ["-o", "out"]}.get(cmd, [])
        args = parser.parse_args([cmd, "log.csv", *extra, *opts])
        assert (args.columns, args.units, args.encoding, args.displacement_topic,
                args.force_topic, args.joint_name) == ("time=t", "ms", "latin-1", "/x", "/F",
                                                       "j"), cmd


def test_replay_of_a_lab_csv_is_the_recorded_force(tmp_path):
    # a lab CSV of a simulated log (ms/mm/kN, own columns): replayed through the same model,
    # the new force differs from the recorded one only by the unit conversions' rounding
    sim = tmp_path / "sim.mcap"
    assert bushing("simulate", "--program", SMOKE, "-o", sim).returncode == 0
    lab = write_lab_csv(read_campaign(sim), tmp_path / "lab.csv")
    res = bushing("replay", lab, "--columns", LAB_CSV_COLUMNS, "--units", LAB_CSV_UNITS, "-o",
                  tmp_path / "re.mcap", "--json")
    assert res.returncode == 0, res.stderr
    s = json.loads(res.stdout.strip().splitlines()[-1])
    peak = np.abs(read_campaign(sim).f).max()
    assert s["samples"] == 623 and s["tests"] == 3
    assert s["max_abs_diff_N"] < 1e-12 * peak


def test_records_laid_end_to_end_are_said(tmp_path):
    # two files whose time both start at 0: the reader lays the second after the first, and
    # the command says so on stderr (the model carries the first one's memory into the second)
    sim = tmp_path / "sim.mcap"
    assert bushing("simulate", "--program", SMOKE, "-o", sim).returncode == 0
    one = write_lab_csv(read_campaign(sim), tmp_path / "one.csv", si=True)
    two = write_lab_csv(read_campaign(sim), tmp_path / "two.csv", si=True)
    res = bushing("validate", one, two, "--params", ROOT / "config/table2_axial.yaml", "--json")
    assert res.returncode == 0, res.stderr
    assert "note: 1 record(s) whose time restarts laid end to end" in res.stderr
    assert len(json.loads(res.stdout.strip().splitlines()[-1])["tests"]) == 6
    res = bushing("validate", one, "--params", ROOT / "config/table2_axial.yaml")
    assert res.returncode == 0 and "note:" not in res.stderr


def test_cli_errors_exit_2_with_one_line(tmp_path):
    bad_prog = tmp_path / "bad.yaml"
    bad_prog.write_text("tests:\n  - {kind: ramp_hold, amplitude: 4 mm, rise_time: 1 s}\n")
    rig = tmp_path / "rig.yaml"
    rig.write_text("limits: {stroke: 3 mm}\n")
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\x00" * 100)
    cases = [("simulate", "--program", bad_prog, "-o", tmp_path / "o.mcap"),
             ("simulate", "--program", SMOKE, "--rig", rig, "-o", tmp_path / "o.mcap"),
             ("replay", junk, "-o", tmp_path / "o.mcap"),
             ("replay", tmp_path / "missing.mcap", "-o", tmp_path / "o.mcap")]
    for args in cases:
        res = bushing(*args)
        assert res.returncode == 2, (args, res.stderr)
        lines = res.stderr.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    assert "ramp_4mm" in bushing(*cases[1]).stderr  # names the over-stroke test
