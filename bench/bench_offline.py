"""Offline campaign throughput: the full default campaign (config/programs/campaign.yaml).

Measured side by side in one run: render, rig set-up, the model over the whole timeline
(vectorised, the `bushing simulate` path), the same with a force limit (block by block), the
scalar step_dt loop on a slice (the node's per-sample path), MCAP write and read.
Target: offline model path >= 1e6 samples/s.
"""

import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bushing_ros.logs.mcap_io import read_campaign, write_campaign_file  # noqa: E402
from bushing_ros.model import BushingState, paper_model  # noqa: E402
from bushing_ros.rig.config import RigConfig  # noqa: E402
from bushing_ros.rig.program import load_program, render  # noqa: E402
from bushing_ros.rig.runner import CampaignRunner  # noqa: E402


def timed(fn):
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - t0, time.process_time() - c0


def main():
    program = load_program(ROOT / "config/programs/campaign.yaml")
    model = paper_model()
    tl, t_render, _ = timed(lambda: render(program))
    n = len(tl)
    rows = [("render", n, t_render)]
    runner, t_setup, _ = timed(lambda: CampaignRunner(tl))
    rows.append(("runner set-up", n, t_setup))
    _, t_model, c_model = timed(lambda: runner.run_offline(model))
    rows.append(("model, vectorised (simulate)", n, t_model))
    limited = CampaignRunner(tl, RigConfig(force_limit_N=1e9))
    _, t_lim, _ = timed(lambda: limited.run_offline(model))
    rows.append(("model, with force limit", n, t_lim))
    m = 200_000
    state = BushingState(model)
    d = tl.d_command[:m].tolist()

    def scalar():
        last = None
        for t_ns, di in zip(tl.t_ns[:m].tolist(), d):
            state.step_dt(0.0 if last is None else (t_ns - last) * 1e-9, di)
            last = t_ns
    _, t_scalar, _ = timed(scalar)
    rows.append(("model, step_dt loop (node path)", m, t_scalar))
    campaign = runner.to_campaign()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "campaign.mcap"
        _, t_write, _ = timed(lambda: write_campaign_file(path, campaign, runner.windows,
                                                          meta=runner.campaign_meta()))
        size = path.stat().st_size
        rows.append(("MCAP write (2 messages/sample)", n, t_write))
        back, t_read, _ = timed(lambda: read_campaign(path))
        rows.append(("MCAP read", n, t_read))
        assert np.array_equal(back.f, runner.f_measured)
    print(f"full default campaign: {n} samples at {tl.sample_rate_hz:g} Hz, "
          f"{len(tl.windows)} tests, MCAP {size / 1e6:.1f} MB")
    print(f"{'stage':34s} {'samples':>10s} {'wall s':>8s} {'samples/s':>11s} {'vs model':>9s}")
    for name, k, t in rows:
        rate = k / t
        print(f"{name:34s} {k:10d} {t:8.2f} {rate:11.3g} {rate / (n / t_model):9.3f}")
    print(f"model path: {n / t_model:.3g} samples/s wall, {n / c_model:.3g} samples/s CPU "
          f"(target >= 1e6)")


if __name__ == "__main__":
    main()
