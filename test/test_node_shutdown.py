"""bushing_node ends on SIGTERM after its peer PROCESS is gone, with either executor.

The scenario: a node on the EventsExecutor (`-p executor:=events`), a peer that publishes a
few samples and exits, then SIGTERM (from `timeout -s TERM 3`); a node that ignores it spins
at 100% CPU. Here the peer is a
real rig_emulator process that plays a short program and exits.
"""

import os
import signal
import time
from pathlib import Path

import pytest
from conftest import NODE, RIG

pytest.importorskip("rclpy")
from bushing_ros.rig.program import load_program  # noqa: E402
from bushing_ros.rig.runner import CampaignRunner  # noqa: E402

pytestmark = pytest.mark.ros

PROGRAM = """\
name: few
sample_rate: 10 Hz
rest: 0.5 s
lead_in: 0.2 s
tests:
  - {id: r, kind: ramp_hold, amplitude: 1 mm, rise_time: 0.5 s, hold: 0.5 s}
"""


def cpu_s(pid) -> float:
    """User + system CPU time of a process so far (from /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


@pytest.mark.parametrize("executor", ["events", "single_threaded"])
def test_sigterm_after_peer_process_exited(processes, tmp_path, executor):
    program = tmp_path / "few.yaml"
    program.write_text(PROGRAM)
    ns = f"/shutdown_{executor}"
    node = processes.start(NODE + ["--ros-args", "-r", f"__ns:={ns}",
                                   "-p", f"executor:={executor}"])
    peer = processes.start(RIG + ["--program", str(program), "-o", str(tmp_path / "p.mcap"),
                                  "--timeout", "30", "--ros-args", "-r", f"__ns:={ns}"])
    _, err = peer.communicate(timeout=90)
    assert peer.returncode == 0, err       # the node answered every sample, then the peer left
    assert node.poll() is None

    # Idle after its peer went away: not spinning (a busy loop would use ~all of its wall time).
    c0, w0 = cpu_s(node.pid), time.monotonic()
    time.sleep(2.0)
    busy = (cpu_s(node.pid) - c0) / (time.monotonic() - w0)
    assert busy < 0.5, f"node uses {busy:.0%} of a core while idle"

    node.send_signal(signal.SIGTERM)
    # A few seconds is plenty for a spin slice of 0.1 s; the bound only catches a hang.
    _, err = node.communicate(timeout=10)
    assert node.returncode == 0, err
    assert "Traceback" not in err
    assert "shutting down (SIGTERM)" in err
    n = len(CampaignRunner(load_program(program)))
    line = next(x for x in err.splitlines() if "shutting down" in x)
    counts = dict(kv.split("=") for kv in line.split(": ", 2)[-1].split(", "))
    # every sample of the program answered (plus the rig's handshake probes before its reset)
    assert int(counts["answered"]) == int(counts["received"]) >= n, line
    assert counts["service_resets"] == "1", line
