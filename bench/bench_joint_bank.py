"""JointBank: core step cost per message and per bushing vs N, beside N BushingStates.

All run in this process on the same messages (all joints, 1 kHz stamps, a sine per joint with
its own phase); every force is checked bit-identical to the single states' on the way.
Columns: `step` (any subset, any order), `step_all` (every joint in order at one stamp: what
the node takes for such a message), the node's whole core (`SampleGate.step`: names matched,
every acceptance rule, counters; positions as a JointState's array), and N BushingStates.
Goal: <= 1 us per bushing at N = 1000.
"""

import array
import sys
import time

import numpy as np

from bushing_ros.model import BushingState
from bushing_ros.model.joint_bank import JointBank
from bushing_ros.model.joint_params import load_joint_models
from bushing_ros.nodes.sample_gate import SampleGate
from bushing_ros.paths import config_path

NS = (1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10_000)
GOAL_US = 1.0


def messages(n_joints, n_msgs, seed=0):
    rng = np.random.default_rng(seed)
    phase = rng.uniform(0.0, 2 * np.pi, n_joints)
    scale = rng.uniform(0.3, 1.0, n_joints)
    for i in range(n_msgs):
        t = np.full(n_joints, 1_000_000_000 + 1_000_000 * i, dtype=np.int64)
        yield t, scale * 3e-3 * np.sin(phase + 2 * np.pi * 2.0 * i * 1e-3)


def time_bank(models, msgs, idx=None):
    bank = JointBank(models)
    idx = np.arange(len(models)) if idx is None else idx
    out, times = [], []
    for t, d in msgs:
        t0 = time.perf_counter()
        f = bank.step(idx, t[idx], d[idx])
        times.append(time.perf_counter() - t0)
        out.append(f)
    return np.median(times[1:]) if len(times) > 1 else times[0], out


def time_step_all(models, msgs):
    bank = JointBank(models)
    out, times = [], []
    for k, (t, d) in enumerate(msgs):
        t0 = time.perf_counter()
        f = bank.step_all(int(t[0]), d) if k else bank.step(np.arange(len(models)), t, d)
        times.append(time.perf_counter() - t0)
        if f is None:
            sys.exit("step_all declined a whole in-order message: a defect")
        out.append(f)
    return np.median(times[1:]), out


def time_gate(models, msgs):
    names = [f"j{k}" for k in range(len(models))]
    gate = SampleGate(names, models)
    out, times = [], []
    for t, d in msgs:
        positions = array.array("d", d.tobytes())
        t0 = time.perf_counter()
        _, f, _ = gate.step(names, positions, int(t[0]))
        times.append(time.perf_counter() - t0)
        out.append(f)
    return np.median(times[1:]), out


def time_states(models, msgs, idx=None):
    states = [BushingState(m) for m in models]
    idx = range(len(models)) if idx is None else idx.tolist()
    last = [None] * len(models)
    out, times = [], []
    for t, d in msgs:
        tl, dl = t.tolist(), d.tolist()
        t0 = time.perf_counter()
        f = []
        for j in idx:
            dt = 0.0 if last[j] is None else (tl[j] - last[j]) * 1e-9
            f.append(states[j].step_dt(dt, dl[j]))
            last[j] = tl[j]
        times.append(time.perf_counter() - t0)
        out.append(f)
    return np.median(times[1:]) if len(times) > 1 else times[0], out


def check_same(a, b):
    for x, y in zip(a, b):
        if np.asarray(x).tobytes() != np.asarray(y, dtype=float).tobytes():
            sys.exit("bank forces differ from the single states: a defect")


def main():
    _, vehicle = load_joint_models(config_path("vehicle_8.yaml"))
    print("all joints in every message, 1 kHz stamps; vehicle_8 models cycled "
          "(5, 3, 2, 3 modes); medians over the messages")
    print(f"{'N':>6s} {'step us/msg':>12s} {'us/bushing':>11s} {'step_all':>9s} "
          f"{'us/bushing':>11s} {'gate us/msg':>12s} {'N states us/msg':>16s} "
          f"{'us/bushing':>11s} {'speed-up':>9s}")
    at_1000 = None
    for n in NS:
        models = [vehicle[j % len(vehicle)] for j in range(n)]
        n_msgs = max(5, min(400, 200_000 // n))
        msgs = list(messages(n, n_msgs))
        t_bank, f_bank = time_bank(models, msgs)
        t_all, f_all = time_step_all(models, msgs)
        t_gate, f_gate = time_gate(models, msgs)
        t_one, f_one = time_states(models, msgs)
        for f in (f_bank, f_all, f_gate):
            check_same(f, f_one)
        print(f"{n:6d} {t_bank * 1e6:12.1f} {t_bank * 1e6 / n:11.3f} {t_all * 1e6:9.1f} "
              f"{t_all * 1e6 / n:11.3f} {t_gate * 1e6:12.1f} {t_one * 1e6:16.1f} "
              f"{t_one * 1e6 / n:11.3f} {t_one / t_all:8.1f}x")
        if n == 1000:
            at_1000 = t_all * 1e6 / n
    # a message with a random half of the joints (the gathered path)
    n = 1000
    models = [vehicle[j % len(vehicle)] for j in range(n)]
    idx = np.sort(np.random.default_rng(5).permutation(n)[:n // 2])
    msgs = list(messages(n, 300))
    t_bank, f_bank = time_bank(models, msgs, idx)
    t_one, f_one = time_states(models, msgs, idx)
    check_same(f_bank, f_one)
    print(f"N = 1000, 500 joints per message: bank {t_bank * 1e6:.1f} us/msg "
          f"({t_bank * 1e6 / 500:.3f} us/bushing), states {t_one * 1e6:.1f} us/msg, "
          f"{t_one / t_bank:.1f}x")
    verdict = "meets" if at_1000 <= GOAL_US else "MISSES"
    print(f"core step (step_all) at N = 1000: {at_1000:.3f} us per bushing ({verdict} the goal "
          f"<= {GOAL_US} us)")


if __name__ == "__main__":
    main()
