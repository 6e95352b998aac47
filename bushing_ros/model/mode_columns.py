"""Unit Prony-mode responses over a record: the hereditary regressor columns that the direct
calibration and the diagnosis fit (one builder for both).

    h(t) = int_0^t exp(-(t-s)/tau) d/ds f(d(s)) ds,
    h[i] = a[i] h[i-1] + I(d[i-1], d[i], dt[i]/tau)

with the exact increment I of `basis.py`, any mix of steps, and the specimen fresh (h = f(d))
at every `from_rest` sample. For monomials the increment is sum_j c_j(dt/tau) P_j with tau-free
parts P_j, which are built once per record; the c_j are evaluated once per distinct step.
The recurrence runs run by run of constant step (`step_runs.first_order`).
"""

import numpy as np
from scipy.signal import lfilter

from .basis import get_basis
from .exact_kernels import decay
from .step_runs import first_order, run_bounds


class RecordSteps:
    """A record prepared once for many mode columns: its runs of constant step, the distinct
    steps, the fresh starts and the tau-free increment parts of each basis.

    dt[i] is the step ending at sample i, s (dt at a fresh sample is ignored); d in m.
    """

    def __init__(self, dt, d, from_rest=(0,)):
        self.d = np.asarray(d, dtype=float)
        dt = np.array(dt, dtype=float)
        n = self.d.size
        if dt.shape != self.d.shape:
            raise ValueError("dt and d must have the same length")
        self.fresh = sorted({0, *(int(i) for i in from_rest if 0 <= int(i) < n)})
        fresh = np.array(self.fresh, dtype=int)
        # the step into a fresh sample plays no part: give it its neighbour's, so that a
        # constant-rate record with several fresh starts still has one step
        nxt = np.minimum(fresh + 1, n - 1)
        dt[fresh] = dt[nxt] if n > 1 else 1.0
        self.bounds = run_bounds(dt, self.fresh)
        step_of_run = dt[[i0 for i0, _ in self.bounds]]
        self.steps, self.inv_run = np.unique(step_of_run, return_inverse=True)
        lengths = np.array([i1 - i0 for i0, i1 in self.bounds])
        self.inv = np.repeat(self.inv_run, lengths)
        self.d0 = np.concatenate(([0.0], self.d[:-1]))
        self.d0[fresh] = 0.0
        self._parts = {}

    @property
    def constant(self) -> bool:
        return self.steps.size == 1

    def parts(self, basis_name):
        """P_j of a monomial: the increment over each linear step is sum_j c_j P_j."""
        if basis_name not in self._parts:
            basis = get_basis(basis_name)
            m = len(basis.increment_coefficients(np.array(1.0)))
            self._parts[basis_name] = [
                basis.increment(self.d0, self.d, [1.0 if i == j else 0.0 for i in range(m)])
                for j in range(m)]
        return self._parts[basis_name]

    def increments(self, basis_name, tau):
        """Exact increments of a unit mode (tau in s); h = f(d) at the fresh samples."""
        basis = get_basis(basis_name)
        coeffs = basis.increment_coefficients(self.steps / tau)
        if hasattr(basis, "power"):    # linear in tau-free parts
            if self.constant:
                inc = sum(float(c[0]) * p for c, p in zip(coeffs, self.parts(basis_name)))
            else:
                inc = sum(np.asarray(c)[self.inv] * p
                          for c, p in zip(coeffs, self.parts(basis_name)))
        else:                           # zero crossings etc.: the basis's own array increment
            inc = basis.increment_array(self.d0, self.d,
                                        [np.asarray(c)[self.inv] for c in coeffs])
        fresh = np.array(self.fresh, dtype=int)
        inc[fresh] = basis.value(self.d[fresh])
        return inc

    def column(self, basis_name, tau):
        """h over the whole record for one unit Prony mode of basis `basis_name`."""
        inc = self.increments(basis_name, tau)
        a = decay(self.steps / tau)
        if self.constant and len(self.fresh) == 1:
            return lfilter([1.0], [1.0, -float(a[0])], inc)
        return first_order(a[self.inv_run], inc, self.bounds, fresh=self.fresh)
