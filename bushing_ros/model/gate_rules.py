"""The rules a node's gate accepts a joint's sample by, written once.

In order, for a sample d (m or rad) at stamp_ns (int ns) of a joint whose last accepted sample
was last_d at last_ns (when `started`):

    NON_FINITE  d is NaN or infinite
    ABSURD      |d| beyond the hard limit (limit_factor x the joint model's calibrated range)
    TIME_JUMP   stamp more than time_jump_ns behind the last one: a restarted simulation; the
                joint starts afresh and the sample is its first (accepted)
    STALE       stamp not after the last one (and no time jump)
    SPEED       |d - last_d| > speed_limit x (stamp_ns - last_ns) 1e-9 s
    ACCEPTED    none of these: the sample steps the joint

`verdict` is the one writing, on plain numbers; `bank_kernels` compiles it into the vehicle's
one-call step, and `verdicts` is it on arrays (a message's joints), tested sample by sample
against it (test/test_sample_gate.py). The gate (nodes/sample_gate.py) counts and says what
they decide.
"""

import numpy as np

ACCEPTED, NON_FINITE, ABSURD, TIME_JUMP, STALE, SPEED = 0, 1, 2, 3, 4, 5
# the drop counter of each refusing rule (nodes/sample_gate.DROP_REASONS)
REASON = {NON_FINITE: "non_finite", ABSURD: "absurd", STALE: "stale", SPEED: "speed"}


def verdict(d, hard_limit, started, last_ns, last_d, stamp_ns, speed_limit, time_jump_ns):
    """The rule that decides one joint's sample (module docstring): an int code."""
    if not abs(d) <= hard_limit:                 # NaN and inf fail the comparison
        return ABSURD if abs(d) < np.inf else NON_FINITE
    if not started:
        return ACCEPTED
    if stamp_ns <= last_ns:
        return TIME_JUMP if last_ns - stamp_ns > time_jump_ns else STALE
    if abs(d - last_d) > speed_limit * ((stamp_ns - last_ns) * 1e-9):
        return SPEED
    return ACCEPTED


def verdicts(d, hard_limit, started, last_ns, last_d, stamp_ns, speed_limit, time_jump_ns):
    """`verdict` for every joint of a message: arrays d, hard_limit, started, last_ns,
    last_d (one per joint), one stamp_ns; int8 codes."""
    code = np.zeros(d.shape, dtype=np.int8)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        finite = np.isfinite(d)
        within = np.abs(d) <= hard_limit
        code[~finite] = NON_FINITE
        code[finite & ~within] = ABSURD
        live = within & started
        behind = live & (stamp_ns <= last_ns)
        jump = behind & (last_ns - stamp_ns > time_jump_ns)
        code[jump] = TIME_JUMP
        code[behind & ~jump] = STALE
        moving = live & ~behind
        if moving.any():
            fast = moving & (np.abs(d - last_d) > speed_limit * ((stamp_ns - last_ns) * 1e-9))
            code[fast] = SPEED
    return code
