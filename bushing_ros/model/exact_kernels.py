"""Exact integrals of an exponential kernel against polynomials, without cancellation.

The recursive Pipkin-Rogers update needs, for every Prony mode (time constant tau) and a step of
length dt over which the displacement is linear,

    phi_j(x) = integral_0^1 exp(-x s) s^j ds,    x = dt / tau,

because  integral_0^dt exp(-w/tau) w^j dw = dt^(j+1) phi_j(x).  phi_j(x) equals
j! P(j+1, x) / x^(j+1) with P the regularised lower incomplete gamma function; that form has no
subtraction of nearly equal numbers, so it keeps full precision for x down to 1e-9 (where the
textbook antiderivative loses five digits) and it does not overflow for large x (exp(-x) only
underflows to 0). Below X_SERIES the power series is used: x^(j+1) never underflows there, and
it is more accurate than the incomplete gamma function for small x.
"""

from math import factorial

import numpy as np
from scipy.special import gammainc

X_SERIES = 1.0
_SERIES_TERMS = 22  # alternating, decreasing for x < 1: first omitted term < 1/22! ~ 9e-22


def phi(j: int, x):
    """phi_j(x) = int_0^1 exp(-x s) s^j ds for x >= 0 (array or scalar in, ndarray out)."""
    x = np.asarray(x, dtype=float)
    out = np.empty_like(x)
    small = x < X_SERIES
    if np.any(small):
        xs = x[small]
        acc = np.zeros_like(xs)
        term = np.ones_like(xs)
        for k in range(_SERIES_TERMS):
            acc = acc + term / (j + k + 1)
            term = term * (-xs) / (k + 1)
        out[small] = acc
    big = ~small
    if np.any(big):
        xb = x[big]
        out[big] = factorial(j) * gammainc(j + 1, xb) / xb ** (j + 1)
    return out


def decay(x):
    """exp(-x) as an ndarray (underflows to 0 for large x, never overflows)."""
    return np.exp(-np.asarray(x, dtype=float))
