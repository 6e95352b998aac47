"""`dynamic/harmonic`: first harmonics of sampled signals against their closed forms (a sine of
known amplitude and phase, a mean, higher harmonics, a drift), and `estimate_stiffness`'s K*,
delta and standard uncertainties against a known complex stiffness and a Monte Carlo of
load-cell noise."""

import numpy as np
import pytest

from bushing_ros.dynamic import harmonic
from bushing_ros.errors import BadInput


def test_dft_first_harmonic_is_exact_over_whole_cycles():
    """x = c + A sin(wt + phi) + B cos(3wt): X1 = A e^{i(phi - pi/2)} (the mean and the third
    harmonic drop out), to rounding."""
    n, cycles, amp, phi = 32, 5, 2.5, 0.7
    t = np.arange(n * cycles) / n          # w = 2 pi: one cycle per unit time
    x = 4.0 + amp * np.sin(2 * np.pi * t + phi) + 0.8 * np.cos(6 * np.pi * t)
    got = harmonic.dft_first_harmonic(x, n)
    assert got == pytest.approx(amp * np.exp(1j * (phi - np.pi / 2)), abs=1e-13)
    with pytest.raises(ValueError, match="whole number"):
        harmonic.dft_first_harmonic(x[:-1], n)


def test_fit_first_harmonic_takes_a_drift_out_on_uneven_stamps():
    rng = np.random.default_rng(2)
    omega, amp, phi = 2 * np.pi * 1.5, 1.2e-3, -0.4
    t = np.sort(rng.uniform(0.0, 1 / 1.5, 60))      # one cycle, every step its own length
    x = 3e-4 + 2e-4 * t + amp * np.sin(omega * t + phi) + 1e-4 * np.sin(2 * omega * t)
    got = harmonic.fit_first_harmonic(t, x, omega, drift_order=1)
    assert got == pytest.approx(amp * np.exp(1j * (phi - np.pi / 2)), abs=1e-15)


def _sine_record(k_star, amp=2e-3, d0=1e-3, hz=2.0, per_cycle=40, cycles=12, noise=0.0,
                 seed=0):
    """d = d0 + A sin(wt), f = F0 + Re(K* D1 e^{iwt}) with D1 = -iA, plus white noise (N);
    the last sample at the end of the last cycle, as a rig renders a sine test."""
    t = np.arange(per_cycle * cycles + 1) / (hz * per_cycle)
    w = 2 * np.pi * hz
    d = d0 + amp * np.sin(w * t)
    f = 30.0 + np.real(k_star * (-1j * amp) * np.exp(1j * w * t))
    f = f + np.random.default_rng(seed).normal(0.0, noise, t.size)
    return t, d, f


def test_estimate_stiffness_recovers_a_known_complex_stiffness():
    k_star = 1.5e5 * np.exp(1j * 0.2)                      # N/m, 0.2 rad loss angle
    t, d, f = _sine_record(k_star)
    est = harmonic.estimate_stiffness(t, d, f, 2.0, 0.0, 12, 2)
    assert est.k_abs == pytest.approx(abs(k_star), rel=1e-10)
    assert est.delta == pytest.approx(0.2, abs=1e-10)
    assert est.amplitude_m == pytest.approx(2e-3, rel=1e-10)
    assert est.offset_m == pytest.approx(1e-3, rel=1e-9)
    assert (est.cycles_used, est.cycles_skipped) == (10, 2)
    assert est.summary()["K_abs_N_per_mm"] == pytest.approx(abs(k_star) * 1e-3, rel=1e-10)


def test_stiffness_uncertainties_match_the_scatter_of_noisy_repeats():
    """The standard errors reported for |K*| and delta against the standard deviation of the
    estimates over 300 noise draws (the Monte Carlo's own scatter ~4 %)."""
    k_star = 1.5e5 * np.exp(1j * 0.2)
    ests = [harmonic.estimate_stiffness(*_sine_record(k_star, noise=3.0, seed=s), 2.0, 0.0,
                                        12, 2) for s in range(300)]
    k = np.array([e.k_abs for e in ests])
    dl = np.array([e.delta for e in ests])
    assert np.mean([e.k_abs_u for e in ests]) == pytest.approx(np.std(k, ddof=1), rel=0.15)
    assert np.mean([e.delta_u for e in ests]) == pytest.approx(np.std(dl, ddof=1), rel=0.15)
    assert np.mean(k) == pytest.approx(abs(k_star), abs=4 * np.std(k) / np.sqrt(300))


def test_fewer_than_two_steady_cycles_is_one_line_naming_the_test():
    t, d, f = _sine_record(1e5, cycles=3)
    with pytest.raises(BadInput, match=r"^sine_2hz: 1 steady cycle\(s\) at 2 Hz after skipping 2"):
        harmonic.estimate_stiffness(t, d, f, 2.0, 0.0, 3, 2, name="sine_2hz")
