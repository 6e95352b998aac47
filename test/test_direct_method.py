"""The direct full-history calibration: round trip, noise within the reported uncertainties,
and the fast-mode truth case that the paper's method cannot see."""

import numpy as np
import pytest

from bushing_ros.calibration.direct_method import calibrate_direct, unit_mode_response
from bushing_ros.calibration.paper_method import calibrate_paper
from bushing_ros.calibration.validation import campaign_steps_s, per_test_errors
from bushing_ros.errors import BadInput
from bushing_ros.model.pipkin_rogers import (
    BushingModel,
    BushingState,
    PronySeries,
    ViscoelasticTerm,
    paper_model,
)
from bushing_ros.synth import build_campaign, fast_history_specs, table1_specs


def _params(model):
    out = {}
    for term in model.terms:
        r = term.relaxation
        out[term.basis_name] = (r.g_inf, np.array(r.g), np.array(r.tau))
    return out


def test_unit_mode_column_equals_the_core_integrator():
    camp = build_campaign(paper_model(), fast_history_specs(), sample_rate_hz=20.0, rest_s=5)
    dt = campaign_steps_s(camp)
    for name, tau in (("d", 0.1), ("d3", 38.0)):
        unit = BushingModel((ViscoelasticTerm(name, PronySeries(0.0, (1.0,), (tau,))),))
        ref = BushingState(unit).simulate_dt(dt, camp.d)
        col = unit_mode_response(name, tau, dt, camp.d)
        np.testing.assert_allclose(col, ref, rtol=1e-12, atol=1e-15 * np.max(np.abs(ref)))


def test_round_trip_gives_table2_back_and_chooses_two_modes():
    truth = paper_model()
    camp = build_campaign(truth, table1_specs(), sample_rate_hz=10.0, rest_s=300.0)
    fit = calibrate_direct([camp])
    assert fit.modes == {"d": 2, "d3": 2}
    got, want = _params(fit.model), _params(truth)
    for name in ("d", "d3"):
        assert got[name][0] == pytest.approx(want[name][0], rel=1e-3)
        np.testing.assert_allclose(got[name][1], want[name][1], rtol=1e-3)
        np.testing.assert_allclose(got[name][2], want[name][2], rtol=5e-3)
    assert len(fit.tests_used) == 30
    assert fit.forward_time_s > 0 and fit.forward_evals > 0


def test_noise_parameters_within_reported_uncertainties():
    truth = paper_model()
    specs = table1_specs(amplitudes_m=(4e-3, 6e-3, 8e-3), rise_times_s=(8.0, 2.0, 0.5))
    camp = build_campaign(truth, specs, sample_rate_hz=10.0, rest_s=300.0, noise_n=0.5, seed=3)
    fit = calibrate_direct([camp], modes=2)
    got, want = _params(fit.model), _params(truth)
    for name in ("d", "d3"):
        s = fit.sigma[name]
        assert abs(got[name][0] - want[name][0]) < 4 * s["g_inf"]
        assert np.all(np.abs(got[name][1] - want[name][1]) < 4 * np.array(s["g"]))
        assert np.all(np.abs(got[name][2] - want[name][2]) < 4 * np.array(s["tau"]))
        assert np.all(np.isfinite(s["tau"])) and np.all(np.array(s["tau"]) > 0)
    # The d^3 branch carries most of the force and is well determined; the slow d mode
    # (0.2 N at 4 mm, tau close to the d^3 slow mode) is not, and its sigma says so.
    assert np.all(np.array(fit.sigma["d3"]["tau"]) < 0.05 * want["d3"][2])


def test_mode_search_on_a_row_subsample_adds_no_mode_for_noise():
    """The mode search compares fits on every k-th row; the BIC must count those rows. Scaled
    to the full record, the ~1 sigma^2 per parameter of noise a spurious mode fits on the
    subsample outweighs the log n penalty, and a search that counted only the subsample would add
    modes past the truth."""
    truth = paper_model()
    specs = table1_specs(amplitudes_m=(4e-3, 6e-3, 8e-3), rise_times_s=(8.0, 2.0, 0.5))
    camp = build_campaign(truth, specs, sample_rate_hz=10.0, rest_s=300.0, noise_n=0.5, seed=4)
    fit = calibrate_direct([camp], search_rows=300)
    assert fit.converged
    # the truth has two modes per basis (the weak d ones may not show at this noise); with
    # the BIC scaled to the full record this draw came out 1 + 3
    assert all(1 <= m <= 2 for m in fit.modes.values()), fit.candidates


def test_fast_mode_paper_method_misses_it_direct_method_recovers_it():
    truth = paper_model(c1=(1.6222, 0.0586, 0.1860, 0.4), tau1=(33.9885, 2.8163, 0.1))
    specs = table1_specs(amplitudes_m=(4e-3, 6e-3, 8e-3)) + fast_history_specs()
    camp = build_campaign(truth, specs, sample_rate_hz=20.0, rest_s=300.0)
    fast_ids = {"tri_fast", "sine_2hz"}

    paper = calibrate_paper([camp])
    assert min(paper.model.terms[0].relaxation.tau) > 0.3     # no mode near 0.1 s
    paper_err = {e.id: e.error_pct for e in per_test_errors(paper.model, [camp])}

    direct = calibrate_direct([camp])
    assert direct.modes["d"] == 3
    r = direct.model.terms[0].relaxation
    assert min(r.tau) == pytest.approx(0.1, rel=1e-3)
    assert r.g[int(np.argmin(r.tau))] == pytest.approx(0.4e3, rel=1e-3)
    direct_err = {e.id: e.error_pct for e in per_test_errors(direct.model, [camp])}
    for tid in fast_ids:
        assert paper_err[tid] > 0.3                 # the paper's model misses the fast mode
        assert direct_err[tid] < 0.01               # the direct fit does not
        assert paper_err[tid] > 30 * direct_err[tid]


def test_too_little_data_is_bad_input():
    camp = build_campaign(paper_model(), fast_history_specs()[:1], sample_rate_hz=20.0,
                          rest_s=1.0)
    with pytest.raises(BadInput, match="no test"):
        calibrate_direct([camp], ids={"nothing"})
    with pytest.raises(BadInput, match="too little data"):
        calibrate_direct([camp], modes=40, search_rows=10**9)


def test_the_mode_search_reports_each_fit_tried_by_name():
    """`DirectFit.candidates` are `ModeChoice`s (modes, bic, rms); the chosen one is among
    them, and its rms is the fit's own weighted residual over the record's rows."""
    from bushing_ros.calibration.direct_method import ModeChoice

    specs = table1_specs(amplitudes_m=(4e-3, 8e-3), rise_times_s=(2.0, 1.0, 0.5))
    camp = build_campaign(paper_model(), specs, sample_rate_hz=5.0, rest_s=60.0, noise_n=0.2,
                          seed=5)
    fit = calibrate_direct([camp], max_modes=2)
    assert fit.candidates and all(type(c) is ModeChoice for c in fit.candidates)
    (chosen,) = [c for c in fit.candidates if c.modes == fit.modes and c.bic == fit.bic]
    assert chosen.rms == pytest.approx(np.sqrt(fit.rss / fit.n_rows), rel=1e-12)


def test_a_later_start_that_cannot_overtake_the_best_is_ended():
    from bushing_ros.calibration.direct_method import _cannot_overtake

    class Step:
        def __init__(self, cost):
            self.cost = cost

    # drifting along a flat valley far above the best start's cost: ended
    slow = _cannot_overtake(best_cost=1.0, budget=200)
    with pytest.raises(StopIteration):
        for k in range(50):
            slow(Step(6.0 - 1e-4 * k))
    # still falling fast enough to pass the best within its budget: kept
    fast = _cannot_overtake(best_cost=1.0, budget=200)
    for k in range(50):
        fast(Step(6.0 - 0.05 * k))
    # below the best already: kept, however slowly it moves
    below = _cannot_overtake(best_cost=1.0, budget=200)
    for k in range(50):
        below(Step(0.9 - 1e-9 * k))


class _Valley:
    """A fit problem of one time constant whose cost, in th = log tau, has a well at th = 0
    (cost 0) and, past a ridge near th = 1.2, a slope that keeps falling towards a floor of 3
    as th grows (the bound is far): a start beyond the ridge drifts along it on any machine,
    and can never reach the well's cost."""

    def __init__(self):
        self.calls = 0

    def solve(self, modes, tau, exact=False):
        self.calls += 1
        th = float(np.log(tau[0]))
        r = np.array([np.sqrt(6.0) * np.tanh(th) * np.sqrt(1.0 + 4.0 / (1.0 + th * th))])
        return np.zeros(1), r, None


def _counting_rule(monkeypatch, dm):
    ended = []
    real = dm._cannot_overtake

    def counting(best_cost, budget, window=5):
        cb = real(best_cost, budget, window)

        def wrapped(intermediate_result):      # the name scipy passes the result by
            try:
                cb(intermediate_result)
            except StopIteration:
                ended.append(intermediate_result.cost)
                raise
        return wrapped

    monkeypatch.setattr(dm, "_cannot_overtake", counting)
    return ended


def test_a_start_drifting_in_a_valley_above_the_best_is_ended(monkeypatch):
    """The rule in the mode search itself, on a problem built so that the second start must
    drift (its basin's floor lies above the first start's minimum), whatever the CPU."""
    import bushing_ros.calibration.direct_method as dm

    ended = _counting_rule(monkeypatch, dm)
    with_stop = _Valley()
    tau, _g, _r, ok = dm._fit_modes(with_stop, {"d": 1}, [np.exp(0.1), np.exp(8.0)],
                                    np.exp(-50.0), np.exp(690.0))
    assert ok and tau == pytest.approx([1.0], abs=1e-9)     # the well's start is kept
    assert len(ended) == 1 and ended[0] >= 3.0
    monkeypatch.setattr(dm, "_cannot_overtake", lambda best_cost, budget, window=5: None)
    without = _Valley()
    tau2, *_ = dm._fit_modes(without, {"d": 1}, [np.exp(0.1), np.exp(8.0)],
                             np.exp(-50.0), np.exp(690.0))
    assert tau2 == tau and with_stop.calls < without.calls


def test_ending_hopeless_starts_leaves_the_fit_as_it_was(monkeypatch):
    """On a campaign, the fit is the same with and without the rule (whether any start drifts
    there depends on the optimizer's path, which differs from CPU to CPU: the rule itself is
    tested on the construction above)."""
    import bushing_ros.calibration.direct_method as dm

    # jittered stamps and a 1 Hz rest: later starts that may wander off in a flat valley
    camp = build_campaign(paper_model(), table1_specs(test_end_s=60.0) + fast_history_specs(),
                          sample_rate_hz=20.0, rest_s=120.0, noise_n=0.5, seed=5,
                          rest_rate_hz=1.0, jitter=0.1)
    ended = _counting_rule(monkeypatch, dm)
    with_stop = calibrate_direct([camp], modes=2)
    monkeypatch.setattr(dm, "_cannot_overtake", lambda best_cost, budget, window=5: None)
    without = calibrate_direct([camp], modes=2)
    assert with_stop.forward_evals <= without.forward_evals
    assert bool(ended) == (with_stop.forward_evals < without.forward_evals)
    assert with_stop.rss == without.rss
    for a, b in zip(with_stop.model.terms, without.model.terms):
        assert a.relaxation == b.relaxation
