"""The Pipkin-Rogers bushing model (paper Eq. 2, 13, 16, 18, 19) and its exact recursive update.

    F(t) = sum_n [ g_n_inf f_n(d(t)) + sum_k g_nk h_nk(t) ],
    h_nk(t) = int_0^t exp(-(t-s)/tau_nk) d/ds f_n(d(s)) ds,

which is Eq. 18 with R(d, t) = sum_n f_n(d) (g_n_inf + sum_k g_nk exp(-t/tau_nk)) and R(0, t) = 0.
Each h_nk is a state variable; over a step with linear displacement

    h(t + dt) = exp(-dt/tau) h(t) + I(d0, d1, dt/tau)      (I exact: see basis.py).

So the model is exact for piecewise-linear displacement at any step size, and with a constant
step each mode is a first-order linear filter of its increments (`scipy.signal.lfilter`).
Units inside: metres, newtons, seconds.
"""

import functools
from dataclasses import dataclass, field
from math import exp

import numpy as np
from scipy.signal import lfilter

from .basis import PAPER_BASIS, get_basis
from .exact_kernels import decay
from .sample_guard import NonFiniteForce, SampleRejected, displacement_limit

_INF = float("inf")


@dataclass(frozen=True)
class PronySeries:
    """G(t) = g_inf + sum_k g_k exp(-t / tau_k)  (N per unit of the basis function, SI)."""

    g_inf: float
    g: tuple = ()
    tau: tuple = ()

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        out = self.g_inf + 0.0 * t
        for gk, tk in zip(self.g, self.tau):
            out = out + gk * np.exp(-t / tk)
        return out

    @property
    def instantaneous(self) -> float:
        return self.g_inf + sum(self.g)


@dataclass(frozen=True)
class ViscoelasticTerm:
    """One basis function f_n with its relaxation function G_n."""

    basis_name: str
    relaxation: PronySeries
    law: object = None  # a basis with parameters of its own (basis.SinhLaw), else None

    @property
    def basis(self):
        return self.law if self.law is not None else get_basis(self.basis_name)


@dataclass(frozen=True)
class BushingModel:
    """A bushing model: the separable viscoelastic terms plus optional extensions (issue 5)."""

    terms: tuple
    calibrated_range_m: float = 8e-3
    extensions: dict = field(default_factory=dict)

    def relaxation_function(self, d, t):
        """R(d, t) = sum_n f_n(d) G_n(t): force at t after a step of size d at 0 (N)."""
        d = np.asarray(d, dtype=float)
        out = 0.0 * d * np.asarray(t, dtype=float)
        for term in self.terms:
            out = out + term.basis.value(d) * term.relaxation(t)
        return out

    def equilibrium_force(self, d):
        """Fully relaxed force sum_n g_n_inf f_n(d) (N)."""
        d = np.asarray(d, dtype=float)
        out = 0.0 * d
        for term in self.terms:
            out = out + term.relaxation.g_inf * term.basis.value(d)
        return out

    @property
    def n_modes(self) -> int:
        return sum(len(t.relaxation.tau) for t in self.terms)


def paper_model(c1=(1.6222, 0.0586, 0.1860), tau1=(33.9885, 2.8163),
                c3=(2.0179, 0.1994, 0.2814), tau3=(38.3531, 1.4039)) -> BushingModel:
    """The paper's Table 2 model, converted from its mm/N units to SI."""
    s1, s3 = get_basis("d").unit_scale(1000.0), get_basis("d3").unit_scale(1000.0)
    return BushingModel(terms=(
        ViscoelasticTerm("d", PronySeries(c1[0] * s1, tuple(c * s1 for c in c1[1:]), tuple(tau1))),
        ViscoelasticTerm("d3", PronySeries(c3[0] * s3, tuple(c * s3 for c in c3[1:]),
                                           tuple(tau3))),
    ))


assert PAPER_BASIS == ("d", "d3")


class _ModeCoefficients:
    """Cache of exp(-dt/tau) and the increment weights of every mode, keyed by dt.

    Stamps i/fs in floating point give a handful of distinct steps, so a small cache makes the
    per-sample path pure float arithmetic; it is bounded so that random steps cannot grow it.
    """

    MAX_ENTRIES = 256

    def __init__(self, model: BushingModel):
        self._model = model
        self._cache = {}

    def get(self, dt: float):
        hit = self._cache.get(dt)
        if hit is None:
            if len(self._cache) >= self.MAX_ENTRIES:
                self._cache.clear()
            hit = self._cache[dt] = _coefficients(self._model, dt)
        return hit


def _coefficients(model: BushingModel, dt):
    """exp(-dt/tau) and increment weights for each mode, as floats (dt scalar) or arrays."""
    scalar = np.ndim(dt) == 0
    decays, weights = [], []
    for term in model.terms:
        tdec, tw = [], []
        for tau in term.relaxation.tau:
            x = np.asarray(dt, dtype=float) / tau
            a = decay(x)
            w = term.basis.increment_coefficients(x)
            if scalar:
                a = float(a)
                w = [float(c) for c in w]
            tdec.append(a)
            tw.append(w)
        decays.append(tdec)
        weights.append(tw)
    return decays, weights


def _output_plan(model: BushingModel):
    """Per term (g_inf, basis, g): looked up once per state, not on every sample."""
    return [(t.relaxation.g_inf, t.basis, t.relaxation.g) for t in model.terms]


def _output(plan, d, states):
    """Force from displacement and hereditary states; one expression for floats and arrays."""
    f_total = 0.0 * d
    for (g_inf, basis, g), hs in zip(plan, states):
        f_total = f_total + g_inf * basis.value(d)
        for gk, h in zip(g, hs):
            f_total = f_total + gk * h
    return f_total


def _guarded_record(method):
    """The batch form of the step's guard: refuse a bad record whole, before any change."""

    @functools.wraps(method)
    def run(self, t_or_dt, d):
        d_arr = np.asarray(d, dtype=float)
        bad = ~(np.abs(d_arr) <= self.d_limit_m)
        if bad.any():
            i = int(np.flatnonzero(bad.reshape(-1))[0])
            raise SampleRejected(f"displacement [{i}] = {d_arr.reshape(-1)[i]!r} is non-finite "
                                 f"or beyond the limit {self.d_limit_m:g} (|d| <= d_limit_m)")
        x = np.asarray(t_or_dt, dtype=float).reshape(-1)
        if method.__name__ == "simulate":   # absolute times: finite and increasing
            steps = np.diff(x) if self.t is None else np.diff(np.concatenate(([self.t], x)))
            if x.size and not (np.isfinite(x).all() and (steps > 0.0).all()):
                raise SampleRejected("time must be finite and increase strictly")
        else:                               # steps: dt[0] only starts a fresh history
            steps = x[1:] if self.t is None else x
            if not ((steps > 0.0) & (steps < _INF)).all():
                raise SampleRejected("time steps must be positive and finite")
        f = method(self, t_or_dt, d)
        if not np.isfinite(f).all():
            self.reset()
            raise NonFiniteForce("non-finite force in the record: the material history was "
                                 "reset")
        return f

    return run


class BushingState:
    """The recursive integrator: a specimen with a memory.

    `step(t, d)` takes one sample (time in s, displacement in m) and returns the force in N.
    The first sample after `reset()` starts the history: the specimen is taken to have been at
    rest at d = 0 before it (R(0, t) = 0), so a non-zero first sample is a step from zero.
    `step_dt(dt, d)` is the same with the time step given directly (the node uses it with
    dt from integer nanosecond stamps, which keeps full precision at large absolute times).

    Guarded (sample_guard.py): a non-finite displacement or one beyond `d_limit_m`, a time or
    step that is not finite and increasing, raises `SampleRejected` with the state untouched;
    a non-finite force resets the state and raises `NonFiniteForce`. The batch paths refuse a
    record with any such sample before touching the state.
    """

    def __init__(self, model: BushingModel):
        self.model = model
        self._coeffs = _ModeCoefficients(model)
        self.d_limit_m = displacement_limit(model)
        self._plan = _output_plan(model)
        ext = model.extensions
        self._shift = ext.get("amplitude_dependent_relaxation")
        self._mullins = ext.get("mullins")
        self._friction = ext.get("friction")
        self._drift = ext.get("sensor_drift")
        # members acting after the viscoelastic force; None keeps the paper's path untouched
        self._post = bool(self._mullins or self._friction or self._drift)
        self._shift_modes = [(term.basis, tuple(term.relaxation.tau))
                             for term in model.terms] if self._shift else None
        self.reset()

    def reset(self):
        self.t = None
        self.t_first = 0.0
        self.d = 0.0
        self.h = [[0.0] * len(term.relaxation.tau) for term in self.model.terms]
        self.d_max = 0.0            # Mullins memory: largest |d| since reset
        self.friction_force = 0.0   # Dahl element state (N)
        self.material_force = 0.0   # last force without the instrument members (N)

    @property
    def started(self) -> bool:
        return self.t is not None

    def step(self, t: float, d: float) -> float:
        if not abs(d) <= self.d_limit_m:
            self._refuse(d)
        if self.t is None:
            if not abs(t) < _INF:
                raise SampleRejected(f"time must be finite, got {t!r}")
            self.t = self.t_first = float(t)
            return self._checked(self._first(float(d)))
        dt = float(t) - self.t
        if not 0.0 < dt < _INF:
            raise SampleRejected(f"time must increase: t={t!r} after {self.t!r}")
        self.t = float(t)
        return self._checked(self._advance(dt, float(d)))

    def step_dt(self, dt: float, d: float) -> float:
        """Advance by dt > 0 (the first call after reset only starts the history)."""
        if not abs(d) <= self.d_limit_m:
            self._refuse(d)
        if self.t is None:
            self.t = self.t_first = 0.0
            return self._checked(self._first(float(d)))
        if not 0.0 < dt < _INF:
            raise SampleRejected(f"time step must be positive and finite, got {dt!r}")
        self.t += dt
        f = self._advance(float(dt), float(d))
        if f - f == 0.0:  # finite: inline, this is the per-sample hot path
            return f
        return self._checked(f)

    def _refuse(self, d):
        raise SampleRejected(f"displacement {d!r} is non-finite or beyond the limit "
                             f"{self.d_limit_m:g} (|d| <= d_limit_m)")

    def _checked(self, f):
        """f if finite; else reset (the memory holds inf/NaN) and raise NonFiniteForce."""
        if f - f == 0.0:
            return f
        self.reset()
        raise NonFiniteForce(f"non-finite force {f!r}: the material history was reset")

    def _first(self, d: float) -> float:
        # A jump from rest at 0 to d: the step response R(d, 0) (the dt -> 0 limit of a ramp).
        for ti, term in enumerate(self.model.terms):
            f1 = term.basis.value(d)
            self.h[ti] = [f1 for _ in term.relaxation.tau]
        self.d = d
        f = _output(self._plan, d, self.h)
        return self._members(0.0, d, f) if self._post else f

    def _advance(self, dt: float, d1: float) -> float:
        d0 = self.d
        if self._shift is None:
            decays, weights = self._coeffs.get(dt)
            for ti, term in enumerate(self.model.terms):
                basis = term.basis
                hs = self.h[ti]
                for k in range(len(hs)):
                    hs[k] = decays[ti][k] * hs[k] + basis.increment(d0, d1, weights[ti][k])
        else:
            self._advance_reduced(self._shift.reduced_step(dt, d0, d1), d0, d1)
        self.d = d1
        f = _output(self._plan, d1, self.h)
        return self._members(d0, d1, f) if self._post else f

    def _advance_reduced(self, dpsi: float, d0: float, d1: float):
        """Prony modes over a reduced-time step dpsi (shift factor): weights fresh every step."""
        if d1 == d0:  # a hold: no increment, only the decay
            for hs, (_, taus) in zip(self.h, self._shift_modes):
                for k, tau in enumerate(taus):
                    hs[k] = exp(-dpsi / tau) * hs[k]
            return
        for hs, (basis, taus) in zip(self.h, self._shift_modes):
            basis.advance_reduced(hs, taus, d0, d1, dpsi)

    def _members(self, d0: float, d1: float, f: float) -> float:
        """Mullins, friction, then the instrument, on one sample (floats)."""
        if self._mullins is not None:
            a1 = abs(d1)
            if a1 > self.d_max:
                self.d_max = a1
            f = f * self._mullins.eta_scalar(d1, self.d_max)
        if self._friction is not None:
            self.friction_force = self._friction.advance(self.friction_force, d0, d1)
            f = f + self.friction_force
        self.material_force = f
        if self._drift is not None:
            f = self._drift.apply(self.t - self.t_first, f)
        return f

    @_guarded_record
    def simulate(self, t, d) -> np.ndarray:
        """Run a whole record from the current state; returns forces (N) at every sample.

        Bit-identical to calling `step` sample by sample. A constant step is vectorised
        (one `lfilter` per mode); a variable step computes the weights vectorised and runs the
        scalar recurrence in a loop.
        """
        t = np.asarray(t, dtype=float)
        d = np.asarray(d, dtype=float)
        if t.shape != d.shape or t.ndim != 1:
            raise ValueError("t and d must be 1-D arrays of equal length")
        if t.size == 0:
            return np.empty(0)
        if self.t is None:
            f0 = self.step(t[0], d[0])
            rest = self.simulate(t[1:], d[1:]) if t.size > 1 else np.empty(0)
            return np.concatenate(([f0], rest))
        dt = np.diff(np.concatenate(([self.t], t)))
        out = self.simulate_dt(dt, d)
        self.t = float(t[-1])
        return out

    @_guarded_record
    def simulate_dt(self, dt, d) -> np.ndarray:
        """Like `simulate`, with the steps dt[i] = t[i] - t[i-1] given (dt[0] from the state)."""
        dt = np.asarray(dt, dtype=float)
        d = np.asarray(d, dtype=float)
        if dt.size == 0:
            return np.empty(0)
        if self.t is None:
            f0 = self.step_dt(0.0, d[0])
            rest = self.simulate_dt(dt[1:], d[1:])
            return np.concatenate(([f0], rest))
        if not np.all(dt > 0.0):
            raise ValueError("time must increase strictly between samples")
        if self._shift is not None:
            # reduced-time weights change every sample: the scalar step is the batch path
            return np.array([self.step_dt(step, di) for step, di in zip(dt.tolist(), d.tolist())])
        d0 = np.concatenate(([self.d], d[:-1]))
        constant = bool(np.all(dt == dt[0]))
        if constant:
            decays, weights = self._coeffs.get(float(dt[0]))
        else:
            decays, weights = _coefficients(self.model, dt)
        states = []
        for ti, term in enumerate(self.model.terms):
            basis = term.basis
            hs_out = []
            for k in range(len(term.relaxation.tau)):
                inc = basis.increment_array(d0, d, weights[ti][k])
                h_prev = self.h[ti][k]
                if constant:
                    a = decays[ti][k]
                    h, _ = lfilter([1.0], [1.0, -a], inc, zi=[a * h_prev])
                else:
                    h = _scan(decays[ti][k], inc, h_prev)
                self.h[ti][k] = float(h[-1])
                hs_out.append(h)
            states.append(hs_out)
        t_end = self.t
        elapsed = []
        for step in dt.tolist():  # the same sum as repeated step_dt calls
            t_end += step
            elapsed.append(t_end - self.t_first)
        self.t = t_end
        self.d = float(d[-1])
        f = _output(self._plan, d, states)
        return self._members_array(d0, d, f, elapsed) if self._post else f

    def _members_array(self, d0, d1, f, elapsed):
        """`_members` over a record: the same float operations, sample by sample."""
        if self._mullins is not None:
            d_max = np.maximum.accumulate(np.concatenate(([self.d_max], np.abs(d1))))[1:]
            eta = self._mullins.eta_scalar
            f = f * np.array([eta(a, b) for a, b in zip(d1.tolist(), d_max.tolist())])
            self.d_max = float(d_max[-1])
        if self._friction is not None:
            advance = self._friction.advance
            ff = self.friction_force
            out = []
            for a, b in zip(d0.tolist(), d1.tolist()):
                ff = advance(ff, a, b)
                out.append(ff)
            self.friction_force = ff
            f = f + np.array(out)
        self.material_force = float(f[-1])
        if self._drift is not None:
            f = self._drift.apply(np.array(elapsed), f)
        return f


def _scan(a, inc, h_prev):
    """h[i] = a[i] h[i-1] + inc[i], the same float operations as the scalar step."""
    out = np.empty(len(inc))
    h = h_prev
    for i, (ai, ii) in enumerate(zip(a.tolist(), inc.tolist())):
        h = ai * h + ii
        out[i] = h
    return out


def simulate(model: BushingModel, t, d) -> np.ndarray:
    """Force history (N) of a fresh specimen for displacement samples d (m) at times t (s)."""
    return BushingState(model).simulate(t, d)
