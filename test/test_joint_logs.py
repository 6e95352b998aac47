"""Multi-joint logs (`logs/joint_logs`): /displacement + /effort JointStates carrying all joints;
readers pick one joint by name; `bushing simulate` with a multi-joint params file."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import Writer

from bushing_ros.errors import BadInput
from bushing_ros.logs import read_logs
from bushing_ros.logs.campaign_layout import JOINT_STATE
from bushing_ros.logs.joint_logs import log_joint_names, write_joint_campaign_file
from bushing_ros.logs.mcap_io import read_campaign
from bushing_ros.logs.msgdefs import full_text
from bushing_ros.model.joint_bank import JointBank
from bushing_ros.model.joint_params import load_joint_model, load_joint_models
from bushing_ros.rig.program import load_program
from bushing_ros.rig.timeline import render

ROOT = Path(__file__).resolve().parent.parent
SMOKE = ROOT / "config/programs/smoke.yaml"
VEHICLE = ROOT / "config/vehicle_8.yaml"


def bushing(*args):
    return subprocess.run([sys.executable, "-m", "bushing_ros", *map(str, args)],
                          capture_output=True, text=True, cwd=str(ROOT), timeout=300)


@pytest.mark.parametrize("engine", ["fast", "mcap"])
def test_written_log_reads_back_every_joint_exactly(tmp_path, engine):
    rng = np.random.default_rng(2)
    t = 1_000_000_000 + np.cumsum(rng.integers(1, 5_000_000, 3000)).astype(np.int64)
    names = ["lca_front_left", "rx", "tz"]
    d = rng.normal(0, 1e-3, (t.size, 3))
    f = rng.normal(0, 100.0, (t.size, 3))
    path = tmp_path / "j.mcap"
    write_joint_campaign_file(path, t, names, d, f, meta={"program": "p"}, clock=True)
    assert log_joint_names(path) == names
    for j, name in enumerate(names):
        c = read_campaign(path, joint_name=name, engine=engine)
        assert np.array_equal(c.t_ns, t)                        # each sample's own stamp
        assert c.d.tobytes() == d[:, j].tobytes() and c.f.tobytes() == f[:, j].tobytes()
        assert c.meta["joint"] == name and c.meta["program"] == "p"
    with pytest.raises(BadInput, match=r"joint 'axial' is not in this multi-joint log "
                                       r"\(joints: lca_front_left, rx, tz\)"):
        read_campaign(path, engine=engine)


def ros_jointstate_log(path, messages):
    """A log of JointStates serialised by rclpy (the middleware's own CDR), as `ros2 bag
    record` of a node serving many joints would hold: subsets, any order, velocities."""
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2")
        sid = w.register_schema(JOINT_STATE, "ros2msg", full_text(JOINT_STATE).encode())
        chans = {t: w.register_channel(t, "cdr", sid) for t in ("/displacement", "/effort")}
        for t_ns, names, pos, eff in messages:
            for topic, field in (("/displacement", "position"), ("/effort", "effort")):
                m = JointState()
                m.header.stamp.sec, m.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
                m.name = list(names)
                if field == "position":
                    m.position = list(pos)
                    m.velocity = [0.5] * len(names)
                else:
                    m.effort = list(eff)
                w.add_message(chans[topic], log_time=t_ns, publish_time=t_ns,
                              data=serialize_message(m))
        w.finish()


@pytest.mark.parametrize("engine", ["fast", "mcap"])
def test_recorded_subsets_give_each_joint_its_own_samples(tmp_path, engine):
    pytest.importorskip("rclpy")
    rng = np.random.default_rng(4)
    joints = ["a", "b", "c", "d"]
    msgs, expect = [], {j: [] for j in joints}
    for i in range(600):
        # runs of equal layout (the fast path) broken by changes of subset and order
        k = 4 if (i // 50) % 2 == 0 else 1 + (i // 7) % 4
        names = list(rng.permutation(joints)[:k]) if (i // 50) % 3 else joints[:k]
        pos, eff = rng.normal(0, 1e-3, k), rng.normal(0, 50, k)
        t_ns = 2_000_000_000 + 1_000_000 * i
        msgs.append((t_ns, names, pos, eff))
        for n, p, e in zip(names, pos, eff):
            expect[n].append((t_ns, p, e))
    path = tmp_path / "rec.mcap"
    ros_jointstate_log(path, msgs)
    for j in joints:
        c = read_campaign(path, joint_name=j, engine=engine)
        ref = np.array(expect[j])
        assert np.array_equal(c.t_ns, ref[:, 0].astype(np.int64))
        assert np.array_equal(c.d, ref[:, 1]) and np.array_equal(c.f, ref[:, 2])


def test_simulate_multi_joint_equals_the_joint_bank_and_tools_pick_a_joint(tmp_path):
    out = tmp_path / "vehicle.mcap"
    res = bushing("simulate", "--params", VEHICLE, "--program", SMOKE, "-o", out, "--json")
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout.strip().splitlines()[-1])
    names, models = load_joint_models(VEHICLE)
    tl = render(load_program(SMOKE))
    assert summary["joints"] == names and summary["samples"] == len(tl)
    # the node's core over the program's samples: every joint's logged force, bit for bit
    bank = JointBank(models)
    idx = np.arange(len(names))
    forces = np.array([bank.step(idx, np.full(len(names), t), np.full(len(names), d))
                       for t, d in zip(tl.t_ns.tolist(), tl.d_command.tolist())])
    for j, name in enumerate(names):
        c = read_logs(out, joint_name=name)
        assert np.array_equal(c.t_ns, tl.t_ns) and np.array_equal(c.d, tl.d_command)
        assert c.f.tobytes() == forces[:, j].tobytes()
        assert [t.id for t in c.tests] == [w.id for w in tl.windows]
    # validate / replay take --joint; the model of that joint comes from the same file
    res = bushing("validate", out, "--params", VEHICLE, "--joint", "uca_right", "--json")
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout.strip().splitlines()[-1])["overall_error_pct"] == 0.0
    res = bushing("replay", out, "--params", VEHICLE, "--joint-name", "lca_rear_left", "-o",
                  tmp_path / "r.mcap", "--json")
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout.strip().splitlines()[-1])["max_abs_diff_N"] == 0.0
    # the wrong model for the joint is not silently zero
    res = bushing("validate", out, "--params", ROOT / "config/table2_axial.yaml", "--joint",
                  "uca_right", "--json")
    assert res.returncode == 0 and json.loads(res.stdout.strip().splitlines()[-1])[
        "overall_error_pct"] > 10.0
    for args, what in [(("--params", VEHICLE), "no joint named"),
                       (("--params", VEHICLE, "--joint", "nope"), "joint 'nope' is not in"),
                       (("--params", ROOT / "config/table2_axial.yaml"),
                        "joint 'axial' is not in this multi-joint log")]:
        res = bushing("validate", out, *args)
        assert res.returncode == 2 and what in res.stderr
        assert len(res.stderr.strip().splitlines()) == 1 and "Traceback" not in res.stderr


def test_load_joint_model_single_file_serves_any_joint():
    table2 = ROOT / "config/table2_axial.yaml"
    assert load_joint_model(table2, "anything") == load_joint_model(table2)
    assert load_joint_model(VEHICLE, "uca_left") == load_joint_models(VEHICLE)[1][2]


def test_simulate_multi_joint_refuses_a_force_limit(tmp_path):
    rig = tmp_path / "rig.yaml"
    rig.write_text("limits:\n  force: 100.0\n")
    res = bushing("simulate", "--params", VEHICLE, "--program", SMOKE, "--rig", rig, "-o",
                  tmp_path / "x.mcap")
    assert res.returncode == 2 and "force limit" in res.stderr, res.stderr
