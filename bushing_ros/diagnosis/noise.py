"""Load-cell noise from the measured samples themselves: second differences over equally
spaced triples (a smooth signal cancels), at the samples' own stamps."""

import numpy as np

MIN_TRIPLES = 20


def equal_triples(t_ns, mask=None) -> np.ndarray:
    """Middle indices i of triples (i-1, i, i+1) with equal steps (integer ns), all in mask."""
    t_ns = np.asarray(t_ns, dtype=np.int64)
    if t_ns.size < 3:
        return np.empty(0, dtype=int)
    ok = (t_ns[1:-1] - t_ns[:-2]) == (t_ns[2:] - t_ns[1:-1])
    if mask is not None:
        m = np.asarray(mask, dtype=bool)
        ok &= m[:-2] & m[1:-1] & m[2:]
    return np.flatnonzero(ok) + 1


def second_difference_sigma(x, t_ns, mask=None, min_triples=MIN_TRIPLES) -> float:
    """White-noise std from second differences over equally spaced triples (a smooth signal
    cancels; x[i-1] - 2 x[i] + x[i+1] of white noise has variance 6 sigma^2), robust (MAD).
    NaN when fewer than min_triples triples are available."""
    i = equal_triples(t_ns, mask)
    if i.size < min_triples:
        return float("nan")
    x = np.asarray(x, dtype=float)
    dd = x[i - 1] - 2.0 * x[i] + x[i + 1]
    mad = np.median(np.abs(dd - np.median(dd)))
    return float(1.4826 * mad / np.sqrt(6.0))
