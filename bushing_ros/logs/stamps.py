"""The stamp rule every log reader applies before it pairs or cuts anything.

A record is a sequence of samples in the order the file holds them. Its stamps must increase:

- a sample repeated exactly (same stamp, same values) is a re-sent message: dropped, counted
  in a note;
- a repeated stamp with other values, or a stamp before the previous one, is refused: the
  order of the samples is then unknown, and sorting would invent a history;
- a step longer than `max_gap_s` (default 1 h) is refused: a clock that jumps, or two sessions
  in one file. A lab that paused for longer raises `--max-gap`.

The messages name the file, the sample index (0-based, in file order, as read) and its time,
so the place can be found in the file.
"""

import numpy as np

from ..errors import BadInput

DEFAULT_MAX_GAP_S = 3600.0


def clean_stamps(t_ns, values, where: str, max_gap_s: float | None = None, locate=None):
    """(indices to keep, number of exact repeats dropped) of samples `t_ns` (int64, file order)
    with `values` (arrays of the same length, compared for repeats; NaN equals NaN).
    BadInput names `where` and the sample when the rule above is broken; `locate(i)` ->
    (where, index in that file, or a label such as "line 12") names the place of sample i
    when several files were joined or the file counts lines."""
    t_ns = np.asarray(t_ns, dtype=np.int64)

    def fail(i, what):
        w, k = (where, i) if locate is None else locate(i)
        label = f"sample {k}" if isinstance(k, int) else str(k)
        raise BadInput(f"{w}: " + what.format(at=f"{label} (t = {int(t_ns[i]) * 1e-9:.9g} s)"))

    n = len(t_ns)
    if n < 2:
        return np.arange(n), 0
    max_gap_s = DEFAULT_MAX_GAP_S if max_gap_s is None else float(max_gap_s)
    step = np.diff(t_ns)
    back = np.flatnonzero(step < 0)
    if back.size:
        i = int(back[0]) + 1
        fail(i, f"stamps go backwards at {{at}}, {-int(step[i - 1]) * 1e-9:.9g} s before the "
             "sample ahead of it")
    same = np.flatnonzero(step == 0)
    drop = np.zeros(n, dtype=bool)
    if same.size:
        for v in values:
            v = np.asarray(v)
            a, b = v[same], v[same + 1]
            differ = ~((a == b) | (np.isnan(a) & np.isnan(b)))
            if differ.any():
                i = int(same[np.argmax(differ)]) + 1
                fail(i, "two different samples at one stamp, {at} and the one before it")
        drop[same + 1] = True
    big = np.flatnonzero(step * 1e-9 > max_gap_s)
    if big.size:
        i = int(big[0]) + 1
        fail(i, f"stamps jump by {int(step[i - 1]) * 1e-9:.6g} s at {{at}}, over --max-gap "
             f"{max_gap_s:g} s (raise --max-gap if the record really paused that long)")
    keep = np.flatnonzero(~drop)
    return keep, int(drop.sum())
