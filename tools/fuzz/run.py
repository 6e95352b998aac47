"""`make fuzz`: every reader on N seeded hostile inputs, each in a forked child under a time and
memory limit; prints per reader the cases run, clean refusals, accepted, and anything else
(goal: 0 tracebacks, 0 multi-line messages, 0 hangs, 0 over the memory limit, 0 crashes).

    python tools/fuzz/run.py [--cases 10000] [--seed 0] [--readers mcap,csv,...]
                             [--time 10] [--mem-mb 512]

Exit 1 if anything but a refusal or an acceptance happened; the first few of each are shown
with the case number, so `--cases K --first K-1` replays one.
"""

import argparse
import collections
import os
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

from cases import READERS, make_case, warm  # noqa: E402
from harness import OUTCOMES, run_case  # noqa: E402

# The program reader renders the timeline too: up to MAX_PROGRAM_SAMPLES (~0.8 GB) is an
# allocation the documented limit allows, so it gets more room than the others.
MEM_MB = {"program": 2048}


def fuzz(reader, cases, seed=0, first=0, time_s=10.0, mem_mb=512, show=3, out=sys.stdout):
    """Counts of outcomes of cases first..cases-1 of `reader`; the first `show` bad ones
    printed."""
    counts = collections.Counter()
    shown = collections.Counter()
    fn = READERS[reader]
    mem = MEM_MB.get(reader, mem_mb) << 20
    with tempfile.TemporaryDirectory(prefix=f"fuzz_{reader}_") as tmp:
        for i in range(first, cases):
            arg = make_case(reader, i, seed, Path(tmp))
            res = run_case(fn, arg, time_s=time_s, mem_bytes=mem)
            counts[res.kind] += 1
            if res.kind not in ("accepted", "refused") and shown[res.kind] < show:
                shown[res.kind] += 1
                print(f"  {reader} case {i} (seed {seed}): {res.kind}: "
                      f"{res.detail.strip()[-1500:]}", file=out)
    return counts


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", type=int, default=10_000)
    p.add_argument("--first", type=int, default=0)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--readers", default=",".join(READERS))
    p.add_argument("--time", type=float, default=10.0, help="seconds per case")
    p.add_argument("--mem-mb", type=int, default=512, help="memory per case beyond the fork")
    a = p.parse_args(argv)
    warm()
    bad_total = 0
    print(f"{'reader':8} {'cases':>7} {'refused':>8} {'accepted':>8}  other        time")
    for reader in a.readers.split(","):
        t0 = time.perf_counter()
        c = fuzz(reader, a.cases, a.seed, a.first, a.time, a.mem_mb)
        other = {k: c[k] for k in OUTCOMES if k not in ("accepted", "refused") and c[k]}
        bad_total += sum(other.values())
        print(f"{reader:8} {sum(c.values()):7d} {c['refused']:8d} {c['accepted']:8d}  "
              f"{str(other or 'none'):12} {time.perf_counter() - t0:6.0f} s", flush=True)
    return 1 if bad_total else 0


if __name__ == "__main__":
    sys.exit(main())
