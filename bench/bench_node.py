"""Round trip displacement -> force through bushing_node vs a bare echo node, side by side.

Both servers are separate processes with the same message types, QoS, executor and spin loop;
the echo copies the stamp and returns position[0] as force.x (no model). Lockstep round trips
alternate between the two in blocks, so both see the same machine load. Then bushing_node
alone holds 1 kHz input (paced sends, up to a few in flight): latency send -> answer.

    .venv/bin/python bench/bench_node.py [--samples 2000] [--executors single_threaded,events]
"""

import argparse
import os
import random
import subprocess
import sys
import time

import numpy as np
from benchlib import stop_processes

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4")
os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, 100)))


def echo_main(executor_kind):
    """The bare echo server (run as a subprocess of this script)."""
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState

    from bushing_ros.nodes.bushing_node import SPIN_SLICE_S, _StopFlag, make_executor

    stop = _StopFlag()
    with rclpy.init(args=sys.argv, signal_handler_options=SignalHandlerOptions.NO):
        stop.install()
        node = rclpy.create_node("echo_node")
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        pub = node.create_publisher(WrenchStamped, "force", qos)
        out = WrenchStamped()

        def on_displacement(msg):
            out.header.stamp = msg.header.stamp
            out.wrench.force.x = msg.position[0]
            pub.publish(out)

        node.create_subscription(JointState, "displacement", on_displacement, qos)
        executor = make_executor(executor_kind)
        executor.add_node(node)
        while not stop.raised and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_SLICE_S)
        executor.shutdown()
        node.destroy_node()


class Client:
    def __init__(self, node, ns):
        from geometry_msgs.msg import WrenchStamped
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState

        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.pub = node.create_publisher(JointState, f"{ns}/displacement", qos)
        self.sub = node.create_subscription(WrenchStamped, f"{ns}/force", self._on, qos)
        self.msg = JointState(name=["axial"], position=[0.0])
        self.answered = {}     # stamp_ns -> perf_counter at arrival
        self.t_ns = 0

    def _on(self, msg):
        s = msg.header.stamp
        self.answered[s.sec * 1_000_000_000 + s.nanosec] = time.perf_counter()

    def send(self, d):
        self.t_ns += 1_000_000
        self.msg.header.stamp.sec, self.msg.header.stamp.nanosec = divmod(self.t_ns, 10**9)
        self.msg.position[0] = d
        sent = time.perf_counter()
        self.pub.publish(self.msg)
        return self.t_ns, sent


def spin_until(executor, pred, timeout):
    end = time.perf_counter() + timeout
    while not pred():
        if time.perf_counter() > end:
            return False
        executor.spin_once(timeout_sec=0.01)
    return True


def handshake(executor, client, timeout=60.0):
    """Probe until the server's answers reach us (its writer may match our reader after we
    have seen it), then let the other probes' answers in and forget them all."""
    end = time.perf_counter() + timeout
    while not client.answered:
        if time.perf_counter() > end:
            raise RuntimeError("server never answered a probe")
        client.send(0.0)
        spin_until(executor, lambda: bool(client.answered), 0.05)
    probes = client.t_ns // 1_000_000
    spin_until(executor, lambda: len(client.answered) >= probes, 5.0)
    client.answered.clear()


def lockstep(executor, client, n):
    rtts = []
    for i in range(n):
        stamp, sent = client.send(4e-3 * np.sin(i * 0.01))
        if not spin_until(executor, lambda s=stamp: s in client.answered, 5.0):
            raise RuntimeError("no answer")
        rtts.append(client.answered.pop(stamp) - sent)
    return rtts


def paced(executor, client, rate_hz, seconds):
    """Send at rate_hz on the wall clock (answers may overlap sends); latency per sample."""
    period, n = 1.0 / rate_hz, int(rate_hz * seconds)
    sent_at, t0 = {}, time.perf_counter()
    for i in range(n):
        due = t0 + i * period
        while time.perf_counter() < due:
            executor.spin_once(timeout_sec=max(0.0, min(due - time.perf_counter(), 0.001)))
        stamp, sent = client.send(4e-3 * np.sin(i * 0.01))
        sent_at[stamp] = sent
    spin_until(executor, lambda: len(client.answered) >= n, 5.0)
    lat = [client.answered[s] - sent_at[s] for s in sent_at if s in client.answered]
    late = (time.perf_counter() - t0) - seconds
    return lat, n - len(lat), late


def run(executor_kind, samples, procs):
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    tag = executor_kind[:6]
    node_ns, echo_ns = f"/bench_node_{tag}", f"/bench_echo_{tag}"
    py = sys.executable
    procs.append(subprocess.Popen(
        [py, "-m", "bushing_ros.nodes.bushing_node", "--ros-args", "-r", f"__ns:={node_ns}",
         "-p", f"executor:={executor_kind}"], start_new_session=True,
        stderr=subprocess.DEVNULL))
    procs.append(subprocess.Popen(
        [py, os.path.abspath(__file__), "--echo", executor_kind, "--ros-args", "-r",
         f"__ns:={echo_ns}"], start_new_session=True, stderr=subprocess.DEVNULL))
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        peer = rclpy.create_node(f"bench_client_{tag}", context=context)
        if executor_kind == "events":
            from rclpy.experimental import EventsExecutor
            executor = EventsExecutor(context=context)
        else:
            from rclpy.executors import SingleThreadedExecutor
            executor = SingleThreadedExecutor(context=context)
        executor.add_node(peer)
        clients = {"bushing_node": Client(peer, node_ns), "echo": Client(peer, echo_ns)}
        for c in clients.values():
            if not spin_until(executor, lambda c=c: c.pub.get_subscription_count() >= 1
                              and c.sub.get_publisher_count() >= 1, 60.0):
                raise RuntimeError("servers not discovered")
        rtts = {k: [] for k in clients}
        for c in clients.values():
            handshake(executor, c)
            lockstep(executor, c, 100)          # warm-up
        for _ in range(samples):   # alternate sample by sample: the same load for both
            for name, c in clients.items():
                rtts[name] += lockstep(executor, c, 1)
        held = {name: paced(executor, c, 1000.0, 3.0) for name, c in clients.items()}
        executor.shutdown()
        peer.destroy_node()
    finally:
        rclpy.shutdown(context=context)
    return rtts, held


def main():
    if "--echo" in sys.argv:
        echo_main(sys.argv[sys.argv.index("--echo") + 1])
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=2000)
    ap.add_argument("--executors", default="single_threaded,events")
    args = ap.parse_args()
    print(f"round trip displacement->force, {args.samples} lockstep samples per server, "
          f"ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']}, load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"{'executor':<16}{'server':<14}{'median us':>10}{'p99 us':>10}{'ratio med':>10}")
    rows_1k = []
    for kind in args.executors.split(","):
        procs = []
        try:
            rtts, held = run(kind, args.samples, procs)
        finally:
            stop_processes(procs)
        med = {k: np.median(v) * 1e6 for k, v in rtts.items()}
        for name, v in rtts.items():
            print(f"{kind:<16}{name:<14}{med[name]:>10.0f}{np.percentile(v, 99) * 1e6:>10.0f}"
                  f"{med[name] / med['echo']:>10.3f}")
        rows_1k += [(kind, name, *v) for name, v in held.items()]
    print("\nholding 1 kHz input for 3 s (latency send -> answer; lost = overwritten in a "
          "depth-100 reader)")
    print(f"{'executor':<16}{'server':<14}{'median us':>10}{'p99 us':>10}{'max us':>10}"
          f"{'lost':>6}")
    for kind, name, lat, lost, _late in rows_1k:
        lat = np.asarray(lat) * 1e6
        print(f"{kind:<16}{name:<14}{np.median(lat):>10.0f}{np.percentile(lat, 99):>10.0f}"
              f"{lat.max():>10.0f}{lost:>6}")
    print("targets: bushing_node median < 1.10 x echo; 1 kHz p99 < 2000 us")


if __name__ == "__main__":
    main()
