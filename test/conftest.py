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
# The contract checker ships in ../shared beside the checkout (CI lays a copy there).
_CHECKERS = (ROOT.parent / "shared" / "tools" / "check_log_contract.py",
             Path("/work/shared/tools/check_log_contract.py"))
CONTRACT_CHECKER = next((p for p in _CHECKERS if p.is_file()), _CHECKERS[0])

# Set before anything imports rclpy, so that the test process itself obeys the network rule.
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["FASTDDS_BUILTIN_TRANSPORTS"] = "UDPv4"
os.environ["ROS_DOMAIN_ID"] = str(random.SystemRandom().randint(1, 100))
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
