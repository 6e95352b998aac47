"""Helpers shared by the benchmark scripts."""

import os
import signal
import subprocess


def stop_processes(procs, timeout=10.0):
    """SIGTERM each process group, SIGKILL the ones that do not end in time."""
    for p in procs:
        try:
            os.killpg(p.pid, signal.SIGTERM)
            p.wait(timeout=timeout)
        except ProcessLookupError:
            pass
        except subprocess.TimeoutExpired:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait(timeout=5)
