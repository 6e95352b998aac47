"""|K*| and delta of measured sine tests, beside the model's prediction for the same test.

A sine test (rig kind `sine`) is: rest at 0, an optional ramp to the static offset d0 and a
hold there, then `cycles` cycles of d0 + A sin(2 pi f t). Its metadata gives `frequency_hz`,
`amplitude_m`, `offset_m`, `cycles` and `sine_start_s` (from the test's first sample); a log
without them (a real rig's bag) has the sine found from the displacement signal.

The first cycles carry the start-up transient of the relaxation modes and are skipped
(`default_skip`); each remaining whole cycle gives one K* (first-harmonic fit with drift terms,
`harmonic.estimate_stiffness`), and the cycle-to-cycle scatter gives the uncertainty.
"""

import math
from dataclasses import dataclass

import numpy as np

from ..errors import BadInput
from ..logs.records import TestRecord
from ..model.pipkin_rogers import BushingModel
from . import linearised, simulated
from .harmonic import StiffnessEstimate, estimate_stiffness

MIN_SIM_SAMPLES_PER_CYCLE = 16


def default_skip(cycles: int) -> int:
    """Start-up cycles left out: a fifth of them, at least one."""
    return max(1, int(math.ceil(0.2 * cycles)))


def sine_tests(tests) -> list:
    return [t for t in tests if t.kind == "sine"]


def _number(meta, key):
    v = meta.get(key)
    try:
        v = float(v)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) else None


@dataclass
class SineLayout:
    """Where the sine of a test is, in seconds from the test's first sample."""

    t_start_s: float
    frequency_hz: float
    cycles: int
    offset_m: float
    from_metadata: bool


def locate_sine(rec: TestRecord) -> SineLayout:
    """The sine's start, frequency and whole cycles, from metadata or from the signal."""
    name = _name(rec)
    t = rec.t
    if len(t) < 4:
        raise BadInput(f"{name}: {len(t)} samples, too few for a sine test")
    fr = _number(rec.meta, "frequency_hz")
    start = _number(rec.meta, "sine_start_s")
    cycles = _number(rec.meta, "cycles")
    offset = _number(rec.meta, "offset_m")
    if fr is not None and not fr > 0:
        raise BadInput(f"{name}: metadata 'frequency_hz' must be > 0, "
                       f"got {rec.meta['frequency_hz']!r}")
    if fr is not None and start is not None and cycles is not None:
        return SineLayout(start, fr, int(math.floor(cycles + 1e-6)),
                          offset if offset is not None else 0.0, True)
    return _detect(rec, fr, name)


def _detect(rec, fr, name) -> SineLayout:
    """Sine found from d alone: the last run of motion about the final static level.

    The offset is the median of d over the last band of samples within the oscillation; the
    sine starts at the first sample after the hold there that leaves the offset by more than
    5 % of the amplitude, and the frequency (when not given) comes from its crossings of the
    offset.
    """
    t, d = rec.t, np.asarray(rec.d, dtype=float)
    # The sine ends where d last crosses its centre before a ramp back (or the record ends).
    level = np.median(d[len(d) // 2:])
    spread = np.percentile(np.abs(d - level), 95)
    if not spread > 0:
        raise BadInput(f"{name}: the displacement does not oscillate: not a sine test")
    band = np.abs(d - level) <= 1.2 * spread
    i_end = len(d) - 1
    while i_end > 0 and not band[i_end]:
        i_end -= 1
    i_band = i_end
    while i_band > 0 and band[i_band - 1]:
        i_band -= 1
    seg = slice(i_band, i_end + 1)
    offset = float(np.median(d[seg]))
    amp = float(np.percentile(np.abs(d[seg] - offset), 99))
    moving = np.abs(d[seg] - offset) > 0.05 * amp
    idx = np.nonzero(moving)[0]
    still = np.nonzero(~moving)[0]
    if idx.size < 4:
        raise BadInput(f"{name}: no sine found in the displacement signal")
    # skip a ramp into the band: first still sample, then the first moving one after it
    first_still = still[0] if still.size else 0
    after = idx[idx > first_still]
    i0 = i_band + int(after[0] if after.size else idx[0])
    x = d[i0:i_end + 1] - offset
    up = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    if fr is None:
        if up.size < 2:
            raise BadInput(f"{name}: fewer than 2 cycles of motion found in the displacement")
        tt = t[i0:i_end + 1]
        fr = (up.size - 1) / (tt[up[-1]] - tt[up[0]])
    t0 = t[i0] - math.asin(0.05) / (2.0 * math.pi * fr)
    cycles = int(math.floor((t[i_end] - t0) * fr + 0.25))
    return SineLayout(float(t0), float(fr), cycles, offset, False)


def _name(rec: TestRecord) -> str:
    return f"{rec.source}: test {rec.id}" if rec.source else f"test {rec.id}"


def analyse_test(rec: TestRecord, skip_cycles: int | None = None) -> StiffnessEstimate:
    """Measured K*, delta of one sine test over its steady cycles (BadInput when too short)."""
    lay = locate_sine(rec)
    skip = default_skip(lay.cycles) if skip_cycles is None else int(skip_cycles)
    return estimate_stiffness(rec.t, rec.d, rec.f, lay.frequency_hz, lay.t_start_s,
                              lay.cycles, skip, name=_name(rec))


def analyse_tests(tests, source: str = "log", skip_cycles: int | None = None) -> list:
    """[(record, estimate)] for every sine test; BadInput when there is none."""
    sines = sine_tests(tests)
    if not sines:
        raise BadInput(f"{source}: no sine tests (kinds found: "
                       f"{', '.join(sorted({t.kind for t in tests})) or 'none'})")
    return [(rec, analyse_test(rec, skip_cycles)) for rec in sines]


def prediction_method(model: BushingModel) -> str:
    """'harmonic' (closed form) for viscoelastic terms alone, else 'simulation'."""
    material = simulated.material_model(model)
    return "simulation" if material.extensions else "harmonic"


def predict(model: BushingModel, frequency_hz: float, amplitude_m: float, offset_m: float,
            dt_s: float | None = None) -> complex:
    """The model's first-harmonic K* (N/m) for the same (f, A, d0) and sampling as a test."""
    if prediction_method(model) == "harmonic":
        return complex(linearised.harmonic_stiffness(model, frequency_hz, amplitude_m, offset_m,
                                                     dt_s=dt_s))
    n = MIN_SIM_SAMPLES_PER_CYCLE
    if dt_s:
        n = max(n, int(round(1.0 / (frequency_hz * dt_s))))
    return simulated.steady_sine_response(model, frequency_hz, amplitude_m, offset_m,
                                          samples_per_cycle=n, start="relaxed").k_star


def sample_period_s(rec: TestRecord) -> float:
    return float(np.median(np.diff(rec.t_ns))) * 1e-9
