"""Dynamic stiffness over a data-sheet grid: closed form vs simulation of the nonlinear model.

Grid: 20 frequencies (0.01..50 Hz) x 5 amplitudes (0.05..2 mm) x 3 preloads (0, 2, 4 mm) of the
Table 2 model, 64 samples per cycle. Columns: wall time, time per grid point, ratio to the
closed form, and the largest |K*| deviation from the describing-function closed form.
"""

import time

import numpy as np

from bushing_ros.dynamic import linearised as lin
from bushing_ros.dynamic import simulated as sim
from bushing_ros.model import paper_model

FREQS_HZ = np.geomspace(0.01, 50.0, 20)
AMPS_M = np.array([0.05, 0.1, 0.5, 1.0, 2.0]) * 1e-3
OFFSETS_M = np.array([0.0, 2.0, 4.0]) * 1e-3


def grid(fn):
    t0 = time.perf_counter()
    out = np.array([[fn(a, d0) for a in AMPS_M] for d0 in OFFSETS_M])
    return time.perf_counter() - t0, out


def main():
    model = paper_model()
    n_points = FREQS_HZ.size * AMPS_M.size * OFFSETS_M.size
    t_lin, k_lin = grid(lambda a, d0: lin.dynamic_stiffness(model, FREQS_HZ, d0))
    t_df, k_df = grid(lambda a, d0: lin.harmonic_stiffness(model, FREQS_HZ, a, d0))
    t_per, k_per = grid(lambda a, d0: sim.simulated_stiffness(model, FREQS_HZ, a, d0,
                                                              start="periodic"))
    t_rel, k_rel = grid(lambda a, d0: sim.simulated_stiffness(model, FREQS_HZ, a, d0,
                                                              start="relaxed"))
    samples_rel = sum((sim.settle_cycles(model, f) + 2) * 64 for f in FREQS_HZ) * \
        AMPS_M.size * OFFSETS_M.size

    def dev(k):
        return float(np.max(np.abs(np.abs(k) / np.abs(k_df) - 1.0)))

    print(f"grid {FREQS_HZ.size} f x {AMPS_M.size} A x {OFFSETS_M.size} d0 = {n_points} points, "
          "Table 2 model, 64 samples/cycle")
    print(f"{'method':<34} {'wall s':>9} {'us/point':>10} {'x linearised':>13} "
          f"{'max |dK|/K':>11}")
    rows = [("linearised K*(w; d0)", t_lin, k_lin),
            ("describing function (closed form)", t_df, k_df),
            ("simulation, periodic start", t_per, k_per),
            ("simulation, relaxed start", t_rel, k_rel)]
    for name, t, k in rows:
        print(f"{name:<34} {t:>9.4f} {t / n_points * 1e6:>10.1f} {t / t_lin:>13.3g} "
              f"{dev(k):>11.2e}")
    print(f"relaxed start: {samples_rel} model samples in all "
          f"({samples_rel / t_rel:.3g} samples/s)")
    print("max |dK|/K of the linearisation is the model's own amplitude dependence "
          "(largest at d0 = 0, A = 2 mm)")


if __name__ == "__main__":
    main()
