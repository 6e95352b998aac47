"""Calibration wall times on the full default campaign (Table 1 + validation suite, 100 Hz).

Targets: paper method < 5 s, direct method < 60 s on this machine. Also the direct
method's time per forward simulation (one unit Prony mode over the whole continuous record)
next to one full-model forward run, measured in the same process.
"""

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bushing_ros.calibration.direct_method import calibrate_direct  # noqa: E402
from bushing_ros.calibration.paper_method import calibrate_paper  # noqa: E402
from bushing_ros.calibration.validation import model_forces  # noqa: E402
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
    n = len(camp.t_ns)
    t0 = time.perf_counter()
    paper = calibrate_paper([camp])
    t_paper = time.perf_counter() - t0
    t0 = time.perf_counter()
    direct = calibrate_direct([camp])
    t_direct = time.perf_counter() - t0
    t0 = time.perf_counter()
    model_forces(direct.model, camp)
    t_full = time.perf_counter() - t0
    print(f"campaign: {len(camp.tests)} tests, {n} samples; read in {t_read:.2f} s")
    print(f"{'step':<44}{'time (s)':>10}{'target':>9}{'ratio':>8}")
    print(f"{'paper method (Eq. 9-17 + Table 3)':<44}{t_paper:>10.3f}{5:>9}{t_paper / 5:>8.2f}")
    print(f"{'direct method (BIC, modes ' + str(direct.modes) + ')':<44}{t_direct:>10.3f}"
          f"{60:>9}{t_direct / 60:>8.2f}")
    print(f"{'direct: per unit-mode forward simulation':<44}{direct.forward_time_s:>10.4f}"
          f"{'':>9}{'':>8}   ({direct.forward_evals} runs)")
    print(f"{'full model forward run (all modes)':<44}{t_full:>10.4f}")
    print(f"paper: tests used {len(paper.tests_used)}, Table 3 max "
          f"{max(paper.table3_pct.values()):.3g} %; direct: {len(direct.tests_used)} tests")


if __name__ == "__main__":
    main()
