"""Tests found from the displacement signal, for logs without `bushing_ros.test` records.

A campaign rests at zero between tests: a test is a run of samples away from zero (|d| above a
small threshold), widened by one sample each side so that it starts and ends at rest, and
rests shorter than `min_rest_s` do not split a test. Its kind is guessed: `ramp_hold` when the
displacement rises monotonically to a plateau and holds there, else `unknown`.
"""

import numpy as np

from .records import Campaign, TestRecord

DEFAULT_MIN_REST_S = 2.0


def find_windows(t_ns, d, threshold_m=None, min_rest_s: float = DEFAULT_MIN_REST_S):
    """[(i0, i1)] inclusive index ranges of the tests in a continuous record."""
    d = np.asarray(d, dtype=float)
    t_ns = np.asarray(t_ns, dtype=np.int64)
    if len(d) == 0:
        return []
    if threshold_m is None:
        peak = float(np.max(np.abs(d)))
        threshold_m = max(1e-9, 1e-3 * peak)
    active = np.abs(d) > threshold_m
    if not active.any():
        return []
    edges = np.diff(np.concatenate(([0], active.astype(np.int8), [0])))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1) - 1
    runs = []
    for s, e in zip(starts.tolist(), ends.tolist()):
        if runs and (t_ns[s] - t_ns[runs[-1][1]]) * 1e-9 < min_rest_s:
            runs[-1] = (runs[-1][0], e)
        else:
            runs.append((s, e))
    n = len(d)
    return [(max(0, s - 1), min(n - 1, e)) for s, e in runs]


def guess_kind(d) -> tuple:
    """('ramp_hold', meta) when d rises monotonically to a plateau and holds; else unknown."""
    d = np.asarray(d, dtype=float)
    if len(d) < 3:
        return "unknown", {}
    peak_i = int(np.argmax(np.abs(d)))
    amp = float(d[peak_i])
    tol = 1e-6 * abs(amp) + 1e-12
    plateau = np.abs(d - amp) <= tol
    first = int(np.argmax(plateau))
    # the hold may be followed by the return to zero: ignore the tail after the plateau
    last = len(d) - 1 - int(np.argmax(plateau[::-1]))
    rise = d[:first + 1] * np.sign(amp)
    monotone = bool(np.all(np.diff(rise) >= -tol))
    held = plateau[first:last + 1].all() and (last - first) >= max(2, (len(d) // 4))
    if monotone and held and first > 0:
        return "ramp_hold", {"amplitude_m": amp, "rise_index": first, "hold_end_index": last}
    return "unknown", {}


def describe_from_signal(t_ns, d) -> tuple:
    """(kind, meta, end) of one test's samples from its displacement alone: a ramp-hold gets
    its amplitude, rise time and hold in meta, and `end` is the index after its hold (the
    return to zero is not part of the test); any other test is ('unknown', meta, len(d))."""
    kind, info = guess_kind(d)
    meta = {"found_from_signal": True}
    if kind != "ramp_hold":
        return kind, meta, len(d)
    rise_i, hold_end = info["rise_index"], info["hold_end_index"]
    meta.update(amplitude_m=info["amplitude_m"],
                rise_time_s=float((t_ns[rise_i] - t_ns[0]) * 1e-9),
                hold_s=float((t_ns[hold_end] - t_ns[rise_i]) * 1e-9))
    return kind, meta, hold_end + 1


def find_tests(campaign: Campaign, **options) -> list:
    """TestRecords cut from a campaign's continuous arrays, ids test_01, test_02, ..."""
    tests = []
    for k, (i0, i1) in enumerate(find_windows(campaign.t_ns, campaign.d, **options)):
        kind, meta, end = describe_from_signal(campaign.t_ns[i0:i1 + 1], campaign.d[i0:i1 + 1])
        sl = slice(i0, i0 + end)
        d_command = None if campaign.d_command is None else campaign.d_command[sl]
        tests.append(TestRecord(id=f"test_{k + 1:02d}", kind=kind, t_ns=campaign.t_ns[sl],
                                d=campaign.d[sl], f=campaign.f[sl], meta=meta,
                                source=campaign.source, d_command=d_command))
    return tests
