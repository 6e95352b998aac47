"""A program rendered to its samples: `render(program)` -> `Timeline`, the commanded history on
an exact integer-ns grid, with a `TestWindow` per test.

Every test starts from rest at d = 0 on a sample; the commanded displacement is piecewise
linear between samples and every corner (end of a ramp, start of a hold) falls on a sample:
durations are rounded to whole sample periods and the actual values are what the test's
metadata records (`rise_time_s`, `rate_m_per_s`, ...). After a test's window the command ramps
back to zero over `return_time` (default: the rise time for ramp_hold, 1 s otherwise), then rests.
A program is refused (BadInput naming the test and field) before anything is allocated when it
would need more than `MAX_PROGRAM_SAMPLES`.

Stamps are integers: period_ns = round(1e9 / sample_rate), t_ns[i] = i * period_ns, so every
step dt = period_ns * 1e-9 is the same float. With `rest_rate` the rig still runs every sample,
but only every k-th sample of a rest (k = round(sample_rate / rest_rate)) and its last one are
logged (`Timeline.logged`), as a lab's logger records rests between fast tests; tests and their
returns to zero are logged at the full rate.
"""

from dataclasses import dataclass, field

import numpy as np

from ..errors import BadInput
from ..logs.campaign_layout import metadata_string
from .program import Program, TestSpec

# Samples in one rendered campaign (2.3 days at 100 Hz; ~0.8 GB of arrays while rendering):
# a program beyond it is refused, naming the field, before anything is allocated.
MAX_PROGRAM_SAMPLES = 20_000_000
MIN_SAMPLES_PER_CYCLE = 10
DEFAULT_RETURN_S = 1.0
# Every logged stamp is a builtin_interfaces/Time (int32 sec, uint32 nanosec): the last
# sample of a program must come before 2^31 s.
MAX_STAMP_NS = 2**31 * 1_000_000_000 - 1


@dataclass
class TestWindow:
    """Where a test sits in the timeline: samples start_index..end_index inclusive."""

    index: int
    id: str
    kind: str
    start_index: int
    end_index: int
    start_ns: int
    end_ns: int
    meta: dict                      # the kind's own fields in SI, as rendered (actual values)
    max_abs_command_m: float = 0.0
    aborted: bool = False
    abort_reason: str = ""

    __test__ = False

    def metadata_record(self) -> dict:
        """The `bushing_ros.test` MCAP metadata: every value a string (interfaces.md)."""
        out = {"id": self.id, "kind": self.kind, "start_ns": str(self.start_ns),
               "end_ns": str(self.end_ns), "aborted": "true" if self.aborted else "false"}
        if self.abort_reason:
            out["abort_reason"] = self.abort_reason
        for key, value in self.meta.items():
            out[key] = metadata_string(value)
        return out


@dataclass
class Timeline:
    """The continuous commanded history of a campaign, on an exact integer-ns sample grid."""

    program: Program
    period_ns: int
    t_ns: np.ndarray                # int64, t_ns[i] = i * period_ns
    d_command: np.ndarray           # m
    test_index: np.ndarray          # int32, index into `windows`, -1 between tests
    windows: list = field(default_factory=list)
    logged: np.ndarray | None = None    # bool: samples the logger records (None: all)

    @property
    def dt_s(self) -> float:
        return self.period_ns * 1e-9

    @property
    def sample_rate_hz(self) -> float:
        return 1e9 / self.period_ns

    def __len__(self):
        return len(self.t_ns)


def _ramp(d0, d1, n):
    """Samples 1..n of a linear ramp from d0 to d1 (the start sample is the caller's)."""
    k = np.arange(1, n + 1, dtype=float)
    return d0 + (d1 - d0) * (k / n)


_STEPS_CAP = 1 << 62  # a count beyond any limit, kept an int so that sums of counts stay exact


def _steps(seconds, period_s, minimum=0):
    x = seconds / period_s
    if not x < _STEPS_CAP:  # also inf: 1e300 s at 1 ns
        return _STEPS_CAP
    return max(minimum, int(round(x)))


def test_sample_counts(spec: TestSpec, period_ns: int) -> dict:
    """{field: samples it puts in the test window}, computed as render_test will, without
    allocating anything (the window holds 1 + their sum samples)."""
    p = period_ns * 1e-9
    f = spec.fields
    if spec.kind == "ramp_hold":
        n_rise = _steps(f["rise_time_s"], p, 1)
        if "hold_until_s" in f:
            return {"rise_time": n_rise,
                    "hold_until": max(_steps(f["hold_until_s"], p), n_rise) - n_rise}
        return {"rise_time": n_rise, "hold": _steps(f["hold_s"], p)}
    if spec.kind == "triangle":
        n_leg = _steps(abs(f["amplitude_m"]) / f["rate_m_per_s"], p, 1)
        return {"cycles": f["cycles"] * (4 if f["symmetric"] else 2) * n_leg}
    if spec.kind == "sine":
        out = {"cycles": _steps(f["cycles"] / f["frequency_hz"], p, 1)}
        if f["offset_m"] != 0.0:
            out["preload_rise_time"] = _steps(f["preload_rise_time_s"], p, 1)
            out["preload_hold"] = _steps(f["preload_hold_s"], p)
        return out
    if spec.kind == "staircase":
        k = len(f["levels_m"])
        return {"rise_time": k * _steps(f["rise_time_s"], p, 1),
                "dwell": k * _steps(f["dwell_s"], p)}
    if spec.kind == "samples":
        return {"file": _steps(float(spec.samples_t_s[-1]), p, 1)}
    return {}


def _check_test_size(spec: TestSpec, period_ns: int, limit: int) -> int:
    counts = test_sample_counts(spec, period_ns)
    n = 1 + sum(counts.values())
    if n > limit:
        key = max(counts, key=counts.get)
        raise BadInput(f"{spec.source}: test {spec.id}: field '{key}': the test needs "
                       f"{_size(n)} samples at {1e9 / period_ns:g} Hz, over the limit of "
                       f"{limit} samples")
    return n


def _size(n: int) -> str:
    if n < 10 ** 7:
        return str(n)
    return f"{float(n):.3g}" if n < 10 ** 300 else "more than 1e300"


def render_test(spec: TestSpec, period_ns: int):
    """(samples of the test window from d = 0 at its first sample, meta with actual values)."""
    _check_test_size(spec, period_ns, MAX_PROGRAM_SAMPLES)
    p = period_ns * 1e-9
    f = spec.fields
    segs = [np.zeros(1)]
    if spec.kind == "ramp_hold":
        n_rise = _steps(f["rise_time_s"], p, 1)
        n_total = (_steps(f["hold_until_s"], p) if "hold_until_s" in f
                   else n_rise + _steps(f["hold_s"], p))
        n_total = max(n_total, n_rise)
        segs += [_ramp(0.0, f["amplitude_m"], n_rise),
                 np.full(n_total - n_rise, f["amplitude_m"])]
        meta = {"amplitude_m": f["amplitude_m"], "rise_time_s": n_rise * p,
                "hold_s": (n_total - n_rise) * p}
        if "hold_until_s" in f:
            meta["hold_until_s"] = n_total * p
    elif spec.kind == "triangle":
        a = f["amplitude_m"]
        n_leg = _steps(abs(a) / f["rate_m_per_s"], p, 1)
        corners = [a, 0.0, -a, 0.0] if f["symmetric"] else [a, 0.0]
        cycle, last = [], 0.0
        for c in corners:
            cycle.append(_ramp(last, c, n_leg))
            last = c
        segs.append(np.tile(np.concatenate(cycle), f["cycles"]))  # every cycle the same
        meta = {"amplitude_m": a, "rate_m_per_s": abs(a) / (n_leg * p),
                "cycles": f["cycles"], "symmetric": f["symmetric"]}
    elif spec.kind == "sine":
        a, fr, off = f["amplitude_m"], f["frequency_hz"], f["offset_m"]
        if 1.0 / (fr * p) < MIN_SAMPLES_PER_CYCLE:
            raise BadInput(f"{spec.source}: test {spec.id}: field 'frequency': {fr} Hz has "
                           f"{1.0 / (fr * p):.1f} samples per cycle at this sample rate, need "
                           f">= {MIN_SAMPLES_PER_CYCLE}: raise sample_rate")
        n_pre_rise = n_pre_hold = 0
        if off != 0.0:
            n_pre_rise = _steps(f["preload_rise_time_s"], p, 1)
            n_pre_hold = _steps(f["preload_hold_s"], p)
            segs += [_ramp(0.0, off, n_pre_rise), np.full(n_pre_hold, off)]
        n_sine = _steps(f["cycles"] / fr, p, 1)
        k = np.arange(1, n_sine + 1, dtype=float)
        segs.append(off + a * np.sin(2.0 * np.pi * fr * p * k))
        meta = {"amplitude_m": a, "frequency_hz": fr, "cycles": n_sine * p * fr,
                "offset_m": off, "preload_rise_time_s": n_pre_rise * p,
                "preload_hold_s": n_pre_hold * p,
                "sine_start_s": (n_pre_rise + n_pre_hold) * p}
    elif spec.kind == "staircase":
        n_rise = _steps(f["rise_time_s"], p, 1)
        n_dwell = _steps(f["dwell_s"], p)
        last = 0.0
        for level in f["levels_m"]:
            segs += [_ramp(last, level, n_rise), np.full(n_dwell, level)]
            last = level
        meta = {"levels_m": list(f["levels_m"]), "rise_time_s": n_rise * p,
                "dwell_s": n_dwell * p}
    elif spec.kind == "samples":
        t, d = spec.samples_t_s, spec.samples_d_m
        n = _steps(t[-1], p, 1)
        grid = np.arange(1, n + 1, dtype=float) * p
        segs.append(np.interp(grid, t, d))
        meta = {"file": f["file"], "duration_s": n * p}
    else:  # pragma: no cover - kinds are checked on load
        raise BadInput(f"{spec.source}: test {spec.id}: field 'kind': {spec.kind!r}")
    return np.concatenate(segs), meta


def default_return_time_s(spec: TestSpec) -> float:
    """The time (s) a test takes back to zero after an abort: its own `return_time`, else a
    ramp-hold's rise time, else DEFAULT_RETURN_S."""
    if spec.return_time_s is not None:
        return spec.return_time_s
    if spec.kind == "ramp_hold":
        return spec.fields["rise_time_s"]
    return DEFAULT_RETURN_S


def _check_program_size(program: Program, period_ns: int, limit: int):
    """Refuse, before any allocation, a program whose timeline would exceed `limit` samples."""
    p = period_ns * 1e-9
    where = program.source or "<program>"
    total = _steps(program.lead_in_s, p, 1)
    if total > limit:
        raise BadInput(f"{where}: field 'lead_in': needs {_size(total)} samples, over the "
                       f"limit of {limit}")
    last_index = MAX_STAMP_NS // period_ns      # the last sample index with a Time stamp
    if total - 1 > last_index:
        raise BadInput(f"{where}: field 'lead_in': {_stamp_beyond(total - 1, period_ns)}")
    for k, spec in enumerate(program.tests):
        last = k == len(program.tests) - 1
        n_ret = _steps(default_return_time_s(spec), p, 1)
        n_rest = _steps(program.lead_in_s if last else spec.rest_s, p, 1)
        for key, n in (("return_time", n_ret), ("rest", n_rest)):
            if n > limit:
                raise BadInput(f"{spec.source or where}: test {spec.id}: field '{key}': needs "
                               f"{_size(n)} samples at {1e9 / period_ns:g} Hz, over the limit "
                               f"of {limit} samples")
        n_test = _check_test_size(spec, period_ns, limit)
        # the window's first sample, its fields in order, the return and the rest
        end = total + 1
        parts = list(test_sample_counts(spec, period_ns).items())
        for key, n in parts + [("return_time", n_ret), ("rest", n_rest)]:
            end += n
            if end - 1 > last_index:
                raise BadInput(f"{spec.source or where}: test {spec.id}: field '{key}': "
                               f"{_stamp_beyond(end - 1, period_ns)}")
        total += n_test + n_ret + n_rest
        if total > limit:
            raise BadInput(f"{where}: the program needs {_size(total)} samples or more at "
                           f"{1e9 / period_ns:g} Hz (up to test {spec.id}), over the limit of "
                           f"{limit} samples (MAX_PROGRAM_SAMPLES)")


def _stamp_beyond(index: int, period_ns: int) -> str:
    return (f"the program's samples reach {index * period_ns * 1e-9:.4g} s at "
            f"{1e9 / period_ns:g} Hz, beyond the last stamp builtin_interfaces/Time holds "
            f"(2^31 s = {2**31:.4g} s); shorten the program or raise sample_rate")


def render(program: Program) -> Timeline:
    """The whole campaign on its sample grid: lead-in, tests, returns to zero, rests."""
    period_ns = program.period_ns
    p = period_ns * 1e-9
    _check_program_size(program, period_ns, MAX_PROGRAM_SAMPLES)
    pieces, owners, windows = [], [], []
    rests = []                       # (first, count) of each rest at zero
    n = _steps(program.lead_in_s, p, 1)
    pieces.append(np.zeros(n))
    owners.append(np.full(n, -1, dtype=np.int32))
    rests.append((0, n))
    cursor = n
    for k, spec in enumerate(program.tests):
        window, meta = render_test(spec, period_ns)
        start = cursor
        end = start + len(window) - 1
        windows.append(TestWindow(index=k, id=spec.id, kind=spec.kind, start_index=start,
                                  end_index=end, start_ns=start * period_ns,
                                  end_ns=end * period_ns, meta=meta,
                                  max_abs_command_m=float(np.max(np.abs(window)))))
        last = k == len(program.tests) - 1
        n_ret = _steps(default_return_time_s(spec), p, 1)
        n_rest = _steps(program.lead_in_s if last else spec.rest_s, p, 1)
        tail = np.concatenate((_ramp(window[-1], 0.0, n_ret), np.zeros(n_rest)))
        rests.append((end + 1 + n_ret, n_rest))
        pieces += [window, tail]
        owners += [np.full(len(window), k, dtype=np.int32), np.full(len(tail), -1, np.int32)]
        cursor = end + 1 + len(tail)
    d = np.concatenate(pieces)
    d[d == 0.0] = 0.0  # no negative zeros in logs
    t_ns = np.arange(len(d), dtype=np.int64) * np.int64(period_ns)
    logged = None
    if program.rest_rate_hz is not None:
        k = max(1, int(round(program.sample_rate_hz / program.rest_rate_hz)))
        logged = np.ones(len(d), dtype=bool)
        for first, count in rests:
            logged[first:first + count] = False
            logged[first:first + count:k] = True
            logged[first + count - 1] = True     # the last sample before the next test
    return Timeline(program=program, period_ns=period_ns, t_ns=t_ns, d_command=d,
                    test_index=np.concatenate(owners), windows=windows, logged=logged)

