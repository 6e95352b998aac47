"""`bushing_node`: the virtual bushing on ROS 2, a thin shell around `BushingState`.

Subscribes `displacement` (sensor_msgs/JointState, metres) and answers each sample on `force`
(geometry_msgs/WrenchStamped, wrench.force.x in newtons, header.stamp copied from the sample).
The step is dt = (stamp_ns - last_stamp_ns) * 1e-9 from integer nanoseconds, exactly as the
offline runners compute it, so the node's forces are bit-identical to `bushing simulate`.

The model comes from the node's `units.*` / `model.*` parameters (a ROS 2 params file, see
config/table2_axial.yaml), validated by `params.model_from_flat`; without any, Table 2.
"""

import json
import math
import signal
import sys

USAGE = """\
usage: bushing_node [--help] [--ros-args --params-file PARAMS.yaml [-p NAME:=VALUE ...]]

The virtual Pipkin-Rogers bushing. Subscribes `displacement` (sensor_msgs/JointState, m),
publishes `force` (geometry_msgs/WrenchStamped, N, stamp copied from the input).
Optional input `displacement_raw` (std_msgs/Float64, m, stamped on arrival with the node clock).
Service `~/reset` (std_srvs/Trigger) forgets the material history; `~/stats` (std_msgs/String,
JSON, transient local) counts answered and dropped samples.

The model is read from the parameters `units.*` and `model.*` (a ROS 2 params file, e.g.
config/table2_axial.yaml); without them the paper's Table 2 model is used.

parameters:
  joint_name (string, read-only)        joint to read from JointState [axial]
  frame_id (string)                     frame_id of the force messages [bushing]
  qos_depth (int 1..100000, read-only)  history depth of topics [100]
  qos_reliability (read-only)           reliable | best_effort [reliable]
  enable_raw_input (bool, read-only)    also subscribe displacement_raw [false]
  time_jump_reset_s (double >= 0)       a stamp this far behind the last one resets [1.0]
  executor (read-only)                  single_threaded | events [single_threaded]
Exit status: 0 on SIGINT/SIGTERM, 2 on invalid parameters.
"""

DEFAULTS = {
    "joint_name": "axial",
    "frame_id": "bushing",
    "qos_depth": 100,
    "qos_reliability": "reliable",
    "enable_raw_input": False,
    "time_jump_reset_s": 1.0,
    "executor": "single_threaded",
}
RELIABILITY = ("reliable", "best_effort")
EXECUTORS = ("single_threaded", "events")
MODEL_PREFIXES = ("units.", "model.")
WARN_THROTTLE_S = 1.0
SPIN_SLICE_S = 0.1
EXIT_BAD_PARAMS = 2


def wants_help(argv) -> bool:
    """--help / -h before any --ros-args: answer without starting ROS."""
    user = argv[: argv.index("--ros-args")] if "--ros-args" in argv else argv
    return any(a in ("-h", "--help") for a in user)


def params_file_from_args(argv):
    """The last `--params-file FILE` among ROS arguments, or None (names the model's source)."""
    found = None
    for i, a in enumerate(argv):
        if a == "--params-file" and i + 1 < len(argv):
            found = argv[i + 1]
    return found


def _import_ros():
    # Deferred so that `--help` answers without loading the middleware.
    global rclpy, Node, ParameterDescriptor, FloatingPointRange, IntegerRange
    global QoSProfile, ReliabilityPolicy, DurabilityPolicy, HistoryPolicy
    global JointState, WrenchStamped, Float64, String, Trigger
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
    from rclpy.node import Node
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64, String
    from std_srvs.srv import Trigger


def make_node_class():
    """The Node subclass, built after rclpy is imported (the module imports without ROS)."""
    from ..model.params import ParamsError, model_from_flat, read_ros_params_yaml
    from ..model.pipkin_rogers import BushingState
    from ..model.sample_guard import NonFiniteForce, SampleRejected
    from ..paths import default_params

    class BushingNode(Node):
        """One bushing specimen answering stamped displacement samples with forces."""

        def __init__(self, params_source=None):
            super().__init__("bushing_node")
            self._declare_settings()
            # The model first: invalid parameters end the node before it subscribes to anything.
            self.model = self._load_model(params_source)
            self.state = BushingState(self.model)
            self.last_stamp_ns = None
            self.range_warned = False
            self.counts = {"received": 0, "answered": 0, "dropped_non_finite": 0,
                           "dropped_stale": 0, "dropped_no_joint": 0,
                           "dropped_no_position": 0, "time_jump_resets": 0,
                           "service_resets": 0, "out_of_range": 0, "dropped_rejected": 0,
                           "non_finite_resets": 0}

            qos = QoSProfile(
                depth=self.get_parameter("qos_depth").value,
                history=HistoryPolicy.KEEP_LAST,
                reliability=(ReliabilityPolicy.RELIABLE
                             if self.get_parameter("qos_reliability").value == "reliable"
                             else ReliabilityPolicy.BEST_EFFORT))
            latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
            self.joint_name = self.get_parameter("joint_name").value
            self.force_pub = self.create_publisher(WrenchStamped, "force", qos)
            self.stats_pub = self.create_publisher(String, "~/stats", latched)
            self.reset_srv = self.create_service(Trigger, "~/reset", self._on_reset)
            self.create_subscription(JointState, "displacement", self._on_joint_state, qos)
            if self.get_parameter("enable_raw_input").value:
                self.create_subscription(Float64, "displacement_raw", self._on_raw, qos)
            self._out = WrenchStamped()
            self._out.header.frame_id = self.get_parameter("frame_id").value
            self.add_post_set_parameters_callback(self._on_params_set)
            self._publish_stats()
            self.get_logger().info(
                f"bushing model from {self.model_source}: {self.model.n_modes} Prony modes, "
                f"calibrated to |d| <= {self.model.calibrated_range_m * 1e3:g} mm; "
                f"joint '{self.joint_name}'")

        # --- parameters -------------------------------------------------------------
        def _declare_settings(self):
            ro = dict(read_only=True)
            self.declare_parameter("joint_name", DEFAULTS["joint_name"], ParameterDescriptor(
                description="joint read from sensor_msgs/JointState", **ro))
            self.declare_parameter("frame_id", DEFAULTS["frame_id"], ParameterDescriptor(
                description="header.frame_id of the force messages"))
            self.declare_parameter("qos_depth", DEFAULTS["qos_depth"], ParameterDescriptor(
                description="history depth of displacement/force", integer_range=[
                    IntegerRange(from_value=1, to_value=100000, step=1)], **ro))
            self.declare_parameter(
                "qos_reliability", DEFAULTS["qos_reliability"], ParameterDescriptor(
                    description="reliable | best_effort", additional_constraints="one of "
                    + ", ".join(RELIABILITY), **ro))
            self.declare_parameter("enable_raw_input", DEFAULTS["enable_raw_input"],
                                   ParameterDescriptor(
                                       description="subscribe std_msgs/Float64 displacement_raw",
                                       **ro))
            self.declare_parameter(
                "time_jump_reset_s", DEFAULTS["time_jump_reset_s"], ParameterDescriptor(
                    description="a stamp this far (s) behind the last one resets the state",
                    floating_point_range=[FloatingPointRange(
                        from_value=0.0, to_value=1e9, step=0.0)]))
            self.declare_parameter("executor", DEFAULTS["executor"], ParameterDescriptor(
                description="single_threaded | events", **ro))
            for name, allowed in (("qos_reliability", RELIABILITY), ("executor", EXECUTORS)):
                value = self.get_parameter(name).value
                if value not in allowed:
                    raise SettingError(f"parameter '{name}': must be one of "
                                       f"{', '.join(allowed)}, got {value!r}")
            # Model parameters are whatever the params file holds under units./model.: they are
            # declared from the overrides (rclpy keeps them in _parameter_overrides), read-only
            # because changing the material mid-history would make its memory meaningless.
            for name, param in self._parameter_overrides.items():
                if name.startswith(MODEL_PREFIXES):
                    self.declare_parameter(name, param.value, ParameterDescriptor(
                        description="bushing model (see config/table2_axial.yaml)", **ro))
            self._time_jump_ns = self._seconds_to_ns(self.get_parameter("time_jump_reset_s"))

        @staticmethod
        def _seconds_to_ns(param):
            return int(round(float(param.value) * 1e9))

        def _load_model(self, params_source):
            flat = {name: p.value for name, p in self._parameters.items()
                    if name.startswith(MODEL_PREFIXES)}
            if flat.get("units.force") is False:
                # rcl's YAML parser reads a bare `N` (newton) as the YAML 1.1 boolean "no",
                # where PyYAML and the offline tools read the string "N".
                flat["units.force"] = "N"
            if flat:
                self.model_source = params_source or "node parameters"
                return model_from_flat(flat, source=self.model_source)
            if params_source and any(k.startswith(MODEL_PREFIXES)
                                     for k in _flat_of_file(params_source)):
                # The file has a model, but under a node name that did not match this node's
                # (e.g. after a namespace remap): running Table 2 instead would be a silent lie.
                raise ParamsError(
                    f"{params_source}: no 'model.*' parameters reached node "
                    f"'{self.get_fully_qualified_name()}': the file's node key must match it "
                    "(or use '/**')")
            path = default_params()
            self.model_source = str(path)
            return model_from_flat(read_ros_params_yaml(path), source=self.model_source)

        def _on_params_set(self, params):
            for p in params:
                if p.name == "frame_id":
                    self._out.header.frame_id = p.value
                elif p.name == "time_jump_reset_s":
                    self._time_jump_ns = self._seconds_to_ns(p)

        # --- samples ----------------------------------------------------------------
        def _on_joint_state(self, msg):
            self.counts["received"] += 1
            try:
                i = msg.name.index(self.joint_name)
            except ValueError:
                self._drop("dropped_no_joint", f"JointState without joint '{self.joint_name}' "
                           f"(names {list(msg.name)})")
                return
            if i >= len(msg.position):
                self._drop("dropped_no_position", f"JointState joint '{self.joint_name}' has no "
                           f"position ({len(msg.position)} positions for {len(msg.name)} names)")
                return
            stamp = msg.header.stamp
            self._answer(stamp.sec * 1_000_000_000 + stamp.nanosec, msg.position[i], stamp)

        def _on_raw(self, msg):
            self.counts["received"] += 1
            now = self.get_clock().now()
            self._answer(now.nanoseconds, msg.data, now.to_msg())

        def _answer(self, stamp_ns, d, stamp_msg):
            if not math.isfinite(d):
                self._drop("dropped_non_finite", f"non-finite displacement {d!r}")
                return
            last = self.last_stamp_ns
            if last is not None and stamp_ns <= last:
                if last - stamp_ns > self._time_jump_ns:
                    self.state.reset()
                    self.range_warned = False
                    self.counts["time_jump_resets"] += 1
                    self.get_logger().warning(
                        f"time jumped back {(last - stamp_ns) * 1e-9:.9g} s (more than "
                        f"time_jump_reset_s): material history reset, as for a restarted "
                        f"simulation")
                    self._publish_stats()
                    last = None
                else:
                    self._drop("dropped_stale", f"stamp {stamp_ns} ns not after the last one "
                               f"({last} ns)")
                    return
            dt = 0.0 if last is None else (stamp_ns - last) * 1e-9
            try:
                force = self.state.step_dt(dt, d)
            except SampleRejected as exc:  # the core's own guard (model/sample_guard.py)
                if isinstance(exc, NonFiniteForce):  # the state has reset itself
                    self.last_stamp_ns = None
                    self.counts["non_finite_resets"] += 1
                self._drop("dropped_rejected", str(exc))
                return
            self.last_stamp_ns = stamp_ns
            if abs(d) > self.model.calibrated_range_m:
                self.counts["out_of_range"] += 1
                if not self.range_warned:
                    self.range_warned = True
                    self.get_logger().warning(
                        f"|d| = {abs(d) * 1e3:.6g} mm is beyond the calibrated range "
                        f"{self.model.calibrated_range_m * 1e3:g} mm: the model extrapolates")
            out = self._out
            out.header.stamp = stamp_msg
            out.wrench.force.x = force
            self.force_pub.publish(out)
            self.counts["answered"] += 1

        def _drop(self, counter, why):
            self.counts[counter] += 1
            self.get_logger().warning(f"sample dropped: {why}",
                                      throttle_duration_sec=WARN_THROTTLE_S)
            self._publish_stats()

        # --- services and stats -----------------------------------------------------
        def _on_reset(self, request, response):
            self.reset_history()
            self.counts["service_resets"] += 1
            self._publish_stats()
            response.success = True
            response.message = "material history reset"
            self.get_logger().info("material history reset by ~/reset")
            return response

        def reset_history(self):
            self.state.reset()
            self.last_stamp_ns = None
            self.range_warned = False

        def _publish_stats(self):
            self.stats_pub.publish(String(data=json.dumps(self.counts)))

        def stats_line(self) -> str:
            return ", ".join(f"{k}={v}" for k, v in self.counts.items())

    return BushingNode


def _flat_of_file(path) -> dict:
    from ..errors import BadInput
    from ..model.params import read_ros_params_yaml

    try:
        return read_ros_params_yaml(path)
    except BadInput:
        return {}


class SettingError(ValueError):
    """A node setting outside its allowed values (exit 2, like a bad params file)."""


def make_executor(kind):
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor()


def main(args=None) -> int:
    # `args` is an argv like sys.argv: program name first (rcl skips it).
    argv = list(sys.argv if args is None else args)
    if wants_help(argv[1:]):
        print(USAGE, end="")
        return 0
    source = params_file_from_args(argv)
    if source is not None:
        # rcl's own message for an unreadable file is a stack of C errors: say it in one line.
        try:
            with open(source, "rb"):
                pass
        except OSError as exc:
            print(f"bushing_node: error: {source}: cannot read parameter file "
                  f"({exc.strerror})", file=sys.stderr)
            return EXIT_BAD_PARAMS
    # The core (numpy, scipy) loads before ROS starts, so slow imports do not delay discovery.
    from ..model import params, pipkin_rogers  # noqa: F401

    _import_ros()
    from rclpy.exceptions import ParameterException
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    from ..errors import BadInput

    stop = _StopFlag()
    try:
        # Our own SIGINT/SIGTERM handlers, for both executors: the EventsExecutor was seen to
        # spin at 100% CPU and never return when rclpy's handler fired inside its spin().
        # Spinning in short slices lets the Python handler run and end the loop.
        with rclpy.init(args=argv, signal_handler_options=SignalHandlerOptions.NO):
            stop.install()
            try:
                node = make_node_class()(source)
            except (BadInput, SettingError, ParameterException) as exc:
                rclpy.logging.get_logger("bushing_node").error(_one_line(exc))
                return EXIT_BAD_PARAMS
            executor = make_executor(node.get_parameter("executor").value)
            executor.add_node(node)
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
            print(f"bushing_node: error: {source}: {_one_line(exc)}", file=sys.stderr)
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


def _one_line(exc) -> str:
    return " ".join(str(exc).split())


if __name__ == "__main__":
    sys.exit(main())
