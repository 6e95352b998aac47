"""The range a calibration covers, from the tests it was calibrated on, and which data-sheet
cells leave it.

- displacement: the lowest and highest displacement reached; a cell needs d0 - A and d0 + A in it;
- frequency: from 1/(2 pi T) with T the longest test (slower than that, no test saw the
  relaxation finish) up to the fastest excitation (`fastest_half_cycle_hz`): the signal is cut
  into monotone moves at its reversals, and each move's 10-90 % transition time is read as that
  of a sine's half cycle (f exactly for a sine, 0.369/T* for a ramp of rise time T*, the
  fundamental for a triangle; a preload ramp before a sine is a slower move of its own).
Without the calibration's records, the params file's `calibrated_range` (|d|) is all there is.
"""

from dataclasses import dataclass

import numpy as np

OUTSIDE_KINDS = ("displacement_above", "displacement_below", "frequency_above",
                 "frequency_below")

# A move must reverse by this fraction of the test's displacement span, and by NOISE_BAND times
# the median |second difference| of d (1.65 sigma for white noise, ~0 on a smooth signal: 16
# sigma clears the spread of noise about a hold), to count as a reversal.
REVERSAL_FRACTION = 1e-3
NOISE_BAND = 10.0
# Phase a sine's half cycle (-cos, 0..pi) spends between 10 % and 90 % of its excursion.
SINE_10_90_RAD = np.pi - 2.0 * np.arccos(0.8)


def reversals(d, band):
    """Indices of the turning points of d (each the last sample of its extreme) with a hysteresis
    band: a reversal counts once d has come back by more than `band`. Starts with 0; ends with
    the last extreme."""
    turns, direction, ext = [0], 0, 0
    for i in range(1, len(d)):
        x = d[i]
        if direction == 0:
            if abs(x - d[0]) > band:
                direction, ext = (1 if x > d[0] else -1), i
        elif direction * (x - d[ext]) >= 0:
            ext = i
        elif direction * (d[ext] - x) > band:
            turns.append(ext)
            direction, ext = -direction, i
    if direction != 0:
        turns.append(ext)
    return turns


def _crossing_time(t, d, i0, i1, level, sign):
    seg = sign * (d[i0:i1 + 1] - level)
    k = int(np.argmax(seg >= 0))
    if k == 0:
        return float(t[i0])
    a, b = seg[k - 1], seg[k]   # a < 0 <= b: linear interpolation between the two samples
    return float(t[i0 + k - 1] + (t[i0 + k] - t[i0 + k - 1]) * (-a) / (b - a))


def fastest_half_cycle_hz(t, d) -> float:
    """The frequency of the sine whose half cycle moves as fast (10-90 %) as the fastest
    monotone move of the record (0 for a record that does not move). Moves between two
    reversals count where there are any (oscillations); else the whole record's (a ramp)."""
    t, d = np.asarray(t, dtype=float), np.asarray(d, dtype=float)
    span = float(d.max() - d.min()) if d.size else 0.0
    if not span > 0:
        return 0.0
    band = REVERSAL_FRACTION * span
    if d.size > 2:
        band = max(band, NOISE_BAND * float(np.median(np.abs(np.diff(d, 2)))))
    turns = reversals(d, band)
    moves = list(zip(turns[:-1], turns[1:]))
    if len(moves) > 2:
        # the first and last moves may be cut short (a sine starting at its mean): moves
        # between two reversals say it exactly
        moves = moves[1:-1]
    best = 0.0
    for i0, i1 in moves:
        d0, d1 = d[i0], d[i1]
        sign = 1.0 if d1 > d0 else -1.0
        t10 = _crossing_time(t, d, i0, i1, d0 + 0.1 * (d1 - d0), sign)
        t90 = _crossing_time(t, d, i0, i1, d0 + 0.9 * (d1 - d0), sign)
        if t90 > t10:
            best = max(best, SINE_10_90_RAD / (2.0 * np.pi * (t90 - t10)))
    return best


@dataclass
class CalibratedRange:
    d_min_m: float
    d_max_m: float
    f_min_hz: float | None = None
    f_max_hz: float | None = None
    source: str = ""

    @classmethod
    def from_model(cls, model):
        """What the params file says (|d| <= calibrated_range); no frequency band."""
        r = float(model.calibrated_range_m)
        return cls(-r, r, None, None, "the params file's calibrated_range")

    @classmethod
    def from_campaign(cls, campaign, ids=None):
        tests = [t for t in campaign.tests if not t.aborted and (ids is None or t.id in ids)]
        if not tests:
            return None
        d_lo, d_hi, longest, fastest = np.inf, -np.inf, 0.0, 0.0
        for t in tests:
            t_ns, d = t.displacement_samples()   # two clocks: its own samples
            d, ts = np.asarray(d, dtype=float), (t_ns - t.t_ns[0]) * 1e-9
            d_lo, d_hi = min(d_lo, float(d.min())), max(d_hi, float(d.max()))
            longest = max(longest, float(ts[-1] - ts[0]))
            fastest = max(fastest, fastest_half_cycle_hz(ts, d))
        return cls(float(d_lo), float(d_hi),
                   float(1.0 / (2.0 * np.pi * longest)) if longest > 0 else None,
                   float(fastest) or None, f"{len(tests)} calibration tests")

    def outside(self, frequency_hz, amplitude_m, preload_m) -> list:
        """[(kind, why)] for a cell outside the range (empty when it is inside); kind is one
        of OUTSIDE_KINDS."""
        why = []
        lo, hi = preload_m - amplitude_m, preload_m + amplitude_m
        tol = 1e-9 * max(abs(self.d_min_m), abs(self.d_max_m), 1e-3)
        if hi > self.d_max_m + tol:
            why.append(("displacement_above", f"d0 + A = {hi * 1e3:.4g} mm above the largest "
                        f"calibrated displacement {self.d_max_m * 1e3:.4g} mm"))
        if lo < self.d_min_m - tol:
            why.append(("displacement_below", f"d0 - A = {lo * 1e3:.4g} mm below the smallest "
                        f"calibrated displacement {self.d_min_m * 1e3:.4g} mm"))
        if self.f_max_hz is not None and frequency_hz > self.f_max_hz * (1 + 1e-9):
            why.append(("frequency_above", f"{frequency_hz:g} Hz above the fastest calibration "
                        f"excitation {self.f_max_hz:.3g} Hz"))
        if self.f_min_hz is not None and frequency_hz < self.f_min_hz * (1 - 1e-9):
            why.append(("frequency_below", f"{frequency_hz:g} Hz below 1/(2 pi x longest "
                        f"calibration test) = {self.f_min_hz:.3g} Hz"))
        return why

    def as_dict(self):
        return {"displacement_mm": [self.d_min_m * 1e3, self.d_max_m * 1e3],
                "frequency_hz": [self.f_min_hz, self.f_max_hz], "from": self.source}


def range_warnings(cells, calibrated_range) -> list:
    """One line per kind of excursion: how many cells, the range, which values."""
    out = []
    n = len(cells)
    for kind in OUTSIDE_KINDS:
        hit = [c for c in cells if any(k == kind for k, _ in c.outside)]
        if not hit:
            continue
        r = calibrated_range
        if kind.startswith("frequency"):
            vals = sorted({c.frequency_hz for c in hit})
            what = (f"frequency above {r.f_max_hz:.3g} Hz, the fastest calibration excitation"
                    if kind == "frequency_above" else
                    f"frequency below {r.f_min_hz:.3g} Hz, 1/(2 pi x the longest calibration "
                    "test)")
            which = ", ".join(f"{v:g}" for v in vals) + " Hz"
        else:
            vals = sorted({(c.preload_m * 1e3, c.amplitude_m * 1e3) for c in hit})
            what = (f"d0 + A above {r.d_max_m * 1e3:.4g} mm" if kind == "displacement_above"
                    else f"d0 - A below {r.d_min_m * 1e3:.4g} mm") + \
                ", outside the displacements the calibration reached"
            which = ", ".join(f"d0 = {d:g} mm A = {a:g} mm" for d, a in vals)
        out.append(f"{len(hit)} of {n} data-sheet cells outside the calibrated range: {what} "
                   f"({which})")
    return out
