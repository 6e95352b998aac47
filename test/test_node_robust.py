"""bushing_node over DDS with what users really send: absurd samples, bursts, best-effort
publishers, parameter files keyed every way rcl allows; health on /diagnostics and ~/stats.

Forces are held to exact equality with BushingState fed the accepted samples only.
"""

import signal

import pytest
from conftest import NODE, TABLE2
from test_node import T0_NS, reference_forces

pytest.importorskip("rclpy")
from rclpy.qos import HistoryPolicy, QoSProfile, qos_profile_sensor_data  # noqa: E402
from ros_peer import Peer, private_context  # noqa: E402

from bushing_ros.model.params import load_model  # noqa: E402

pytestmark = pytest.mark.ros
MS = 1_000_000


@pytest.fixture(scope="module")
def ros_context():
    with private_context() as context:
        yield context


@pytest.fixture(scope="module")
def model():
    return load_model(TABLE2)


def sine(n, t0=T0_NS, step_ns=MS, amp=5e-3):
    import math

    return [(t0 + k * step_ns, amp * math.sin(k * 0.01)) for k in range(n)]


def stop_node(proc):
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=20)
    assert proc.returncode == 0, err
    return err


def test_absurd_samples_between_good_ones_leave_forces_bit_identical(processes, ros_context,
                                                                     model):
    processes.start(NODE + ["--ros-args", "-r", "__ns:=/absurd"])
    good = sine(200)
    p = Peer(ros_context, "/absurd")
    try:
        p.connect()
        got = []
        for k, (t, d) in enumerate(good):
            got.append(p.exchange(t, d))
            if k % 20 == 5:       # 1e9 m, 1e200 m, and a 2 m jump in 1 us: dropped, counted
                p.send(t + 1000, (1e9, 1e200, -1e9)[k % 3])
                p.send(t + 2000, 0.5)
        assert got == reference_forces(model, good)
        assert p.spin_until(lambda: p.stats.get("dropped_speed", 0) == 10)
        assert p.stats["dropped_absurd"] == 10
        assert p.stats["non_finite_force_resets"] == 0
    finally:
        p.close()


def test_burst_of_20000_from_a_reliable_publisher_answered_in_full(processes, ros_context,
                                                                   model):
    # default settings on the node; the publisher and our reader hold the whole burst
    proc = processes.start(NODE + ["--ros-args", "-r", "__ns:=/burst"])
    samples = sine(20_000, step_ns=100_000)
    p = Peer(ros_context, "/burst", depth=25_000)
    try:
        p.connect()
        for t, d in samples:
            p.send(t, d)                       # as fast as Python publishes: no waiting
        assert p.spin_until(lambda: len(p.forces) == len(samples), timeout=120), (
            f"{len(p.forces)} of {len(samples)} answered")
        assert [t for t, _ in p.forces] == [t for t, _ in samples]
        assert [f for _, f in p.forces] == reference_forces(model, samples)
        assert p.spin_until(lambda: p.stats.get("lost", -1) == 0 and p.stats.get(
            "joints.axial.answered", 0) >= 20_000)
    finally:
        p.close()
    stop_node(proc)


def _best_effort_peer(context, ns):
    qos = QoSProfile(depth=qos_profile_sensor_data.depth, history=HistoryPolicy.KEEP_LAST,
                     reliability=qos_profile_sensor_data.reliability,
                     durability=qos_profile_sensor_data.durability)
    return Peer(context, ns, qos=qos)


def _subscription_reliability(peer, topic):
    infos = peer.node.get_subscriptions_info_by_topic(topic)
    return [i.qos_profile.reliability.name for i in infos
            if i.node_name == "bushing_node"]


def _settled_reliability(peer, topic):
    """The node's subscription as the peer's ROS graph shows it, once it shows one: the graph
    cache is filled from discovery messages of its own, which may lag the data matching (a
    fresh-clone CI run saw an answered exchange and still an empty graph)."""
    peer.spin_until(lambda: _subscription_reliability(peer, topic) != [])
    return _subscription_reliability(peer, topic)


@pytest.mark.parametrize("order", ["node_first", "publisher_first"])
def test_best_effort_publisher_gets_answers_in_either_start_order(processes, ros_context,
                                                                 model, order):
    ns = f"/be_{order}"
    proc, p = _start_in_order(processes, ros_context, ns, order, _best_effort_peer)
    try:
        p.connect()
        samples = sine(100, step_ns=10 * MS)
        got = [p.exchange(t, d) for t, d in samples]
        assert got == reference_forces(model, samples)
        assert _settled_reliability(p, f"{ns}/displacement") == ["BEST_EFFORT"]
    finally:
        p.close()
    err = stop_node(proc)
    said = [ln for ln in err.splitlines() if "best-effort publisher" in ln]
    # said once; not at all if the publisher was known when the subscription was made
    assert len(said) == 1 if order == "node_first" else len(said) <= 1, err


def _start_in_order(processes, context, ns, order, make_peer):
    """(node process, peer) started publisher first (discovered before the node subscribes)
    or node first (its subscription made before any publisher exists)."""
    if order == "publisher_first":
        p = make_peer(context, ns)
        p.spin_for(1.0)
    proc = processes.start(NODE + ["--ros-args", "-r", f"__ns:={ns}"])
    if order == "node_first":
        assert _wait_for_node_log_free_start(context, ns)
        p = make_peer(context, ns)
    return proc, p


def _wait_for_node_log_free_start(context, ns):
    # The node is up when its ~/reset service is there (before any publisher exists).
    from ros_peer import SpinningNode
    from std_srvs.srv import Trigger

    watcher = SpinningNode(context, "be_watcher")
    try:
        client = watcher.node.create_client(Trigger, f"{ns}/bushing_node/reset")
        return watcher.spin_until(client.service_is_ready, timeout=30)
    finally:
        watcher.close()


@pytest.mark.parametrize("order", ["node_first", "publisher_first"])
def test_reliable_publisher_stays_reliable_in_either_start_order(processes, ros_context, model,
                                                                order):
    ns = f"/rel_{order}"
    proc, p = _start_in_order(processes, ros_context, ns, order, Peer)
    try:
        p.connect()
        samples = sine(50, step_ns=10 * MS)
        assert [p.exchange(t, d) for t, d in samples] == reference_forces(model, samples)
        assert _settled_reliability(p, f"{ns}/displacement") == ["RELIABLE"]
    finally:
        p.close()
    err = stop_node(proc)
    assert "best-effort publisher" not in err


def test_incompatible_qos_with_fixed_reliable_is_said_once_with_the_fix(processes,
                                                                       ros_context):
    ns = "/fixed_reliable"
    proc = processes.start(NODE + ["--ros-args", "-r", f"__ns:={ns}",
                                   "-p", "qos_reliability:=reliable"])
    assert _wait_for_node_log_free_start(ros_context, ns)
    peers = [_best_effort_peer(ros_context, ns) for _ in range(2)]
    try:
        for p in peers:
            p.spin_for(1.5)
            p.send(T0_NS, 1e-3)
        peers[0].spin_for(1.0)
    finally:
        for p in peers:
            p.close()
    err = stop_node(proc)
    said = [ln for ln in err.splitlines() if "incompatible" in ln]
    assert len(said) == 1, err
    assert "qos_reliability:=best_available" in said[0]


def test_diagnostics_carry_counters_after_bad_samples(processes, ros_context, model):
    processes.start(NODE + ["--ros-args", "-r", "__ns:=/diag", "-r", "__node:=diag_bushing"])
    p = Peer(ros_context, "/diag", node_name="diag_bushing")
    try:
        p.connect()
        p.exchange(T0_NS, 1e-3)
        p.send(T0_NS + MS, float("nan"))
        p.send(T0_NS + 2 * MS, 1e9)
        p.exchange(T0_NS + 3 * MS, 9e-3)          # beyond the 8 mm calibrated range

        def ours():
            for array in reversed(p.diagnostics):
                for s in array.status:
                    if s.name == "diag_bushing: samples":
                        return s
            return None

        def counted():
            s = ours()
            return s is not None and {kv.key: kv.value for kv in s.values}.get(
                "dropped_absurd") == "1"
        assert p.spin_until(counted, timeout=5)
        status = ours()
        values = {kv.key: kv.value for kv in status.values}
        assert status.level == status.WARN
        assert status.hardware_id == "/diag/diag_bushing"
        assert values["dropped_non_finite"] == "1"
        assert values["samples_in"] == values["received"]
        assert values["calibrated_range_exceeded"] == "true"
        assert values["state_finite"] == "true"
        assert float(values["latency_p99_us"]) >= float(values["latency_p50_us"]) > 0
        joint = [s for a in p.diagnostics for s in a.status
                 if s.name == "diag_bushing: joint axial"]
        assert joint
        # quiet again: a later report (1 Hz) is OK
        p.exchange(T0_NS + 4 * MS, 1e-3)
        n = len(p.diagnostics)
        assert p.spin_until(lambda: len(p.diagnostics) > n + 1, timeout=5)
        assert ours().level == status.OK
    finally:
        p.close()


MODEL_TEXT_C11 = "1.9"


def _params_under(key, tmp_path, name):
    path = tmp_path / name
    text = TABLE2.read_text().replace("bushing_node:", f"{key}:")
    path.write_text(text.replace("g_inf: 1.6222", f"g_inf: {MODEL_TEXT_C11}"))
    return path


@pytest.mark.parametrize("key", ["/**", "/keyed/renamed", "/**/renamed", "/keyed/*"])
def test_params_file_keyed_by_pattern_or_remapped_name_loads_the_model(processes, ros_context,
                                                                      tmp_path, key):
    params = _params_under(key, tmp_path, "p.yaml")
    model = load_model(_params_under("bushing_node", tmp_path, "ref.yaml"))
    processes.start(NODE + ["--ros-args", "-r", "__ns:=/keyed", "-r", "__node:=renamed",
                            "--params-file", str(params)])
    p = Peer(ros_context, "/keyed", node_name="renamed")
    try:
        p.connect()
        samples = sine(20, step_ns=20 * MS)
        assert [p.exchange(t, d) for t, d in samples] == reference_forces(model, samples)
        assert reference_forces(model, samples) != reference_forces(load_model(TABLE2),
                                                                    samples)
    finally:
        p.close()


@pytest.mark.parametrize("text", ["", "# nothing\n", "42\n", "[a, b]\n", "just a string\n"])
def test_empty_or_non_mapping_params_file_is_an_error(processes, tmp_path, text):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    proc = processes.start(NODE + ["--ros-args", "--params-file", str(path)])
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and str(path) in lines[0] and "mapping" in lines[0], err


def test_message_lost_events_are_counted_in_stats_and_diagnostics(ros_context):
    # The middleware's message-lost event cannot be provoked on demand over loopback; its
    # callback is the node's, fed here what rclpy hands it (QoSMessageLostInfo's counts).
    from types import SimpleNamespace

    from bushing_ros.nodes.node_shell import BushingNode

    node = BushingNode(context=ros_context)
    try:
        node._on_message_lost(SimpleNamespace(total_count=3, total_count_change=3))
        node._on_message_lost(SimpleNamespace(total_count=5, total_count_change=2))
        assert node.gate.stats()["lost"] == 5
        head = node.diagnostics().status[0]
        values = {kv.key: kv.value for kv in head.values}
        assert values["lost"] == "5" and head.level == head.WARN and "lost" in head.message
        assert node.diagnostics().status[0].level == head.OK      # nothing new since
    finally:
        node.destroy_node()


def test_node_declares_every_setting_with_its_descriptor_and_the_model_read_only(ros_context):
    from rclpy.parameter import Parameter

    from bushing_ros.nodes.node_parameters import SETTINGS, descriptor
    from bushing_ros.nodes.node_shell import BushingNode

    node = BushingNode(context=ros_context, parameter_overrides=[
        Parameter("model.calibrated_range", value=6.0),
        Parameter("model.basis", value=["d"]),
        Parameter("model.d.g_inf", value=1.5), Parameter("model.d.g", value=[0.5]),
        Parameter("model.d.tau", value=[0.2]), Parameter("units.displacement", value="mm")])
    try:
        got = {d.name: d for d in node.describe_parameters([s.name for s in SETTINGS])}
        for s in SETTINGS:
            want = descriptor(s)
            d = got[s.name]
            assert (d.type, d.read_only, d.description, list(d.floating_point_range),
                    list(d.integer_range), d.additional_constraints) == (
                want.type, want.read_only, want.description, list(want.floating_point_range),
                list(want.integer_range), want.additional_constraints), s.name
        assert node.describe_parameters(["model.d.g_inf"])[0].read_only
        assert node.gate.models[0].calibrated_range_m == pytest.approx(6e-3)
        result = node.set_parameters([Parameter("speed_limit", value=-1.0)])[0]
        assert not result.successful                         # out of its range
    finally:
        node.destroy_node()


def test_joints_file_under_a_node_key_that_does_not_match_is_refused(processes, tmp_path):
    # joints and joint_params only (no node-level model) under 'bushing_node:', the node
    # remapped into a namespace: one line naming the file, not a silent single Table 2 joint
    from conftest import ROOT

    path = ROOT / "config" / "vehicle_8.yaml"
    proc = processes.start(NODE + ["--ros-args", "-r", "__ns:=/elsewhere", "--params-file",
                                   str(path)])
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 2, err
    lines = [ln for ln in err.splitlines() if str(path) in ln]
    assert len(lines) == 1 and "'joints'" in lines[0] and "/elsewhere/bushing_node" in lines[0]
