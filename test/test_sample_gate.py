"""The node's sample gate, sample by sample, without DDS: every acceptance rule and counter.

References are independent BushingState objects fed only the samples that should be accepted,
with dt from integer ns exactly as the offline runners compute it; forces must match bit for bit.
"""

import math

import numpy as np
import pytest
from conftest import TABLE2
from test_family import every_member_model

from bushing_ros.model.joint_bank import JointBank
from bushing_ros.model.params import load_model, model_from_flat
from bushing_ros.model.pipkin_rogers import BushingState
from bushing_ros.nodes.sample_gate import GateLimits, SampleGate

T0 = 1_700_000_000_123_456_789
MS = 1_000_000


@pytest.fixture(scope="module")
def table2():
    return load_model(TABLE2)


def one_mode(g_inf=1.0, tau=0.05):
    return model_from_flat({"units.displacement": "mm", "model.basis": ["d"],
                            "model.calibrated_range": 5.0, "model.d.g_inf": g_inf,
                            "model.d.g": [0.7], "model.d.tau": [tau]})


class Reference:
    """One joint's expected forces: a BushingState fed the accepted samples only."""

    def __init__(self, model):
        self.state, self.last = BushingState(model), None

    def step(self, t, d):
        f = self.state.step_dt(0.0 if self.last is None else (t - self.last) * 1e-9, d)
        self.last = t
        return f

    def reset(self):
        self.state.reset()
        self.last = None


BANKS = {"one_state": lambda m: None, "joint_bank": lambda m: JointBank([m])}


@pytest.mark.parametrize("bank", BANKS)   # one joint: BushingState itself, or a JointBank of one
def test_single_joint_good_samples_bit_identical(table2, bank):
    gate, ref = SampleGate(["axial"], [table2], bank=BANKS[bank](table2)), Reference(table2)
    rng = np.random.default_rng(1)
    t = T0
    for _ in range(300):
        t += int(rng.integers(1, 20 * MS))
        d = float(rng.uniform(-6e-3, 6e-3))
        idx, f, names = gate.step(["axial"], [d], t)
        assert names == ["axial"] and idx.tolist() == [0]
        assert f[0] == ref.step(t, d)
    assert gate.totals()["received"] == gate.totals()["answered"] == 300


@pytest.mark.parametrize("bank", BANKS)
def test_bad_samples_dropped_leave_later_forces_bit_identical(table2, bank):
    gate = SampleGate(["axial"], [table2], GateLimits(time_jump_ns=10**9),
                      bank=BANKS[bank](table2))
    ref = Reference(table2)
    good = [(T0 + k * 5 * MS, 4e-3 * math.sin(k / 7)) for k in range(60)]
    bad_after = {  # sample index -> bad sample sent right after it, and the reason counted
        3: ((T0 + 3 * 5 * MS + MS, math.nan), "dropped_non_finite"),
        7: ((T0 + 7 * 5 * MS + MS, math.inf), "dropped_non_finite"),
        11: ((T0 + 11 * 5 * MS + MS, 1e9), "dropped_absurd"),          # 1e9 m
        13: ((T0 + 13 * 5 * MS + MS, 1e200), "dropped_absurd"),
        17: ((T0 + 17 * 5 * MS, 1e-3), "dropped_stale"),               # equal stamp
        19: ((T0 + 19 * 5 * MS - 900 * MS, 1e-3), "dropped_stale"),    # 0.9 s back: < 1 s
        23: ((T0 + 23 * 5 * MS + 1, 0.5), "dropped_speed"),            # 0.5 m in 1 ns
        29: ((T0 + 29 * 5 * MS + MS // 10, 0.7), "dropped_speed"),     # 0.7 m in 0.1 ms
    }
    expect = {}
    for k, (t, d) in enumerate(good):
        idx, f, _ = gate.step(["axial"], [d], t)
        assert f.tolist() == [ref.step(t, d)], k
        if k in bad_after:
            (tb, db), reason = bad_after[k]
            before = gate.totals()[reason]
            idx, f, names = gate.step(["axial"], [db], tb)
            assert len(idx) == 0 and len(f) == 0 and names == []
            assert gate.totals()[reason] == before + 1, (k, reason)
            expect[reason] = expect.get(reason, 0) + 1
    totals = gate.totals()
    for reason, n in expect.items():
        assert totals[reason] == n
    assert totals["time_jump_resets"] == 0 and totals["non_finite_force_resets"] == 0
    assert len(gate.take_notices()) == len(bad_after)


def test_speed_limit_is_per_second_of_the_stamps(table2):
    # 0.7 mm in 1 ms is 0.7 m/s: dropped at a 0.5 m/s limit, accepted at 1 m/s
    for limit, accepted in ((0.5, False), (1.0, True)):
        gate = SampleGate(["axial"], [table2], GateLimits(speed_limit=limit))
        gate.step(["axial"], [1e-3], T0)
        idx, _, _ = gate.step(["axial"], [1.7e-3], T0 + MS)
        assert (len(idx) == 1) is accepted
        assert gate.totals()["dropped_speed"] == (0 if accepted else 1)


def test_hard_limit_is_a_multiple_of_each_joints_calibrated_range(table2):
    small = one_mode()                       # calibrated to 5 mm; Table 2 to 8 mm
    gate = SampleGate(["a", "b"], [table2, small], GateLimits(limit_factor=10.0))
    # 60 mm: within 10 x 8 mm for a, beyond 10 x 5 mm for b (first samples: no speed check)
    idx, _, names = gate.step(["a", "b"], [60e-3, 60e-3], T0)
    assert names == ["a"]
    assert gate.stats()["joints.b.dropped_absurd"] == 1
    assert gate.stats()["joints.a.dropped_absurd"] == 0


def test_time_jump_back_resets_that_joint_only(table2):
    gate = SampleGate(["a", "b"], [table2, table2], GateLimits(time_jump_ns=10**9))
    ra, rb = Reference(table2), Reference(table2)
    for k in range(1, 6):
        t = T0 + k * 10 * MS
        gate.step(["a", "b"], [1e-3 * k, 2e-3], t)
        ra.step(t, 1e-3 * k)
        rb.step(t, 2e-3)
    gate.step(["b"], [2.5e-3], T0 + 60 * MS)
    rb.step(T0 + 60 * MS, 2.5e-3)
    # a's stamp goes back 1.05 s from its last (T0 + 50 ms): a restart for a; the same stamp is
    # 1.06 s behind b's last, so b (given in the same message) restarts too
    t = T0 - 1000 * MS
    _, f, names = gate.step(["a"], [3e-3], t)
    ra.reset()
    assert f.tolist() == [ra.step(t, 3e-3)] and names == ["a"]
    s = gate.stats()
    assert s["joints.a.time_jump_resets"] == 1 and s["joints.b.time_jump_resets"] == 0
    _, f, _ = gate.step(["b"], [2.6e-3], T0 + 70 * MS)     # b went on undisturbed
    assert f.tolist() == [rb.step(T0 + 70 * MS, 2.6e-3)]


@pytest.mark.parametrize("bank", BANKS)
def test_non_finite_force_resets_and_is_not_published(bank):
    # Parameters at the edge of float range: a finite displacement within every limit gives an
    # infinite force (1e300 N/m^3 x (1e3 m)^3); the gate's limits cannot see it coming.
    huge = model_from_flat({"units.displacement": "m", "model.basis": ["d", "d3"],
                            "model.calibrated_range": 1e4, "model.d.g_inf": 1.0,
                            "model.d.g": [0.5], "model.d.tau": [0.1], "model.d3.g_inf": 1e300,
                            "model.d3.g": [0.5], "model.d3.tau": [0.2]})
    gate = SampleGate(["axial"], [huge], GateLimits(speed_limit=math.inf),
                      bank=BANKS[bank](huge))
    ref = Reference(huge)
    gate.step(["axial"], [1e-3], T0)
    ref.step(T0, 1e-3)
    with np.errstate(over="ignore"):
        idx, f, _ = gate.step(["axial"], [1e3], T0 + MS)
    assert len(idx) == 0
    assert gate.totals()["non_finite_force_resets"] == 1
    assert [lvl for lvl, _ in gate.take_notices()] == ["error"]
    # a fresh specimen afterwards, not a poisoned one
    ref.reset()
    _, f, _ = gate.step(["axial"], [2e-3], T0 + 2 * MS)
    assert f.tolist() == [ref.step(T0 + 2 * MS, 2e-3)]
    assert math.isfinite(f[0])


def test_non_finite_force_on_one_joint_the_others_answered(table2):
    huge = model_from_flat({"units.displacement": "m", "model.basis": ["d3"],
                            "model.calibrated_range": 1e4, "model.d3.g_inf": 1e300,
                            "model.d3.g": [0.5], "model.d3.tau": [0.2]})
    gate = SampleGate(["a", "b", "c"], [table2, huge, table2], GateLimits(speed_limit=math.inf))
    refs = [Reference(table2), Reference(huge), Reference(table2)]
    for k, big in enumerate((1e-3, 2e-3, 1e3, 3e-3)):       # all started: the fast path
        t = T0 + k * MS
        with np.errstate(over="ignore", invalid="ignore"):
            idx, f, names = gate.step(["a", "b", "c"], [1e-3 * k, big, 2e-3], t)
        if big == 1e3:
            assert names == ["a", "c"] and idx.tolist() == [0, 2]
            refs[1].reset()
            expect = [refs[0].step(t, 1e-3 * k), refs[2].step(t, 2e-3)]
        else:
            assert names == ["a", "b", "c"]
            expect = [refs[0].step(t, 1e-3 * k), refs[1].step(t, big), refs[2].step(t, 2e-3)]
        assert f.tolist() == expect
    s = gate.stats()
    assert s["joints.b.non_finite_force_resets"] == 1 and s["non_finite_force_resets"] == 1
    assert s["joints.a.answered"] == 4 and s["joints.b.answered"] == 3


def test_many_joints_different_models_any_subset_any_order(table2):
    models = [table2, one_mode(), one_mode(2.0, 0.3), every_member_model()]
    joints = ["fl", "fr", "rl", "rr"]
    gate = SampleGate(joints, models)
    refs = [Reference(m) for m in models]
    rng = np.random.default_rng(7)
    t, times_present, none_ours = T0, np.zeros(4, dtype=int), 0
    for _ in range(200):
        t += int(rng.integers(1, 10 * MS))
        present = [j for j in rng.permutation(4).tolist() if rng.random() < 0.7]
        names = [joints[j] for j in present] + ["not_ours"]
        d = [float(x) for x in rng.uniform(-4e-3, 4e-3, len(names))]
        idx, f, out_names = gate.step(names, d, t)
        assert out_names == [joints[j] for j in present]
        assert idx.tolist() == present
        assert f.tolist() == [refs[j].step(t, x) for j, x in zip(present, d)]
        times_present[present] += 1
        none_ours += not present
    s = gate.stats()
    assert [s[f"joints.{j}.answered"] for j in joints] == times_present.tolist()
    assert s["dropped_no_joint"] == none_ours > 0    # messages with only "not_ours"


def test_bad_value_on_one_joint_leaves_the_others_exact(table2):
    joints = [f"j{k}" for k in range(8)]
    models = [table2 if k % 2 else one_mode(1.0 + k, 0.01 * (k + 1)) for k in range(8)]
    gate, refs = SampleGate(joints, models), [Reference(m) for m in models]
    for k in range(50):
        t = T0 + k * 2 * MS
        d = [2e-3 * math.sin(k / 5 + j) for j in range(8)]
        sent = list(d)
        if k % 10 == 3:
            sent[5] = math.nan if k % 20 == 3 else 1e9
        idx, f, names = gate.step(joints, sent, t)
        ok = [j for j in range(8) if not (k % 10 == 3 and j == 5)]
        assert idx.tolist() == ok
        assert f.tolist() == [refs[j].step(t, d[j]) for j in ok]
    s = gate.stats()
    assert s["joints.j5.dropped_non_finite"] == 3 and s["joints.j5.dropped_absurd"] == 2
    assert s["dropped_non_finite"] == 3 and s["dropped_absurd"] == 2
    assert all(s[f"joints.j{j}.answered"] == 50 for j in range(8) if j != 5)


def test_missing_joint_waits_and_missing_positions_count(table2):
    gate = SampleGate(["a", "b"], [table2, table2])
    ra, rb = Reference(table2), Reference(table2)
    _, f, _ = gate.step(["a", "b"], [1e-3, 2e-3], T0)
    assert f.tolist() == [ra.step(T0, 1e-3), rb.step(T0, 2e-3)]
    for k in range(1, 5):                                    # b absent: waits
        _, f, names = gate.step(["a"], [1e-3 * k], T0 + k * MS)
        assert names == ["a"] and f.tolist() == [ra.step(T0 + k * MS, 1e-3 * k)]
    _, f, names = gate.step(["b", "a"], [3e-3], T0 + 9 * MS)   # a has no position
    assert names == ["b"] and f.tolist() == [rb.step(T0 + 9 * MS, 3e-3)]
    idx, _, _ = gate.step(["x", "y"], [1.0, 2.0], T0 + 10 * MS)
    assert len(idx) == 0
    s = gate.stats()
    assert s["joints.a.dropped_no_position"] == 1 and s["dropped_no_joint"] == 1
    assert s["received"] == 7 and s["answered"] == 6


def test_reset_named_joints_and_all(table2):
    gate = SampleGate(["a", "b", "c"], [table2] * 3)
    refs = [Reference(table2) for _ in range(3)]
    for k in range(10):
        t = T0 + k * 5 * MS
        gate.step(["a", "b", "c"], [3e-3] * 3, t)
        for r in refs:
            r.step(t, 3e-3)
    gate.reset(gate.indexes(["b"]))
    refs[1].reset()
    t = T0 + 100 * MS
    _, f, _ = gate.step(["a", "b", "c"], [1e-3] * 3, t)
    assert f.tolist() == [r.step(t, 1e-3) for r in refs]
    assert f[1] != f[0]                      # b forgot, a remembers
    assert gate.stats()["joints.b.resets"] == 1 and gate.stats()["joints.a.resets"] == 0
    with pytest.raises(ValueError, match="unknown joint"):
        gate.indexes(["b", "zz"])
    gate.reset()
    for r in refs:
        r.reset()
    t += 7 * MS
    _, f, _ = gate.step(["c", "a", "b"], [2e-3, 1e-3, 0.5e-3], t)
    assert f.tolist() == [refs[2].step(t, 2e-3), refs[0].step(t, 1e-3),
                          refs[1].step(t, 0.5e-3)]


def test_out_of_range_counted_and_said_once_per_joint_until_reset(table2):
    gate = SampleGate(["axial"], [table2])
    for k in range(3):
        gate.step(["axial"], [9e-3], T0 + k * 100 * MS)
    assert gate.totals()["out_of_range"] == 3
    assert len(gate.take_notices()) == 1
    gate.reset()
    gate.step(["axial"], [9e-3], T0 + 10**9)
    assert len(gate.take_notices()) == 1


def test_readme_parameter_table_is_the_one_the_descriptors_give():
    pytest.importorskip("rcl_interfaces")
    from conftest import ROOT

    from bushing_ros.nodes.node_parameters import README_BEGIN, README_END, markdown_table

    text = (ROOT / "README.md").read_text(encoding="utf-8")
    table = text.split(README_BEGIN, 1)[1].split(README_END, 1)[0].lstrip("\n")
    assert table == markdown_table(), "README parameter table is stale: regenerate it with " \
        "python -m bushing_ros.nodes.node_parameters"
    assert "| `speed_limit` | double | m/s (rad/s) | 1000.0 |" in table


def test_whole_messages_in_order_take_the_synced_path_with_every_rule(table2, monkeypatch):
    """A vehicle's usual message (every joint, in order, one stamp): the bank's `step_synced`
    answers it, and a stale stamp, an impossible speed or a bad value in it still drops
    exactly what the general rules drop."""
    joints = [f"j{k}" for k in range(6)]
    models = [table2, one_mode(), table2, one_mode(2.0, 0.3), table2, one_mode(0.5, 0.02)]
    gate = SampleGate(joints, models, GateLimits(speed_limit=2.0))
    refs = [Reference(m) for m in models]
    calls = []
    real = gate.bank.step_synced
    monkeypatch.setattr(gate.bank, "step_synced",
                        lambda t, *rest: calls.append(t) or real(t, *rest))
    t = T0
    for k in range(400):
        t += MS
        d = [1e-3 * math.sin(k / 30 + j) for j in range(6)]
        sent, t_sent = list(d), t
        if k == 100:
            t_sent = t - 5 * MS                        # stale for every joint: all dropped
        if k == 200:
            sent[3] = sent[3] + 0.05                   # 50 mm in 1 ms: over 2 m/s
        if k == 300:
            sent[1] = math.nan
        idx, f, names = gate.step(joints, array_d(sent), t_sent)
        ok = [j for j in range(6) if not ((k == 100) or (k == 200 and j == 3)
                                          or (k == 300 and j == 1))]
        assert idx.tolist() == ok and names == [joints[j] for j in ok]
        assert f.tolist() == [refs[j].step(t, d[j]) for j in ok], k
    s = gate.stats()
    assert s["dropped_stale"] == 6 and s["joints.j3.dropped_speed"] == 1
    assert s["joints.j1.dropped_non_finite"] == 1
    assert s["joints.j0.answered"] == 399 and s["joints.j3.answered"] == 398
    assert len(calls) > 390      # all but the first, the refused and the resynchronising ones


def array_d(values):
    import array

    return array.array("d", values)


def test_unreadable_message_counted_said_and_the_states_untouched(table2):
    gate = SampleGate(["a", "b"], [table2, table2])
    gate.step(["a", "b"], array_d([1e-3, 2e-3]), T0)
    before = gate.bank.displacement.tolist(), gate.last_ns.tolist()
    gate.count_malformed("24 bytes of plain CDR")
    totals = gate.totals()
    assert totals["received"] == 2 and totals["dropped_malformed"] == 1
    assert totals["answered"] == 1
    assert (gate.bank.displacement.tolist(), gate.last_ns.tolist()) == before
    (level, text), = gate.take_notices()
    assert level == "warn" and "24 bytes of plain CDR" in text and "\n" not in text
