"""`model/step_runs` and the batch path it serves: a record logged at several rates, or with
jittered stamps, runs through `simulate_ns` / `simulate_dt` (one lfilter per run of constant
step, `first_order`) and gives the forces of `step_dt` sample by sample, bit for bit, for every
member of the model family; the state starts fresh at every `from_rest` index."""


import numpy as np
import pytest
from test_family import CATALOGUE, EXAMPLES, every_member_model

from bushing_ros.model import (
    BushingState,
    paper_model,
)
from bushing_ros.model.params import load_model
from bushing_ros.model.step_runs import first_order, run_bounds


def mixed_stamps(seed=0):
    """Tests at 50 Hz, rests at 1 Hz, a stretch at 3 Hz whose ns stamps alternate by 1 ns
    (1e9/3 is not an integer), and single odd steps: ns stamps as a lab logger writes them."""
    rng = np.random.default_rng(seed)
    steps = np.concatenate([np.full(400, 20_000_000), np.full(40, 1_000_000_000),
                            [7_000_000, 13_000_000], np.full(9, 20_000_000),
                            np.where(np.arange(60) % 3 == 2, 333_333_334, 333_333_333),
                            np.full(300, 20_000_000), np.full(25, 1_000_000_000),
                            np.full(200, 20_000_000)]).astype(np.int64)
    t_ns = 1_700_000_000_000_000_000 + np.concatenate(([0], np.cumsum(steps)))
    d = np.clip(np.cumsum(rng.normal(0.0, 4e-4, t_ns.size)), -8e-3, 8e-3)
    d[440:451] = 0.0          # a rest at zero
    d[700:760] = -3e-3        # a hold at negative d
    return t_ns, d


def stepped(model, t_ns, d, from_rest=(0,)):
    """The node's way: step_dt with dt = (ns1 - ns0) * 1e-9, reset where the record says."""
    s, out = BushingState(model), []
    for i in range(t_ns.size):
        if i in from_rest:
            s.reset()
        out.append(s.step_dt(0.0 if i in from_rest else int(t_ns[i] - t_ns[i - 1]) * 1e-9,
                             float(d[i])))
    return np.array(out)


@pytest.mark.parametrize("name", ("paper",) + CATALOGUE + ("every_member",))
def test_mixed_rate_batch_is_step_by_step_bit_for_bit(name):
    model = (paper_model() if name == "paper" else every_member_model()
             if name == "every_member" else load_model(EXAMPLES / f"{name}.yaml"))
    t_ns, d = mixed_stamps()
    batch = BushingState(model).simulate_ns(t_ns, d)
    assert np.array_equal(batch, stepped(model, t_ns, d))
    # and simulate_dt continuing a state over a cut in the middle of a 50 Hz run
    dt = np.concatenate(([0.0], np.diff(t_ns) * 1e-9))
    a, b = BushingState(model), BushingState(model)
    half = 620
    fa = np.concatenate((a.simulate_dt(dt[:half], d[:half]), a.simulate_dt(dt[half:], d[half:])))
    fb = np.array([b.step_dt(x, y) for x, y in zip(dt.tolist(), d.tolist())])
    assert np.array_equal(fa, fb)
    assert a.h == b.h and a.t == b.t


def test_from_rest_restarts_the_history_and_nothing_else():
    model = load_model(EXAMPLES / "friction.yaml")
    t_ns, d = mixed_stamps(1)
    cuts = (0, 300, 441, 900)
    got = BushingState(model).simulate_ns(t_ns, d, from_rest=list(cuts))
    assert np.array_equal(got, stepped(model, t_ns, d, cuts))
    # each segment alone, from rest, is the same as its part of the whole
    for i0, i1 in zip(cuts, cuts[1:] + (t_ns.size,)):
        alone = BushingState(model).simulate_ns(t_ns[i0:i1], d[i0:i1])
        assert np.array_equal(alone, got[i0:i1])
    # without the cuts the memory carries through: the forces after a cut differ
    carried = BushingState(model).simulate_ns(t_ns, d)
    assert not np.allclose(carried[300:310], got[300:310])


def test_random_steps_agree_to_rounding():
    """Every step distinct (beyond the scalar coefficient cache): coefficients are computed
    vectorised, which may differ from the scalar ones in the last bit."""
    model = paper_model()
    rng = np.random.default_rng(7)
    n = 6000
    t_ns = np.concatenate(([0], np.cumsum(rng.integers(5_000_000, 60_000_000, n - 1))))
    d = np.clip(np.cumsum(rng.normal(0.0, 3e-4, n)), -8e-3, 8e-3)
    got = BushingState(model).simulate_ns(t_ns, d)
    want = stepped(model, t_ns, d)
    np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-12 * np.max(np.abs(want)))


def test_stamps_that_do_not_increase_are_named():
    t_ns = np.array([0, 10, 20, 20, 30], dtype=np.int64)
    with pytest.raises(ValueError, match="sample 3"):
        BushingState(paper_model()).simulate_ns(t_ns, np.zeros(5))


def test_first_order_runs_equal_the_scalar_loop():
    rng = np.random.default_rng(2)
    dt = np.concatenate([np.full(50, 0.1), np.full(3, 0.5), np.full(100, 0.02), [0.7],
                         np.full(30, 0.1)])
    bounds = run_bounds(dt, from_rest=(60, 120))
    assert all(np.all(dt[i0 + 1:i1] == dt[i0]) for i0, i1 in bounds if i0 not in (60, 120))
    a_run = np.exp(-dt[[i0 for i0, _ in bounds]] / 0.3)
    u = rng.normal(size=dt.size)
    got = first_order(a_run, u, bounds, h0=0.25, fresh=(60, 120))
    h, want = 0.25, []
    for r, (i0, i1) in enumerate(bounds):
        for i in range(i0, i1):
            h = u[i] if i in (60, 120) else float(a_run[r]) * h + u[i]
            want.append(h)
    assert np.array_equal(got, np.array(want))
