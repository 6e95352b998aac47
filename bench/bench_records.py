"""Records as labs make them, on the full default campaign (config/programs/campaign.yaml).

Measured side by side in one run, all on the same samples: the single-file read (tests from
the records: the reference), the same campaign as a rosbag2 bag directory of 3 split files,
the single file without test records (tests found from the displacement), the recognition
alone, and a mixed-rate record (rests at 1 Hz, tests at 100 Hz) without records.
Targets: a bag directory reads within 1.2x of the single file; reading with recognition
>= 5e5 samples/s.
"""

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "test"))

from mixed_rate import mixed_rate  # noqa: E402

from bushing_ros.logs import read_logs  # noqa: E402
from bushing_ros.logs.bag_dirs import write_bag  # noqa: E402
from bushing_ros.logs.mcap_io import write_campaign_file  # noqa: E402
from bushing_ros.logs.segment import find_tests  # noqa: E402
from bushing_ros.model import paper_model  # noqa: E402
from bushing_ros.rig.config import RigConfig  # noqa: E402
from bushing_ros.rig.program import load_program  # noqa: E402
from bushing_ros.rig.runner import CampaignRunner  # noqa: E402


def timed(fn, repeat=2):
    """(result, best CPU seconds of `repeat` runs): CPU time, since the machine is shared."""
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.process_time()
        out = fn()
        best = min(best, time.process_time() - t0)
    return out, best


def main():
    program = load_program(ROOT / "config/programs/campaign.yaml")
    runner = CampaignRunner(program, RigConfig(noise_sigma_N=0.5), seed=1)
    runner.run_offline(paper_model())
    c = runner.to_campaign()
    n = len(c.t_ns)
    mixed = mixed_rate(c, runner.windows, 1.0)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        write_campaign_file(tmp / "one.mcap", c, runner.windows, meta=runner.campaign_meta())
        k = len(runner.windows) // 3 + 1
        write_bag(tmp / "bag", c, runner.windows, split_tests=k, meta=runner.campaign_meta())
        write_campaign_file(tmp / "bare.mcap", c, windows=[])
        write_campaign_file(tmp / "mixed.mcap", mixed, windows=[])
        one, t_one = timed(lambda: read_logs(tmp / "one.mcap"))
        rows.append(("single file, test records", n, t_one))
        bag, t_bag = timed(lambda: read_logs(tmp / "bag"))
        assert np.array_equal(bag.f, one.f) and len(bag.tests) == len(one.tests)
        rows.append((f"bag dir, {len(list((tmp / 'bag').glob('*.mcap')))} split files", n,
                     t_bag))
        bare, t_bare = timed(lambda: read_logs(tmp / "bare.mcap"))
        rows.append(("single file, no records (recognition)", n, t_bare))
        found, t_rec = timed(lambda: find_tests(one))
        rows.append(("recognition alone", n, t_rec))
        mx, t_mx = timed(lambda: read_logs(tmp / "mixed.mcap"))
        rows.append(("mixed-rate file, no records", len(mixed.t_ns), t_mx))
    kinds = sum(a.kind == w.kind for a, w in zip(bare.tests, runner.windows))
    kinds_mx = sum(a.kind == w.kind for a, w in zip(mx.tests, runner.windows))
    print(f"full default campaign: {n} samples, {len(runner.windows)} tests; recognised "
          f"{len(bare.tests)} tests, {kinds} of the generator's kinds (mixed-rate: "
          f"{len(mx.tests)}, {kinds_mx})")
    print(f"{'read':40s} {'samples':>10s} {'cpu s':>8s} {'samples/s':>11s} {'x single':>9s}")
    for name, k, t in rows:
        print(f"{name:40s} {k:10d} {t:8.3f} {k / t:11.3g} {t / t_one:9.2f}")
    print("targets: bag dir <= 1.2x the single file; with recognition >= 5e5 samples/s")


if __name__ == "__main__":
    main()
