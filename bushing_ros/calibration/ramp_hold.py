"""Rise time and hold start of a ramp-hold test, from the recorded displacement.

The paper's T* is "the time where the displacement rate changes from constant to zero"; a real
actuator's corner is not where the program put it, so both corners are found from the samples:
the ramp line through the 10 % and 90 % crossings of the hold level, extended to 0 and to the
hold level. For an ideal linear ramp this is exact whatever the sampling; it is insensitive to
load-cell noise (it uses displacement only) and to a little displacement noise.
"""

from dataclasses import dataclass

import numpy as np

from ..errors import BadInput


@dataclass(frozen=True)
class RampHoldTiming:
    amplitude_m: float
    ramp_start_s: float       # from the test's first sample
    hold_start_s: float       # t-hat = 0

    @property
    def rise_time_s(self) -> float:
        return self.hold_start_s - self.ramp_start_s


def _crossing(t, d, level):
    """First time the signal reaches `level` (linear interpolation between samples)."""
    idx = np.flatnonzero(d >= level)
    if idx.size == 0:
        return None
    i = int(idx[0])
    if i == 0:
        return float(t[0])
    d0, d1 = d[i - 1], d[i]
    return float(t[i - 1] + (level - d0) / (d1 - d0) * (t[i] - t[i - 1]))


def ramp_hold_timing(test) -> RampHoldTiming:
    """Find amplitude, ramp start and hold start of one ramp-hold test (BadInput if none)."""
    t_ns, d = test.displacement_samples()   # two clocks: the displacement's own samples
    t, d = (t_ns - test.t_ns[0]) * 1e-9, np.asarray(d, dtype=float)
    if len(t) < 8:
        raise BadInput(f"{test.source}: test '{test.id}': too few samples for a ramp-hold")
    sign = 1.0 if d[np.argmax(np.abs(d))] >= 0 else -1.0
    x = sign * d
    tail = x[len(x) // 2:]
    level = float(np.median(tail))
    if not level > 0:
        raise BadInput(f"{test.source}: test '{test.id}': no hold found in the displacement")
    t10, t90 = _crossing(t, x, 0.1 * level), _crossing(t, x, 0.9 * level)
    if t10 is None or t90 is None or not t90 >= t10:
        raise BadInput(f"{test.source}: test '{test.id}': no ramp found in the displacement")
    slope_time = (t90 - t10) / 0.8            # time to go from 0 to the hold level
    return RampHoldTiming(sign * level, t10 - 0.1 * slope_time, t90 + 0.1 * slope_time)
