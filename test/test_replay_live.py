"""`bushing replay --live`: an offline-recorded log through a real bushing_node over DDS.

The reference is the log itself: `bushing simulate` wrote it with the model core, the node runs
the same core on the same stamps, so with the same params the difference is exactly 0.
"""

import json

import numpy as np
import pytest
from conftest import BUSHING, NODE, TABLE2

pytest.importorskip("rclpy")
from mcap.reader import make_reader  # noqa: E402
from mcap_ros2.decoder import DecoderFactory  # noqa: E402

pytestmark = pytest.mark.ros


PROGRAM = """\
name: live_small
sample_rate: 20 Hz
rest: 1 s
lead_in: 0.5 s
tests:
  - {id: ramp_5mm, kind: ramp_hold, amplitude: 5 mm, rise_time: 1 s, hold: 3 s}
  - {id: tri_neg, kind: triangle, amplitude: -3 mm, rate: 6 mm/s, cycles: 1}
"""


def params_text(c11="1.6222"):
    # `/**`: the file reaches a node under any namespace (a `bushing_node:` key would not).
    text = TABLE2.read_text().replace("bushing_node:", "/**:")
    assert "g_inf: 1.6222" in text
    return text.replace("g_inf: 1.6222", f"g_inf: {c11}")


@pytest.fixture(scope="module")
def recorded_log(tmp_path_factory):
    import subprocess

    tmp = tmp_path_factory.mktemp("live")
    program, log = tmp / "program.yaml", tmp / "offline.mcap"
    program.write_text(PROGRAM)
    done = subprocess.run(BUSHING + ["simulate", "--params", str(TABLE2), "--program",
                                     str(program), "-o", str(log)],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    return log


def start_node(processes, tmp_path, ns, c11="1.6222"):
    params = tmp_path / f"params_{c11}.yaml"
    params.write_text(params_text(c11))
    return processes.start(NODE + ["--ros-args", "-r", f"__ns:={ns}", "--params-file",
                                   str(params)]), params


def replay(processes, log, params, out, ns, *extra):
    proc = processes.start(BUSHING + ["replay", str(log), "--params", str(params), "-o",
                                      str(out), "--live", "--namespace", ns, "--json",
                                      "--timeout", "20", *extra])
    stdout, err = proc.communicate(timeout=180)
    return proc.returncode, stdout, err


def forces_by_topic(path):
    out = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _s, channel, message, msg in reader.iter_decoded_messages(
                topics=["/force", "/force_recorded"]):
            stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            assert stamp == message.log_time
            out.setdefault(channel.topic, []).append((stamp, msg.wrench.force.x))
    return out


def test_same_params_through_live_node_differ_by_exactly_zero(processes, tmp_path,
                                                              recorded_log):
    _node, params = start_node(processes, tmp_path, "/live_same")
    out = tmp_path / "replayed.mcap"
    rc, stdout, err = replay(processes, recorded_log, params, out, "/live_same")
    assert rc == 0, err
    summary = json.loads(stdout.strip().splitlines()[-1])
    assert summary["live"] is True
    assert summary["max_abs_diff_N"] == 0.0
    # read back with mcap_ros2: both force topics, every sample once, equal bit for bit
    topics = forces_by_topic(out)
    new, old = topics["/force"], topics["/force_recorded"]
    assert [t for t, _ in new] == [t for t, _ in old]
    assert len(new) == summary["samples"] > 100
    assert np.array_equal([f for _, f in new], [f for _, f in old])
    assert np.abs([f for _, f in new]).max() > 100.0   # a real signal, not zeros


def test_changed_params_show_a_difference(processes, tmp_path, recorded_log):
    _node, params = start_node(processes, tmp_path, "/live_changed", c11="1.7")
    out = tmp_path / "changed.mcap"
    rc, stdout, err = replay(processes, recorded_log, params, out, "/live_changed")
    assert rc == 0, err
    summary = json.loads(stdout.strip().splitlines()[-1])
    # C11 up by 0.0778 N/mm: at 5 mm held, the relaxed force moves by ~0.39 N at least
    assert summary["max_abs_diff_N"] > 0.3
    new = forces_by_topic(out)["/force"]
    assert np.all(np.isfinite([f for _, f in new]))


def test_no_node_is_a_one_line_error(processes, tmp_path, recorded_log):
    out = tmp_path / "none.mcap"
    rc, _stdout, err = replay(processes, recorded_log, TABLE2, out, "/live_nobody",
                              "--timeout", "2")
    assert rc == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "no bushing_node" in lines[0], err
    assert "Traceback" not in err
