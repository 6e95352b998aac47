"""Round trip displacement -> force through bushing_node vs a bare echo node, side by side.

The echo servers are separate processes with the same message types, QoS, executor and spin
loop as bushing_node, and no model: the wrench echo copies the stamp and returns position[0] as
force.x (one joint, `force`), the joint echo returns every position as effort (`effort`), as
rclpy messages. The wire echo does the same from and to serialized bytes with the node's own
`joint_state_wire` (how bushing_node takes and answers JointState): node / wire echo is what the
gate and the model cost. Lockstep round trips alternate sample by sample between the servers,
so all see the same machine load.

1. one joint: node (default settings) vs the wrench echo; then each holding 1 kHz input;
2. N = 40 joints, JointState -> JointState: node vs the joint echo and the wire echo, lockstep
   and at 1 kHz;
3. N = 1000 joints at 100 Hz for --long-seconds (60): the node alone, every sample answered?
The client side is bushing_ros.nodes.windowed_client (the rig's and live replay's), spun by
an EventsExecutor unless --client-executor says otherwise: a SingleThreadedExecutor rebuilds
its wait set of five servers' topics on every wake, and at 1 kHz its own delay adds to what a
p99 measures (2.7-6.8 ms instead of 2.2-2.5 ms in one run; `--client-executor both` prints
both kinds).

    .venv/bin/python bench/bench_node.py [--samples 2000] [--executors single_threaded,events]
                                         [--held-seconds 5] [--long-seconds 60]
                                         [--client-executor events]
"""

import argparse
import gc
import math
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


def echo_main(kind, executor_kind):
    """A bare echo server (run as a subprocess of this script), QoS as bushing_node's."""
    import array

    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState

    from bushing_ros.nodes.bushing_node import SPIN_SLICE_S, _StopFlag, make_executor
    from bushing_ros.nodes.node_parameters import BY_NAME

    depth = BY_NAME["qos_depth"].default
    stop = _StopFlag()
    with rclpy.init(args=sys.argv, signal_handler_options=SignalHandlerOptions.NO):
        stop.install()
        node = rclpy.create_node("echo_node")
        in_qos = QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                            reliability=ReliabilityPolicy.BEST_AVAILABLE)
        out_qos = QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST,
                             reliability=ReliabilityPolicy.RELIABLE)
        if kind == "wrench":
            pub = node.create_publisher(WrenchStamped, "force", out_qos)
            out = WrenchStamped()

            def on_displacement(msg):
                out.header.stamp = msg.header.stamp
                out.wrench.force.x = msg.position[0]
                pub.publish(out)
        elif kind == "joint":
            pub = node.create_publisher(JointState, "effort", out_qos)
            out = JointState()

            def on_displacement(msg):
                out.header.stamp = msg.header.stamp
                out.name = msg.name
                out.effort = array.array("d", msg.position)
                pub.publish(out)
        else:                                   # "wire": serialized in and out
            from bushing_ros.nodes import joint_state_wire as wire

            pub = node.create_publisher(JointState, "effort", out_qos)
            writer = wire.EffortWriter("")

            def on_displacement(data):
                _, stamp, names, positions = wire.read(data)
                pub.publish(writer.write(stamp, names, positions))

        node.create_subscription(JointState, "displacement", on_displacement, in_qos,
                                 raw=kind == "wire")
        executor = make_executor(executor_kind)
        executor.add_node(node)
        while not stop.raised and rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_SLICE_S)
        executor.shutdown()
        node.destroy_node()


class Timed:
    """A windowed client whose answers are timed: stamp -> perf_counter at arrival."""

    def __init__(self, node, executor, ns, joints, answer, depth=1000):
        from bushing_ros.nodes.windowed_client import WindowedClient

        self.arrived = {}
        self.joints = joints
        self.client = WindowedClient(node, executor, joints, answer=answer, depth=depth,
                                     timeout=60.0, on_answer=self._on, prefix=f"{ns}/")
        self.t_ns = 1_000_000_000
        self.positions = [0.0] * len(joints)

    def _on(self, stamp, value):
        self.arrived[stamp] = time.perf_counter()

    def send(self, i):
        self.t_ns += 1_000_000
        phase = 4e-3 * math.sin(i * 0.01)
        p = self.positions
        for j in range(len(p)):
            p[j] = phase
        sent = time.perf_counter()
        self.client.send(self.t_ns, p, self.t_ns)
        return self.t_ns, sent


def lockstep(executor, timed, n, start=0):
    rtts = []
    for i in range(start, start + n):
        stamp, sent = timed.send(i)
        if not timed.client.spin_until(lambda s=stamp: s in timed.arrived, 5.0, slice_s=0.01):
            raise RuntimeError("no answer")
        rtts.append(timed.arrived.pop(stamp) - sent)
    return rtts


def paced(executor, timed, rate_hz, seconds):
    """Send at rate_hz on the wall clock (answers may overlap sends); latency per sample."""
    period, n = 1.0 / rate_hz, int(rate_hz * seconds)
    sent_at = {}
    timed.arrived.clear()
    # The client's own garbage collections (a process holding rclpy, numpy and five servers'
    # clients) would stall it for milliseconds: not the server's latency.
    gc.collect()
    gc.disable()
    try:
        t0 = time.perf_counter()
        for i in range(n):
            due = t0 + i * period
            while time.perf_counter() < due:
                executor.spin_once(timeout_sec=max(0.0, min(due - time.perf_counter(), 0.001)))
            stamp, sent = timed.send(i)
            sent_at[stamp] = sent
        timed.client.spin_until(lambda: len(timed.arrived) >= n, 10.0, slice_s=0.01)
    finally:
        gc.enable()
    lat = [timed.arrived[s] - sent_at[s] for s in sent_at if s in timed.arrived]
    timed.client.in_flight.clear()
    return lat, n - len(lat)


def _spawn(procs, args):
    procs.append(subprocess.Popen([sys.executable, *args], start_new_session=True,
                                  stderr=subprocess.DEVNULL))


def run(executor_kind, client_kind, samples, held_s, long_s, procs):
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    tag = executor_kind[:6]
    me = os.path.abspath(__file__)
    joints40 = [f"j{k}" for k in range(40)]
    joints1000 = [f"j{k}" for k in range(1000)]
    servers = {  # name -> (namespace, joints, answer, command)
        "node_1": (f"/bn1_{tag}", ["axial"], "force",
                   ["-m", "bushing_ros.nodes.bushing_node"]),
        "echo_1": (f"/be1_{tag}", ["axial"], "force", [me, "--echo", "wrench", executor_kind]),
        "node_40": (f"/bn40_{tag}", joints40, "effort",
                    ["-m", "bushing_ros.nodes.bushing_node"]),
        "echo_40": (f"/be40_{tag}", joints40, "effort",
                    [me, "--echo", "joint", executor_kind]),
        "wire_40": (f"/bw40_{tag}", joints40, "effort",
                    [me, "--echo", "wire", executor_kind]),
    }
    if long_s > 0:
        servers["node_1000"] = (f"/bn1000_{tag}", joints1000, "effort",
                                ["-m", "bushing_ros.nodes.bushing_node"])
    for name, (ns, joints, _, cmd) in servers.items():
        extra = ["-p", f"executor:={executor_kind}"] if name.startswith("node") else []
        if name.startswith("node") and len(joints) > 1:
            extra += ["-p", "joints:=[" + ",".join(f"'{j}'" for j in joints) + "]"]
        _spawn(procs, [*cmd, "--ros-args", "-r", f"__ns:={ns}", *extra])
    context = rclpy.Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    out = {}
    try:
        peer = rclpy.create_node(f"bench_client_{tag}", context=context)
        if client_kind == "events":
            from rclpy.experimental import EventsExecutor
            executor = EventsExecutor(context=context)
        else:
            from rclpy.executors import SingleThreadedExecutor
            executor = SingleThreadedExecutor(context=context)
        executor.add_node(peer)
        timed = {name: Timed(peer, executor, ns, joints, answer)
                 for name, (ns, joints, answer, _) in servers.items()}
        for t in timed.values():
            t.client.wait_connected(60.0)
            t.client.handshake(60.0, slice_s=0.05)
            lockstep(executor, t, 100)          # warm-up
        for pair in (("node_1", "echo_1"), ("node_40", "echo_40", "wire_40")):
            rtts = {k: [] for k in pair}
            for i in range(samples):   # alternate sample by sample: the same load for both
                for name in pair:
                    rtts[name] += lockstep(executor, timed[name], 1, start=i)
            held = {name: paced(executor, timed[name], 1000.0, held_s) for name in pair}
            out[pair] = (rtts, held)
        if long_s > 0:
            out["long"] = paced(executor, timed["node_1000"], 100.0, long_s)
        executor.shutdown()
        peer.destroy_node()
    finally:
        rclpy.shutdown(context=context)
    return out


def main():
    if "--echo" in sys.argv:
        i = sys.argv.index("--echo")
        echo_main(sys.argv[i + 1], sys.argv[i + 2])
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=2000)
    ap.add_argument("--executors", default="single_threaded,events")
    ap.add_argument("--long-seconds", type=float, default=60.0,
                    help="N = 1000 at 100 Hz for this long (first run only; 0: skip)")
    ap.add_argument("--held-seconds", type=float, default=5.0,
                    help="each server holding 1 kHz input for this long [5]")
    ap.add_argument("--client-executor", choices=("events", "single_threaded", "both"),
                    default="events", help="the measuring client's executor [events]")
    args = ap.parse_args()
    print(f"round trip displacement->force, {args.samples} lockstep samples per server, "
          f"ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']}, load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    clients = (("events", "single_threaded") if args.client_executor == "both"
               else (args.client_executor,))
    rows, held_rows, long_rows = [], [], []
    runs = [(kind, client) for kind in args.executors.split(",") for client in clients]
    for k, (kind, client) in enumerate(runs):
        procs = []
        try:
            res = run(kind, client, args.samples, args.held_seconds,
                      args.long_seconds if k == 0 else 0.0, procs)
        finally:
            stop_processes(procs)
        for group, (rtts, held) in ((p, v) for p, v in res.items() if p != "long"):
            med = {n: np.median(v) * 1e6 for n, v in rtts.items()}
            echo = group[1]
            wire = med.get("wire_40")
            for n in group:
                rows.append((kind, client, n, med[n], np.percentile(rtts[n], 99) * 1e6,
                             med[n] / med[echo], med[n] / wire if wire else None))
                lat, lost = held[n]
                held_rows.append((kind, client, n, lat, lost))
        if "long" in res:
            long_rows.append((kind, client, *res["long"]))
    head = f"{'server executor':<17}{'client':<17}{'server':<10}"
    print(f"{head}{'median us':>10}{'p99 us':>10}{'/ echo':>8}{'/ wire':>8}")
    for kind, client, n, med, p99, ratio, to_wire in rows:
        wire = f"{to_wire:>8.3f}" if to_wire else f"{'':>8}"
        print(f"{kind:<17}{client:<17}{n:<10}{med:>10.0f}{p99:>10.0f}{ratio:>8.3f}{wire}")
    print(f"\nholding 1 kHz input for {args.held_seconds:g} s (latency send -> answer; lost = "
          "never answered)")
    print(f"{head}{'median us':>10}{'p99 us':>10}{'max us':>10}{'lost':>6}")
    for kind, client, n, lat, lost in held_rows:
        lat = np.asarray(lat) * 1e6
        print(f"{kind:<17}{client:<17}{n:<10}{np.median(lat):>10.0f}"
              f"{np.percentile(lat, 99):>10.0f}{lat.max():>10.0f}{lost:>6}")
    for kind, client, lat, lost in long_rows:
        lat = np.asarray(lat) * 1e6
        print(f"\nN = 1000 joints at 100 Hz for {args.long_seconds:g} s ({kind}, client "
              f"{client}): {len(lat) + lost} sent, {lost} lost; latency median "
              f"{np.median(lat):.0f} us, p99 {np.percentile(lat, 99):.0f} us, max "
              f"{lat.max():.0f} us")
    print("targets: node median <= 1.10 x echo (N = 1 and N = 40); 1 kHz p99 < 2000 us; "
          "N = 1000 at 100 Hz: 0 lost")


if __name__ == "__main__":
    main()
