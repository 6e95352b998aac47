"""The rig side of a conversation with `bushing_node`: a window of samples out, answers by stamp.

One client for the rig emulator, live replay, the test peer and the node benchmark:
- `publish(t_ns, positions)` sends one JointState (`displacement`); `send(...)` also keeps the
  sample in flight (`in_flight`: stamp -> the caller's key) until its answer comes;
- answers (`force` WrenchStamped, or `effort` JointState) are paired by stamp: `on_answer(key,
  value)` for ours, `on_other(stamp_ns, value)` for answers to samples not sent with `send`
  (another rig's, a stale one); a probe's answer is swallowed;
- `handshake()`: seeing the node's answer writer from here does not mean it has matched our
  reader, and answers sent before it has are lost. Our displacement writer has matched the
  node's reader (seen from the writer side), so probes (d = 0, stamped k ns) go out until one
  answer is back; the reliable, ordered stream then brings the later ones (the earlier ones'
  answers went out before the match: lost). `reset()` (the node's `~/reset`) wipes the history
  the probes made.
Every failure is `NoAnswer` with one line naming the topic or service.
"""

import time
from collections import OrderedDict

SPIN_SLICE_S = 0.05
_NOT_OURS = object()


class NoAnswer(RuntimeError):
    """bushing_node did not answer in time (rig: exit 3; live replay: a BadInput)."""


def stamp_ns(stamp) -> int:
    """A builtin_interfaces/Time as integer ns (sec * 1e9 + nanosec, exact)."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class WindowedClient:
    """Publisher, answer subscription and reset client on `node`, spun by `executor`."""

    def __init__(self, node, executor, joints=("axial",), *, answer="force",
                 node_name="bushing_node", depth=100, timeout=10.0, on_answer=None,
                 on_other=None, stop=None, prefix="", qos=None):
        from geometry_msgs.msg import WrenchStamped
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from std_srvs.srv import Trigger

        self.node, self.executor, self.timeout = node, executor, timeout
        self.stop = stop or (lambda: False)
        qos = qos or QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                                reliability=ReliabilityPolicy.RELIABLE)
        self.pub = node.create_publisher(JointState, f"{prefix}displacement", qos)
        if answer == "force":
            self.sub = node.create_subscription(WrenchStamped, f"{prefix}force",
                                                self._on_wrench, qos)
        elif answer == "effort":
            self.sub = node.create_subscription(JointState, f"{prefix}effort",
                                                self._on_effort, qos)
        else:
            raise ValueError(f"answer must be 'force' or 'effort', got {answer!r}")
        self.reset_client = node.create_client(Trigger, f"{prefix}{node_name}/reset")
        self._trigger = Trigger
        self.on_answer = on_answer or (lambda key, value: None)
        self.on_other = on_other or self._count_other
        self.in_flight = OrderedDict()   # stamp_ns -> key, oldest first
        self.unmatched = 0
        self.probes = set()
        self.probe_answered = False
        self._probe_k = 0
        self.last_answer = time.monotonic()
        self.msg = JointState()
        self.msg.name = list(joints)
        self.msg.position = [0.0] * len(joints)

    # --- answers ----------------------------------------------------------------------
    def _on_wrench(self, msg):
        self._answer(stamp_ns(msg.header.stamp), msg.wrench.force.x)

    def _on_effort(self, msg):
        self._answer(stamp_ns(msg.header.stamp), (list(msg.name), msg.effort))

    def _answer(self, t_ns, value):
        if t_ns in self.probes:
            # Answers come in order: earlier probes not answered by now were answered before
            # the node's writer matched our reader (or not at all while nobody listened).
            self.probes = {k for k in self.probes if k > t_ns}
            self.probe_answered = True
            return
        key = self.in_flight.pop(t_ns, _NOT_OURS)
        if key is _NOT_OURS:
            self.on_other(t_ns, value)
            return
        self.last_answer = time.monotonic()
        self.on_answer(key, value)

    def _count_other(self, t_ns, value):
        self.unmatched += 1

    # --- samples ----------------------------------------------------------------------
    def publish(self, t_ns, positions=None, names=None):
        """One JointState stamped t_ns (positions: one per joint; names: the client's)."""
        msg = self.msg
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(t_ns), 1_000_000_000)
        if names is not None:
            msg.name = list(names)
        if positions is not None:
            msg.position = positions
        self.pub.publish(msg)

    def send(self, t_ns, positions, key=None):
        """Publish and keep in flight until answered; the timeout runs from the oldest send."""
        if not self.in_flight:
            self.last_answer = time.monotonic()
        self.in_flight[int(t_ns)] = key
        self.publish(t_ns, positions)

    def check_answers(self):
        """NoAnswer if the oldest sample in flight waited longer than the timeout."""
        if self.in_flight and time.monotonic() - self.last_answer > self.timeout:
            oldest = next(iter(self.in_flight))
            raise NoAnswer(f"no force answer on '{self.sub.topic_name}' for the sample "
                           f"stamped {oldest} ns within {self.timeout:g} s (bushing_node gone "
                           "or stalled?)")

    # --- spinning -----------------------------------------------------------------------
    def spin_once(self, timeout=SPIN_SLICE_S):
        self.executor.spin_once(timeout_sec=timeout)

    def spin_until(self, pred, timeout, slice_s=SPIN_SLICE_S) -> bool:
        end = time.monotonic() + timeout
        while not pred() and not self.stop():
            if time.monotonic() > end:
                return False
            self.executor.spin_once(timeout_sec=slice_s)
        return pred()

    def connected(self) -> bool:
        return (self.pub.get_subscription_count() >= 1
                and self.sub.get_publisher_count() >= 1)

    def wait_connected(self, timeout=None):
        timeout = self.timeout if timeout is None else timeout
        if not self.spin_until(self.connected, timeout) and not self.stop():
            raise NoAnswer(f"no bushing_node subscribed to '{self.pub.topic_name}' and "
                           f"publishing '{self.sub.topic_name}' within {timeout:g} s (is "
                           "bushing_node running in this ROS_DOMAIN_ID?)")

    def handshake(self, timeout=None, slice_s=0.2):
        """Probes until one answer is back, then the rest of them (see the module doc)."""
        timeout = self.timeout if timeout is None else timeout
        end = time.monotonic() + timeout
        zeros = [0.0] * len(self.msg.name)
        while not self.probe_answered and not self.stop():
            if time.monotonic() > end:
                raise NoAnswer(f"no answer on '{self.sub.topic_name}' to probe samples "
                               f"within {timeout:g} s (bushing_node stalled?)")
            self._probe_k += 1
            self.probes.add(self._probe_k)
            self.publish(self._probe_k, zeros)
            self.spin_until(lambda: self.probe_answered, slice_s, slice_s=min(slice_s, 0.05))
        if not self.spin_until(lambda: not self.probes, timeout) and not self.stop():
            raise NoAnswer(f"bushing_node answered only some probes on "
                           f"'{self.sub.topic_name}'")

    def reset(self, timeout=None):
        """Call the node's ~/reset (a fresh specimen); NoAnswer if it is not there."""
        timeout = self.timeout if timeout is None else timeout
        srv = self.reset_client.srv_name
        if not self.spin_until(self.reset_client.service_is_ready, timeout):
            if self.stop():
                return
            raise NoAnswer(f"service '{srv}' not available within {timeout:g} s (name the "
                           "node whose ~/reset to call)")
        future = self.reset_client.call_async(self._trigger.Request())
        if not self.spin_until(future.done, timeout):
            if self.stop():
                return
            raise NoAnswer(f"service '{srv}' did not answer within {timeout:g} s")
        if not future.result().success:
            raise NoAnswer(f"service '{srv}' did not reset the node")

    def connect(self, reset=True):
        """Discovery, the handshake, the reset: a fresh specimen afterwards."""
        self.wait_connected()
        if reset:
            self.handshake()
            self.reset()
