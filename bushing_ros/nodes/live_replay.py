"""`bushing replay LOG --live`: a recorded log's displacement through a RUNNING bushing_node.

The node is the user's (started with the params file under test, e.g.
`bushing_node --ros-args --params-file P`): this module only talks to it over DDS, so what is
compared is the deployed node, shell and all. Its model is the node's own; `--params` of the
replay is then only written into the output's metadata. Before the first sample the node's
`~/reset` is called (a fresh specimen, like the start of the recorded campaign), then the log's
samples go out with their recorded stamps, a bounded window in flight (reliable QoS, window no
deeper than the node's history: nothing lost or reordered), answers paired by stamp.

Errors (no node, no reset service, no answer in time, stamps the node would drop) are BadInput:
one line, exit 2 from the `bushing` CLI.
"""

import time

import numpy as np

from ..errors import BadInput

DEFAULT_TIMEOUT_S = 10.0
DEFAULT_WINDOW = 32
SPIN_SLICE_S = 0.05


def _stamp_ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def replay_forces(campaign, args) -> np.ndarray:
    """The node's force (N) for every sample of `campaign`, in the campaign's order."""
    t_ns = np.asarray(campaign.t_ns, dtype=np.int64)
    d = np.asarray(campaign.d, dtype=float)
    if len(t_ns) > 1 and np.any(np.diff(t_ns) <= 0):
        raise BadInput(f"{args.log}: --live needs strictly increasing stamps (bushing_node "
                       "drops a sample stamped at or before the last one)")
    if not np.isfinite(d).all():
        raise BadInput(f"{args.log}: --live: non-finite displacement samples (bushing_node "
                       "would drop them)")
    timeout = float(getattr(args, "timeout", None) or DEFAULT_TIMEOUT_S)
    window = int(getattr(args, "window", None) or DEFAULT_WINDOW)
    if window < 1:
        raise BadInput(f"option '--window': must be >= 1, got {window}")
    namespace = getattr(args, "namespace", None) or ""
    node_name = getattr(args, "bushing_node", None) or "bushing_node"
    joint = getattr(args, "joint_name", None) or "axial"

    import rclpy
    from rclpy.signals import SignalHandlerOptions

    ros_args = ["bushing_replay"]
    if namespace:
        ros_args += ["--ros-args", "-r", f"__ns:={namespace}"]
    context = rclpy.Context()
    # No rclpy signal handlers: Ctrl-C stays a KeyboardInterrupt, which the CLI turns into 130.
    rclpy.init(args=ros_args, context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        return _LiveReplay(context, joint, node_name, timeout, window).run(t_ns, d)
    finally:
        rclpy.shutdown(context=context)


class _LiveReplay:
    def __init__(self, context, joint, node_name, timeout, window):
        import rclpy
        from geometry_msgs.msg import WrenchStamped
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from std_srvs.srv import Trigger

        self.timeout, self.window = timeout, window
        self.node = rclpy.create_node("bushing_replay", context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        qos = QoSProfile(depth=max(100, 2 * window), history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE)
        self.pub = self.node.create_publisher(JointState, "displacement", qos)
        self.sub = self.node.create_subscription(WrenchStamped, "force", self._on_force, qos)
        self.reset_client = self.node.create_client(Trigger, f"{node_name}/reset")
        self._trigger = Trigger
        self._msg = JointState()
        self._msg.name = [joint]
        self._msg.position = [0.0]
        self.in_flight = {}      # stamp_ns -> sample index
        self.forces = None
        self.last_answer = time.monotonic()

    def _on_force(self, msg):
        i = self.in_flight.pop(_stamp_ns(msg.header.stamp), None)
        if i is not None:      # an answer to someone else's sample is not ours
            self.forces[i] = msg.wrench.force.x
            self.last_answer = time.monotonic()

    def _spin_until(self, pred, timeout):
        end = time.monotonic() + timeout
        while not pred():
            if time.monotonic() > end:
                return False
            self.executor.spin_once(timeout_sec=SPIN_SLICE_S)
        return True

    def _connect(self):
        topic_d, topic_f = self.pub.topic_name, self.sub.topic_name
        if not self._spin_until(lambda: self.pub.get_subscription_count() >= 1
                                and self.sub.get_publisher_count() >= 1, self.timeout):
            raise BadInput(f"--live: no bushing_node subscribed to '{topic_d}' and publishing "
                           f"'{topic_f}' within {self.timeout:g} s (start one with the params "
                           "under test in this ROS_DOMAIN_ID, or use --namespace)")
        self._probe()
        srv = self.reset_client.srv_name
        if not self._spin_until(self.reset_client.service_is_ready, self.timeout):
            raise BadInput(f"--live: service '{srv}' not available within {self.timeout:g} s "
                           "(use --bushing-node NAME)")
        future = self.reset_client.call_async(self._trigger.Request())
        if not self._spin_until(future.done, self.timeout) or not future.result().success:
            raise BadInput(f"--live: service '{srv}' did not reset the node")

    def _probe(self):
        """Probe samples until the node's answers reach us, then the reset wipes them.

        Seeing the node's force writer from our side does not mean it has matched our reader:
        answers sent before it has are lost, and the first log samples would time out. Our
        displacement writer has matched the node's reader (we saw that from the writer side),
        so every probe arrives, in order; once one answer is back, all later ones come too.
        """
        self.forces = {}
        msg, stamp = self._msg, self._msg.header.stamp
        msg.position[0] = 0.0
        end = time.monotonic() + self.timeout
        k = 0
        while not self.forces:
            if time.monotonic() > end:
                raise BadInput(f"--live: bushing_node never answered on "
                               f"'{self.sub.topic_name}' within {self.timeout:g} s")
            k += 1
            stamp.sec, stamp.nanosec = 0, k
            self.in_flight[k] = k
            self.pub.publish(msg)
            for _ in range(4):
                self.executor.spin_once(timeout_sec=SPIN_SLICE_S)
        if not self._spin_until(lambda: not self.in_flight, self.timeout):
            raise BadInput(f"--live: bushing_node answered only some probes on "
                           f"'{self.sub.topic_name}'")

    def run(self, t_ns, d) -> np.ndarray:
        from ..cli.progress import Progress

        try:
            self._connect()
            n = len(t_ns)
            self.forces = np.full(n, np.nan)
            msg, stamp = self._msg, self._msg.header.stamp
            sent = done_before = 0
            with Progress(n, "live replay") as progress:
                while sent < n or self.in_flight:
                    while sent < n and len(self.in_flight) < self.window:
                        t = int(t_ns[sent])
                        stamp.sec, stamp.nanosec = divmod(t, 1_000_000_000)
                        msg.position[0] = float(d[sent])
                        if not self.in_flight:
                            self.last_answer = time.monotonic()  # timeout from oldest send
                        self.in_flight[t] = sent
                        self.pub.publish(msg)
                        sent += 1
                    self.executor.spin_once(timeout_sec=SPIN_SLICE_S)
                    if self.in_flight and time.monotonic() - self.last_answer > self.timeout:
                        oldest = min(self.in_flight)
                        raise BadInput(f"--live: no force answer on '{self.sub.topic_name}' "
                                       f"for the sample stamped {oldest} ns within "
                                       f"{self.timeout:g} s (bushing_node gone or stalled?)")
                    done = sent - len(self.in_flight)
                    if done - done_before >= 256:
                        progress(done - done_before)
                        done_before = done
            return self.forces
        finally:
            self.executor.shutdown()
            self.node.destroy_node()
