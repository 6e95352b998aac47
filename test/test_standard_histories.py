"""The data sheet's standard histories (dynamic/standard_histories.py) against independent
references: on a one-mode linear model the ramp-and-hold force in closed form (a ramp of rate v
into G(t) = g_inf + g exp(-t/tau): F(T) = v (g_inf T + g tau (1 - exp(-T/tau))), then the hold
relaxes the mode), and the propagated uncertainty against the spread of the figures over draws
of the parameters from their covariance."""

import numpy as np
import pytest

from bushing_ros.dynamic.standard_histories import ramp_hold_forces, standard_histories
from bushing_ros.dynamic.uncertainty import ParameterCovariance, parameter_vector, with_parameters
from bushing_ros.model.pipkin_rogers import BushingModel, PronySeries, ViscoelasticTerm


def _linear(g_inf=2e4, g=8e3, tau=0.7):
    return BushingModel((ViscoelasticTerm("d", PronySeries(g_inf, (g,), (tau,))),))


def test_ramp_hold_force_is_the_closed_form():
    g_inf, g, tau, d, rise, hold = 2e4, 8e3, 0.7, 4e-3, 1.0, 60.0
    peak, held = ramp_hold_forces(_linear(g_inf, g, tau), d, rise, hold)
    v = d / rise
    want_peak = v * (g_inf * rise + g * tau * (1 - np.exp(-rise / tau)))
    want_held = g_inf * d + v * g * tau * (1 - np.exp(-rise / tau)) * np.exp(-hold / tau)
    assert peak == pytest.approx(want_peak, rel=1e-9)
    assert held == pytest.approx(want_held, rel=1e-9)


def test_uncertainty_is_the_spread_over_parameter_draws():
    model = _linear()
    names, theta = parameter_vector(model)
    sd = np.array([200.0, 150.0, 0.02])                  # g_inf, g, log tau
    corr = np.array([[1.0, -0.6, 0.3], [-0.6, 1.0, -0.4], [0.3, -0.4, 1.0]])
    cov = ParameterCovariance(names, theta, corr * np.outer(sd, sd), np.ones(3, bool), 1000,
                              1.0, [])
    (r,) = standard_histories(model, [4e-3], cov)
    rng = np.random.default_rng(5)
    draws = rng.multivariate_normal(theta, cov.cov, 400)
    forces = np.array([ramp_hold_forces(with_parameters(model, x), 4e-3) for x in draws])
    assert r.u_peak_N == pytest.approx(forces[:, 0].std(), rel=0.12)
    assert r.u_held_N == pytest.approx(forces[:, 1].std(), rel=0.12)
    assert r.row()["in_calibrated_range"] and r.name() == "ramp_d4mm_1s"
