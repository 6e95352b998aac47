"""Channels as other drivers publish them (bags by rosbags): force as WrenchStamped, Wrench or
Float64, the axis chosen; displacement as JointState or Float64; headerless messages stamped
by the log time, and which topic and clock was used said on stderr and in --json."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rosbags_bags import write_rosbags

from bushing_ros.errors import BadInput
from bushing_ros.logs import read_logs

ROOT = Path(__file__).resolve().parent.parent
T0 = 1_700_000_000_000_000_000
N = 800


@pytest.fixture(scope="module")
def samples():
    rng = np.random.default_rng(11)
    t = T0 + np.arange(N, dtype=np.int64) * 10_000_000
    d = 2e-3 * np.sin(np.arange(N) / 30.0)
    f = 250.0 * np.sin(np.arange(N) / 30.0 + 0.2) + rng.normal(0, 0.5, N)
    return t, d, f


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
@pytest.mark.parametrize("d_type,f_type,axis", [
    ("JointState", "WrenchStamped", "z"), ("JointState", "Wrench", "y"),
    ("JointState", "Float64", "x"), ("Float64", "WrenchStamped", "x"),
    ("Float64", "Float64", "x")])
def test_every_message_type_and_axis(tmp_path, samples, storage, d_type, f_type, axis):
    """Headerless messages carry no stamp: logged 2 ms after the sample, they are read at the
    log time (t + 2 ms), the header-stamped ones at their stamp; values exactly as written."""
    t, d, f = samples
    delay = 2_000_000
    root = write_rosbags(tmp_path / "bag", t, d, t, f, storage=storage, d_type=d_type,
                         f_type=f_type, axis=axis, log_delay_ns=delay)
    headerless = {"Float64", "Wrench"}
    if (d_type in headerless) != (f_type in headerless):
        # one channel at its log time, the other at its stamp: two clocks 2 ms apart, each
        # sample at its own stamp; the one force sample past the displacement's span dropped
        got = read_logs(root, force_axis=axis)
        td = t + (delay if d_type in headerless else 0)
        tf = t + (delay if f_type in headerless else 0)
        inside = (tf >= td[0]) & (tf <= td[-1])
        assert np.array_equal(got.t_ns[got.d_measured], td)
        assert np.array_equal(got.d[got.d_measured], d)
        assert np.array_equal(got.t_ns[got.f_measured], tf[inside])
        assert np.array_equal(got.f[got.f_measured], f[inside])
        assert np.isnan(got.f[~got.f_measured]).all() and (~inside).sum() == 1
        assert any("two clocks" in n and "1 /force sample(s) outside" in n for n in got.notes)
        return
    got = read_logs(root, force_axis=axis)
    want_t = t + (delay if d_type in headerless else 0)
    assert np.array_equal(got.t_ns, want_t)
    assert np.array_equal(got.d, d) and np.array_equal(got.f, f)
    ch = got.channels
    assert ch["displacement"]["clock"] == ("log time" if d_type in headerless else
                                           "header stamp")
    assert ch["force"]["type"].endswith(f_type)
    if f_type != "Float64":
        assert ch["force"]["axis"] == axis
    if d_type in headerless:
        assert any("stamped by the log time" in n for n in got.notes)


def test_the_wrong_axis_reads_zero(tmp_path, samples):
    t, d, f = samples
    root = write_rosbags(tmp_path / "bag", t, d, t, f, f_type="Wrench", axis="y")
    assert not read_logs(root, force_axis="x").f.any()
    assert np.array_equal(read_logs(root, force_axis="y").f, f)


def test_a_float64_is_taken_by_name_only(tmp_path, samples):
    t, d, f = samples
    root = write_rosbags(tmp_path / "bag", t, d, t, f, f_type="Float64",
                         f_topic="/load_cell/value")
    with pytest.raises(BadInput, match="no geometry_msgs/msg/WrenchStamped topic for the force"):
        read_logs(root)
    got = read_logs(root, force_topic="load_cell/value")
    assert np.array_equal(got.f, f) and got.channels["force"]["clock"] == "log time"


def test_cli_says_topic_and_clock_on_stderr_and_in_json(tmp_path, samples):
    t, d, f = samples
    root = write_rosbags(tmp_path / "bag", t, d, t, f, f_type="Wrench", axis="z",
                         f_topic="/cell/wrench", d_type="JointState")
    out = subprocess.run([sys.executable, "-m", "bushing_ros", "validate", str(root),
                          "--params", str(ROOT / "config" / "table2_axial.yaml"),
                          "--force-topic", "/cell/wrench", "--force-axis", "z", "--json"],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert ("note: force: /cell/wrench (geometry_msgs/msg/Wrench, axis z), stamped by the "
            "log time") in out.stderr
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    assert summary["channels"]["force"] == {"topic": "/cell/wrench",
                                            "type": "geometry_msgs/msg/Wrench",
                                            "clock": "log time", "axis": "z"}
    assert summary["channels"]["displacement"]["clock"] == "header stamp"
