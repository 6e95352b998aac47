"""`rig_emulator`: plays a campaign program through a running `bushing_node` over DDS.

A thin shell around `rig.runner.CampaignRunner`: the runner says what to send (stamped actual
and commanded positions) and turns the node's answers into load-cell readings; this module
only moves them over DDS and hands them to the MCAP writer. In simulated time (the default)
it keeps a bounded window of samples in flight, as fast as the node answers, and publishes
`/clock`; with `--realtime` it paces the samples on the wall clock (HIL style).
Answers are paired with samples by stamp; with reliable QoS and a window no deeper than the
node's history nothing is lost or reordered.
"""

import argparse
import math
import signal
import sys
import time

from .windowed_client import NoAnswer  # the rig exits 3 with it

EXIT_BAD_INPUT = 2
EXIT_NO_ANSWER = 3
RECORD_BLOCK = 1024          # samples buffered before they go to the MCAP writer (bulk path)
FLUSH_INTERVAL_S = 1.0       # wall time between flushes: what SIGKILL can lose at most
SPIN_SLICE_S = 0.05

DESCRIPTION = """\
Play a campaign program through a running bushing_node over DDS and record it as MCAP.
Publishes `displacement` (and `displacement_command` with an actuator model) and `/clock`,
subscribes `force`. ROS arguments (remaps, e.g. -r displacement:=/rig/d) follow --ros-args.
Exit status: 0 done or interrupted (SIGINT/SIGTERM; the file is finished cleanly),
2 bad input (program, rig file, output path), 3 no force answer from bushing_node in time.
Every option is also a ROS parameter of the node (`--ros-args -p program:=paper_table1.yaml
-p output:=table1.mcap`, names with underscores: joint_name, no_reset, ...); -p wins."""

# option name -> ROS parameter default when the CLI left it unset (ROS params need a type)
PARAMETERS = ("program", "output", "rig", "rate", "seed", "window", "timeout", "realtime",
              "joint_name", "bushing_node", "no_reset", "executor", "clock")


def build_parser():
    from ..cli import argtypes
    from ..paths import config_path

    p = argtypes.OneLineParser(prog="rig_emulator", description=DESCRIPTION,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--program", default=str(config_path("programs", "campaign.yaml")),
                   help="campaign program YAML; a bare name is looked up in config/programs "
                   "(default: campaign.yaml)")
    p.add_argument("-o", "--output", default="", help="MCAP file to write (required)")
    p.add_argument("--rig", default=None, help="rig settings YAML (default: ideal rig)")
    p.add_argument("--rate", type=argtypes.rate_hz, default=None, metavar="HZ",
                   help="override the program's sample rate")
    p.add_argument("--seed", type=argtypes.seed, default=0, help="seed of the load-cell noise")
    p.add_argument("--window", type=argtypes.window_samples, default=32,
                   help="samples in flight at most (<= bushing_node qos_depth) [32]")
    p.add_argument("--timeout", type=argtypes.duration_s, default=10.0, metavar="S",
                   help="seconds to wait for bushing_node / for a force answer [10]")
    p.add_argument("--realtime", action="store_true",
                   help="pace samples on the wall clock instead of simulated time")
    p.add_argument("--clock", action="store_true",
                   help="also record /clock (one message per sample) in the MCAP; "
                   "simulated time only")
    p.add_argument("--joint-name", default="axial", help="JointState joint name [axial]")
    p.add_argument("--bushing-node", default="bushing_node", type=argtypes.ros_node_name,
                   help="node whose ~/reset starts a fresh specimen; relative names resolve "
                   "in the rig's namespace [bushing_node]")
    p.add_argument("--no-reset", action="store_true",
                   help="do not call the node's ~/reset before the campaign")
    p.add_argument("--json", action="store_true",
                   help="print one JSON summary object on stdout as the last output")
    p.add_argument("--executor", choices=("single_threaded", "events"),
                   default="single_threaded", help="rclpy executor [single_threaded]")
    return p


def split_ros_args(argv):
    """(user args, ROS args) from an argv without the program name."""
    if "--ros-args" in argv:
        i = argv.index("--ros-args")
        return argv[:i], argv[i:]
    return argv, []


class Stop:
    """SIGINT/SIGTERM set a flag checked between spin slices (see bushing_node.main)."""

    def __init__(self):
        self.name = None

    def install(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handler)

    def _handler(self, signum, frame):
        self.name = signal.Signals(signum).name


def make_rig_node(opts):
    from rclpy.node import Node
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState

    class RigEmulator(Node):
        """The rig side: sends the runner's samples, pairs the answers by stamp."""

        def __init__(self):
            super().__init__("rig_emulator")
            # Settings: the command line gives the defaults, ROS parameters override them.
            from rcl_interfaces.msg import ParameterDescriptor

            values = {}
            for name in PARAMETERS:
                cli = getattr(opts, name)
                default = {"rig": "", "rate": 0.0}.get(name, cli) if cli is None else cli
                value = self.declare_parameter(name, default, ParameterDescriptor(
                    dynamic_typing=True, read_only=True)).value
                values[name] = _coerce(name, value, type(default))
            values["rig"] = values["rig"] or None
            values["rate"] = values["rate"] or None
            self.opts = argparse.Namespace(**{**vars(opts), **values})

        def start(self, runner, writer, executor, stop):
            from .windowed_client import WindowedClient

            opts = self.opts
            self.runner, self.writer = runner, writer
            depth = max(100, 2 * opts.window)
            qos = QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                             reliability=ReliabilityPolicy.RELIABLE)
            # Relative names: with both nodes under one namespace (-r __ns:=/x) it still works.
            self.client = WindowedClient(self, executor, (opts.joint_name,),
                                         node_name=opts.bushing_node, depth=depth,
                                         timeout=opts.timeout, on_answer=self._on_force,
                                         stop=stop)
            self.command = runner.rig.actuator is not None
            self.cmd_pub = (self.create_publisher(JointState, "displacement_command", qos)
                            if self.command else None)
            self.clock_pub = (None if opts.realtime
                              else self.create_publisher(Clock, "/clock", qos))
            self.n_recorded = 0
            self._buf = ([], [], [], [])     # t_ns, d_actual, force measured, d_command
            self._cmd = JointState()
            self._cmd.name = [opts.joint_name]
            self._cmd.position = [0.0]
            self._position = [0.0]
            self._clock = Clock()
            self.progress = _NoProgress()

        def send(self, sample):
            if self.clock_pub is not None:
                self._clock.clock.sec, self._clock.clock.nanosec = divmod(
                    sample.t_ns, 1_000_000_000)
                self.clock_pub.publish(self._clock)
            if self.cmd_pub is not None:
                cmd = self._cmd
                cmd.header.stamp.sec, cmd.header.stamp.nanosec = divmod(sample.t_ns,
                                                                        1_000_000_000)
                cmd.position[0] = sample.d_command
                self.cmd_pub.publish(cmd)
            self._position[0] = sample.d_actual
            self.client.send(sample.t_ns, self._position, sample)

        def _on_force(self, sample, force):
            measured = self.runner.record(sample, force)
            self.n_recorded += 1
            self.progress.sample_done(sample)
            t, d, f, c = self._buf
            t.append(sample.t_ns)
            d.append(sample.d_actual)
            f.append(measured)
            c.append(sample.d_command)
            if len(t) >= RECORD_BLOCK:
                self.flush_records()

        def flush_records(self):
            t, d, f, c = self._buf
            if t:
                self.writer.write_arrays(t, d, f, d_command=c if self.command else None)
            # (/clock, when recorded, is written by write_arrays: one per sample stamp)
                self._buf = ([], [], [], [])
            for w in self.runner.finished_windows():
                self.writer.write_test(w)

    return RigEmulator()


def run(opts, ros_args, stop) -> dict:
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from ..logs.mcap_writer import CampaignWriter
    from ..rig.config import RigConfig, load_rig_config
    from ..rig.program import load_program
    from ..rig.runner import CampaignRunner

    with rclpy.init(args=["rig_emulator", *ros_args],
                    signal_handler_options=SignalHandlerOptions.NO):
        stop.install()
        node = make_rig_node(opts)
        try:
            opts = node.opts
            if not opts.output:
                raise _bad("-o/--output", "is required (or the ROS parameter 'output')")
            if opts.window < 1:
                raise _bad("--window", f"must be >= 1, got {opts.window}")
            if not (opts.timeout > 0 and math.isfinite(opts.timeout)):
                raise _bad("--timeout", f"must be a positive number of seconds, "
                           f"got {opts.timeout}")
            if opts.executor not in ("single_threaded", "events"):
                raise _bad("--executor", f"must be single_threaded or events, "
                           f"got {opts.executor!r}")
            if opts.clock and opts.realtime:
                raise _bad("--clock", "/clock is only published in simulated time (not with "
                           "--realtime)")
            program = load_program(_program_path(opts.program), sample_rate_hz=opts.rate)
            rig = load_rig_config(opts.rig) if opts.rig else RigConfig()
            runner = CampaignRunner(program, rig, seed=opts.seed)
            writer = CampaignWriter(opts.output, command=rig.actuator is not None,
                                    clock=opts.clock, joint_name=opts.joint_name)
            try:
                writer.write_campaign(runner.campaign_meta(writer="rig_emulator",
                                                           realtime=opts.realtime,
                                                           window=opts.window,
                                                           clock_recorded=opts.clock))
                executor = _executor(opts.executor)
                executor.add_node(node)
                node.start(runner, writer, executor,
                           stop=lambda: bool(stop.name) or not rclpy.ok())
                try:
                    summary = _play(node, executor, runner, writer, opts, stop)
                except NoAnswer as exc:
                    raise NoAnswer(f"{exc}; partial log finished in {opts.output}") from None
                finally:
                    node.flush_records()
                    executor.shutdown()
            finally:
                writer.close()
        finally:
            node.destroy_node()
    summary["output"] = opts.output
    return summary


def _coerce(name, value, kind):
    """A ROS parameter value as the option's type (ints pass as floats, not the reverse),
    in the range the command-line flag allows (0.0 = unset for `rate`)."""
    import argparse

    from ..cli import argtypes

    ok = (isinstance(value, kind) if kind is not float
          else isinstance(value, (int, float)) and not isinstance(value, bool))
    if kind is int and isinstance(value, bool):
        ok = False
    if not ok:
        raise _bad(name, f"ROS parameter must be a {kind.__name__}, got {value!r}")
    check = {"rate": argtypes.rate_hz, "seed": argtypes.seed, "window": argtypes.window_samples,
             "timeout": argtypes.duration_s}.get(name)
    if check is not None and not (name == "rate" and value == 0):
        try:
            check(str(value))
        except argparse.ArgumentTypeError as exc:
            raise _bad(name, str(exc)) from None
    return kind(value)


def _program_path(name):
    """A program file, or a bare name of one shipped in config/programs."""
    from pathlib import Path

    from ..paths import config_path

    path = Path(name)
    if not path.exists() and not path.is_absolute() and len(path.parts) == 1:
        shipped = config_path("programs", name)
        if shipped.exists():
            return shipped
    return path


def _executor(kind):
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor()


def _play(node, executor, runner, writer, opts, stop):
    import rclpy

    client = node.client
    client.wait_connected()
    if not opts.no_reset and not stop.name:
        # Probes, then ~/reset wipes them from the specimen's history (--no-reset: no probes,
        # the history is the user's). See windowed_client.
        client.handshake()
        client.reset()
    samples = iter(runner)
    pending = None
    t_start = time.monotonic()
    t0_ns = int(runner.t_ns[0]) if len(runner) else 0
    sent = 0
    last_flush = t_start
    with _RigProgress(runner) as progress:
        node.progress = progress
        while not stop.name and rclpy.ok():
            while len(client.in_flight) < opts.window:
                if pending is None:
                    pending = next(samples, None)
                    if pending is None:
                        break
                if opts.realtime:
                    due = t_start + (pending.t_ns - t0_ns) * 1e-9
                    if time.monotonic() < due:
                        break
                node.send(pending)
                sent += 1
                pending = None
            if pending is None and not client.in_flight and runner.done:
                break
            if opts.realtime and pending is not None and len(client.in_flight) < opts.window:
                wait = t_start + (pending.t_ns - t0_ns) * 1e-9 - time.monotonic()
                executor.spin_once(timeout_sec=max(0.0, min(wait, SPIN_SLICE_S)))
            else:
                executor.spin_once(timeout_sec=SPIN_SLICE_S)
            client.check_answers()
            now = time.monotonic()
            if now - last_flush > FLUSH_INTERVAL_S:
                node.flush_records()
                writer.flush()
                last_flush = now
        if stop.name and client.in_flight:
            # Interrupted: take the answers already on their way, then finish the file.
            end = time.monotonic() + min(1.0, opts.timeout)
            while client.in_flight and time.monotonic() < end:
                executor.spin_once(timeout_sec=SPIN_SLICE_S)
    wall = time.monotonic() - t_start
    recorded = int(runner.recorded.sum())
    return {"samples": recorded, "sent": sent, "planned": len(runner),
            "tests": len([w for w in runner.windows
                          if runner.recorded[w.start_index:w.end_index + 1].all()]),
            "aborted": [w.id for w in runner.windows if w.aborted],
            "interrupted": stop.name, "wall_s": wall,
            "samples_per_s": recorded / wall if wall > 0 else 0.0,
            "unmatched_answers": client.unmatched}


class _NoProgress:
    def sample_done(self, sample):
        pass


class _RigProgress:
    """Two bars on a terminal: the campaign, and the test under way (samples/s in both).

    Quiet (no tqdm at all) when `cli.progress.wanted()` says so: stderr not a TTY, or CI set.
    """

    def __init__(self, runner):
        from ..cli.progress import wanted

        self.runner = runner
        self.campaign = self.test = None
        self._test_index = None
        self._tqdm = None
        if wanted():
            try:
                from tqdm import tqdm
            except ImportError:
                return
            self._tqdm = tqdm
            self.campaign = tqdm(total=len(runner), desc=f"campaign {runner.program.name}",
                                 unit="sample", unit_scale=True, file=sys.stderr, position=0,
                                 leave=True, mininterval=0.2)

    def sample_done(self, sample):
        if self.campaign is None:
            return
        self.campaign.update(1)
        k = sample.test_index
        if k < 0:
            return
        if k != self._test_index:
            if self.test is not None:
                self.test.close()
            self._test_index = k
            w = self.runner.windows[k]
            self.test = self._tqdm(total=w.end_index - w.start_index + 1,
                                   desc=f"  test {w.id} ({k + 1}/{len(self.runner.windows)})",
                                   unit="sample", unit_scale=True, file=sys.stderr,
                                   position=1, leave=False, mininterval=0.2)
        self.test.update(1)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        for bar in (self.test, self.campaign):
            if bar is not None:
                bar.close()


def _bad(option, rule):
    from ..errors import BadInput

    return BadInput(f"option '{option}': {rule}")


def main(args=None) -> int:
    # `args` is an argv like sys.argv: program name first.
    argv = list(sys.argv if args is None else args)[1:]
    user, ros_args = split_ros_args(argv)
    opts = build_parser().parse_args(user)   # --help prints usage and exits 0, no ROS
    from ..errors import BadInput

    stop = Stop()
    try:
        summary = run(opts, ros_args, stop)
    except BadInput as exc:
        print(f"rig_emulator: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except NoAnswer as exc:
        print(f"rig_emulator: error: {exc}", file=sys.stderr)
        return EXIT_NO_ANSWER
    except KeyboardInterrupt:
        return 0
    print(f"rig_emulator: {summary['samples']} of {summary['planned']} samples, "
          f"{summary['tests']} tests recorded in {summary['wall_s']:.2f} s "
          f"({summary['samples_per_s']:.0f} samples/s) -> {summary['output']}"
          + (f"; interrupted by {summary['interrupted']}" if summary["interrupted"] else "")
          + (f"; aborted: {', '.join(summary['aborted'])}" if summary["aborted"] else ""),
          file=sys.stderr)
    if opts.json:
        from ..cli import json_text

        print(json_text(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
