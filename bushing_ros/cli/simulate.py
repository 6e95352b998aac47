"""`bushing simulate`: a campaign program through the model core offline, into an MCAP log.

Same rig (actuator, load cell, limits), same samples and same core as `rig_emulator` with
`bushing_node` over DDS, so the forces equal the DDS-recorded ones bit for bit.
"""

import time
from pathlib import Path

from ..errors import BadInput
from ..paths import config_path, default_params
from . import argtypes

HELP = "run a campaign program through the model offline and record it as an MCAP log"


def add_arguments(p):
    p.add_argument("--params", type=Path, default=None,
                   help="bushing parameter file (default: the paper's Table 2)")
    p.add_argument("--program", type=Path, default=None,
                   help="campaign program YAML (default: config/programs/campaign.yaml)")
    p.add_argument("-o", "--output", type=Path, required=True,
                   help="MCAP file to write (a rosbag2 bag directory with --split-*)")
    p.add_argument("--rate", type=argtypes.rate_hz, default=None, metavar="HZ",
                   help="override the program's sample rate")
    p.add_argument("--rest-rate", type=argtypes.rate_hz, default=None, metavar="HZ",
                   help="log the rests at this lower rate (e.g. 1 Hz between 50 Hz tests)")
    p.add_argument("--rig", type=Path, default=None,
                   help="rig settings YAML (actuator, load cell, limits; default: ideal)")
    p.add_argument("--seed", type=argtypes.seed, default=0, help="seed of the load-cell noise")
    p.add_argument("--clock", action="store_true", help="also record /clock")
    p.add_argument("--split-bytes", type=argtypes.split_bytes, default=None, metavar="N",
                   help="write a rosbag2 bag directory, a new split file when one reaches N "
                        "bytes")
    p.add_argument("--split-tests", type=argtypes.split_tests, default=None, metavar="N",
                   help="write a rosbag2 bag directory, a new split file before every N-th "
                        "test")
    p.add_argument("--no-test-records", action="store_true",
                   help="leave out the bushing_ros.test records (a log as other programs "
                        "write it: readers find the tests from the signal)")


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
    if args.rest_rate is not None:
        if not args.rest_rate > 0:
            raise BadInput(f"--rest-rate: must be > 0 Hz, got {args.rest_rate}")
        program = program.with_rest_rate(args.rest_rate)
    rig = load_rig_config(args.rig) if args.rig else RigConfig()
    t0 = time.perf_counter()
    runner = CampaignRunner(program, rig, seed=args.seed).run_offline(model)
    t_model = time.perf_counter() - t0
    campaign = runner.to_campaign(source=str(args.output))
    meta = runner.campaign_meta(params=str(params), writer="bushing simulate")
    windows = [] if args.no_test_records else runner.windows
    split = args.split_bytes is not None or args.split_tests is not None
    with Progress(len(campaign.t_ns), "writing MCAP") as step:
        if split:
            from ..logs.bag_dirs import write_bag

            files = write_bag(args.output, campaign, windows, split_bytes=args.split_bytes,
                              split_tests=args.split_tests, command=rig.actuator is not None,
                              meta=meta, clock=args.clock, progress=step)
        else:
            write_campaign_file(args.output, campaign, windows=windows,
                                command=rig.actuator is not None, meta=meta, clock=args.clock,
                                progress=step)
    wall = time.perf_counter() - t0
    aborted = [w.id for w in runner.windows if w.aborted]
    n = len(campaign.t_ns)
    rests = (f" (rests logged at {program.rest_rate_hz:g} Hz)"
             if program.rest_rate_hz is not None else "")
    print(f"simulated {program.name}: {len(runner.windows)} tests, {n} samples at "
          f"{runner.timeline.sample_rate_hz:g} Hz{rests} in {t_model:.2f} s "
          f"({n / max(t_model, 1e-9):.3g} samples/s); wrote {args.output} in {wall:.2f} s"
          + (f" ({len(files)} split files)" if split else "")
          + (f"; aborted: {', '.join(aborted)}" if aborted else ""))
    return {"output": str(args.output), "samples": n, "tests": len(runner.windows),
            "aborted": aborted, "program": program.name,
            "sample_rate_hz": runner.timeline.sample_rate_hz, "params": str(params),
            "rest_rate_hz": program.rest_rate_hz,
            "model_s": t_model, "wall_s": wall}
