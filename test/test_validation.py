"""`calibration/validation`: the model forces of a record (`model_forces`: `simulate_ns` over
its ns stamps, fresh at its `from_rest` indices; N, one per sample) on a campaign logged at
two rates against the same campaign logged at one rate."""

import numpy as np

from bushing_ros.calibration.validation import model_forces
from bushing_ros.model import paper_model
from bushing_ros.synth import build_campaign, table1_specs


def test_validation_forces_on_a_mixed_rate_record_are_the_constant_rate_ones():
    """The same campaign logged at 10 Hz throughout and with its rests at 1 Hz: the model
    forces agree at every sample both logs hold (the displacement is linear between rest
    samples, where the model is exact at any step)."""
    specs = table1_specs(amplitudes_m=(4e-3, 8e-3), rise_times_s=(2.0, 0.5))
    const = build_campaign(paper_model(), specs, sample_rate_hz=10.0, rest_s=300.0)
    mixed = build_campaign(paper_model(), specs, sample_rate_hz=10.0, rest_s=300.0,
                           rest_rate_hz=1.0)
    assert len(mixed.t_ns) < 0.5 * len(const.t_ns)
    fc, fm = model_forces(paper_model(), const), model_forces(paper_model(), mixed)
    common = np.isin(const.t_ns, mixed.t_ns)
    assert common.sum() == len(mixed.t_ns)
    np.testing.assert_allclose(fm, fc[common], rtol=1e-9, atol=1e-9 * np.max(np.abs(fc)))
    np.testing.assert_allclose(fm, mixed.f, rtol=1e-9, atol=1e-9 * np.max(np.abs(fc)))
