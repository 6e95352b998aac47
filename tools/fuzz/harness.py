"""Run one reader on one input in a forked child under a time and memory limit, and say how it
ended: accepted, refused (one-line BadInput), or anything else (traceback, multi-line message,
hang, over the memory limit, crash).

The parent imports the readers once; each case is a fork (a few ms), so 10 000 cases per reader
take minutes. The child's address space is capped at its size after the fork plus `mem_bytes`
(RLIMIT_AS), its CPU time at `time_s` (RLIMIT_CPU) and its wall time by SIGALRM (default action:
the child dies, which the parent reports as a hang).
"""

import os
import resource
import select
import signal
import time
import traceback
from dataclasses import dataclass

OUTCOMES = ("accepted", "refused", "traceback", "multi-line", "hang", "memory", "crash")


@dataclass
class Outcome:
    kind: str
    detail: str = ""


def _vm_size() -> int:
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmSize:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


def _child(fn, arg, time_s, mem_bytes, wfd):
    from bushing_ros.errors import BadInput

    code, detail = "crash", ""
    try:
        base = _vm_size()
        if base and mem_bytes:
            resource.setrlimit(resource.RLIMIT_AS, (base + mem_bytes, base + mem_bytes))
        cpu = max(1, int(time_s) + 1)
        resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu + 1))
        signal.signal(signal.SIGALRM, signal.SIG_DFL)
        signal.alarm(max(1, int(round(time_s))))
        try:
            fn(arg)
            code = "accepted"
        except BadInput as exc:
            text = str(exc)
            code = "refused" if text and "\n" not in text else "multi-line"
            detail = text[:500]
        except MemoryError:
            code, detail = "memory", traceback.format_exc()[-1500:]
        except RecursionError:
            code, detail = "traceback", traceback.format_exc()[-2000:]
        except Exception:  # noqa: BLE001 - what the fuzzer looks for
            code, detail = "traceback", traceback.format_exc()[-2000:]
        signal.alarm(0)
    except BaseException:  # noqa: BLE001
        detail = traceback.format_exc()[-2000:]
    try:
        os.write(wfd, f"{code}\n{detail}".encode("utf-8", "replace")[:8000])
    finally:
        os._exit(0)


def run_case(fn, arg, time_s: float = 10.0, mem_bytes: int = 512 << 20) -> Outcome:
    """fn(arg) in a forked child; the Outcome of it."""
    rfd, wfd = os.pipe()
    pid = os.fork()
    if pid == 0:  # pragma: no cover - the child
        os.close(rfd)
        _child(fn, arg, time_s, mem_bytes, wfd)
    os.close(wfd)
    chunks, deadline = [], time.monotonic() + time_s + 5.0
    timed_out = False
    while True:
        left = deadline - time.monotonic()
        if left <= 0:
            timed_out = True
            break
        ready, _, _ = select.select([rfd], [], [], left)
        if not ready:
            continue
        b = os.read(rfd, 65536)
        if not b:
            break
        chunks.append(b)
    os.close(rfd)
    if timed_out:
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    _, status = os.waitpid(pid, 0)
    if timed_out:
        return Outcome("hang", f"no result in {time_s + 5.0:.0f} s")
    if os.WIFSIGNALED(status):
        sig = os.WTERMSIG(status)
        if sig in (signal.SIGALRM, signal.SIGXCPU, signal.SIGKILL):
            return Outcome("hang", f"killed by {signal.Signals(sig).name}")
        return Outcome("crash", f"killed by {signal.Signals(sig).name}")
    text = b"".join(chunks).decode("utf-8", "replace")
    code, _, detail = text.partition("\n")
    if code not in OUTCOMES:
        return Outcome("crash", text[:2000])
    return Outcome(code, detail)
