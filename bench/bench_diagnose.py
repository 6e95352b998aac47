"""`bushing diagnose` on the default campaign (`bushing simulate`, full rate): wall time, and
time per candidate, measured in one run. The analysis runs at --max-rate (default 20 Hz)."""

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bushing_ros.diagnosis import candidates, dataset, diagnose, selection  # noqa: E402
from bushing_ros.logs import read_logs  # noqa: E402


def main():
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               FASTDDS_BUILTIN_TRANSPORTS="UDPv4")
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "campaign.mcap"
        subprocess.run([sys.executable, "-m", "bushing_ros", "simulate", "-o", str(log)],
                       check=True, env=env, stdout=subprocess.DEVNULL)
        t0 = time.perf_counter()
        camp = read_logs([log])
        t_read = time.perf_counter() - t0
    times = {}
    orig = selection._best_fit

    def timed(structure, *a, **kw):
        t = time.perf_counter()
        out = orig(structure, *a, **kw)
        times.setdefault(structure, []).append(time.perf_counter() - t)
        return out

    selection._best_fit = timed
    orig_paper = diagnose.paper_method_check
    paper_time = []

    def timed_paper(*a, **kw):
        t = time.perf_counter()
        out = orig_paper(*a, **kw)
        paper_time.append(time.perf_counter() - t)
        return out

    diagnose.paper_method_check = timed_paper
    t0 = time.perf_counter()
    diag = diagnose.run(camp)
    wall = time.perf_counter() - t0
    rec = diag.record
    print(f"campaign: {len(camp.tests)} tests, {len(camp.t_ns)} samples (read {t_read:.2f} s); "
          f"analysed {len(rec.t)} samples at {1 / rec.dt:.0f} Hz "
          f"(max {dataset.DEFAULT_MAX_RATE_HZ:g} Hz)")
    print(f"verdict: {[e['name'] for e in diag.summary['effects']]}")
    print(f"{'step':<40}{'time (s)':>10}{'share':>8}")
    base = sum(times.pop(candidates.baseline_structure(), [0.0]))
    print(f"{'baseline (paper structure)':<40}{base:>10.2f}{base / wall:>8.2f}")
    per = [sum(v) for v in times.values()]
    if per:
        print(f"{'per candidate (mean of ' + str(len(per)) + ')':<40}"
              f"{sum(per) / len(per):>10.2f}{sum(per) / len(per) / wall:>8.2f}")
    pm = sum(paper_time)
    print(f"{'paper method beside it (Eq. 7-17)':<40}{pm:>10.2f}{pm / wall:>8.2f}")
    print(f"{'diagnose total':<40}{wall:>10.2f}{1.0:>8.2f}")
    print(f"candidates fitted: {len(per)}; paper method: {diag.summary['method'][:60]}...")


if __name__ == "__main__":
    main()
