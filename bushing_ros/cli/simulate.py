"""`bushing simulate`: a campaign program through the model core offline, into an MCAP log.

Same rig (actuator, load cell, limits), same samples and same core as `rig_emulator` with
`bushing_node` over DDS, so the forces equal the DDS-recorded ones bit for bit.
"""

import time
from pathlib import Path

from ..paths import config_path, default_params
from . import argtypes

HELP = "run a campaign program through the model offline and record it as an MCAP log"


def add_arguments(p):
    p.add_argument("--params", type=Path, default=None,
                   help="bushing parameter file (default: the paper's Table 2)")
    p.add_argument("--program", type=Path, default=None,
                   help="campaign program YAML (default: config/programs/campaign.yaml)")
    p.add_argument("-o", "--output", type=Path, required=True, help="MCAP file to write")
    p.add_argument("--rate", type=argtypes.rate_hz, default=None, metavar="HZ",
                   help="override the program's sample rate")
    p.add_argument("--rig", type=Path, default=None,
                   help="rig settings YAML (actuator, load cell, limits; default: ideal)")
    p.add_argument("--seed", type=argtypes.seed, default=0, help="seed of the load-cell noise")
    p.add_argument("--clock", action="store_true", help="also record /clock")


def run(args) -> dict:
    from ..logs.mcap_io import write_campaign_file
    from ..model.params import load_model
    from ..rig.config import RigConfig, load_rig_config
    from ..rig.program import load_program
    from ..rig.runner import CampaignRunner
    from .progress import Progress

    params = args.params or default_params()
    program_path = args.program or config_path("programs", "campaign.yaml")
    model = load_model(params)
    program = load_program(program_path, sample_rate_hz=args.rate)
    rig = load_rig_config(args.rig) if args.rig else RigConfig()
    t0 = time.perf_counter()
    runner = CampaignRunner(program, rig, seed=args.seed).run_offline(model)
    t_model = time.perf_counter() - t0
    campaign = runner.to_campaign(source=str(args.output))
    meta = runner.campaign_meta(params=str(params), writer="bushing simulate")
    with Progress(len(campaign.t_ns), "writing MCAP") as step:
        write_campaign_file(args.output, campaign, windows=runner.windows,
                            command=rig.actuator is not None, meta=meta, clock=args.clock,
                            progress=step)
    wall = time.perf_counter() - t0
    aborted = [w.id for w in runner.windows if w.aborted]
    n = len(campaign.t_ns)
    print(f"simulated {program.name}: {len(runner.windows)} tests, {n} samples at "
          f"{runner.timeline.sample_rate_hz:g} Hz in {t_model:.2f} s "
          f"({n / max(t_model, 1e-9):.3g} samples/s); wrote {args.output} in {wall:.2f} s"
          + (f"; aborted: {', '.join(aborted)}" if aborted else ""))
    return {"output": str(args.output), "samples": n, "tests": len(runner.windows),
            "aborted": aborted, "program": program.name,
            "sample_rate_hz": runner.timeline.sample_rate_hz, "params": str(params),
            "model_s": t_model, "wall_s": wall}
