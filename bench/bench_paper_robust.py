"""The paper's method on real-looking data, before and after the robustness work.

The default campaign (Table 1 + validation suite, 100 Hz) recorded from the friction bushing
(config/examples/friction.yaml) through the noisy load cell (config/rig/loadcell_noise.yaml),
calibrated by the paper method as it was before (loaded from git, commit BEFORE) and as it is,
in the same process. Also the noise gain of Eq. 11 (rms error of R / load-cell sigma) with the
old and the new tau bounds of Eq. 10, on the same noise draws.
"""

import importlib.util
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bushing_ros.calibration import paper_method as after  # noqa: E402
from bushing_ros.logs import read_logs  # noqa: E402

BEFORE = "f1b80aa~1"       # the last commit with the unconstrained Eq. 10 / Eq. 16


def load_before():
    try:
        src = subprocess.run(["git", "-C", str(ROOT), "show",
                              f"{BEFORE}:bushing_ros/calibration/paper_method.py"],
                             check=True, capture_output=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    name = "bushing_ros.calibration._paper_method_before"
    spec = importlib.util.spec_from_loader(name, loader=None)
    mod = importlib.util.module_from_spec(spec)
    mod.__package__ = "bushing_ros.calibration"
    exec(compile(src, f"{BEFORE}:paper_method.py", "exec"), mod.__dict__)
    return mod


def summarise(res):
    worst = 0.0
    for pf in res.prony.values():
        s = pf.series
        worst = max(worst, (abs(s.g_inf) + sum(map(abs, s.g))) / max(abs(s.g_inf + sum(s.g)),
                                                                     1e-300))
    gmin = min(min(pf.series.g) / (pf.series.g_inf + sum(pf.series.g))
               for pf in res.prony.values())
    return {"tests used": len(res.tests_used), "E1 (%)": res.E_pct["d"],
            "E3 (%)": res.E_pct["d3"], "Table 3 max (%)": max(res.table3_pct.values()),
            "sum|C| / G(0)": worst, "min g / G(0)": gmin}


def eq10_noise_gain():
    rise = np.array([8.0, 6.0, 4.0, 2.0, 1.0, 0.5])
    rng = np.random.default_rng(0)
    rows = []
    for tau, c2 in ((3.0, 20.0), (30.0, 5.0), (60.0, 1.0)):
        x = rise / tau
        y = 150.0 + c2 * (1 - np.exp(-x)) / x
        Y = y[:, None] + rng.normal(0, 0.5, (6, 2000))
        g = []
        for bounds in ((rise.min() / 100, rise.max() * 100), None):
            fit = after.extrapolate_step_response(rise, Y, tau_bounds_s=bounds)
            g.append(float(np.sqrt(np.mean((fit.R - 150.0 - c2) ** 2))) / 0.5)
        rows.append((tau, c2, *g))
    return rows


def main():
    env = dict(os.environ, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               FASTDDS_BUILTIN_TRANSPORTS="UDPv4")
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "friction.mcap"
        subprocess.run([sys.executable, "-m", "bushing_ros", "simulate",
                        "--params", str(ROOT / "config" / "examples" / "friction.yaml"),
                        "--rig", str(ROOT / "config" / "rig" / "loadcell_noise.yaml"),
                        "-o", str(log)], check=True, env=env, stdout=subprocess.DEVNULL)
        camp = read_logs([log])
    print(f"friction campaign: {len(camp.tests)} tests, {len(camp.t_ns)} samples at 100 Hz")
    cols = {}
    before = load_before()
    for label, mod in (("before", before), ("after", after)):
        if mod is None:
            continue
        t0 = time.perf_counter()
        res = mod.calibrate_paper([camp])
        cols[label] = dict(summarise(res), **{"wall time (s)": time.perf_counter() - t0})
    names = list(next(iter(cols.values())))
    print(f"{'paper method':<18}" + "".join(f"{c:>14}" for c in cols))
    for n in names:
        print(f"{n:<18}" + "".join(f"{cols[c][n]:>14.4g}" for c in cols))
    print("\nEq. 11 noise gain (rms R error / sigma, 2000 draws, sigma = 0.5 N)")
    print(f"{'tau (s)':>8}{'C2 (N)':>8}{'tau>=Tmin/100':>15}{'tau>=Tmin/2':>13}{'ratio':>8}")
    for tau, c2, old, new in eq10_noise_gain():
        print(f"{tau:>8.3g}{c2:>8.3g}{old:>15.3g}{new:>13.3g}{old / new:>8.3g}")


if __name__ == "__main__":
    main()
