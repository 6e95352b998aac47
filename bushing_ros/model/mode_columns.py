"""Unit Prony-mode responses over a record: the hereditary regressor columns that the direct
calibration and the diagnosis fit (one builder for both).

    h(t) = int_0^t exp(-(t-s)/tau) d/ds f(d(s)) ds,
    h[i] = a[i] h[i-1] + I(d[i-1], d[i], dt[i]/tau)

with the exact increment I of `basis.py`, any mix of steps, and the specimen fresh (h = f(d))
at every `from_rest` sample. For monomials the increment is sum_j c_j(dt/tau) P_j with tau-free
parts P_j, which are built once per record; the c_j are evaluated once per distinct step.
With several steps, the samples of all long runs of one step are filtered in one `lfilter`
call from zero, and each run is then given the state it inherits by superposition,
h = y + a^k (h_in - y_before); this agrees with the sample-by-sample recurrence to rounding
(~1e-16 of the column's scale), which is all a regressor column needs. (`BushingState` keeps
its bit-identical run-by-run path.) Short runs (the odd step between two rates, fresh
samples) are stepped one by one.
"""

import numpy as np
from scipy.signal import lfilter

from .basis import get_basis
from .exact_kernels import decay
from .step_runs import run_bounds


class RecordSteps:
    """A record prepared once for many mode columns: its runs of constant step, the distinct
    steps, the fresh starts and the tau-free increment parts of each basis.

    dt[i] is the step ending at sample i, s (dt at a fresh sample is ignored); d in m.
    """

    LONG_RUN = 16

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
        self.bounds = run_bounds(dt, self.fresh)   # fresh samples are runs of their own
        step_of_run = dt[[i0 for i0, _ in self.bounds]]
        self.steps, self.inv_run = np.unique(step_of_run, return_inverse=True)
        self.d0 = np.concatenate(([0.0], self.d[:-1]))
        self.d0[fresh] = 0.0
        self._parts = {}
        self._group_parts = {}
        # runs in time order: (i0, i1, group, offset in the group's concatenation) for long
        # runs, (i0, i1, group, -1) for short ones
        fresh_set = set(self.fresh)
        self.plan, sizes, short = [], [0] * self.steps.size, []
        for (i0, i1), g in zip(self.bounds, self.inv_run.tolist()):
            if i1 - i0 >= self.LONG_RUN and i0 not in fresh_set:
                self.plan.append((i0, i1, g, sizes[g]))
                sizes[g] += i1 - i0
            else:
                self.plan.append((i0, i1, g, -1))
                short.extend(range(i0, i1))
        self.group_index = [np.concatenate([np.arange(i0, i1) for i0, i1, gg, off in self.plan
                                            if gg == g and off >= 0] or [np.empty(0, int)])
                            for g in range(self.steps.size)]
        self.longest = [max([i1 - i0 for i0, i1, gg, off in self.plan if gg == g and off >= 0]
                            or [0]) for g in range(self.steps.size)]
        self.short = np.array(short, dtype=int)
        self.short_group = np.repeat(self.inv_run, [i1 - i0 for i0, i1 in self.bounds])[
            self.short] if self.short.size else np.empty(0, int)
        self.short_fresh = np.isin(self.short, fresh)

    @property
    def constant(self) -> bool:
        return self.steps.size == 1 and len(self.fresh) == 1

    def parts(self, basis_name):
        """P_j of a monomial: the increment over each linear step is sum_j c_j P_j."""
        if basis_name not in self._parts:
            basis = get_basis(basis_name)
            m = len(basis.increment_coefficients(np.array(1.0)))
            self._parts[basis_name] = [
                basis.increment(self.d0, self.d, [1.0 if i == j else 0.0 for i in range(m)])
                for j in range(m)]
        return self._parts[basis_name]

    def _parts_of_groups(self, basis_name):
        if basis_name not in self._group_parts:
            parts = self.parts(basis_name)
            self._group_parts[basis_name] = (
                [[p[idx] for p in parts] for idx in self.group_index],
                [p[self.short] for p in parts])
        return self._group_parts[basis_name]

    def increments(self, basis_name, tau):
        """Exact increments of a unit mode at every sample (tau in s); f(d) at fresh ones."""
        basis = get_basis(basis_name)
        coeffs = basis.increment_coefficients(self.steps / tau)
        inv = np.repeat(self.inv_run, [i1 - i0 for i0, i1 in self.bounds])
        if hasattr(basis, "power"):
            inc = sum(np.asarray(c)[inv] * p for c, p in zip(coeffs, self.parts(basis_name)))
        else:
            inc = basis.increment_array(self.d0, self.d, [np.asarray(c)[inv] for c in coeffs])
        fresh = np.array(self.fresh, dtype=int)
        inc[fresh] = basis.value(self.d[fresh])
        return inc

    def column(self, basis_name, tau):
        """h over the whole record for one unit Prony mode of basis `basis_name`."""
        basis = get_basis(basis_name)
        x = self.steps / tau
        a = decay(x)
        if self.constant:
            coeffs = basis.increment_coefficients(x)
            if hasattr(basis, "power"):
                inc = sum(float(c[0]) * p for c, p in zip(coeffs, self.parts(basis_name)))
            else:
                inc = basis.increment_array(self.d0, self.d, [float(c[0]) for c in coeffs])
            inc[0] = basis.value(self.d[0])
            return lfilter([1.0], [1.0, -float(a[0])], inc)
        # the increments of each group of long runs, and of the short-run samples
        if hasattr(basis, "power"):
            cs = [np.asarray(c, dtype=float) for c in basis.increment_coefficients(x)]
            gparts, sparts = self._parts_of_groups(basis_name)
            u_groups = [_weighted_sum([float(c[g]) for c in cs], gp) if len(gp[0]) else None
                        for g, gp in enumerate(gparts)]
            u_short = (sum(c[self.short_group] * p for c, p in zip(cs, sparts))
                       if self.short.size else np.empty(0))
        else:
            inc = self.increments(basis_name, tau)
            u_groups = [inc[idx] if idx.size else None for idx in self.group_index]
            u_short = inc[self.short]
        if self.short.size:
            u_short = np.where(self.short_fresh, basis.value(self.d[self.short]), u_short)
        y_groups = [lfilter([1.0], [1.0, -float(a[g])], u) if u is not None else None
                    for g, u in enumerate(u_groups)]
        powers = [np.power(float(a[g]), np.arange(1, n + 1)) if n else None
                  for g, n in enumerate(self.longest)]
        out = np.empty(self.d.size)
        a_list = a.tolist()
        fresh_short = self.short_fresh.tolist()
        u_list = u_short.tolist()
        k = 0          # position in the short samples
        h = 0.0
        for i0, i1, g, off in self.plan:
            if off >= 0:
                y = y_groups[g]
                before = float(y[off - 1]) if off > 0 else 0.0
                seg = out[i0:i1]
                np.multiply(powers[g][:i1 - i0], h - before, out=seg)
                seg += y[off:off + i1 - i0]
                h = float(seg[-1])
            else:
                ag = a_list[g]
                for i in range(i0, i1):
                    h = u_list[k] if fresh_short[k] else ag * h + u_list[k]
                    out[i] = h
                    k += 1
        return out


def _weighted_sum(weights, parts):
    """sum_j w_j P_j with one temporary (the same operations, in the same order, as sum())."""
    out = weights[0] * parts[0]
    tmp = np.empty_like(out)
    for w, p in zip(weights[1:], parts[1:]):
        np.multiply(p, w, out=tmp)
        out += tmp
    return out
