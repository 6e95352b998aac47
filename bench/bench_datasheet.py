"""The data sheet of a calibrated bushing: the calibration's parameter covariance, then the
default grid with and without propagated uncertainties, side by side in one run.

Campaign: the paper's Table 1 at 100 Hz (30 ramp-holds, 1.24e6 samples) through the Table 2
model with the 0.5 N load cell. The covariance takes one forward run of the whole record per
coefficient and two per time constant, plus the model's own
(16 for the 10 Prony parameters); the grid is 7 frequencies x 3 amplitudes x 3 preloads.
"""

import time

from bushing_ros.calibration.validation import model_forces
from bushing_ros.dynamic import datasheet as ds
from bushing_ros.dynamic.calibrated_range import CalibratedRange
from bushing_ros.dynamic.uncertainty import parameter_covariance
from bushing_ros.model import paper_model
from bushing_ros.paths import config_path
from bushing_ros.rig.config import load_rig_config
from bushing_ros.rig.program import load_program
from bushing_ros.rig.runner import CampaignRunner

FREQS_HZ = [0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0]
AMPS_M = [1e-4, 5e-4, 1e-3]
PRELOADS_M = [0.0, 2e-3, 4e-3]


def main():
    model = paper_model()
    prog = load_program(config_path("programs", "paper_table1.yaml"))
    rig = load_rig_config(config_path("rig", "loadcell_noise.yaml"))
    campaign = CampaignRunner(prog, rig).run_offline(model).to_campaign()
    n = len(campaign.t_ns)
    t0 = time.perf_counter()
    model_forces(model, campaign)
    t_one = time.perf_counter() - t0
    t0 = time.perf_counter()
    cov = parameter_covariance(model, campaign)
    t_cov = time.perf_counter() - t0
    rng = CalibratedRange.from_campaign(campaign)
    t_rng = time.perf_counter() - t0 - t_cov
    ds.datasheet(model, FREQS_HZ, AMPS_M, PRELOADS_M)     # warm-up (imports, caches)
    t0 = time.perf_counter()
    bare = ds.datasheet(model, FREQS_HZ, AMPS_M, PRELOADS_M)
    t_bare = time.perf_counter() - t0
    t0 = time.perf_counter()
    full = ds.datasheet(model, FREQS_HZ, AMPS_M, PRELOADS_M, cov, rng)
    t_full = time.perf_counter() - t0
    print(f"Table 1 at 100 Hz: {n} samples, {len(campaign.tests)} tests; "
          f"{int(cov.free.sum())} free parameters, {cov.n_rows} residual rows")
    runs = 1 + sum(2 if ".log_tau[" in name else 1
                   for name, free in zip(cov.names, cov.free) if free)
    print(f"parameter covariance ({runs} forward runs): {t_cov:.2f} s = {t_cov / t_one:.3g} x "
          f"one forward run of the record ({t_one:.2f} s, {n / t_one:.3g} samples/s)")
    print(f"calibrated range from the tests: {t_rng:.3f} s -> {rng.as_dict()}")
    print(f"grid of {len(bare)} cells: values only {t_bare * 1e3:.2f} ms, with uncertainties "
          f"and range {t_full * 1e3:.2f} ms ({t_full / t_bare:.2g}x)")
    outside = sum(bool(c.outside) for c in full)
    worst = max(full, key=lambda c: c.u_abs / abs(c.k_star))
    print(f"{outside} of {len(full)} cells outside the calibrated range; largest relative "
          f"u(|K*|) {worst.u_abs / abs(worst.k_star):.2e} at {worst.frequency_hz:g} Hz, "
          f"A = {worst.amplitude_m * 1e3:g} mm, d0 = {worst.preload_m * 1e3:g} mm")


if __name__ == "__main__":
    main()
