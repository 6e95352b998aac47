"""Campaign throughput through DDS: rig_emulator + bushing_node vs a bare echo lockstep.

Measured in one run, side by side, with the same window of samples in flight:
  bare lockstep -> echo      this script's own minimal client, nothing recorded (the ceiling)
  rig_emulator  -> echo      the rig's own overhead (runner, load cell, MCAP) on a model-free peer
  rig_emulator  -> bushing_node   the real thing
and the full default campaign's wall time, ESTIMATED from the measured rate (the full campaign
is hours of simulated time; it is not run here).

    .venv/bin/python bench/bench_rig.py [--seconds 60] [--window 32]
"""

import argparse
import json
import os
import random
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "bench"))
from benchlib import stop_processes  # noqa: E402

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("FASTDDS_BUILTIN_TRANSPORTS", "UDPv4")
os.environ.setdefault("ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, 100)))

PROGRAM = """\
name: bench_subset
sample_rate: 100 Hz
rest: 5 s
lead_in: 1 s
tests:
  - {{id: d6_T1, kind: ramp_hold, amplitude: 6 mm, rise_time: 1 s, hold_until: {hold} s}}
"""


def bare_lockstep(ns, window, n):
    """Minimal client: JointState out, WrenchStamped back, `window` in flight, paired by stamp."""
    import rclpy
    from geometry_msgs.msg import WrenchStamped
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rclpy.signals import SignalHandlerOptions
    from sensor_msgs.msg import JointState

    ctx = rclpy.Context()
    rclpy.init(context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = rclpy.create_node("bench_lockstep", context=ctx)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        qos = QoSProfile(depth=max(100, 2 * window), reliability=ReliabilityPolicy.RELIABLE)
        pub = node.create_publisher(JointState, f"{ns}/displacement", qos)
        in_flight = set()
        got = [0]

        def on_force(msg):
            s = msg.header.stamp
            t_ns = s.sec * 1_000_000_000 + s.nanosec
            if t_ns in in_flight:      # a late answer to a probe is not counted
                in_flight.discard(t_ns)
                got[0] += 1

        sub = node.create_subscription(WrenchStamped, f"{ns}/force", on_force, qos)
        end = time.monotonic() + 60
        while not (pub.get_subscription_count() and sub.get_publisher_count()):
            ex.spin_once(timeout_sec=0.05)
            if time.monotonic() > end:
                raise RuntimeError("echo not discovered")
        msg = JointState(name=["axial"], position=[0.0])
        # Our side seeing the echo's force writer does not mean that writer has matched our
        # reader yet: answers sent before it has are lost. Probe until one answer comes back.
        probe = 0
        while not got[0]:
            if time.monotonic() > end:
                raise RuntimeError("echo never answered a probe")
            probe += 1
            msg.header.stamp.sec, msg.header.stamp.nanosec = 0, probe
            in_flight.add(probe)
            pub.publish(msg)
            for _ in range(4):
                ex.spin_once(timeout_sec=0.05)
        for _ in range(10):           # let the other probes' answers drain
            ex.spin_once(timeout_sec=0.05)
        in_flight.clear()
        got[0] = 0
        sent, t0 = 0, time.perf_counter()
        last_progress, last_got = time.monotonic(), 0
        while got[0] < n:
            if got[0] != last_got:
                last_progress, last_got = time.monotonic(), got[0]
            elif time.monotonic() - last_progress > 30:
                raise RuntimeError(f"lockstep stalled: {len(in_flight)} answers missing")
            while len(in_flight) < window and sent < n:
                t_ns = sent * 10_000_000
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 10**9)
                msg.position[0] = 1e-3
                in_flight.add(t_ns)
                pub.publish(msg)
                sent += 1
            ex.spin_once(timeout_sec=0.05)
        wall = time.perf_counter() - t0
        ex.shutdown()
        node.destroy_node()
    finally:
        rclpy.shutdown(context=ctx)
    return n / wall


def rig_run(program, ns, window, extra=()):
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "bench.mcap")
        proc = subprocess.run(
            [sys.executable, "-m", "bushing_ros.nodes.rig_emulator", "--program", program,
             "-o", out, "--window", str(window), "--json", *extra,
             "--ros-args", "-r", f"__ns:={ns}"], capture_output=True, text=True, timeout=1800)
        if proc.returncode != 0:
            raise RuntimeError(proc.stderr.strip())
        return json.loads(proc.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0,
                    help="simulated seconds of the measured subset (100 Hz)")
    ap.add_argument("--window", type=int, default=32)
    args = ap.parse_args()
    from bushing_ros.paths import config_path
    from bushing_ros.rig.program import load_program
    from bushing_ros.rig.timeline import render

    procs = []
    py = sys.executable
    try:
        procs.append(subprocess.Popen(
            [py, "-m", "bushing_ros.nodes.bushing_node", "--ros-args", "-r",
             "__ns:=/bench_rig_node"], start_new_session=True, stderr=subprocess.DEVNULL))
        procs.append(subprocess.Popen(
            [py, os.path.join(ROOT, "bench", "bench_node.py"), "--echo", "single_threaded",
             "--ros-args", "-r", "__ns:=/bench_rig_echo"], start_new_session=True,
            stderr=subprocess.DEVNULL))
        with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as f:
            f.write(PROGRAM.format(hold=max(2.0, args.seconds - 7.0)))
            program = f.name
        n = len(render(load_program(program)).t_ns)
        rows = []
        # Alternate twice so that both see similar load; report the better of the two.
        for _ in range(2):
            rows.append(("bare lockstep -> echo", bare_lockstep("/bench_rig_echo",
                                                                 args.window, n)))
            rows.append(("rig_emulator -> echo", rig_run(program, "/bench_rig_echo",
                                                         args.window,
                                                         ["--no-reset"])["samples_per_s"]))
            rows.append(("rig_emulator -> bushing_node",
                         rig_run(program, "/bench_rig_node", args.window)["samples_per_s"]))
        os.unlink(program)
    finally:
        stop_processes(procs)
    best = {}
    for name, rate in rows:
        best[name] = max(best.get(name, 0.0), rate)
    ref = best["bare lockstep -> echo"]
    print(f"campaign throughput through DDS, window {args.window}, {n} samples per run, "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"{'path':<32}{'samples/s':>12}{'vs bare echo':>14}")
    for name, rate in best.items():
        print(f"{name:<32}{rate:>12.0f}{rate / ref:>14.2f}")
    full = render(load_program(config_path("programs", "campaign.yaml")))
    n_full = len(full.t_ns)
    rate = best["rig_emulator -> bushing_node"]
    print(f"\nfull default campaign (campaign.yaml): {n_full} samples, "
          f"{n_full * full.period_ns * 1e-9 / 3600:.2f} h simulated; ESTIMATED wall time "
          f"through DDS at the measured rate: {n_full / rate / 60:.1f} min (not run)")
    print("target: rig_emulator -> bushing_node >= 0.80 x bare lockstep -> echo")


if __name__ == "__main__":
    main()
