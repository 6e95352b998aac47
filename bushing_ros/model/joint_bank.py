"""N bushings (joints) stepped together: one array operation per message over all joints and modes.

Every joint has its own `BushingModel` (any basis set, any number of Prony modes), its own last
stamp and displacement; a message carries any subset of the joints, in any order. The result is
bit-identical to one `BushingState` per joint driven the way the node drives it
(`step_dt((t_ns - last_ns) * 1e-9, d)`, the first sample after a reset starting the history),
because every mode is advanced by the same float expression as `recursion.advance_modes`, only
evaluated on arrays, and the per-joint force is summed in the same order as `recursion.force`.

Layout. The modes of all joints are flattened and grouped by basis function (one group per
distinct basis object: d, d3, sinh with a given d_ref, ...); each group holds, per mode, its
joint, tau, g and hereditary state h. Per message and group, the decay and increment weights
(cached per dt, as `BushingState` does) and the exact increments are array expressions. Each
joint's force terms (g_inf f_n(d), then g_nk h_nk, in the model's order) are written into a
slot table of shape (slots, joints) padded with -0.0 (x + -0.0 == x for every x, the sign of
zero included), whose rows are then added one by one: a loop over slots, never over joints.

The usual message of a vehicle (every joint, in joint order, at one stamp after their common
last one) goes through `step_all` / `step_synced`: the same float expressions as compiled loops
(`bank_kernels`), one call per message, which is what a node answering at 1 kHz needs (a numpy
expression costs a microsecond or more there); all groups' states are slices of one array.

Slower paths, stated: joints whose model has a member of the family (shift factor, friction,
Mullins, sensor drift; `model.extensions` not empty) are stepped by their own `BushingState`, in
a Python loop over those joints only; the `sinh` basis and zero-crossing steps of `d_abs_d` go
through their bases' `increment_array`, which loops over the affected modes in Python.

Guard: a message with a bad sample (non-finite or |d| beyond `d_limit_m`, a stamp
not after the joint's last one) raises `SampleRejected` with `.rejected` (bool, message order)
before any state changes; `check()` gives the same mask without raising, to drop the bad joints
and step the rest. A non-finite force resets those joints and raises `NonFiniteForce` with
`.rejected` (the joints reset) and `.forces` (the message's forces, NaN where reset): the other
joints did advance.
"""

import math

import numpy as np

from . import bank_kernels
from .basis import Monomial, SignedSquare
from .exact_kernels import decay
from .pipkin_rogers import BushingModel, BushingState
from .sample_guard import NonFiniteForce, SampleRejected, displacement_limit

_CACHE_ENTRIES = 256
_PLAN_ENTRIES = 64


class _Group:
    """The modes and force terms of all fast-path joints that use one basis function."""

    def __init__(self, basis):
        self.basis = basis
        self.mode_joint, self.tau, self.g, self.mode_slot = [], [], [], []
        self.term_joint, self.g_inf, self.term_slot = [], [], []

    def freeze(self, n_joints):
        self.mode_joint = np.array(self.mode_joint, dtype=np.intp)
        self.tau = np.array(self.tau, dtype=float)
        self.g = np.array(self.g, dtype=float)
        self.term_joint = np.array(self.term_joint, dtype=np.intp)
        self.g_inf = np.array(self.g_inf, dtype=float)
        # flat positions in the (slots, joints) table
        self.mode_pos = np.array(self.mode_slot, dtype=np.intp) * n_joints + self.mode_joint
        self.term_pos = np.array(self.term_slot, dtype=np.intp) * n_joints + self.term_joint

    def coefficients(self, x):
        """exp(-x) and the increment weights of every mode, x = dt / tau (array)."""
        return decay(x), self.basis.increment_coefficients(x)


class _Fused:
    """The bank's modes and force terms laid out for `bank_kernels` (polynomial bases only):
    per mode its joint, basis kind and power, g; per joint its force slots in model order."""

    def __init__(self, bank, models):
        groups, start = bank._groups, bank._mode_start.tolist()
        kind = [bank_kernels.SIGNED_SQUARE if isinstance(grp.basis, SignedSquare)
                else bank_kernels.MONOMIAL for grp in groups]
        power = [getattr(grp.basis, "power", 2) for grp in groups]
        self.mode_joint = np.concatenate([grp.mode_joint for grp in groups]).astype(np.intp)
        self.mode_kind = np.repeat(np.array(kind, dtype=np.int8), [grp.tau.size for grp in groups])
        self.mode_power = np.repeat(np.array(power, dtype=np.intp),
                                    [grp.tau.size for grp in groups])
        self.g = np.concatenate([grp.g for grp in groups])
        self.crossing = np.zeros(self.g.size, dtype=np.intp)
        # terms: one per (joint, model term); slots: per joint, its terms and modes in order
        gi_of = {grp.basis: gi for gi, grp in enumerate(groups)}
        used = [0] * len(groups)      # modes of each group taken so far (joint order)
        term_kind, term_power, g_inf, slot_ref, slot_start = [], [], [], [], [0]
        for m in models:
            for term in m.terms:
                gi = gi_of[term.basis]
                slot_ref.append(-1 - len(g_inf))
                term_kind.append(kind[gi])
                term_power.append(power[gi])
                g_inf.append(term.relaxation.g_inf)
                for _ in term.relaxation.tau:
                    slot_ref.append(start[gi] + used[gi])
                    used[gi] += 1
            slot_start.append(len(slot_ref))
        self.term_kind = np.array(term_kind, dtype=np.int8)
        self.term_power = np.array(term_power, dtype=np.intp)
        self.g_inf = np.array(g_inf, dtype=float)
        self.slot_ref = np.array(slot_ref, dtype=np.intp)
        self.slot_start = np.array(slot_start, dtype=np.intp)
        self.width = max(len(grp.coefficients(np.ones(1))[1]) for grp in groups) if groups else 1
        self.cache = {}
        self.step_synced, self.finish = bank_kernels.step_synced, bank_kernels.finish
        bank_kernels.warm()

    def coefficients(self, dt, per_group):
        """(a, c) for all modes at step dt from the groups' own (a, w): the same values."""
        if len(self.cache) >= _CACHE_ENTRIES:
            self.cache.clear()
        a = np.concatenate([ag for ag, _ in per_group]) if per_group else np.zeros(0)
        c = np.zeros((a.size, self.width))
        row = 0
        for ag, w in per_group:
            for k, wk in enumerate(w):
                c[row:row + ag.size, k] = wk
            row += ag.size
        self.cache[dt] = a, c
        return a, c


class JointBank:
    """Many joints, one call per message: `step(idx, t_ns, d) -> forces` (N or N·m)."""

    def __init__(self, models):
        models = list(models)
        if not models:
            raise ValueError("JointBank needs at least one joint model")
        for i, m in enumerate(models):
            if not isinstance(m, BushingModel):
                raise TypeError(f"joint {i}: expected a BushingModel, got {type(m).__name__}")
        self.models = tuple(models)
        n = self.n_joints = len(models)
        self.d_limit_m = np.array([displacement_limit(m) for m in models], dtype=float)
        self._slow = {i: BushingState(m) for i, m in enumerate(models) if m.extensions}
        for s in self._slow.values():
            s.d_limit_m = float("inf")  # the bank's own check (d_limit_m above) comes first
        self._slow_joint = np.zeros(n, dtype=bool)
        self._slow_joint[list(self._slow)] = True
        self._any_slow = bool(self._slow)

        groups = {}
        n_slots = 1
        for j, m in enumerate(models):
            if j in self._slow:
                continue
            slot = 0
            for term in m.terms:
                grp = groups.get(term.basis)
                if grp is None:
                    grp = groups[term.basis] = _Group(term.basis)
                grp.term_joint.append(j)
                grp.g_inf.append(term.relaxation.g_inf)
                grp.term_slot.append(slot)
                slot += 1
                for gk, tau in zip(term.relaxation.g, term.relaxation.tau):
                    grp.mode_joint.append(j)
                    grp.tau.append(tau)
                    grp.g.append(gk)
                    grp.mode_slot.append(slot)
                    slot += 1
            n_slots = max(n_slots, slot)
        self._groups = list(groups.values())
        for grp in self._groups:
            grp.freeze(n)
        # every group's states are a slice of one array: the compiled step sees them all
        sizes = [grp.tau.size for grp in self._groups]
        self._h = np.zeros(sum(sizes))
        self._mode_start = np.concatenate(([0], np.cumsum(sizes))).astype(np.intp)
        for grp, start, size in zip(self._groups, self._mode_start.tolist(), sizes):
            grp.h = self._h[start:start + size]
        self._n_slots = n_slots
        # -0.0 padding: adding it leaves every value, -0.0 included, as it is
        self._table = np.full((n_slots, n), -0.0)
        self._cache = {}
        self._started = np.zeros(n, dtype=bool)
        self._t_ns = np.zeros(n, dtype=np.int64)
        self._d = np.zeros(n)
        self._arange = np.arange(n)
        self._plans = {}   # idx bytes -> slice(None) (all joints in order) or None: checked
        # `step_all` serves banks without a per-joint Python path whose bases' array increments
        # cannot overflow part-way (polynomials, d|d|; sinh is evaluated in math)
        self._vector_only = not self._any_slow and all(
            isinstance(grp.basis, (Monomial, SignedSquare)) for grp in self._groups)
        self._fused = _Fused(self, models) if self._vector_only else None
        self._no_range = np.full(n, np.inf)           # step_all: no gate around it
        self._uncounted = np.zeros(n, dtype=np.int64)
        self.all_in_step = False    # `step_all` applies: every joint at one last stamp
        self.synced_ns = 0          # that stamp, where `all_in_step`

    # --- state ---------------------------------------------------------------------------
    @property
    def started(self) -> np.ndarray:
        """Per joint: has it had a sample since its last reset (read-only view)."""
        v = self._started.view()
        v.flags.writeable = False
        return v

    @property
    def last_stamp_ns(self) -> np.ndarray:
        """Per joint: stamp (ns) of its last sample; meaningful where `started` (read-only)."""
        v = self._t_ns.view()
        v.flags.writeable = False
        return v

    @property
    def displacement(self) -> np.ndarray:
        """Per joint: its last displacement (0 after a reset; read-only view)."""
        v = self._d.view()
        v.flags.writeable = False
        return v

    def reset(self, idx=None):
        """Forget the history of all joints, or of the joints `idx` (the next sample restarts)."""
        if idx is None:
            mask = np.ones(self.n_joints, dtype=bool)
        else:
            idx = self._indices(idx)
            mask = np.zeros(self.n_joints, dtype=bool)
            mask[idx] = True
        self._started[mask] = False
        self.all_in_step = False
        self._t_ns[mask] = 0
        self._d[mask] = 0.0
        for grp in self._groups:
            grp.h[mask[grp.mode_joint]] = 0.0
        for j in np.flatnonzero(mask & self._slow_joint).tolist():
            self._slow[j].reset()

    # --- stepping --------------------------------------------------------------------------
    def check(self, idx, t_ns, d) -> np.ndarray:
        """Bool mask (message order): True for the samples `step` would accept. No state change."""
        idx, ix, t_ns, d = self._message(idx, t_ns, d)
        return self._accepted(ix, t_ns, d)

    def step(self, idx, t_ns, d) -> np.ndarray:
        """Advance the joints `idx` to stamps `t_ns` (int ns) and displacements `d` (m or rad).

        Returns the forces in the order of `idx`. Joints not in `idx` keep their state.
        """
        idx, ix, t_ns, d = self._message(idx, t_ns, d)
        ok = self._accepted(ix, t_ns, d)
        if not ok.all():
            raise self._rejection(idx, t_ns, d, ok)
        n = self.n_joints
        first = ~self._started[ix]
        any_first = bool(first.any())
        full = idx.size == n
        dt_j = (t_ns - self._t_ns[ix]) * 1e-9
        d_new = self._d.copy()
        d_new[ix] = d
        if full and not any_first:
            adv_joints = None           # every joint advances: no gathering
        else:
            adv = np.zeros(n, dtype=bool)
            adv[idx[~first]] = True
            adv_joints = adv
        dt_adv = dt_j[~first] if any_first else dt_j
        uniform = dt_adv.size > 0 and bool((dt_adv == dt_adv[0]).all())
        dt_full = None
        if not uniform and dt_adv.size:
            dt_full = np.zeros(n)
            dt_full[idx] = dt_j
        try:
            f = self._forces(idx, ix, d, d_new, first, full, adv_joints, dt_adv, uniform,
                             dt_full)
            if self._any_slow:
                self._step_slow(idx, dt_j, d, first, f)
        except OverflowError:
            # a basis evaluated in math (sinh) overflowed part-way: no consistent state is
            # left for the joints of this message, so they start afresh
            self.reset(idx)
            err = NonFiniteForce(f"force overflowed for a joint of {idx.tolist()[:20]}: "
                                 "the message's joints were reset")
            err.rejected, err.forces = np.ones(idx.size, dtype=bool), np.full(idx.size, np.nan)
            raise err from None
        self._commit(idx, ix, t_ns, d_new, full)
        if not np.isfinite(f).all():
            self._non_finite(idx, f)
        return f

    def step_all(self, t_ns: int, d: np.ndarray) -> np.ndarray:
        """`step` for the common message: every joint, in joint order, at one stamp `t_ns`
        after the joints' common last one (`all_in_step`). Compiled loops (`bank_kernels`)
        with `step`'s float expressions, so bit-identical to it, without its per-message
        checks and gathers. None, nothing changed, where it does not apply (`all_in_step`
        false, a per-joint path, the sinh basis, some |d| beyond `d_limit_m`): then `step`
        answers (or refuses).
        """
        answer = self.step_synced(t_ns, d, self.d_limit_m, math.inf, self._no_range,
                                  self._uncounted)
        return None if answer is None else answer[0]

    def step_synced(self, t_ns: int, d, limit, speed_limit: float, calibrated, answered):
        """`step_all` and a node gate's rules for its message in one call: None, nothing
        changed, unless every |d| <= limit and every |d - last d| <= speed_limit * dt (limit,
        calibrated: per joint). Every finite force counts one in `answered` (per joint,
        int64). Returns (forces, whether some force is for |d| > calibrated)."""
        if not self.all_in_step or t_ns <= self.synced_ns:
            return None
        fz = self._fused
        d = np.ascontiguousarray(d, dtype=float)    # one compiled layout
        dt = (t_ns - self.synced_ns) * 1e-9
        coeffs = fz.cache.get(dt)
        if coeffs is None:
            coeffs = fz.coefficients(dt, self._cached(dt))
        a, c = coeffs
        f = np.empty(self.n_joints)
        r = fz.step_synced(d, self._d, self._t_ns, t_ns, limit, speed_limit, calibrated,
                           answered, fz.mode_joint, fz.mode_kind, fz.mode_power, a, c, self._h,
                           fz.crossing, fz.g, fz.slot_start, fz.slot_ref, fz.term_kind,
                           fz.term_power, fz.g_inf, f)
        if r == bank_kernels.REFUSED:
            return None
        if r < bank_kernels.REFUSED:
            r = self._finish_crossing(fz, t_ns, d, a, c, -2 - r, calibrated, answered, f)
        self.synced_ns = t_ns
        if r & bank_kernels.NON_FINITE:
            self._non_finite(self._arange, f)
        return f, bool(r & bank_kernels.BEYOND)

    def _finish_crossing(self, fz, t_ns, d, a, c, n_cross, calibrated, answered, f):
        """d|d| modes whose step crosses zero: the basis's own split step, as its
        `increment_array` patches them; then the forces."""
        d_old, h = self._d, self._h
        for m in fz.crossing[:n_cross].tolist():
            j = int(fz.mode_joint[m])
            h[m] = a[m] * h[m] + SignedSquare._crossing(float(d_old[j]), float(d[j]),
                                                        float(c[m, 2]))
        return fz.finish(d, d_old, self._t_ns, t_ns, h, fz.g, fz.slot_start, fz.slot_ref,
                         fz.term_kind, fz.term_power, fz.g_inf, calibrated, answered, f)

    def _non_finite(self, idx, f):
        """Reset the joints whose force is not finite and raise NonFiniteForce (the message's
        forces, NaN for those; the other joints did advance)."""
        bad = ~np.isfinite(f)
        self.reset(idx[bad])
        f[bad] = np.nan
        err = NonFiniteForce(f"non-finite force for joint(s) {idx[bad].tolist()}: "
                             "their history was reset")
        err.rejected, err.forces = bad, f
        raise err

    def _commit(self, idx, ix, t_ns, d_new, full):
        self._d = d_new
        self._t_ns[ix] = t_ns
        self._started[ix] = True
        if full and self._vector_only and (t_ns == t_ns[0]).all():
            self.all_in_step, self.synced_ns = True, int(t_ns[0])
        elif self.all_in_step:
            self.all_in_step = False

    def _forces(self, idx, ix, d, d_new, first, full, adv_joints, dt_adv, uniform, dt_full):
        """Advance the fast-path modes of the message's joints; their forces in idx order."""
        n = self.n_joints
        any_first = dt_adv.size < idx.size
        coeffs = self._cached(float(dt_adv[0])) if uniform else None
        d_old = self._d
        table = self._table
        flat = table.reshape(-1)
        first_joint = self._first_mask(idx, first) if any_first else None
        present = None
        if not full:
            present = np.zeros(n, dtype=bool)
            present[idx] = True
        for gi, grp in enumerate(self._groups):
            basis = grp.basis
            mj = grp.mode_joint
            if mj.size and dt_adv.size:
                sel = None if adv_joints is None else np.flatnonzero(adv_joints[mj])
                if sel is None:
                    a, w = coeffs[gi] if uniform else grp.coefficients(dt_full[mj] / grp.tau)
                    grp.h[:] = a * grp.h + basis.increment_array(d_old[mj], d_new[mj], w)
                elif sel.size:
                    ms = mj[sel]
                    if uniform:
                        a, w = coeffs[gi]
                        a = a[sel]
                        w = [c[sel] for c in w]
                    else:
                        a, w = grp.coefficients(dt_full[ms] / grp.tau[sel])
                    grp.h[sel] = a * grp.h[sel] + basis.increment_array(d_old[ms], d_new[ms], w)
            if any_first and mj.size:
                fsel = np.flatnonzero(first_joint[mj])
                if fsel.size:
                    grp.h[fsel] = basis.value(d_new[mj[fsel]])
            # force terms of the joints in this message
            if present is None:
                flat[grp.mode_pos] = grp.g * grp.h
                flat[grp.term_pos] = grp.g_inf * basis.value(d_new[grp.term_joint])
            else:
                ms = np.flatnonzero(present[mj])
                flat[grp.mode_pos[ms]] = grp.g[ms] * grp.h[ms]
                ts = np.flatnonzero(present[grp.term_joint])
                flat[grp.term_pos[ts]] = grp.g_inf[ts] * basis.value(d_new[grp.term_joint[ts]])
        rows = table if isinstance(ix, slice) else table[:, idx]
        f = 0.0 * d
        for s in range(self._n_slots):
            f = f + rows[s]
        return f

    def _step_slow(self, idx, dt_j, d, first, f):
        """Joints with family members: their own BushingState, one by one (the slower path)."""
        for pos in np.flatnonzero(self._slow_joint[idx]).tolist():
            state = self._slow[int(idx[pos])]
            dt = 0.0 if first[pos] else float(dt_j[pos])
            try:
                f[pos] = state.step_dt(dt, float(d[pos]))
            except NonFiniteForce:
                f[pos] = np.nan  # the state has reset itself; reported with the others below

    def _first_mask(self, idx, first):
        m = np.zeros(self.n_joints, dtype=bool)
        m[idx[first]] = True
        return m

    def _cached(self, dt: float):
        hit = self._cache.get(dt)
        if hit is None:
            if len(self._cache) >= _CACHE_ENTRIES:
                self._cache.clear()
            hit = self._cache[dt] = [grp.coefficients(dt / grp.tau) for grp in self._groups]
        return hit

    # --- input checks --------------------------------------------------------------------
    def _indices(self, idx):
        idx = np.asarray(idx)
        if idx.ndim != 1 or (idx.size and idx.dtype.kind not in "iu"):
            raise ValueError("joint indices must be a 1-D integer array")
        idx = idx.astype(np.intp, copy=False)
        key = idx.tobytes()
        if key in self._plans:     # a message layout seen before: already checked
            return idx
        if idx.size:
            # one pass: negative (bincount refuses), too large (longer counts), repeated
            try:
                counts = np.bincount(idx, minlength=self.n_joints)
            except ValueError:
                counts = None
            if counts is None or counts.size > self.n_joints:
                raise ValueError(f"joint index out of range 0..{self.n_joints - 1}: "
                                 f"{idx.tolist()[:20]}")
            if counts.max() > 1:
                raise ValueError(f"a joint appears twice in one message: "
                                 f"{np.flatnonzero(counts > 1).tolist()[:20]}")
        if len(self._plans) >= _PLAN_ENTRIES:
            self._plans.clear()
        # every joint in joint order: gathers and scatters become views (a slice)
        identity = idx.size == self.n_joints and bool((idx == self._arange).all())
        self._plans[key] = slice(None) if identity else None
        return idx

    def _message(self, idx, t_ns, d):
        """(idx, ix, t_ns, d) checked; ix indexes the joints (a slice when idx is all of them
        in order, else idx)."""
        idx = self._indices(idx)
        ix = self._plans.get(idx.tobytes())
        ix = idx if ix is None else ix
        t_ns = np.asarray(t_ns)
        if t_ns.shape != idx.shape or (t_ns.size and t_ns.dtype.kind not in "iu"):
            raise ValueError("t_ns must be integer nanoseconds, one per joint index")
        t_ns = t_ns.astype(np.int64, copy=False)
        d = np.asarray(d, dtype=float)
        if d.shape != idx.shape:
            raise ValueError("d must hold one displacement per joint index")
        return idx, ix, t_ns, d

    def _accepted(self, ix, t_ns, d):
        ok = np.abs(d) <= self.d_limit_m[ix]     # False for NaN and inf too
        ok &= ~self._started[ix] | (t_ns > self._t_ns[ix])
        return ok

    def _rejection(self, idx, t_ns, d, ok):
        pos = int(np.flatnonzero(~ok)[0])
        j = int(idx[pos])
        if not np.abs(d[pos]) <= self.d_limit_m[j]:
            why = (f"displacement {float(d[pos])!r} is non-finite or beyond the limit "
                   f"{self.d_limit_m[j]:g}")
        else:
            why = f"stamp {int(t_ns[pos])} ns is not after the last one ({int(self._t_ns[j])} ns)"
        err = SampleRejected(f"joint {j}: {why} ({int((~ok).sum())} sample(s) refused, "
                             "no joint advanced)")
        err.rejected = ~ok
        return err
