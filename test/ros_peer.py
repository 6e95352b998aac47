"""An rclpy peer inside the test process, for tests that talk to real nodes over DDS.

Import it after `pytest.importorskip("rclpy")`. Each peer has a private rclpy context (so that
tests do not share one global init) and a SingleThreadedExecutor it spins itself.
"""

import json
import time
from contextlib import contextmanager

import rclpy
from conftest import wait_for
from geometry_msgs.msg import WrenchStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, String
from std_srvs.srv import Trigger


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
    Float64 out, WrenchStamped back, the latched ~/stats, the ~/reset service, /clock."""

    def __init__(self, context, ns="", depth=100):
        super().__init__(context, f"test_peer{ns.replace('/', '_')}")
        self.ns = ns
        qos = reliable(depth)
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self.pub = self.node.create_publisher(JointState, f"{ns}/displacement", qos)
        self.raw_pub = self.node.create_publisher(Float64, f"{ns}/displacement_raw", qos)
        self.clock_pub = self.node.create_publisher(Clock, "/clock", qos)
        self.forces = []  # (stamp_ns, force_N)
        self._last_sent = -1
        self._probes, self._probe_answered = set(), False   # handshake stamps (k ns)
        self.force_sub = self.node.create_subscription(
            WrenchStamped, f"{ns}/force", self._on_force, qos)
        self.stats = {}
        self.node.create_subscription(String, f"{ns}/bushing_node/stats", self._on_stats,
                                      latched)
        self.reset_client = self.node.create_client(Trigger, f"{ns}/bushing_node/reset")

    def _on_force(self, msg):
        s = msg.header.stamp
        stamp_ns = s.sec * 1_000_000_000 + s.nanosec
        if stamp_ns in self._probes:
            self._probes.discard(stamp_ns)
            self._probe_answered = True
            return
        self.forces.append((stamp_ns, msg.wrench.force.x))

    def forces_pending(self, samples):
        return sum(1 for s, _ in samples if s <= self._last_sent) - len(self.forces)

    def _on_stats(self, msg):
        self.stats = json.loads(msg.data)

    def connect(self, timeout=30.0):
        """Discovery, a handshake, then ~/reset: the node is a fresh specimen afterwards.

        Seeing the node's force writer from here does not mean it has matched our reader:
        answers sent before it has are lost (as `live_replay._probe` says). So probe samples
        (d = 0, stamped k ns) go out until one answer is back; the reliable, ordered stream
        then brings the rest, and the reset wipes the history they made.
        """
        where = f"bushing_node under '{self.ns or '/'}'"
        ok = self.spin_until(lambda: self.pub.get_subscription_count() >= 1
                             and self.force_sub.get_publisher_count() >= 1
                             and self.reset_client.service_is_ready(), timeout)
        assert ok, f"{where} not discovered in {timeout} s"
        k, end = 0, time.monotonic() + timeout
        while not self._probe_answered:
            assert time.monotonic() < end, f"{where} never answered a probe in {timeout} s"
            k += 1
            self._probes.add(k)
            self.send(k, 0.0)
            self.spin_until(lambda: self._probe_answered, timeout=0.05)
        assert self.spin_until(lambda: not self._probes, timeout), f"{where}: probes lost"
        self.reset()

    def send(self, stamp_ns, d, names=("axial",), position=None):
        msg = JointState()
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        msg.name = list(names)
        msg.position = [d] if position is None else list(position)
        self.pub.publish(msg)
        self._last_sent = stamp_ns

    def exchange(self, stamp_ns, d, **kw):
        """Send one good sample and wait for its answer; returns the force."""
        n = len(self.forces)
        self.send(stamp_ns, d, **kw)
        assert self.spin_until(lambda: len(self.forces) > n), f"no answer to {stamp_ns}"
        got_ns, force = self.forces[-1]
        assert got_ns == stamp_ns
        return force

    def reset(self):
        future = self.reset_client.call_async(Trigger.Request())
        assert self.spin_until(future.done), "~/reset did not answer"
        assert future.result().success
        self.forces.clear()
        self._last_sent = -1
