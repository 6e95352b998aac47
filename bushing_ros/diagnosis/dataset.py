"""From a read campaign to the diagnosis record: a constant step, the tests, the split."""

import numpy as np

from ..errors import BadInput
from .fit import Record

DEFAULT_MAX_RATE_HZ = 20.0


def to_record(campaign, max_rate_hz: float = DEFAULT_MAX_RATE_HZ) -> Record:
    """Continuous record at a constant step no faster than max_rate_hz.

    The model is exact for piecewise-linear displacement, so analysing every k-th sample keeps
    the physics; it only drops noise samples. Jittered stamps are put on a uniform grid.
    """
    t_ns = np.asarray(campaign.t_ns, dtype=np.int64)
    if len(t_ns) < 10 or not campaign.tests:
        raise BadInput(f"{campaign.source or 'campaign'}: too little data to diagnose "
                       f"({len(t_ns)} samples, {len(campaign.tests)} tests)")
    steps = np.diff(t_ns)
    dt_ns = int(np.median(steps))
    if dt_ns <= 0:
        raise BadInput(f"{campaign.source or 'campaign'}: stamps do not increase")
    k = max(1, int(round(1e9 / max_rate_hz / dt_ns)))
    t = (t_ns - t_ns[0]) * 1e-9
    d, f = np.asarray(campaign.d, float), np.asarray(campaign.f, float)
    if np.any(steps != dt_ns):
        n_grid = int((t_ns[-1] - t_ns[0]) // dt_ns) + 1
        if n_grid > 4 * len(t_ns) + 5_000_000:    # a long pause or a stamp glitch, not jitter
            i = int(np.argmax(steps))
            raise BadInput(f"{campaign.source or 'campaign'}: a gap of {steps[i] * 1e-9:.6g} s "
                           f"between samples at t = {(t_ns[i] - t_ns[0]) * 1e-9:.6g} s (the "
                           f"step is {dt_ns * 1e-9:.6g} s): diagnose needs one sample grid; "
                           "cut the record at the gap")
        grid = np.arange(0.0, t[-1] + 0.5e-9 * dt_ns, dt_ns * 1e-9)
        d, f, t = np.interp(grid, t, d), np.interp(grid, t, f), grid
    idx = np.arange(0, len(t), k)
    t, d, f = t[idx], d[idx], f[idx]
    dt = dt_ns * 1e-9 * k
    starts = []
    for test in campaign.tests:
        ts = (int(test.t_ns[0]) - int(t_ns[0])) * 1e-9
        te = (int(test.t_ns[-1]) - int(t_ns[0])) * 1e-9
        starts.append((test, int(np.searchsorted(t, ts - 1e-9)),
                       int(np.searchsorted(t, te + 1e-9))))
    starts.sort(key=lambda x: x[1])
    segments, windows = [], {}
    for j, (test, i0, i1) in enumerate(starts):
        nxt = starts[j + 1][1] if j + 1 < len(starts) else len(t)
        if j == 0:
            i_from = 0
        else:
            i_from = i0
        segments.append((test.id, test.kind, slice(i_from, max(nxt, i1)), dict(test.meta)))
        windows[test.id] = slice(i0, i1)
    return Record(dt, t, d, f, segments, windows)


def _group_key(kind, meta):
    amp = meta.get("amplitude_m", 0.0)
    sign = np.sign(amp) if isinstance(amp, (int, float)) else 0
    hold = meta.get("hold_s")
    hold_class = round(float(np.log2(hold))) if isinstance(hold, (int, float)) and hold > 0 \
        else None
    return (kind, sign, hold_class)


def default_split(rec: Record):
    """Alternate fit / held-out within each group of like tests; lone tests are fitted."""
    groups = {}
    for tid, kind, _sl, meta in rec.segments:
        groups.setdefault(_group_key(kind, meta), []).append(tid)
    fit_ids, ho_ids = [], []
    for ids in groups.values():
        for i, tid in enumerate(ids):
            (ho_ids if i % 2 else fit_ids).append(tid)
    order = [s[0] for s in rec.segments]
    return sorted(fit_ids, key=order.index), sorted(ho_ids, key=order.index)


def resolve(spec, rec: Record, what: str):
    """Test ids from a list of ids or kinds (a kind selects every test of that kind)."""
    ids = []
    known = {s[0]: s[1] for s in rec.segments}
    for item in spec:
        if item in known:
            ids.append(item)
        elif item in set(known.values()):
            ids += [tid for tid, k in known.items() if k == item]
        else:
            raise BadInput(f"--{what}: {item!r} is neither a test id nor a kind in the logs")
    return list(dict.fromkeys(ids))
