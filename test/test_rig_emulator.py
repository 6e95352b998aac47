"""rig_emulator against a real bushing_node over DDS, recorded MCAP read back independently.

The reference is the offline campaign (same runner, same core, no DDS): every sample must be in
the file once, and the forces bit-equal.
"""

import signal
import time
from pathlib import Path

import numpy as np
import pytest
from conftest import NODE, RIG, TABLE2, wait_for

pytest.importorskip("rclpy")
from mcap.reader import make_reader  # noqa: E402
from mcap_ros2.decoder import DecoderFactory  # noqa: E402

from bushing_ros.logs.mcap_io import read_campaign  # noqa: E402
from bushing_ros.model.params import load_model  # noqa: E402
from bushing_ros.rig.config import load_rig_config  # noqa: E402
from bushing_ros.rig.program import load_program  # noqa: E402
from bushing_ros.rig.runner import CampaignRunner  # noqa: E402

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parent.parent

# A Table-1 subset (d = 4, 6, 8 mm; T* = 2, 1, 0.5 s), holds shortened, at a low rate.
SUBSET = """\
name: table1_subset
sample_rate: 40 Hz
rest: 2 s
lead_in: 1 s
tests:
  - {id: d4_T2, kind: ramp_hold, amplitude: 4 mm, rise_time: 2 s, hold_until: 8 s}
  - {id: d6_T1, kind: ramp_hold, amplitude: 6 mm, rise_time: 1 s, hold_until: 8 s}
  - {id: d8_T05, kind: ramp_hold, amplitude: 8 mm, rise_time: 0.5 s, hold_until: 8 s}
"""
RIG_FILE = """\
actuator: {natural_frequency: 15 Hz, damping_ratio: 0.7}
load_cell: {noise_sigma: 0.2 N, resolution: 0.01 N}
"""
LONG = """\
name: long_sine
sample_rate: 100 Hz
rest: 1 s
lead_in: 1 s
tests:
  - {id: s1, kind: sine, amplitude: 2 mm, frequency: 0.5 Hz, cycles: 30, offset: 0 mm}
"""


def start_node(processes, ns):
    # No params file: the default is Table 2 (a file keyed `bushing_node:` would not reach a
    # namespaced node, which bushing_node refuses rather than ignores).
    return processes.start(NODE + ["--ros-args", "-r", f"__ns:={ns}"])


def rig_cmd(program, output, ns, *extra):
    return RIG + ["--program", str(program), "-o", str(output), *extra,
                  "--ros-args", "-r", f"__ns:={ns}"]


def decoded_messages(path):
    """Every message, decoded by mcap_ros2 (not by our reader): topic -> [(log_time, msg)]."""
    out = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _schema, channel, message, ros_msg in reader.iter_decoded_messages():
            out.setdefault(channel.topic, []).append((message.log_time, ros_msg))
    return out


def stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def test_subset_campaign_through_dds_equals_offline(processes, tmp_path):
    program_path, rig_path = tmp_path / "subset.yaml", tmp_path / "rig.yaml"
    program_path.write_text(SUBSET)
    rig_path.write_text(RIG_FILE)
    out = tmp_path / "dds.mcap"
    start_node(processes, "/rig_a")
    rig = processes.start(rig_cmd(program_path, out, "/rig_a", "--rig", str(rig_path),
                                  "--seed", "7", "--window", "16", "--timeout", "30"))
    _, err = rig.communicate(timeout=120)
    assert rig.returncode == 0, err

    offline = CampaignRunner(load_program(program_path), load_rig_config(rig_path),
                             seed=7).run_offline(load_model(TABLE2))
    msgs = decoded_messages(out)
    for topic, expected in (("/displacement", offline.d_actual),
                            ("/displacement_command", offline.d_command),
                            ("/force", offline.f_measured)):
        got = msgs[topic]
        stamps = [stamp_ns(m) for _, m in got]
        assert stamps == offline.t_ns.tolist(), topic          # every sample, once, in order
        assert [t for t, _ in got] == stamps, topic            # log_time = stamp
        values = [m.wrench.force.x if topic == "/force" else m.position[0] for _, m in got]
        assert np.array_equal(values, expected), topic          # bit for bit
    assert all(list(m.name) == ["axial"] for _, m in msgs["/displacement"])

    camp = read_campaign(out)
    assert camp.recovered == ""
    assert [t.id for t in camp.tests] == ["d4_T2", "d6_T1", "d8_T05"]
    assert np.array_equal(camp.f, offline.f_measured)
    assert camp.meta.get("program") == "table1_subset"


def _long_program(tmp_path):
    path = tmp_path / "long.yaml"
    path.write_text(LONG)
    return path


@pytest.mark.parametrize("sig, executor", [(signal.SIGINT, "single_threaded"),
                                           (signal.SIGTERM, "events")])
def test_signal_mid_campaign_gives_complete_file(processes, tmp_path, sig, executor):
    out = tmp_path / "int.mcap"
    ns = f"/rig_b_{executor}"
    start_node(processes, ns)
    rig = processes.start(rig_cmd(_long_program(tmp_path), out, ns, "--realtime",
                                  "--timeout", "30", "--executor", executor))
    assert wait_for(lambda: out.exists() and out.stat().st_size > 2000, timeout=60)
    time.sleep(1.0)
    rig.send_signal(sig)
    _, err = rig.communicate(timeout=15)
    assert rig.returncode == 0, err
    assert "Traceback" not in err
    assert f"interrupted by {sig.name}" in err
    camp = read_campaign(out)
    assert camp.recovered == ""                      # finished cleanly: summary and footer
    n = len(camp.t_ns)
    assert 0 < n < 6300
    assert np.array_equal(camp.t_ns, np.arange(n) * 10_000_000)  # a prefix, no gaps
    with open(out, "rb") as f:
        assert make_reader(f).get_summary() is not None


def test_sigkill_mid_campaign_gives_recoverable_file(processes, tmp_path):
    out = tmp_path / "kill.mcap"
    start_node(processes, "/rig_c")
    rig = processes.start(rig_cmd(_long_program(tmp_path), out, "/rig_c", "--realtime",
                                  "--timeout", "30"))
    assert wait_for(lambda: out.exists() and out.stat().st_size > 2000, timeout=60)
    time.sleep(3.0)
    rig.send_signal(signal.SIGKILL)
    rig.wait(timeout=10)
    camp = read_campaign(out)
    assert camp.recovered.startswith("recovered"), camp.recovered
    n = len(camp.t_ns)
    assert n > 100
    assert np.array_equal(camp.t_ns, np.arange(n) * 10_000_000)
    offline = CampaignRunner(load_program(_long_program(tmp_path))).run_offline(
        load_model(TABLE2))
    assert np.array_equal(camp.f, offline.f_measured[:n])


def test_missing_node_is_a_clear_error(processes, tmp_path):
    # Settings as ROS parameters (the README's form), the program by its shipped name.
    out = tmp_path / "none.mcap"
    rig = processes.start(RIG + ["--ros-args", "-r", "__ns:=/nobody_here",
                                 "-p", "program:=smoke.yaml", "-p", f"output:={out}",
                                 "-p", "timeout:=2"])
    _, err = rig.communicate(timeout=60)
    assert rig.returncode == 3, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "no bushing_node" in lines[0], err
    assert str(out) in lines[0]
    assert "Traceback" not in err
    assert read_campaign_or_none(out) is None   # header only: no samples, still an MCAP
    with open(out, "rb") as f:
        assert f.read(8) == b"\x89MCAP0\r\n"


def read_campaign_or_none(path):
    from bushing_ros.errors import BadInput

    try:
        return read_campaign(path)
    except BadInput:
        return None


def test_bad_program_exit_2(processes, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: x\nsample_rate: 10 Hz\ntests:\n  - {id: a, kind: ramp_hold}\n")
    rig = processes.start(rig_cmd(bad, tmp_path / "x.mcap", "/bad"))
    bad_param = processes.start(rig_cmd(ROOT / "config" / "programs" / "smoke.yaml",
                                        tmp_path / "y.mcap", "/bad2") + ["-p", "window:=wide"])
    _, err = rig.communicate(timeout=60)
    assert rig.returncode == 2, err
    assert str(bad) in err and len(err.strip().splitlines()) == 1, err
    _, err = bad_param.communicate(timeout=60)
    assert bad_param.returncode == 2, err
    assert "'window'" in err and len(err.strip().splitlines()) == 1, err
