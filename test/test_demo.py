"""`bushing demo` end to end on a small matrix: DDS recording, checks, calibration, diagnosis."""

import json
import signal
import subprocess
import sys

from conftest import ROOT, ProcessGroup, ros_env

from bushing_ros.model.params import load_model


def test_demo_through_dds_records_checks_calibrates_and_says_none(tmp_path):
    out = tmp_path / "demo"
    proc = subprocess.Popen(
        [sys.executable, "-m", "bushing_ros", "demo", "--program",
         str(ROOT / "test" / "data" / "demo_mini.yaml"), "--out", str(out), "--json"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=ros_env(),
        start_new_session=True)
    try:
        stdout, stderr = proc.communicate(timeout=400)
    finally:
        # SIGTERM first: the demo then stops the node and the rig it started
        ProcessGroup.stop(proc, signal.SIGTERM, timeout=20)
    assert proc.returncode == 0, stderr[-2000:]
    summary = json.loads(stdout.strip().splitlines()[-1])
    assert summary["mode"] == "dds" and summary["node_exit"] == 0
    assert summary["tests"] == 6 and summary["samples"] > 5000
    assert summary["contract"] == "ok"   # tools/check_log_contract.py ran and passed
    assert summary["bit_identical_to_offline"] is True and summary["max_abs_diff_N"] == 0.0
    # the paper's method recovers the node's Table 2 bushing from the DDS log
    cal = load_model(summary["calibrated_params"])
    d3 = {t.basis_name: t for t in cal.terms}["d3"].relaxation
    assert abs(d3.g_inf / 2.0179e9 - 1) < 0.02      # C_31 of Table 2 (N/mm^3 -> N/m^3)
    # a clean Table-2 bushing: nothing for diagnose to name
    assert summary["diagnosis"] == ["none"]
    assert "Table 1 layout" in stdout and "Table 2 layout" in stdout


def test_demo_sigterm_stops_the_node_and_rig_it_started(tmp_path):
    """A demo ended mid-campaign leaves no bushing_node or rig_emulator behind."""
    import time

    proc = subprocess.Popen(
        [sys.executable, "-m", "bushing_ros", "demo", "--program", "paper_table1.yaml",
         "--rate", "10", "--out", str(tmp_path / "demo"), "--skip-diagnose"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=ros_env(),
        start_new_session=True)
    children = []
    try:
        end = time.monotonic() + 60
        while time.monotonic() < end and len(children) < 2:
            time.sleep(0.5)
            out = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True)
            children = [int(x) for x in out.stdout.split()]
        assert len(children) == 2, "the demo did not start the node and the rig"
        time.sleep(3)
        rc = ProcessGroup.stop(proc, signal.SIGTERM, timeout=30)
        assert rc != 0  # interrupted, not done
        for pid in children:
            assert not _alive(pid), f"child {pid} still running"
    finally:
        ProcessGroup.stop(proc, signal.SIGKILL, timeout=5)
        for pid in children:
            if _alive(pid):
                import os

                os.kill(pid, signal.SIGKILL)


def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split()[2] != "Z"
    except FileNotFoundError:
        return False
