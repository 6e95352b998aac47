"""Test session set-up: DDS stays on this machine, in a domain of this session's own.

Every process a test starts goes through `ros_processes` (or `ProcessGroup`), which ends it by
pid, process group and all, even when the test fails.
"""

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
# The contract checker of docs/interfaces.md ships in the repository (and in the install).
CONTRACT_CHECKER = ROOT / "tools" / "check_log_contract.py"
TABLE2 = ROOT / "config" / "table2_axial.yaml"
# the programs the tests start, as they run from a source checkout (ros2 run: test_colcon.py)
NODE = [sys.executable, "-m", "bushing_ros.nodes.bushing_node"]
RIG = [sys.executable, "-m", "bushing_ros.nodes.rig_emulator"]
BUSHING = [sys.executable, "-m", "bushing_ros"]

# Set before anything imports rclpy, so that the test process itself obeys the network rule.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["FASTDDS_BUILTIN_TRANSPORTS"] = "UDPv4"
# A domain given by the caller (make test, .ci/run, a developer running several suites at once)
# is kept, so that parallel suites on one machine never share a domain.
os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, 100)))
os.environ.setdefault("PYTHONUNBUFFERED", "1")


def ros_env(**extra) -> dict:
    env = dict(os.environ)
    env.update({k: str(v) for k, v in extra.items()})
    return env


class ProcessGroup:
    """Starts processes in their own process groups and ends every one of them on close()."""

    def __init__(self):
        self.procs = []

    def start(self, args, **kw):
        kw.setdefault("env", ros_env())
        kw.setdefault("stdout", subprocess.PIPE)
        kw.setdefault("stderr", subprocess.PIPE)
        kw.setdefault("text", True)
        proc = subprocess.Popen(args, start_new_session=True, **kw)
        self.procs.append(proc)
        return proc

    def python(self, module_or_args, *args, **kw):
        if isinstance(module_or_args, str):
            cmd = [sys.executable, "-m", module_or_args, *args]
        else:
            cmd = [sys.executable, *module_or_args, *args]
        return self.start(cmd, **kw)

    @staticmethod
    def stop(proc, sig=signal.SIGTERM, timeout=10.0):
        """Signal one process and wait for it; SIGKILL its group if it does not end."""
        if proc.poll() is None:
            try:
                os.killpg(proc.pid, sig)
            except ProcessLookupError:
                pass
            try:
                proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                try:
                    os.killpg(proc.pid, signal.SIGKILL)
                except ProcessLookupError:
                    pass
                proc.wait(timeout=5)
        return proc.returncode

    def close(self):
        for proc in self.procs:
            self.stop(proc, timeout=5.0)
            for stream in (proc.stdout, proc.stderr):
                if stream is not None:
                    stream.close()
        self.procs.clear()


@pytest.fixture
def processes():
    group = ProcessGroup()
    try:
        yield group
    finally:
        group.close()


# another lab's CSV export of a campaign: its own column names and units, ';' separated
LAB_CSV_COLUMNS = "time=t_ms,displacement=x_mm,force=F_kN,test_id=run"
LAB_CSV_UNITS = "ms/mm/kN"


def write_lab_csv(campaign, path, si=False):
    """The whole record (rests too, with an empty test id) as a lab CSV (LAB_CSV_*): time in
    ms from the first sample, displacement in mm, force in kN, full float precision. si=True:
    the default columns and SI units instead, so that the values round-trip bit for bit."""
    import csv

    import numpy as np

    owner = np.full(len(campaign.t_ns), "", dtype=object)
    for test in campaign.tests:
        owner[campaign.slice_of(test)] = test.id
    t_rel = np.asarray(campaign.t_ns) - campaign.t_ns[0]
    if si:
        header, cols = ["time_s", "displacement_m", "force_N", "test_id"], (
            t_rel / 1e9, campaign.d, campaign.f)
    else:
        header, cols = ["t_ms", "x_mm", "F_kN", "run"], (
            t_rel / 1e6, campaign.d * 1e3, campaign.f / 1e3)
    with open(path, "w", newline="") as fh:
        out = csv.writer(fh, delimiter="," if si else ";")
        out.writerow(header)
        out.writerows(zip(*(map(repr, np.asarray(x).tolist()) for x in cols), owner.tolist()))
    return path


def wait_for(predicate, timeout=10.0, interval=0.02):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(interval)
    return predicate()


@pytest.fixture(scope="session")
def root():
    return ROOT


@pytest.fixture
def table2_params():
    return ROOT / "config" / "table2_axial.yaml"
