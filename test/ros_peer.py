"""An rclpy peer inside the test process, for tests that talk to real nodes over DDS.

Import it after `pytest.importorskip("rclpy")`. Each peer has a private rclpy context (so that
tests do not share one global init) and a SingleThreadedExecutor it spins itself.
"""

import json
from contextlib import contextmanager

import rclpy
from conftest import wait_for
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, String


@contextmanager
def private_context():
    """An initialised rclpy context of its own, shut down on exit (test or not)."""
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        yield context
    finally:
        rclpy.shutdown(context=context)


def reliable(depth=100):
    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)


class SpinningNode:
    """One node and the executor that spins it, on a given context."""

    def __init__(self, context, name):
        self.node = rclpy.create_node(name, context=context)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)

    def spin_until(self, predicate, timeout=10.0, slice_s=0.01):
        def check():
            self.executor.spin_once(timeout_sec=slice_s)
            return predicate()
        return wait_for(check, timeout=timeout, interval=0.0)

    def spin_for(self, seconds, slice_s=0.02):
        """Spin for a while regardless (what is still on its way)."""
        self.spin_until(lambda: False, timeout=seconds, slice_s=slice_s)

    def close(self):
        self.executor.shutdown()
        self.node.destroy_node()


class Peer(SpinningNode):
    """The rig side of a conversation with bushing_node (namespace ns): JointState and raw
    Float64 out, answers back (WrenchStamped on `force`, or JointState on `effort` with
    answer="effort"), the latched ~/stats, /diagnostics, the resets, /clock.

    The windowed client (bushing_ros.nodes.windowed_client) does the talking; every answer not
    a probe's lands in `forces` as (stamp_ns, force_N) — or (stamp_ns, names, efforts)."""

    def __init__(self, context, ns="", depth=100, joints=("axial",), answer="force",
                 node_name="bushing_node", qos=None):
        super().__init__(context, f"test_peer{ns.replace('/', '_')}")
        from bushing_ros.nodes.windowed_client import WindowedClient

        self.ns, self.answer = ns, answer
        talk_qos, qos = qos, reliable(depth)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.client = WindowedClient(self.node, self.executor, joints, answer=answer,
                                     node_name=node_name, depth=depth, timeout=30.0,
                                     on_other=self._on_answer, prefix=f"{ns}/", qos=talk_qos)
        self.pub = self.client.pub
        self.joints = list(joints)
        self.raw_pub = self.node.create_publisher(Float64, f"{ns}/displacement_raw", qos)
        self.clock_pub = self.node.create_publisher(Clock, "/clock", qos)
        self.reset_joints_pub = self.node.create_publisher(
            JointState, f"{ns}/{node_name}/reset_joints", qos)
        self.forces = []
        self._last_sent = -1
        self.stats = {}
        self.node.create_subscription(String, f"{ns}/{node_name}/stats", self._on_stats,
                                      latched)
        self.diagnostics = []
        self.node.create_subscription(DiagnosticArray, "/diagnostics", self.diagnostics.append,
                                      reliable(100))

    def _on_answer(self, stamp_ns, value):
        if self.answer == "force":
            self.forces.append((stamp_ns, value))
        else:
            names, efforts = value
            self.forces.append((stamp_ns, names, list(efforts)))

    def forces_pending(self, samples):
        return sum(1 for s, _ in samples if s <= self._last_sent) - len(self.forces)

    def _on_stats(self, msg):
        self.stats = json.loads(msg.data)

    def connect(self, timeout=30.0):
        """Discovery, the handshake (see windowed_client), then ~/reset: a fresh specimen."""
        where = f"bushing_node under '{self.ns or '/'}'"
        from bushing_ros.nodes.windowed_client import NoAnswer

        try:
            self.client.wait_connected(timeout)
            self.client.handshake(timeout, slice_s=0.05)
        except NoAnswer as exc:
            raise AssertionError(f"{where}: {exc}") from None
        self.reset()

    def send(self, stamp_ns, d, names=None, position=None):
        """One JointState: `d` for the peer's joint(s) (a float or one per joint), or explicit
        `names` and `position` (a malformed message on purpose)."""
        names = self.joints if names is None else list(names)
        if position is None:
            position = [d] * len(names) if isinstance(d, float) else list(d)
        self.client.publish(stamp_ns, list(position), names)
        self._last_sent = stamp_ns

    def exchange(self, stamp_ns, d, **kw):
        """Send one good sample and wait for its answer; returns the force (or the answer)."""
        n = len(self.forces)
        self.send(stamp_ns, d, **kw)
        assert self.spin_until(lambda: len(self.forces) > n), f"no answer to {stamp_ns}"
        got = self.forces[-1]
        assert got[0] == stamp_ns
        return got[1] if self.answer == "force" else got[1:]

    def reset(self):
        from bushing_ros.nodes.windowed_client import NoAnswer

        try:
            self.client.reset(timeout=10.0)
        except NoAnswer as exc:
            raise AssertionError(f"~/reset: {exc}") from None
        self.forces.clear()
        self._last_sent = -1

    def reset_joints(self, names):
        self.reset_joints_pub.publish(JointState(name=list(names)))
