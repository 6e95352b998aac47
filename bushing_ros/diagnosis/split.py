"""Which tests are fitted and which are held out, and the sentence that says why.

The paper calibrates on its Table-1 matrix of ramp-holds (one per amplitude and rise time, the
hold at least its 60 s window, three or more rise times per amplitude) and validates on other
histories; when a campaign holds such a matrix it is fitted whole, so the paper method can be
calibrated on exactly the fit tests the direct baseline sees. The other tests alternate fit /
held out within each group of like tests (kind, sign of d, hold length) in time order; a test
with no like test is fitted. When that leaves nothing held out but there are two tests or
more, every second test in time order is held out, and the split says so. With one test
nothing can be held out: the diagnosis is then `inconclusive`.
"""

import numpy as np

from ..calibration.paper_method import PAPER_WINDOW_S

MIN_RISE_TIMES = 3          # Eq. 10 fits three constants per amplitude


def _num(meta, key):
    v = meta.get(key)
    return float(v) if isinstance(v, (int, float)) and np.isfinite(v) else None


def paper_matrix(segments) -> list:
    """Ids of the ramp-holds the paper's method would calibrate on, in time order."""
    first = {}
    for seg in segments:
        tid, kind, meta = seg.test_id, seg.kind, seg.meta
        a, r, hold = _num(meta, "amplitude_m"), _num(meta, "rise_time_s"), _num(meta, "hold_s")
        if kind != "ramp_hold" or None in (a, r, hold) or hold < PAPER_WINDOW_S - 1e-6:
            continue
        first.setdefault((round(a, 6), round(r, 3)), tid)
    per_amp = {}
    for (a, _r), tid in first.items():
        per_amp.setdefault(a, []).append(tid)
    keep = {t for ids in per_amp.values() if len(ids) >= MIN_RISE_TIMES for t in ids}
    return [s.test_id for s in segments if s.test_id in keep]


def _group_key(kind, meta):
    amp = _num(meta, "amplitude_m") or 0.0
    hold = _num(meta, "hold_s")
    hold_class = round(float(np.log2(hold))) if hold and hold > 0 else None
    return (kind, np.sign(amp), hold_class)


def choose(segments):
    """(fit ids, held-out ids, how the split was made) for the tests in `segments`."""
    order = [s.test_id for s in segments]
    matrix = set(paper_matrix(segments))
    groups = {}
    for seg in segments:
        if seg.test_id not in matrix:
            groups.setdefault(_group_key(seg.kind, seg.meta), []).append(seg.test_id)
    fit_ids, ho_ids = list(matrix), []
    for ids in groups.values():
        for i, tid in enumerate(ids):
            (ho_ids if i % 2 else fit_ids).append(tid)
    how = ("fixed calibration/validation split: "
           + (f"the paper's ramp-hold matrix ({len(matrix)} tests) is fitted; " if matrix else "")
           + "like tests (kind, sign, hold) alternate fit / held out; lone tests are fitted")
    if not ho_ids and len(order) >= 2:
        fit_ids, ho_ids = order[0::2], order[1::2]
        how = ("no two like tests: every second test in time order is held out "
               f"(fit {', '.join(fit_ids)}; held out {', '.join(ho_ids)})")
    elif not ho_ids:
        how = "one test: nothing can be held out"
    return sorted(fit_ids, key=order.index), sorted(ho_ids, key=order.index), how
