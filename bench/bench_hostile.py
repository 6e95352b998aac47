"""What the hostile-input bounds cost on the normal path, measured side by side in one
run on the default campaign (config/programs/campaign.yaml, ~2.2 M samples):

- MCAP read with the chunk bounds (zstd frame header checked before every decompression)
  against the same read with that check switched off;
- MCAP write atomic (beside, fsync, rename: `write_campaign_file`) against in place
  (the live recorder's way);
- the YAML reader (depth counted while composing, aliases expanded in a count) against plain
  `yaml.safe_load` on the shipped parameter file and programs.
Target: the bounded read and YAML paths within 1.10x of the unbounded ones. The atomic write
is reported, not held to it: its extra cost is the fsync that makes an output complete or absent.
"""

import sys
import tempfile
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bushing_ros.logs import mcap_scan  # noqa: E402
from bushing_ros.logs.mcap_io import CampaignWriter, read_campaign, write_campaign_file  # noqa: E402
from bushing_ros.model import paper_model  # noqa: E402
from bushing_ros.rig.program import load_program  # noqa: E402
from bushing_ros.rig.runner import CampaignRunner  # noqa: E402
from bushing_ros.rig.timeline import render  # noqa: E402
from bushing_ros.yaml_files import parse_yaml  # noqa: E402


def best(fn, repeat=3):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def _unchecked_decompress(compression, data, size):
    d = mcap_scan._ZSTD.get("d")
    if d is None:
        import zstandard

        d = mcap_scan._ZSTD["d"] = zstandard.ZstdDecompressor()
    return d.decompress(data, max_output_size=size) if compression == "zstd" else bytes(data)


def main():
    runner = CampaignRunner(render(load_program(ROOT / "config/programs/campaign.yaml")))
    runner.run_offline(paper_model())
    campaign = runner.to_campaign()
    n = len(campaign.t_ns)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "c.mcap"
        t_atomic = best(lambda: write_campaign_file(path, campaign, windows=runner.windows))

        def in_place():
            with CampaignWriter(Path(tmp) / "live.mcap") as w:
                w.write_campaign(campaign.meta)
                w.write_arrays(campaign.t_ns, campaign.d, campaign.f)
                for rec in runner.windows:
                    w.write_test(rec)

        t_place = best(in_place)
        rows.append(("MCAP write: atomic / in place", t_atomic, t_place))
        t_bounded = best(lambda: read_campaign(path))
        checked = mcap_scan._decompress
        mcap_scan._decompress = _unchecked_decompress
        try:
            t_plain = best(lambda: read_campaign(path))
        finally:
            mcap_scan._decompress = checked
        rows.append(("MCAP read: bounded / unchecked", t_bounded, t_plain))
    texts = [p.read_text() for p in (ROOT / "config/table2_axial.yaml",
                                     *sorted((ROOT / "config/programs").glob("*.yaml")))]
    t_yaml = best(lambda: [parse_yaml(t, "<bench>") for t in texts for _ in range(20)])
    t_safe = best(lambda: [yaml.safe_load(t) for t in texts for _ in range(20)])
    rows.append(("YAML: bounded / safe_load", t_yaml, t_safe))
    print(f"{n} samples; best of 3")
    print(f"{'':34} {'bounded s':>10} {'plain s':>10} {'ratio':>7}")
    ok = True
    for name, a, b in rows:
        ratio = a / b
        if not name.startswith("MCAP write"):
            ok &= ratio <= 1.10
        print(f"{name:34} {a:10.3f} {b:10.3f} {ratio:7.3f}")
    print("target (read, YAML <= 1.10x):", "met" if ok else "NOT met")
    return 0


if __name__ == "__main__":
    sys.exit(main())
