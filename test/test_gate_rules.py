"""`model/gate_rules`: the gate's rules written once. Each rule on its own cases and its
edges; the array form and the compiled copy (`bank_kernels`) against `verdict` sample by
sample; the vehicle's one-call step refuses exactly the messages the rules refuse."""

import numpy as np
import pytest

from bushing_ros.model import bank_kernels
from bushing_ros.model.gate_rules import (
    ABSURD,
    ACCEPTED,
    NON_FINITE,
    SPEED,
    STALE,
    TIME_JUMP,
    verdict,
    verdicts,
)
from bushing_ros.model.joint_bank import JointBank
from bushing_ros.model.pipkin_rogers import paper_model

HARD, SPEED_LIMIT, JUMP = 0.02, 1.0, 1_000_000_000
T = 5_000_000_000     # last stamp (ns)

# (d, started, stamp_ns, last_d) -> the rule, one row per rule and per edge of it
CASES = [
    ((0.001, True, T + 1_000_000, 0.0), ACCEPTED),
    ((np.nan, True, T + 1_000_000, 0.0), NON_FINITE),
    ((np.inf, False, T + 1_000_000, 0.0), NON_FINITE),
    ((-np.inf, True, T - 1, 0.0), NON_FINITE),           # the first rule wins
    ((0.0201, True, T + 1_000_000, 0.0), ABSURD),
    ((-0.02, True, T + 1_000_000, -0.0195), ACCEPTED),   # on the limit: accepted
    ((0.03, False, T + 1_000_000, 0.0), ABSURD),
    ((0.001, False, T - 5 * JUMP, 0.0), ACCEPTED),       # not started: no time rules
    ((0.001, True, T, 0.0), STALE),                      # the same stamp
    ((0.001, True, T - JUMP, 0.0), STALE),               # exactly time_jump_ns behind
    ((0.001, True, T - JUMP - 1, 0.0), TIME_JUMP),
    ((0.0011, True, T + 1_000_000, 0.0), SPEED),         # 1.1 m/s over 1 ms
    ((0.001, True, T + 1_000_000, 0.0), ACCEPTED),       # 1 m/s: on the limit
    ((-0.001, True, T + 1_000_000, 0.0005), SPEED),
]

compiled_verdict = bank_kernels._verdict


@pytest.mark.parametrize("case,rule", CASES)
def test_each_rule_and_its_edges(case, rule):
    d, started, stamp, last_d = case
    args = (d, HARD, started, T, last_d, stamp, SPEED_LIMIT, JUMP)
    assert verdict(*args) == rule
    assert compiled_verdict(*args) == rule
    one = verdicts(np.array([d]), np.array([HARD]), np.array([started]),
                   np.array([T], dtype=np.int64), np.array([last_d]), stamp, SPEED_LIMIT, JUMP)
    assert one.tolist() == [rule]


def random_message(rng, n):
    d = rng.choice([0.0, 1e-3, -1e-3, 0.0199, 0.0201, np.nan, np.inf], n) + rng.normal(0, 2e-4, n)
    started = rng.random(n) < 0.8
    last_ns = T + rng.integers(-3 * JUMP, 3 * JUMP, n)
    last_d = d + rng.choice([0.0, 1e-4, 2e-3, -5e-1], n)
    return d, started, last_ns.astype(np.int64), last_d


def test_array_and_compiled_forms_are_verdict_sample_by_sample():
    rng = np.random.default_rng(3)
    seen = set()
    for _ in range(200):
        n = 12
        d, started, last_ns, last_d = random_message(rng, n)
        hard = rng.choice([0.01, 0.02], n)
        stamp = T + int(rng.integers(-3 * JUMP, 3 * JUMP))
        got = verdicts(d, hard, started, last_ns, last_d, stamp, SPEED_LIMIT, JUMP).tolist()
        for j in range(n):
            args = (float(d[j]), float(hard[j]), bool(started[j]), int(last_ns[j]),
                    float(last_d[j]), stamp, SPEED_LIMIT, JUMP)
            assert got[j] == verdict(*args) == compiled_verdict(*args)
            seen.add(got[j])
    assert seen == {ACCEPTED, NON_FINITE, ABSURD, TIME_JUMP, STALE, SPEED}


def test_one_call_step_refuses_exactly_what_the_rules_refuse():
    """`JointBank.step_synced` (the compiled kernel) on messages whose joints all follow one
    last stamp: None, nothing changed, iff some joint's verdict is not ACCEPTED."""
    models = [paper_model()] * 4
    n = len(models)
    bank = JointBank(models)
    rng = np.random.default_rng(4)
    t = T
    bank.step(np.arange(n), np.full(n, t, dtype=np.int64), np.zeros(n))
    limit = np.full(n, 0.012)
    answered = np.zeros(n, dtype=np.int64)
    refused = accepted = 0
    for _ in range(300):
        dt_ns = int(rng.choice([1_000_000, 4_000_000]))
        d = bank.displacement + rng.choice([0.0, 1e-4, -1e-3, 5e-3, np.nan], n, p=[
            0.3, 0.5, 0.1, 0.07, 0.03])
        last_ns, last_d = bank.last_stamp_ns.copy(), bank.displacement.copy()
        rules = [verdict(float(d[j]), float(limit[j]), True, int(last_ns[j]), float(last_d[j]),
                         t + dt_ns, 0.5, JUMP) for j in range(n)]
        answer = bank.step_synced(t + dt_ns, d, limit, 0.5, limit, answered)
        if any(r != ACCEPTED for r in rules):
            assert answer is None
            assert np.array_equal(bank.displacement, last_d)
            refused += 1
        else:
            assert answer is not None
            t += dt_ns
            accepted += 1
    assert refused > 50 and accepted > 50
