"""Many joints in one bushing_node over DDS: JointState in, JointState efforts out.

Eight joints with different models (family members, mode counts, units, inline or from a file
of their own, or the node's model) against eight offline BushingStates fed the same stamps:
bit for bit, also when one joint's values are bad, joints are missing or one is reset.
"""

import math
from contextlib import contextmanager

import numpy as np
import pytest
from conftest import NODE, TABLE2
from test_family import every_member_model
from test_node import T0_NS

pytest.importorskip("rclpy")
from ros_peer import Peer, private_context  # noqa: E402

from bushing_ros.model.params import (  # noqa: E402
    load_model,
    model_from_flat,
    model_to_flat,
    write_params_file,
)
from bushing_ros.model.pipkin_rogers import BushingState  # noqa: E402

pytestmark = pytest.mark.ros
MS = 1_000_000
JOINTS = [f"arm_{k}" for k in range(8)]


@contextmanager
def node_and_peer(ros_context, ns, joints, ros_args, depth=100):
    """bushing_node under `ns` (its --ros-args after the namespace) and an effort Peer, not yet
    connected; on leaving, both are closed and the node must have been alive until then."""
    from conftest import ProcessGroup

    group = ProcessGroup()
    proc = group.start(NODE + ["--ros-args", "-r", f"__ns:={ns}", *ros_args])
    p = Peer(ros_context, ns, joints=joints, answer="effort", depth=depth)
    try:
        yield p
    finally:
        p.close()
        alive = proc.poll() is None
        group.close()
        assert alive, proc.communicate()[1]


def linear(modes, g_inf, tau0, rng_mm=6.0):
    return model_from_flat({
        "units.displacement": "mm", "model.basis": ["d"], "model.calibrated_range": rng_mm,
        "model.d.g_inf": g_inf, "model.d.g": [0.3 / (k + 1) for k in range(modes)],
        "model.d.tau": [tau0 * 10.0 ** k for k in range(modes)]})


@pytest.fixture(scope="module")
def vehicle(tmp_path_factory):
    """(params file, the eight joints' models as loaded offline from their own files)."""
    tmp = tmp_path_factory.mktemp("joints")
    table2 = load_model(TABLE2)
    own = {1: linear(1, 2.0, 0.05), 2: linear(3, 0.8, 0.01, rng_mm=4.0),
           3: every_member_model(), 5: linear(2, 5.0, 0.2), 6: table2}
    extra = {"joints": JOINTS}
    refs = {}
    for k, model in own.items():
        path = write_params_file(model, tmp / f"joint_{k}.yaml", units="m" if k == 5 else "mm")
        refs[k] = load_model(path)
        if k in (1, 3):                      # a params file of its own
            extra[f"joint_params.{JOINTS[k]}.params_file"] = str(path)
        else:                                # inline
            flat = model_to_flat(model, "m" if k == 5 else "mm")
            extra.update({f"joint_params.{JOINTS[k]}.{n}": v for n, v in flat.items()})
    node_file = write_params_file(table2, tmp / "vehicle.yaml", node_name="/**", extra=extra)
    models = [refs.get(k, table2) for k in range(8)]   # 0, 4, 7: the node's model
    return node_file, models


@pytest.fixture(scope="module")
def ros_context():
    with private_context() as context:
        yield context


@pytest.fixture(scope="module")
def peer(ros_context, vehicle):
    with node_and_peer(ros_context, "/vehicle", JOINTS, ["--params-file", str(vehicle[0])],
                       depth=1000) as p:
        p.connect()
        yield p


class Offline:
    def __init__(self, models):
        self.states = [BushingState(m) for m in models]
        self.last = [None] * len(models)

    def step(self, j, t, d):
        last = self.last[j]
        f = self.states[j].step_dt(0.0 if last is None else (t - last) * 1e-9, d)
        self.last[j] = t
        return f

    def reset(self, j):
        self.states[j].reset()
        self.last[j] = None


def _play(peer, offline, messages):
    """Send (t, names, positions) messages one by one; answers vs the offline states."""
    for t, names, positions, expect_names in messages:
        got_names, efforts = peer.exchange(t, None, names=names, position=positions)
        assert got_names == expect_names
        want = [offline.step(JOINTS.index(n), t, positions[names.index(n)])
                for n in expect_names]
        assert efforts == want, (t, got_names)


def test_eight_joints_with_different_models_bit_identical(peer, vehicle):
    peer.reset()
    offline = Offline(vehicle[1])
    rng = np.random.default_rng(3)
    messages = []
    for k in range(80):
        order = rng.permutation(8).tolist()
        names = [JOINTS[j] for j in order]
        positions = [3e-3 * math.sin(k / 9 + j) for j in order]
        messages.append((T0_NS + k * 4 * MS, names, positions, names))
    _play(peer, offline, messages)
    # the models differ: eight different forces for the same displacement
    got = peer.exchange(T0_NS + 10**9, None, names=JOINTS, position=[2e-3] * 8)[1]
    assert len(set(got)) >= 6


def test_bad_value_on_one_joint_leaves_the_other_seven_exact(peer, vehicle):
    peer.reset()
    before = dict(peer.stats)
    offline = Offline(vehicle[1])
    messages = []
    for k in range(40):
        positions = [2e-3 * math.cos(k / 7 + j) for j in range(8)]
        expect = list(JOINTS)
        if k % 8 == 2:
            positions[4] = (math.nan, 1e9, math.inf)[k // 8 % 3]
            expect.remove(JOINTS[4])
        messages.append((T0_NS + k * 5 * MS, JOINTS, positions, expect))
    _play(peer, offline, messages)
    key = f"joints.{JOINTS[4]}."

    def grew():
        return {k: peer.stats[k] - before.get(k, 0) for k in peer.stats if k.startswith(key)}
    assert peer.spin_until(lambda: grew().get(key + "dropped_non_finite") == 3
                           and grew().get(key + "dropped_absurd") == 2), grew()
    other = f"joints.{JOINTS[0]}.dropped_non_finite"
    assert peer.stats[other] == before.get(other, 0)


def test_missing_joints_wait_and_output_carries_only_those_given(peer, vehicle):
    peer.reset()
    offline = Offline(vehicle[1])
    rng = np.random.default_rng(11)
    messages = []
    for k in range(60):
        present = sorted(rng.choice(8, size=int(rng.integers(1, 8)), replace=False).tolist(),
                         key=lambda j: -j)          # reversed order: names matched, not places
        names = [JOINTS[j] for j in present] + ["someone_else"]
        positions = [1e-3 * (j + 1) * math.sin(k / 5) for j in present] + [1.0]
        messages.append((T0_NS + k * 3 * MS, names, positions, names[:-1]))
    _play(peer, offline, messages)


def test_reset_named_joints_only(peer, vehicle):
    peer.reset()
    offline = Offline(vehicle[1])
    messages = [(T0_NS + k * 10 * MS, JOINTS, [4e-3] * 8, JOINTS) for k in range(20)]
    _play(peer, offline, messages)
    before = peer.stats.get(f"joints.{JOINTS[2]}.resets", 0)
    peer.reset_joints([JOINTS[2], JOINTS[7]])
    assert peer.spin_until(lambda: peer.stats.get(f"joints.{JOINTS[2]}.resets", 0)
                           == before + 1)
    offline.reset(2)
    offline.reset(7)
    t = T0_NS + 300 * MS
    _play(peer, offline, [(t, JOINTS, [1e-3] * 8, JOINTS)])
    assert peer.stats[f"joints.{JOINTS[3]}.resets"] == peer.stats[
        f"joints.{JOINTS[2]}.resets"] - 1


@pytest.mark.parametrize("executor", ["single_threaded", "events"])
def test_forty_joints_burst_answered_in_order_bit_identical(ros_context, executor):
    """40 polynomial joints (the node's whole-message path) and a burst sent without waiting:
    the samples that queue up are answered in one executor wake, in order, bit for bit."""
    joints = [f"j{k}" for k in range(40)]
    with node_and_peer(ros_context, f"/burst_{executor}", joints,
                       ["-p", f"executor:={executor}", "-p",
                        "joints:=[" + ",".join(f"'{j}'" for j in joints) + "]"],
                       depth=1000) as p:
        p.connect()
        offline = Offline([load_model(TABLE2)] * 40)
        sent = []
        for k in range(400):
            t = T0_NS + k * MS
            d = [4e-3 * math.sin(k / 40 + j / 7) for j in range(40)]
            p.send(t, d)
            sent.append((t, d))
        assert p.spin_until(lambda: len(p.forces) == len(sent), timeout=60.0), len(p.forces)
        for (t, d), (t_got, names, efforts) in zip(sent, p.forces):
            assert t_got == t and names == joints
            assert efforts == [offline.step(j, t, d[j]) for j in range(40)], t
        p.spin_until(lambda: p.stats.get("received", 0) >= len(sent), timeout=10.0)
        assert p.stats.get("answered") == p.stats.get("received")
        assert p.stats.get("backlog", 0) > 0      # the burst did queue up: taken in one wake


def test_input_in_another_encoding_is_answered_and_unreadable_bytes_counted(ros_context):
    """The node reads JointState serialized, plain CDR of either endianness (a big-endian
    sender is answered bit for bit), other encodings through rclpy's deserialiser, and bytes
    that are no JointState are dropped and counted while the states stay exact."""
    from test_joint_state_wire import big_endian, xcdr2_little

    joints = ["left", "right"]
    with node_and_peer(ros_context, "/wire_in", joints, ["-p", "joints:=['left','right']"]) as p:
        p.connect()
        offline = Offline([load_model(TABLE2)] * 2)
        t = T0_NS
        for k in range(6):
            t += MS
            d = [1e-3 * (k + 1), -2e-3 * k]
            n = len(p.forces)
            sec, nanosec = divmod(t, 1_000_000_000)
            if k == 4:              # another encoding: read by rclpy's deserialiser
                p.pub.publish(xcdr2_little(sec, nanosec, "abcde", joints, d))
            elif k % 2:
                p.pub.publish(big_endian(sec, nanosec, "", joints, d))
                if k == 3:          # no JointState at all, then cut short: dropped
                    p.pub.publish(b"\x00\x01\x00\x00" + b"\xff" * 20)
                    p.pub.publish(b"\x07")
            else:
                p.send(t, d)
            assert p.spin_until(lambda n=n: len(p.forces) > n), k
            t_got, names, efforts = p.forces[-1]
            assert t_got == t and names == joints
            assert efforts == [offline.step(j, t, d[j]) for j in range(2)], k
        assert p.spin_until(lambda: p.stats.get("dropped_malformed") == 2, timeout=10.0)
        assert p.stats["answered"] == p.stats["received"] - 2     # nothing else was dropped


def test_per_joint_wrench_topics_carry_the_same_forces_when_asked(ros_context):
    """publish_wrench:=on with many joints (rcl reads `on` as YAML's true: meant is the word):
    `force/<joint>` (WrenchStamped, wrench.force.x) beside `effort`, the same stamp and bits,
    and only for the joints the input carried."""
    from geometry_msgs.msg import WrenchStamped
    from ros_peer import reliable

    joints = ["left", "right", "rear"]
    ns = "/wrench_on"
    with node_and_peer(ros_context, ns, joints, ["-p", "joints:=['left','right','rear']", "-p",
                                                 "publish_wrench:=on", "-p", "frame_id:=axle"]
                       ) as p:
        wrenches = {j: [] for j in joints}
        for j in joints:
            p.node.create_subscription(WrenchStamped, f"{ns}/force/{j}", wrenches[j].append,
                                       reliable(100))
        assert p.spin_until(lambda: all(p.node.count_publishers(f"{ns}/force/{j}")
                                        for j in joints), timeout=30.0)
        p.connect()
        for j in joints:
            wrenches[j].clear()
        offline = Offline([load_model(TABLE2)] * 3)
        t = T0_NS
        for k in range(5):
            t += MS
            names = joints if k != 2 else ["rear", "left"]     # one message without 'right'
            d = [1e-3 * (k + 1) * (i + 1) for i in range(len(names))]
            _, efforts = p.exchange(t, None, names=names, position=d)
            assert efforts == [offline.step(joints.index(n), t, x) for n, x in zip(names, d)]
            for n, f in zip(names, efforts):
                assert p.spin_until(lambda n=n, t=t: wrenches[n] and wrenches[n][-1].header
                                    .stamp.nanosec == t % 1_000_000_000), (k, n)
                w = wrenches[n][-1]
                assert w.wrench.force.x == f and w.header.frame_id == "axle"
                assert w.header.stamp.sec * 1_000_000_000 + w.header.stamp.nanosec == t
        p.spin_for(0.2)
        assert [len(wrenches[j]) for j in joints] == [5, 4, 5]
