"""Offline campaign throughput: the full default campaign (config/programs/campaign.yaml).

Measured side by side in one run: render, rig set-up, the model over the whole timeline
(vectorised, the `bushing simulate` path), the same with a force limit (block by block), the
scalar step_dt loop on a slice (the node's per-sample path), MCAP write and read by the
fast path and by the mcap library (engine="mcap", the path before it) on the same campaign.
Targets: offline model path >= 1e6 samples/s; MCAP write and read >= 5e5 samples/s.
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
from bushing_ros.rig.program import load_program  # noqa: E402
from bushing_ros.rig.runner import CampaignRunner  # noqa: E402
from bushing_ros.rig.timeline import render  # noqa: E402


def timed(fn):
    t0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - t0, time.process_time() - c0


def _same_file(a: Path, b: Path) -> bool:
    if a.stat().st_size != b.stat().st_size:
        return False
    with open(a, "rb") as fa, open(b, "rb") as fb:
        while True:
            x, y = fa.read(1 << 22), fb.read(1 << 22)
            if x != y:
                return False
            if not x:
                return True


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
    io_rows = []
    with tempfile.TemporaryDirectory() as tmp:
        files = {}
        for engine in ("fast", "mcap"):
            path = Path(tmp) / f"campaign_{engine}.mcap"
            _, t, c = timed(lambda p=path, e=engine: write_campaign_file(
                p, campaign, runner.windows, meta=runner.campaign_meta(), engine=e))
            files[engine] = path
            io_rows.append((f"MCAP write ({engine})", t, c))
        size = files["fast"].stat().st_size
        same_bytes = _same_file(files["fast"], files["mcap"])
        backs = {}
        for engine in ("fast", "mcap"):
            backs[engine], t, c = timed(lambda e=engine: read_campaign(files["fast"], engine=e))
            io_rows.append((f"MCAP read ({engine})", t, c))
        for back in backs.values():
            assert np.array_equal(back.f, runner.f_measured)
            assert np.array_equal(back.t_ns, campaign.t_ns)
    rows += [(name, n, t) for name, t, _ in io_rows]
    print(f"full default campaign: {n} samples at {tl.sample_rate_hz:g} Hz, "
          f"{len(tl.windows)} tests, MCAP {size / 1e6:.1f} MB")
    print(f"{'stage':34s} {'samples':>10s} {'wall s':>8s} {'samples/s':>11s} {'vs model':>9s}")
    for name, k, t in rows:
        rate = k / t
        print(f"{name:34s} {k:10d} {t:8.2f} {rate:11.3g} {rate / (n / t_model):9.3f}")
    print()
    print("MCAP I/O, fast path vs the mcap library (engine='mcap'), same run, 2 messages/sample;"
          f" files byte-identical: {same_bytes}")
    print(f"{'stage':22s} {'wall s':>8s} {'cpu s':>8s} {'samples/s wall':>15s} "
          f"{'samples/s cpu':>14s} {'x (wall)':>9s} {'x (cpu)':>8s}")
    ref = {r[0].split(" (")[0]: r for r in io_rows if r[0].endswith("(mcap)")}
    for name, t, c in io_rows:
        base = ref[name.split(" (")[0]]
        print(f"{name:22s} {t:8.2f} {c:8.2f} {n / t:15.3g} {n / c:14.3g} "
              f"{base[1] / t:9.1f} {base[2] / c:8.1f}")
    print("target: >= 5e5 samples/s for both write and read")
    print(f"model path: {n / t_model:.3g} samples/s wall, {n / c_model:.3g} samples/s CPU "
          f"(target >= 1e6)")


if __name__ == "__main__":
    main()
