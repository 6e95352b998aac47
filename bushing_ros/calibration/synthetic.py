"""Campaigns generated from a known model, built directly on the model core.

Used by the calibration tests and benchmarks as an independent source of data with a known
truth (the rig's `bushing simulate` writes the same kind of campaign to MCAP). Displacement is
piecewise linear between samples, where the recursive model is exact at any step.
"""

import numpy as np

from ..logs.records import Campaign, TestRecord
from ..model.pipkin_rogers import BushingState

TABLE1_AMPLITUDES_M = (4e-3, 5e-3, 6e-3, 7e-3, 8e-3)
TABLE1_RISE_TIMES_S = (8.0, 6.0, 4.0, 2.0, 1.0, 0.5)


def ramp_hold(amplitude_m, rise_time_s, end_s=120.0):
    """Breakpoints (t, d) of Eq. 12: ramp to amplitude in rise_time_s, hold until end_s."""
    return [(0.0, 0.0), (rise_time_s, amplitude_m), (end_s, amplitude_m)]


def triangle(amplitude_m, rate_m_per_s, cycles=1):
    half = abs(amplitude_m) / rate_m_per_s
    pts = [(0.0, 0.0)]
    for _ in range(cycles):
        pts += [(pts[-1][0] + half, amplitude_m), (pts[-1][0] + 2 * half, 0.0)]
    return pts


def sine(amplitude_m, frequency_hz, cycles, points_per_cycle=64):
    n = int(cycles * points_per_cycle)
    t = np.arange(n + 1) / (frequency_hz * points_per_cycle)
    return list(zip(t.tolist(), (amplitude_m * np.sin(2 * np.pi * frequency_hz * t)).tolist()))


def fast_history_specs(amplitude_m=6e-3):
    """Triangles and sines faster than the paper's shortest rise time (validation histories)."""
    return [
        ("tri_fast", "triangle", triangle(amplitude_m, 0.05, 2), {"amplitude_m": amplitude_m,
                                                                   "rate_m_per_s": 0.05}),
        ("tri_slow", "triangle", triangle(amplitude_m, 0.002, 1), {"amplitude_m": amplitude_m,
                                                                    "rate_m_per_s": 0.002}),
        ("sine_2hz", "sine", sine(amplitude_m / 2, 2.0, 10), {"amplitude_m": amplitude_m / 2,
                                                               "frequency_hz": 2.0,
                                                               "cycles": 10}),
    ]


def table1_specs(amplitudes_m=TABLE1_AMPLITUDES_M, rise_times_s=TABLE1_RISE_TIMES_S,
                 test_end_s=120.0):
    """The paper's Table 1 matrix as test specs (id, kind, breakpoints, meta)."""
    specs = []
    for a in amplitudes_m:
        for r in rise_times_s:
            specs.append((f"rh_{a * 1e3:g}mm_{r:g}s", "ramp_hold", ramp_hold(a, r, test_end_s),
                          {"amplitude_m": a, "rise_time_s": r, "hold_s": test_end_s - r}))
    return specs


def build_campaign(model, specs, sample_rate_hz=50.0, rest_s=300.0, unload_s=2.0,
                   noise_n=0.0, seed=0, lead_s=1.0, rest_rate_hz=None) -> Campaign:
    """Run `model` over tests one after another (unload ramp and rest at zero between them).

    specs: (id, kind, [(t_s, d_m) breakpoints from the test start], meta). Breakpoint times are
    rounded to the sample grid. noise_n adds white Gaussian load-cell noise (N, standard dev.).
    rest_rate_hz: log the rests (d = 0, after each unload) at this lower rate, as labs do: every
    k-th sample of the test rate's grid, k = round(sample_rate / rest_rate), so the stamps are
    those of the constant-rate campaign minus the rest samples in between.
    """
    period_ns = int(round(1e9 / sample_rate_hz))
    fs = 1e9 / period_ns
    knots_t, knots_d, windows = [0.0], [0.0], []
    t0 = lead_s
    for test_id, kind, pts, meta in specs:
        start = round(t0 * fs) / fs
        for tp, dp in pts:
            knots_t.append(start + round(tp * fs) / fs)
            knots_d.append(dp)
        end = knots_t[-1]
        windows.append((test_id, kind, start, end, meta))
        if knots_d[-1] != 0.0:
            knots_t.append(end + unload_s)
            knots_d.append(0.0)
        t0 = knots_t[-1] + rest_s
    knots_t.append(t0)
    knots_d.append(0.0)
    n = int(round(knots_t[-1] * fs)) + 1
    t_ns = np.arange(n, dtype=np.int64) * period_ns
    kept = slice(None)
    if rest_rate_hz is not None:
        kept = _rest_thinned(n, fs, windows, unload_s, rest_rate_hz)
        t_ns = t_ns[kept]
    t_s = t_ns * 1e-9
    d = _piecewise(t_s, np.array(knots_t), np.array(knots_d))
    if rest_rate_hz is None:
        f = BushingState(model).simulate_dt(np.full(n, period_ns * 1e-9), d)
    else:
        f = BushingState(model).simulate_ns(t_ns, d)
    if noise_n > 0:   # drawn on the full grid: the kept samples read as at the full rate
        f = f + np.random.default_rng(seed).normal(0.0, noise_n, n)[kept]
    tests = []
    grid = np.round(t_ns / period_ns).astype(np.int64)   # index on the test-rate grid
    for test_id, kind, start, end, meta in windows:
        i0 = int(np.searchsorted(grid, int(round(start * fs))))
        i1 = int(np.searchsorted(grid, int(round(end * fs)), side="right"))
        m = dict(meta)
        m.update(start_ns=int(t_ns[i0]), end_ns=int(t_ns[i1 - 1]))
        tests.append(TestRecord(test_id, kind, t_ns[i0:i1], d[i0:i1], f[i0:i1], m,
                                source="synthetic"))
    meta = {"program": "synthetic", "sample_rate_hz": fs}
    if rest_rate_hz is not None:
        meta["rest_rate_hz"] = float(rest_rate_hz)
    return Campaign(t_ns, d, f, tests, meta=meta, source="synthetic")


def _rest_thinned(n, fs, windows, unload_s, rest_rate_hz):
    """Indices of the test-rate grid kept when rests are logged at rest_rate_hz."""
    k = max(1, int(round(fs / float(rest_rate_hz))))
    keep = np.zeros(n, dtype=bool)
    keep[::k] = True                       # the rests' own grid
    for _tid, _kind, start, end, _meta in windows:
        i0 = int(round(start * fs))
        i1 = min(n - 1, int(round((end + unload_s) * fs)))
        # each test and its unload at the test rate, and the rest sample just before the
        # test (a test whose first sample is off zero starts with a step from it)
        keep[max(i0 - 1, 0):i1 + 1] = True
    keep[-1] = True
    return keep


def _piecewise(t, kt, kd):
    # Knots may repeat a time (a jump); np.interp then takes the later value, which is fine
    # because every test here starts from rest with a ramp.
    return np.interp(t, kt, kd)
