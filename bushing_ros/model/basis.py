"""Basis functions f_n(d) of the separable relaxation function R(d, t) = sum_n f_n(d) G_n(t).

Every basis here is a polynomial in d (or, for `d_abs_d`, a polynomial on each side of d = 0), so
its hereditary increment over a step with linear displacement has a closed form: see
`Basis.increment_coefficients` and `Basis.increment`. Displacement is in metres (SI) inside the
core; parameter files may use mm and are converted on load (`params.py`).

The increment of h = int exp(-(t-s)/tau) df(d(s))/ds ds over one step from (t0, d0) to
(t1 = t0 + dt, d1), with d linear on the step and delta = d1 - d0, for f = d^n is

    I = sum_{j=0}^{n-1} n C(n-1, j) (-1)^j d1^(n-1-j) delta^(j+1) phi_j(dt / tau).

The same Python expression is evaluated on floats (one sample, `BushingState.step`) and on numpy
arrays (a whole record, `simulate`) so that both give bit-identical results.
"""

from dataclasses import dataclass
from math import comb

from .exact_kernels import phi


def ipow(x, n: int):
    """x**n by repeated multiplication (identical on floats and arrays, unlike pow())."""
    if n == 0:
        return x * 0.0 + 1.0
    r = x
    for _ in range(n - 1):
        r = r * x
    return r


@dataclass(frozen=True)
class Monomial:
    """f(d) = d^n."""

    name: str
    power: int

    def value(self, d):
        return ipow(d, self.power)

    def derivative(self, d):
        n = self.power
        return n * ipow(d, n - 1) if n > 1 else d * 0.0 + 1.0

    def increment_coefficients(self, x):
        """Per-step weights for a Prony mode: list over j of n C(n-1,j) (-1)^j phi_j(x)."""
        n = self.power
        return [n * comb(n - 1, j) * (-1.0) ** j * phi(j, x) for j in range(n)]

    def increment(self, d0, d1, coeffs):
        """Exact increment of the hereditary state over a linear step (floats or arrays)."""
        n = self.power
        delta = d1 - d0
        acc = coeffs[0] * (ipow(d1, n - 1) * delta) if n > 1 else coeffs[0] * delta
        dpow = delta
        for j in range(1, n):
            dpow = dpow * delta
            if n - 1 - j > 0:
                acc = acc + coeffs[j] * (ipow(d1, n - 1 - j) * dpow)
            else:
                acc = acc + coeffs[j] * dpow
        return acc

    def unit_scale(self, units_per_metre: float) -> float:
        """Factor that turns a coefficient per unit^n into one per m^n (mm: 1000.0**n)."""
        return float(units_per_metre) ** self.power


BASES = {
    "d": Monomial("d", 1),
    "d2": Monomial("d2", 2),
    "d3": Monomial("d3", 3),
    "d5": Monomial("d5", 5),
    "d7": Monomial("d7", 7),
}

PAPER_BASIS = ("d", "d3")


def get_basis(name: str):
    """Look a basis function up by its parameter-file name (KeyError when unknown)."""
    return BASES[name]
