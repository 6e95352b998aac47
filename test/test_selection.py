"""`diagnosis/selection`: the load-cell noise the criterion uses (`noise_estimates`, N: second
differences of the baseline residual in the tests, of the measured force in the rests, the
resolution floor), measured on mixed-rate records with a known noise."""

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
