"""rig_emulator over DDS, the rest of the rig: /clock, force-limit aborts, real-time pacing,
progress bars. Real bushing_node and rig_emulator processes; logs read back with mcap_ros2.
"""

import fcntl
import json
import os
import pty
import struct
import termios
import threading
from pathlib import Path

import numpy as np
import pytest
from conftest import NODE, RIG, TABLE2, ros_env

pytest.importorskip("rclpy")
from mcap.reader import make_reader  # noqa: E402
from mcap_ros2.decoder import DecoderFactory  # noqa: E402
from ros_peer import SpinningNode, private_context, reliable  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from bushing_ros.logs.mcap_io import read_campaign  # noqa: E402
from bushing_ros.model.params import load_model  # noqa: E402
from bushing_ros.rig.config import load_rig_config  # noqa: E402
from bushing_ros.rig.program import load_program  # noqa: E402
from bushing_ros.rig.runner import CampaignRunner  # noqa: E402

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parent.parent
SMOKE = ROOT / "config" / "programs" / "smoke.yaml"

LIMITED = """\
name: limited
sample_rate: 20 Hz
rest: 1 s
lead_in: 0.5 s
tests:
  - {id: d4, kind: ramp_hold, amplitude: 4 mm, rise_time: 1 s, hold: 2 s}
  - {id: d8, kind: ramp_hold, amplitude: 8 mm, rise_time: 0.5 s, hold: 2 s}
  - {id: d4_again, kind: ramp_hold, amplitude: 4 mm, rise_time: 1 s, hold: 2 s}
"""
LIMIT_RIG = "limits: {force: 600 N}\nabort_return_time: 0.5 s\n"
SHORT = """\
name: short
sample_rate: 20 Hz
rest: 0.5 s
lead_in: 0.5 s
tests:
  - {id: r, kind: ramp_hold, amplitude: 2 mm, rise_time: 1 s, hold: 1.5 s}
"""


def start_node(processes, ns):
    return processes.start(NODE + ["--ros-args", "-r", f"__ns:={ns}"])


def rig_cmd(program, output, ns, *extra):
    return RIG + ["--program", str(program), "-o", str(output), "--timeout", "30", *extra,
                  "--ros-args", "-r", f"__ns:={ns}"]


def decoded(path, topics=None):
    out = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _s, channel, message, msg in reader.iter_decoded_messages(topics=topics):
            out.setdefault(channel.topic, []).append((message.log_time, msg))
    return out


def test_clock_published_in_sim_time_and_recorded(processes, tmp_path):
    seen = []
    out = tmp_path / "clock.mcap"
    with private_context() as context:
        watcher = SpinningNode(context, "clock_watcher")
        try:
            watcher.node.create_subscription(
                Clock, "/clock", lambda m: seen.append(m.clock.sec * 1_000_000_000
                                                       + m.clock.nanosec), reliable(10000))
            # The rig first: it waits for the node; the node only once this watcher sees the
            # rig's /clock writer, so the campaign does not run before the watcher has joined.
            rig = processes.start(rig_cmd(SMOKE, out, "/clk", "--clock", "--rate", "100"))
            assert watcher.spin_until(lambda: watcher.node.count_publishers("/clock") >= 1,
                                      timeout=60, slice_s=0.02)
            start_node(processes, "/clk")
            watcher.spin_until(lambda: rig.poll() is not None, timeout=120, slice_s=0.02)
            watcher.spin_for(1.0)     # what is still on its way
        finally:
            watcher.close()
    _, err = rig.communicate(timeout=30)
    assert rig.returncode == 0, err

    t_ns = CampaignRunner(load_program(SMOKE, sample_rate_hz=100.0)).t_ns
    duration_ns = int(t_ns[-1] - t_ns[0])
    # Seen by a subscriber: the samples' own stamps, advancing, over most of the campaign
    # (it may join after the first ones).
    assert len(seen) >= 20, err
    assert np.all(np.diff(seen) > 0)
    assert set(seen) <= set(t_ns.tolist())
    assert seen[-1] - seen[0] > 0.5 * duration_ns
    # Recorded: one /clock per sample, log_time = the stamp = the displacement's stamp.
    msgs = decoded(out, ["/clock", "/displacement"])
    clock = [(t, m.clock.sec * 1_000_000_000 + m.clock.nanosec) for t, m in msgs["/clock"]]
    assert [c for _, c in clock] == t_ns.tolist()
    assert all(t == c for t, c in clock)
    assert [t for t, _ in msgs["/displacement"]] == t_ns.tolist()
    assert len(read_campaign(out).t_ns) == len(t_ns)   # our reader ignores /clock


def test_clock_refused_with_realtime(processes, tmp_path):
    rig = processes.start(rig_cmd(SMOKE, tmp_path / "x.mcap", "/clk_rt", "--clock",
                                  "--realtime"))
    _, err = rig.communicate(timeout=60)
    assert rig.returncode == 2, err
    assert "'--clock'" in err and len(err.strip().splitlines()) == 1, err


def test_force_limit_aborts_one_test_and_the_rest_run(processes, tmp_path):
    program, rig_file = tmp_path / "limited.yaml", tmp_path / "rig.yaml"
    program.write_text(LIMITED)
    rig_file.write_text(LIMIT_RIG)
    out = tmp_path / "limited.mcap"
    start_node(processes, "/lim")
    rig = processes.start(rig_cmd(program, out, "/lim", "--rig", str(rig_file), "--json",
                                  "--window", "4"))
    stdout, err = rig.communicate(timeout=120)
    assert rig.returncode == 0, err
    summary = json.loads(stdout.strip().splitlines()[-1])
    assert summary["aborted"] == ["d8"]
    assert "aborted: d8" in err

    # Offline reference: the same history up to the offending sample, so the same abort point.
    offline = CampaignRunner(load_program(program), load_rig_config(rig_file)).run_offline(
        load_model(TABLE2))
    ref = {w.id: w for w in offline.windows}
    assert ref["d8"].aborted and not ref["d4"].aborted and not ref["d4_again"].aborted

    with open(out, "rb") as f:
        records = {m.metadata["id"]: m.metadata for m in make_reader(f).iter_metadata()
                   if m.name == "bushing_ros.test"}
    assert set(records) == {"d4", "d8", "d4_again"}
    assert records["d8"]["aborted"] == "true"
    assert "over the force limit" in records["d8"]["abort_reason"]
    assert records["d4"]["aborted"] == records["d4_again"]["aborted"] == "false"
    assert int(records["d8"]["end_ns"]) == ref["d8"].end_ns

    camp = read_campaign(out)
    tests = {t.id: t for t in camp.tests}
    assert tests["d8"].aborted
    assert np.abs(tests["d8"].f[:-1]).max() <= 600.0 < abs(tests["d8"].f[-1])
    # The campaign went on: the last test complete at its scheduled samples, at rest before it.
    again = tests["d4_again"]
    w = ref["d4_again"]
    assert again.start_ns == w.start_ns and again.end_ns == w.end_ns
    assert len(again) == w.end_index - w.start_index + 1
    assert np.all(np.diff(camp.t_ns) == offline.period_ns)      # every sample once
    i0 = int(np.searchsorted(camp.t_ns, again.start_ns))
    assert camp.d[i0 - 1] == 0.0
    # Before the abort, the forces are those of the offline core, bit for bit.
    i_abort = int(np.searchsorted(camp.t_ns, ref["d8"].end_ns))
    assert np.array_equal(camp.f[:i_abort + 1], offline.f_measured[:i_abort + 1])


def test_realtime_takes_about_the_simulated_duration(processes, tmp_path):
    program = tmp_path / "short.yaml"
    program.write_text(SHORT)
    t_ns = CampaignRunner(load_program(program)).t_ns
    duration_s = (t_ns[-1] - t_ns[0]) * 1e-9
    assert duration_s > 2.0
    start_node(processes, "/rt")
    rig = processes.start(rig_cmd(program, tmp_path / "rt.mcap", "/rt", "--realtime",
                                  "--json"))
    stdout, err = rig.communicate(timeout=120)
    assert rig.returncode == 0, err
    summary = json.loads(stdout.strip().splitlines()[-1])
    assert summary["samples"] == len(t_ns)
    # Paced on the wall clock: a lower bound only (tests never assert speed).
    assert summary["wall_s"] >= 0.8 * duration_s


def _run_on_pty(processes, args, env):
    """Run with stderr on a pseudo-terminal (stdout a pipe); returns (rc, stderr text)."""
    master, slave = pty.openpty()
    # a terminal 120 columns wide (a fresh pty is 0x0, and tqdm fits its bar to the width)
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 120, 0, 0))
    proc = processes.start(args, stderr=slave, env=env)
    os.close(slave)
    chunks = []

    def drain():
        while True:
            try:
                data = os.read(master, 4096)
            except OSError:   # EIO: the child side is closed
                return
            if not data:
                return
            chunks.append(data)

    reader = threading.Thread(target=drain, daemon=True)
    reader.start()
    proc.communicate(timeout=120)
    reader.join(timeout=10)
    os.close(master)
    return proc.returncode, b"".join(chunks).decode("utf-8", "replace")


def test_progress_bars_on_a_terminal_quiet_in_ci(processes, tmp_path):
    env = ros_env()
    env.pop("CI", None)
    start_node(processes, "/prog")
    rc, err = _run_on_pty(processes, rig_cmd(SMOKE, tmp_path / "p.mcap", "/prog"), env)
    assert rc == 0, err
    assert "campaign smoke" in err                        # the campaign bar
    for test_id in ("ramp_4mm", "tri_neg", "sine_pre"):   # a bar per test
        assert f"test {test_id}" in err, err
    assert "sample/s" in err                              # tqdm's rate
    rc, err = _run_on_pty(processes, rig_cmd(SMOKE, tmp_path / "q.mcap", "/prog"),
                          ros_env(CI="true"))
    assert rc == 0, err
    assert "campaign smoke" not in err and "sample/s" not in err, err
    assert len(err.strip().splitlines()) == 1             # just the summary line
