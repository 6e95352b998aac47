"""Mixed-rate records: tests at 50 Hz, rests logged at 1 Hz, ~250 k samples.

Measured side by side in one run, on the same campaign (the default program's first 42 tests,
0.5 N load-cell noise) logged two ways: rests at 1 Hz (mixed) and at 50 Hz (constant):
- forward simulation (`BushingState.simulate_ns`, Table 2 model), samples/s; goal: the mixed
  figure within 2x of the constant one. The scalar `step_dt` loop is shown for scale.
- `calibrate --method direct` (modes by BIC) wall time; goal: mixed < 60 s on 2 cores.
"""

import os
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bushing_ros.calibration.direct_method import calibrate_direct  # noqa: E402
from bushing_ros.calibration.validation import campaign_steps_s  # noqa: E402
from bushing_ros.model import BushingState, paper_model  # noqa: E402
from bushing_ros.model.mode_columns import RecordSteps  # noqa: E402
from bushing_ros.paths import config_path  # noqa: E402
from bushing_ros.rig.config import RigConfig  # noqa: E402
from bushing_ros.rig.program import load_program  # noqa: E402
from bushing_ros.rig.runner import CampaignRunner  # noqa: E402

N_TESTS = 42


def campaign(rest_rate_hz):
    program = load_program(config_path("programs", "campaign.yaml"), sample_rate_hz=50.0)
    program = replace(program, tests=program.tests[:N_TESTS]).with_rest_rate(rest_rate_hz)
    runner = CampaignRunner(program, RigConfig(noise_sigma_N=0.5), seed=5)
    return runner.run_offline(paper_model()).to_campaign()


def best_of(fn, repeats=3):
    best, out = float("inf"), None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main():
    mixed, const = campaign(1.0), campaign(None)
    model = paper_model()
    steps = np.unique(np.diff(mixed.t_ns))
    print(f"mixed: {len(mixed.t_ns)} samples ({len(steps)} distinct steps), constant: "
          f"{len(const.t_ns)} samples; {len(mixed.tests)} tests")
    t_m, f_m = best_of(lambda: BushingState(model).simulate_ns(mixed.t_ns, mixed.d))
    t_c, _ = best_of(lambda: BushingState(model).simulate_ns(const.t_ns, const.d))
    n_loop = 20_000
    dt = (np.diff(mixed.t_ns[:n_loop]) * 1e-9).tolist()

    def loop():
        s = BushingState(model)
        s.step_dt(0.0, float(mixed.d[0]))
        for a, b in zip(dt, mixed.d[1:n_loop].tolist()):
            s.step_dt(a, b)
    t_l, _ = best_of(loop, 1)
    rate_m, rate_c, rate_l = len(mixed.t_ns) / t_m, len(const.t_ns) / t_c, n_loop / t_l
    print(f"{'forward simulation (Table 2)':<44}{'samples/s':>12}{'ratio':>8}")
    print(f"{'  constant rate (50 Hz throughout)':<44}{rate_c:>12.3e}{1.0:>8.2f}")
    print(f"{'  mixed rate (rests at 1 Hz), run by run':<44}{rate_m:>12.3e}"
          f"{rate_c / rate_m:>8.2f}   goal <= 2")
    print(f"{'  step_dt sample by sample (for scale)':<44}{rate_l:>12.3e}{rate_c / rate_l:>8.1f}")
    assert np.allclose(f_m[:100], BushingState(model).simulate_ns(mixed.t_ns[:100],
                                                                   mixed.d[:100]))
    cols = []
    for camp in (const, mixed):
        rs = RecordSteps(campaign_steps_s(camp), camp.d)
        rs.column("d3", 1.0)
        cols.append(best_of(lambda rs=rs: rs.column("d3", 0.7), 5)[0])
    print(f"{'one d^3 mode column (best of 5)':<44}{'ms':>12}{'ns/sample':>10}")
    print(f"{'  constant rate':<44}{cols[0] * 1e3:>12.2f}{cols[0] / len(const.t_ns) * 1e9:>10.1f}")
    print(f"{'  mixed rate':<44}{cols[1] * 1e3:>12.2f}{cols[1] / len(mixed.t_ns) * 1e9:>10.1f}")
    print(f"load average (1 min) before the fits: {os.getloadavg()[0]:.1f} on "
          f"{os.cpu_count()} cores")
    t0 = time.perf_counter()
    fit_m = calibrate_direct([mixed])
    t_dm = time.perf_counter() - t0
    t0 = time.perf_counter()
    fit_c = calibrate_direct([const])
    t_dc = time.perf_counter() - t0
    print(f"{'calibrate --method direct (BIC)':<44}{'wall (s)':>12}{'target':>8}")
    print(f"{'  constant rate, ' + str(len(const.t_ns)) + ' samples':<44}{t_dc:>12.2f}"
          f"{'':>8}   modes {fit_c.modes}, {fit_c.forward_evals} columns, "
          f"{fit_c.forward_time_s * 1e3:.1f} ms each")
    print(f"{'  mixed rate, ' + str(len(mixed.t_ns)) + ' samples':<44}{t_dm:>12.2f}{60:>8}"
          f"   modes {fit_m.modes}, {fit_m.forward_evals} columns, "
          f"{fit_m.forward_time_s * 1e3:.1f} ms each")


if __name__ == "__main__":
    main()
