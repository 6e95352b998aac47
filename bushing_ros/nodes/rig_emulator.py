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
from collections import OrderedDict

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


class NoAnswer(RuntimeError):
    """bushing_node did not answer in time (exit 3)."""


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
    from geometry_msgs.msg import WrenchStamped
    from rclpy.node import Node
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from sensor_msgs.msg import JointState
    from std_srvs.srv import Trigger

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

        def start(self, runner, writer):
            opts = self.opts
            self.runner, self.writer = runner, writer
            qos = QoSProfile(depth=max(100, 2 * opts.window), history=HistoryPolicy.KEEP_LAST,
                             reliability=ReliabilityPolicy.RELIABLE)
            self.d_pub = self.create_publisher(JointState, "displacement", qos)
            self.command = runner.rig.actuator is not None
            self.cmd_pub = (self.create_publisher(JointState, "displacement_command", qos)
                            if self.command else None)
            self.clock_pub = (None if opts.realtime
                              else self.create_publisher(Clock, "/clock", qos))
            self.force_sub = self.create_subscription(WrenchStamped, "force", self._on_force,
                                                      qos)
            # Relative: with both nodes under one namespace (-r __ns:=/x) it still finds it.
            self.reset_client = self.create_client(Trigger, f"{opts.bushing_node}/reset")
            self.in_flight = OrderedDict()   # stamp_ns -> Sample
            self.unmatched = 0
            self.n_recorded = 0
            self.last_answer = time.monotonic()
            self._buf = ([], [], [], [])     # t_ns, d_actual, force measured, d_command
            self._msg = JointState()
            self._msg.name = [opts.joint_name]
            self._msg.position = [0.0]
            self._clock = Clock()
            self.progress = _NoProgress()
            self.probes = set()           # stamps of handshake probes not yet answered
            self.probe_answered = False
            self._probe_k = 0

        def probe(self):
            """One probe sample (d = 0, stamped k ns) before the reset wipes the history."""
            self._probe_k += 1
            k = self._probe_k
            msg = self._msg
            msg.header.stamp.sec, msg.header.stamp.nanosec = 0, k
            msg.position[0] = 0.0
            self.probes.add(k)
            self.d_pub.publish(msg)

        def send(self, sample):
            msg = self._msg
            msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(sample.t_ns, 1_000_000_000)
            if self.clock_pub is not None:
                self._clock.clock = msg.header.stamp
                self.clock_pub.publish(self._clock)
            if self.cmd_pub is not None:
                msg.position[0] = sample.d_command
                self.cmd_pub.publish(msg)
            msg.position[0] = sample.d_actual
            if not self.in_flight:
                self.last_answer = time.monotonic()  # the timeout runs from the oldest send
            self.in_flight[sample.t_ns] = sample
            self.d_pub.publish(msg)

        def _on_force(self, msg):
            s = msg.header.stamp
            t_ns = s.sec * 1_000_000_000 + s.nanosec
            if t_ns in self.probes:
                self.probes.discard(t_ns)
                self.probe_answered = True
                return
            sample = self.in_flight.pop(t_ns, None)
            if sample is None:
                self.unmatched += 1   # not ours (another rig, a stale answer): ignored
                return
            self.last_answer = time.monotonic()
            measured = self.runner.record(sample, msg.wrench.force.x)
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

        def connected(self):
            return (self.d_pub.get_subscription_count() >= 1
                    and self.force_sub.get_publisher_count() >= 1)

    return RigEmulator()


def run(opts, ros_args, stop) -> dict:
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from ..logs.mcap_io import CampaignWriter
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
                node.start(runner, writer)
                executor = _executor(opts.executor)
                executor.add_node(node)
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

    def spin_until(pred, timeout):
        end = time.monotonic() + timeout
        while not pred() and not stop.name and rclpy.ok():
            if time.monotonic() > end:
                return False
            executor.spin_once(timeout_sec=SPIN_SLICE_S)
        return pred()

    if not spin_until(node.connected, opts.timeout) and not stop.name:
        raise NoAnswer(f"no bushing_node subscribed to '{node.d_pub.topic_name}' and "
                       f"publishing '{node.force_sub.topic_name}' within {opts.timeout:g} s "
                       "(is bushing_node running in this ROS_DOMAIN_ID?)")
    if not opts.no_reset and not stop.name:
        # Seeing the node's force writer does not mean it has matched our reader: answers it
        # sends before that are lost (the first samples would time out). Probe until answers
        # come back; our writer has matched its reader, so every probe arrives, and the reset
        # below wipes them from the specimen's history. (--no-reset: no probes, the history
        # is the user's.)
        end = time.monotonic() + opts.timeout
        while not node.probe_answered and not stop.name and time.monotonic() < end:
            node.probe()
            spin_until(lambda: node.probe_answered, 0.2)
        if not node.probe_answered and not stop.name:
            raise NoAnswer(f"no force answer on '{node.force_sub.topic_name}' to probe "
                           f"samples within {opts.timeout:g} s (bushing_node stalled?)")
        if not spin_until(lambda: not node.probes, opts.timeout) and not stop.name:
            raise NoAnswer(f"bushing_node answered only some probes on "
                           f"'{node.force_sub.topic_name}'")
        if not spin_until(node.reset_client.service_is_ready, opts.timeout):
            raise NoAnswer(f"service '{node.reset_client.srv_name}' not available within "
                           f"{opts.timeout:g} s (use --bushing-node NAME or --no-reset)")
        from std_srvs.srv import Trigger

        future = node.reset_client.call_async(Trigger.Request())
        if not spin_until(future.done, opts.timeout) and not stop.name:
            raise NoAnswer(f"service '{node.reset_client.srv_name}' did not answer")
    samples = iter(runner)
    pending = None
    t_start = time.monotonic()
    t0_ns = int(runner.t_ns[0]) if len(runner) else 0
    sent = 0
    last_flush = t_start
    with _RigProgress(runner) as progress:
        node.progress = progress
        while not stop.name and rclpy.ok():
            while len(node.in_flight) < opts.window:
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
            if pending is None and not node.in_flight and runner.done:
                break
            if opts.realtime and pending is not None and len(node.in_flight) < opts.window:
                wait = t_start + (pending.t_ns - t0_ns) * 1e-9 - time.monotonic()
                executor.spin_once(timeout_sec=max(0.0, min(wait, SPIN_SLICE_S)))
            else:
                executor.spin_once(timeout_sec=SPIN_SLICE_S)
            if node.in_flight and time.monotonic() - node.last_answer > opts.timeout:
                oldest = next(iter(node.in_flight))
                raise NoAnswer(f"no force answer on '{node.force_sub.topic_name}' for the "
                               f"sample stamped {oldest} ns within {opts.timeout:g} s "
                               "(bushing_node gone or stalled?)")
            now = time.monotonic()
            if now - last_flush > FLUSH_INTERVAL_S:
                node.flush_records()
                writer.flush()
                last_flush = now
        if stop.name and node.in_flight:
            # Interrupted: take the answers already on their way, then finish the file.
            spin_until(lambda: not node.in_flight, min(1.0, opts.timeout))
    wall = time.monotonic() - t_start
    recorded = int(runner.recorded.sum())
    return {"samples": recorded, "sent": sent, "planned": len(runner),
            "tests": len([w for w in runner.windows
                          if runner.recorded[w.start_index:w.end_index + 1].all()]),
            "aborted": [w.id for w in runner.windows if w.aborted],
            "interrupted": stop.name, "wall_s": wall,
            "samples_per_s": recorded / wall if wall > 0 else 0.0,
            "unmatched_answers": node.unmatched}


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
