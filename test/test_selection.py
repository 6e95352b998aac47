"""`diagnosis/selection`: the load-cell noise the criterion uses (`noise_estimates`, N: second
differences of the baseline residual in the tests, of the measured force in the rests, the
resolution floor), measured on mixed-rate records with a known noise; `lag1` on an AR(1)
series; the rules of `final_verdict`; `heldout_uncertainty_sse` against a Monte Carlo of
refits on noise."""

import numpy as np
import pytest
from test_mixed_rate import pair, perturbed

from bushing_ros.diagnosis import dataset, selection
from bushing_ros.model import BushingState, paper_model


@pytest.mark.parametrize("sigma", (0.2, 0.5, 1.0))
def test_noise_measured_in_tests_and_rests_within_10_percent(sigma):
    _const, mixed = pair(noise_n=sigma)
    rec = dataset.to_record(mixed)
    # a baseline with a smooth error: the second differences cancel it
    pred = BushingState(perturbed(paper_model())).simulate_ns(rec.t_ns, rec.d, rec.from_rest)
    used = np.zeros(len(rec.t), dtype=bool)
    for sl in rec.windows.values():
        used[sl] = True
    est = selection.noise_estimates(rec, pred, used)
    assert est["tests_N"] == pytest.approx(sigma, rel=0.10)
    assert est["rests_N"] == pytest.approx(sigma, rel=0.10)
    assert est["sigma_N"] == est["tests_N"] and est["source"].startswith("tests")


def test_noise_free_log_reports_the_resolution_floor_as_such():
    _const, mixed = pair()
    rec = dataset.to_record(mixed)
    pred = BushingState(paper_model()).simulate_ns(rec.t_ns, rec.d, rec.from_rest)
    est = selection.noise_estimates(rec, pred, np.ones(len(rec.t), dtype=bool))
    assert est["tests_N"] < 1e-6 and est["sigma_N"] == est["floor_N"] > est["tests_N"]
    assert "resolution floor" in est["source"]


def test_lag1_is_the_lag_one_autocorrelation_of_an_ar1_series():
    """An AR(1) series x_i = phi x_(i-1) + e_i has lag-1 autocorrelation phi; white noise 0; the
    estimate within 4 standard errors (1/sqrt(n)) of both, and 0 for a constant."""
    rng = np.random.default_rng(5)
    n, phi = 20_000, 0.6
    e = rng.normal(size=n)
    x = np.empty(n)
    x[0] = e[0] / np.sqrt(1 - phi ** 2)
    for i in range(1, n):
        x[i] = phi * x[i - 1] + e[i]
    assert abs(selection.lag1(x + 3.0) - phi) < 4 / np.sqrt(n)
    assert abs(selection.lag1(e)) < 4 / np.sqrt(n)
    assert selection.lag1(np.full(50, 2.5)) == 0.0


def test_final_verdict_rules():
    at_noise, structured = selection.AT_NOISE, selection.STRUCTURED_RHO
    assert selection.final_verdict([], 1.0, 0.0, None) == ["none"]
    assert selection.final_verdict(["friction"], 1.0, 0.0, None) == ["friction"]
    assert selection.final_verdict(["friction"], 2 * at_noise, 2 * structured, None) \
        == ["friction", "unexplained"]
    assert selection.final_verdict([], 2 * at_noise, 2 * structured, None) == ["unexplained"]
    # structured but at the noise level, or large but white: nothing left to explain
    assert selection.final_verdict([], 0.9 * at_noise, 2 * structured, None) == ["none"]
    assert selection.final_verdict([], 2 * at_noise, 0.5 * structured, None) == ["none"]
    # an open question wins over `unexplained`
    assert selection.final_verdict(["mullins"], 2 * at_noise, 2 * structured,
                                   {"candidates": ["mullins"]}) == ["mullins", "inconclusive"]


def test_heldout_uncertainty_is_the_expected_heldout_sse_of_refits_on_noise():
    """A linear structure (elastic d and d^3, no shapes) fitted by least squares on the 4 mm
    test and scored on the 8 mm one: the held-out SSE its parameter scatter adds, averaged over
    2000 noise draws, against `heldout_uncertainty_sse` (sigma^2 tr(J_ho (J_fit' J_fit)^-1
    J_ho')); the Monte Carlo mean's own scatter is ~3 %."""
    from bushing_ros.diagnosis.fit import Fit, Structure, design
    from bushing_ros.synth import build_campaign, table1_specs

    specs = table1_specs(amplitudes_m=(4e-3, 8e-3), rise_times_s=(2.0,))
    rec = dataset.to_record(build_campaign(paper_model(), specs, sample_rate_hz=5.0,
                                           rest_s=30.0))
    fit_mask = np.zeros(len(rec.t), dtype=bool)
    ho_mask = np.zeros(len(rec.t), dtype=bool)
    fit_mask[rec.windows["rh_4mm_2s"]] = True
    ho_mask[rec.windows["rh_8mm_2s"]] = True
    structure = Structure(elastic=("d", "d3"), modes=())
    x, names = design(structure, {}, rec)
    beta = np.array([3.0e3, 2.0e7])
    sigma = 0.5
    rng = np.random.default_rng(17)
    added = []
    for _ in range(2000):
        y = x[fit_mask] @ beta + rng.normal(0.0, sigma, int(fit_mask.sum()))
        b_hat = np.linalg.lstsq(x[fit_mask], y, rcond=None)[0]
        added.append(float(np.sum((x[ho_mask] @ (b_hat - beta)) ** 2)))
    fit_ = Fit(structure, {}, dict(zip(names, beta.tolist())), x @ beta, 0.0, len(names))
    want = selection.heldout_uncertainty_sse(fit_, rec, fit_mask, ho_mask, sigma)
    assert np.mean(added) == pytest.approx(want, rel=0.12)
