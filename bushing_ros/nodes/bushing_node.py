"""`bushing_node`: the virtual bushing on ROS 2 (the entry point; the node is `node_shell`).

Subscribes `displacement` (sensor_msgs/JointState, metres or radians per joint) and answers each
sample on `effort` (JointState, the input's joint names and stamp, effort in N or N·m) and, for a
single joint, on `force` (geometry_msgs/WrenchStamped, wrench.force.x in newtons). The step is
dt = (stamp_ns - last_stamp_ns) * 1e-9 from integer nanoseconds, exactly as the offline runners
compute it, so the node's forces are bit-identical to `bushing simulate`. Which samples are
accepted is `sample_gate.SampleGate` (no ROS); the parameters are `node_parameters.SETTINGS`.
"""

import faulthandler
import gc
import signal
import sys

from ..errors import one_line

USAGE = """\
usage: bushing_node [--help] [--ros-args --params-file PARAMS.yaml [-p NAME:=VALUE ...]]

The virtual Pipkin-Rogers bushing, one or many joints. Subscribes `displacement`
(sensor_msgs/JointState, m or rad), publishes `effort` (JointState, N or N·m, the input's names
and stamp) and, for a single joint, `force` (geometry_msgs/WrenchStamped, N, stamp copied).
Optional input `displacement_raw` (std_msgs/Float64, m, stamped on arrival with the node clock).
Service `~/reset` (std_srvs/Trigger) forgets the material history of every joint; a JointState
on `~/reset_joints` forgets that of the joints it names. Health: `/diagnostics` and `~/stats`
(std_msgs/String, JSON, transient local), both live.

The model is read from the parameters `units.*` and `model.*` (a ROS 2 params file, e.g.
config/table2_axial.yaml); without them the paper's Table 2 model is used. A joint may have its
own: `joint_params.<joint>.units.*` / `.model.*`, or `joint_params.<joint>.params_file`.

parameters (README.md lists each with its unit and range):
  joints (string[], read-only)          joints read from JointState [axial]
  joint_name (string, read-only)        the single joint when joints is not given [axial]
  frame_id (string)                     frame_id of the output messages [bushing]
  publish_effort (bool, read-only)      JointState on effort [true]
  publish_wrench (read-only)            auto | on | off: WrenchStamped per joint [auto]
  qos_depth (int, read-only)            history depth of topics [25000]
  qos_reliability (read-only)           best_available | reliable | best_effort [best_available]
  enable_raw_input (bool, read-only)    also subscribe displacement_raw [false]
  time_jump_reset_s (double >= 0)       a stamp this far behind the last one resets [1.0]
  displacement_limit_factor (double)    |d| over this x the calibrated range is dropped [100]
  speed_limit (double, m/s)             a faster implied move is dropped [1000]
  diagnostics_period_s (double, s)      period of /diagnostics and ~/stats [1.0]
  executor (read-only)                  single_threaded | events [single_threaded]
Exit status: 0 on SIGINT/SIGTERM, 2 on invalid parameters. SIGUSR1 prints every thread's
Python stack to stderr (for a node that seems stuck).
"""

SPIN_SLICE_S = 0.1
EXIT_BAD_PARAMS = 2


def wants_help(argv) -> bool:
    """--help / -h before any --ros-args: answer without starting ROS."""
    user = argv[: argv.index("--ros-args")] if "--ros-args" in argv else argv
    return any(a in ("-h", "--help") for a in user)


def params_files_from_args(argv):
    """Every `--params-file FILE` among ROS arguments, in order (the last names the model)."""
    return [argv[i + 1] for i, a in enumerate(argv)
            if a == "--params-file" and i + 1 < len(argv)]


def check_params_file(path):
    """A one-line error for a file rcl would choke on or ignore (empty, not a mapping)."""
    from ..errors import BadInput
    from ..model.params import read_ros_params_yaml

    try:
        read_ros_params_yaml(path)   # bounded, regular files only (a FIFO or /dev/zero refused)
    except BadInput as exc:
        return one_line(exc)
    return None


def make_executor(kind):
    """The rclpy executor the `executor` parameter names: `events` (rclpy's EventsExecutor),
    else a SingleThreadedExecutor."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor()


def main(args=None) -> int:
    """bushing_node's entry point; `args` an argv like sys.argv (program name first, ROS
    arguments after --ros-args). Returns the exit code: 0 after --help or a stop (SIGINT,
    SIGTERM, the context shut down), EXIT_BAD_PARAMS (2) on a bad parameter or parameter file
    (one line)."""
    # `args` is an argv like sys.argv: program name first (rcl skips it).
    argv = list(sys.argv if args is None else args)
    if wants_help(argv[1:]):
        print(USAGE, end="")
        return 0
    # `kill -USR1 <pid>`: every thread's Python stack to stderr, for a node that seems stuck
    faulthandler.register(signal.SIGUSR1, all_threads=True)
    files = params_files_from_args(argv)
    source = files[-1] if files else None
    for path in files:
        # rcl's own message for an unreadable file is a stack of C errors, and it runs on an
        # empty one or a scalar without a word: say what the file must hold, in one line.
        problem = check_params_file(path)
        if problem:
            print(f"bushing_node: error: {problem}", file=sys.stderr)
            return EXIT_BAD_PARAMS
    # The core (numpy, scipy) loads before ROS starts, so slow imports do not delay discovery.
    from ..model import params, pipkin_rogers  # noqa: F401, I001

    import rclpy  # noqa: I001
    from rclpy.exceptions import ParameterException
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    from ..errors import BadInput
    from .node_shell import BushingNode

    stop = _StopFlag()
    try:
        # Our own SIGINT/SIGTERM handlers, for both executors: the EventsExecutor was seen to
        # spin at 100% CPU and never return when rclpy's handler fired inside its spin().
        # Spinning in short slices lets the Python handler run and end the loop.
        with rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO):
            stop.install()
            try:
                node = BushingNode(source)
            except (BadInput, ParameterException, ValueError) as exc:
                rclpy.logging.get_logger("bushing_node").error(one_line(exc))
                return EXIT_BAD_PARAMS
            executor = make_executor(node.get_parameter("executor").value)
            executor.add_node(node)
            # What start-up made (rclpy, numpy, scipy, the models: some 10^5 objects) is kept
            # out of the cyclic collector: its collections then scan only what the samples
            # made, and do not stall an answer for a millisecond (p99 at 1 kHz: bench_node).
            gc.collect()
            gc.freeze()
            try:
                while not stop.raised and rclpy.ok():
                    executor.spin_once(timeout_sec=SPIN_SLICE_S)
            finally:
                node.get_logger().info(f"shutting down ({stop.name or 'context shut down'}): "
                                       f"{node.stats_line()}")
                executor.shutdown()
                node.destroy_node()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception as exc:
        if "rcl" in type(exc).__module__ and "params" in str(exc).lower():
            print(f"bushing_node: error: {source}: {one_line(exc)}", file=sys.stderr)
            return EXIT_BAD_PARAMS
        raise
    return 0


class _StopFlag:
    """SIGINT/SIGTERM set a flag that the spin loop checks between slices."""

    def __init__(self):
        self.name = None

    @property
    def raised(self):
        return self.name is not None

    def install(self):
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handler)

    def _handler(self, signum, frame):
        self.name = signal.Signals(signum).name


if __name__ == "__main__":
    sys.exit(main())
