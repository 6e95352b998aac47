"""`make bench`: run every bench/bench_*.py in turn, each in its own process; report failures."""

import subprocess
import sys
import time
from pathlib import Path

here = Path(__file__).resolve().parent
only = sys.argv[1:]
failed = []
for script in sorted(here.glob("bench_*.py")):
    if only and not any(o in script.name for o in only):
        continue
    print(f"\n=== {script.name} ===", flush=True)
    t0 = time.perf_counter()
    rc = subprocess.call([sys.executable, str(script)])
    print(f"--- {script.name}: exit {rc}, {time.perf_counter() - t0:.1f} s", flush=True)
    if rc:
        failed.append(script.name)
if failed:
    print("failed:", ", ".join(failed))
sys.exit(1 if failed else 0)
