"""Campaign programs: YAML files of tests -> `Program` (parsed, validated, in SI).

The samples a program commands are rendered by `timeline.render(program)`.

A program file (yaml.safe_load; values carry their units, or bare numbers take the file's
`units:` mapping, else SI):

    name: paper_table1
    sample_rate: 100 Hz          # overridable (`bushing simulate --rate`)
    rest: 150 s                  # at zero displacement after each test (a test may override)
    lead_in: 1 s                 # zeros before the first test and after the last
    rest_rate: 1 Hz              # optional: log rests at this lower rate (`--rest-rate`)
    units: {displacement: mm}    # optional: unit of bare numbers (displacement, time, ...)
    include: [other.yaml]        # optional: tests of other programs first, in order
    tests:
      - {id: d4_T8, kind: ramp_hold, amplitude: 4 mm, rise_time: 8 s, hold_until: 120 s}
      - {kind: triangle, amplitude: -3 mm, rate: 0.5 mm/s, cycles: 2, symmetric: false}
      - {kind: sine, amplitude: [1 mm, 2 mm], frequency: [0.1 Hz, 1 Hz], cycles: 10,
         offset: 2 mm, preload_rise_time: 2 s, preload_hold: 60 s}
      - {kind: staircase, levels: [2 mm, 4 mm, 6 mm], rise_time: 1 s, dwell: 30 s}
      - {kind: samples, file: history.csv, units: {time: s, displacement: mm}}

Durations are kept as given (SI); `timeline.py` rounds them to whole sample periods.
"""

import csv
import io
import itertools
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..errors import BadInput
from ..files import read_regular
from ..units import file_units, quantity, short
from ..yaml_files import load_yaml_file

MAX_PROGRAM_BYTES = 4 * 1024 * 1024
MAX_SAMPLES_FILE_BYTES = 256 * 1024 * 1024
MAX_INCLUDE_DEPTH = 8
DEFAULT_RATE_HZ = 100.0
DEFAULT_REST_S = 150.0
DEFAULT_LEAD_IN_S = 1.0
DEFAULT_PRELOAD_RISE_S = 2.0
DEFAULT_PRELOAD_HOLD_S = 60.0

KINDS = ("ramp_hold", "triangle", "sine", "staircase", "samples")
COMMON_FIELDS = {"id", "kind", "rest", "return_time"}
# kind -> {field: (dimension, required)}
KIND_FIELDS = {
    "ramp_hold": {"amplitude": ("length", True), "rise_time": ("time", True),
                  "hold": ("time", False), "hold_until": ("time", False)},
    "triangle": {"amplitude": ("length", True), "rate": ("rate", True),
                 "cycles": ("count", False), "symmetric": ("bool", False)},
    "sine": {"amplitude": ("length", True), "frequency": ("frequency", True),
             "cycles": ("count", True), "offset": ("length", False),
             "preload_rise_time": ("time", False), "preload_hold": ("time", False)},
    "staircase": {"levels": ("length", True), "rise_time": ("time", True),
                  "dwell": ("time", True)},
    "samples": {"file": ("path", True), "columns": ("map", False), "units": ("map", False)},
}


@dataclass(frozen=True)
class TestSpec:
    """One test as the program file defines it, values in SI (before rounding to samples)."""

    id: str
    kind: str
    fields: dict                    # SI values: amplitude_m, rise_time_s, ... (lists expanded)
    rest_s: float
    return_time_s: float | None
    source: str = ""
    samples_t_s: np.ndarray | None = None   # `samples` kind: the history read from its file
    samples_d_m: np.ndarray | None = None

    __test__ = False


@dataclass(frozen=True)
class Program:
    name: str
    sample_rate_hz: float
    tests: tuple
    lead_in_s: float = DEFAULT_LEAD_IN_S
    source: str = ""
    rest_rate_hz: float | None = None   # rests logged at this lower rate (None: full rate)

    @property
    def period_ns(self) -> int:
        return int(round(1e9 / self.sample_rate_hz))

    def with_rate(self, sample_rate_hz: float) -> "Program":
        _check_rate(sample_rate_hz, self.source or "<program>")
        return replace(self, sample_rate_hz=float(sample_rate_hz))

    def with_rest_rate(self, rest_rate_hz: float | None) -> "Program":
        if rest_rate_hz is not None:
            _check_rest_rate(rest_rate_hz, self.sample_rate_hz, self.source or "<program>")
        return replace(self, rest_rate_hz=None if rest_rate_hz is None else float(rest_rate_hz))


def load_program(path, sample_rate_hz: float | None = None) -> Program:
    """Read a program file (and its includes); BadInput names the file, the test and the field."""
    program = _load(Path(path), depth=0)
    if sample_rate_hz is not None:
        program = program.with_rate(sample_rate_hz)
    ids = [t.id for t in program.tests]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise BadInput(f"{path}: test ids must be unique, repeated: {', '.join(dup)}")
    if not program.tests:
        raise BadInput(f"{path}: field 'tests': the program has no tests")
    return program


def _read_yaml(path: Path):
    doc = load_yaml_file(path, MAX_PROGRAM_BYTES, "program file")
    if not isinstance(doc, dict):
        raise BadInput(f"{path}: expected a mapping with 'tests:' (a campaign program)")
    return doc


def _load(path: Path, depth: int) -> Program:
    if depth > MAX_INCLUDE_DEPTH:
        raise BadInput(f"{path}: field 'include': nested more than {MAX_INCLUDE_DEPTH} deep")
    doc = _read_yaml(path)
    return program_from_dict(doc, source=str(path), base_dir=path.parent, _depth=depth)


def program_from_dict(doc: dict, source: str = "<program>", base_dir=None,
                      _depth: int = 0) -> Program:
    known = {"name", "sample_rate", "rest", "lead_in", "units", "include", "tests",
             "description", "rest_rate"}
    for key in doc:
        if key not in known:
            raise BadInput(f"{source}: field '{key}': unknown; program fields are "
                           f"{sorted(known)}")
    units = file_units(doc, source)
    base_dir = Path(base_dir) if base_dir is not None else Path(".")
    name = str(doc.get("name") or Path(source).stem)
    rate = quantity(doc.get("sample_rate", DEFAULT_RATE_HZ), "frequency", source,
                    "sample_rate", units)
    _check_rate(rate, source)
    rest = _nonneg(quantity(doc.get("rest", DEFAULT_REST_S), "time", source, "rest", units),
                   source, "rest")
    lead_in = _nonneg(quantity(doc.get("lead_in", DEFAULT_LEAD_IN_S), "time", source,
                               "lead_in", units), source, "lead_in")
    tests = []
    includes = doc.get("include") or []
    if isinstance(includes, str):
        includes = [includes]
    if not isinstance(includes, list):
        raise BadInput(f"{source}: field 'include': expected a list of program files")
    for inc in includes:
        if not isinstance(inc, str):
            raise BadInput(f"{source}: field 'include': expected file names, got {inc!r}")
        tests.extend(_load(base_dir / inc, _depth + 1).tests)
    raw = doc.get("tests", [])
    if raw is None:
        raw = []
    if not isinstance(raw, list):
        raise BadInput(f"{source}: field 'tests': expected a list of tests")
    for i, entry in enumerate(raw):
        tests.extend(_parse_test(entry, i, source, units, rest, base_dir))
    rest_rate = None
    if doc.get("rest_rate") is not None:
        rest_rate = quantity(doc["rest_rate"], "frequency", source, "rest_rate", units)
        _check_rest_rate(rest_rate, rate, source)
    return Program(name=name, sample_rate_hz=rate, tests=tuple(tests), lead_in_s=lead_in,
                   source=source, rest_rate_hz=rest_rate)


def _check_rest_rate(rest_rate, rate, source):
    if not (rest_rate > 0 and math.isfinite(rest_rate)) or rest_rate > rate:
        raise BadInput(f"{source}: field 'rest_rate': must be > 0 and at most the sample_rate "
                       f"({rate:g} Hz), got {rest_rate!r}")


MIN_RATE_HZ, MAX_RATE_HZ = 1e-6, 1e9  # a period from 1 ns to 11.6 days, in int64 ns


def _check_rate(rate, source):
    if not (MIN_RATE_HZ <= rate <= MAX_RATE_HZ):
        raise BadInput(f"{source}: field 'sample_rate': must be from {MIN_RATE_HZ:g} Hz to "
                       f"{MAX_RATE_HZ:g} Hz, got {rate!r} Hz")


def _nonneg(x, where, name):
    if x < 0:
        raise BadInput(f"{where}: field '{name}': must be >= 0, got {x!r}")
    return x


def _parse_test(entry, i, source, units, rest, base_dir):
    if not isinstance(entry, dict):
        raise BadInput(f"{source}: test #{i + 1}: expected a mapping with 'kind:'")
    tid = entry.get("id")
    label = f"test #{i + 1}" + (f" ({tid})" if tid is not None else "")
    where = f"{source}: {label}"
    kind = entry.get("kind")
    if kind not in KINDS:
        raise BadInput(f"{where}: field 'kind': {kind!r} is not one of {', '.join(KINDS)}")
    spec = KIND_FIELDS[kind]
    for key in entry:
        if key not in spec and key not in COMMON_FIELDS:
            raise BadInput(f"{where}: field '{key}': unknown for kind {kind}; fields are "
                           f"{sorted(set(spec) | COMMON_FIELDS)}")
    for key, (_, required) in spec.items():
        if required and key not in entry:
            raise BadInput(f"{where}: field '{key}': required for kind {kind}")
    if tid is None:
        tid = f"{kind}_{i + 1:02d}"
    if not isinstance(tid, (str, int)) or not str(tid).strip() or any(
            c in str(tid) for c in "\n\r\t"):
        raise BadInput(f"{where}: field 'id': expected a non-empty one-line name")
    tid = str(tid)
    rest_s = rest
    if "rest" in entry:
        rest_s = _nonneg(quantity(entry["rest"], "time", where, "rest", units), where, "rest")
    ret = None
    if "return_time" in entry:
        ret = _nonneg(quantity(entry["return_time"], "time", where, "return_time", units),
                      where, "return_time")

    def q(key, dim=None):
        return quantity(entry[key], dim or spec[key][0], where, key, units)

    def positive(key, dim=None):
        x = q(key, dim)
        if not x > 0:
            raise BadInput(f"{where}: field '{key}': must be > 0, got {entry[key]!r}")
        return x

    def test(fields, suffix="", **extra):
        return TestSpec(id=tid + suffix, kind=kind, fields=fields, rest_s=rest_s,
                        return_time_s=ret, source=source, **extra)

    if kind == "ramp_hold":
        f = {"amplitude_m": _nonzero(q("amplitude"), where, "amplitude"),
             "rise_time_s": positive("rise_time")}
        if ("hold" in entry) == ("hold_until" in entry):
            raise BadInput(f"{where}: field 'hold': give exactly one of 'hold' or 'hold_until'")
        if "hold" in entry:
            f["hold_s"] = _nonneg(q("hold"), where, "hold")
        else:
            f["hold_until_s"] = q("hold_until")
            if f["hold_until_s"] < f["rise_time_s"]:
                raise BadInput(f"{where}: field 'hold_until': must be >= rise_time "
                               f"({f['rise_time_s']} s), got {entry['hold_until']!r}")
        return [test(f)]
    if kind == "triangle":
        f = {"amplitude_m": _nonzero(q("amplitude"), where, "amplitude"),
             "rate_m_per_s": positive("rate"),
             "cycles": _count(entry.get("cycles", 1), where, "cycles", integer=True),
             "symmetric": _bool(entry.get("symmetric", False), where, "symmetric")}
        return [test(f)]
    if kind == "sine":
        amps = _listed(entry["amplitude"], "length", where, "amplitude", units)
        freqs = _listed(entry["frequency"], "frequency", where, "frequency", units)
        for a in amps:
            _nonzero(a, where, "amplitude")
        for fr in freqs:
            if not fr > 0:
                raise BadInput(f"{where}: field 'frequency': must be > 0, got {fr!r}")
        cycles = _count(entry["cycles"], where, "cycles", integer=False)
        offset = q("offset") if "offset" in entry else 0.0
        pre_rise = (positive("preload_rise_time") if "preload_rise_time" in entry
                    else DEFAULT_PRELOAD_RISE_S)
        pre_hold = (_nonneg(q("preload_hold"), where, "preload_hold") if "preload_hold" in entry
                    else DEFAULT_PRELOAD_HOLD_S)
        if offset == 0.0:
            pre_rise = pre_hold = 0.0
        blocks = list(itertools.product(freqs, amps))
        out = []
        for j, (fr, a) in enumerate(blocks):
            f = {"amplitude_m": a, "frequency_hz": fr, "cycles": cycles, "offset_m": offset,
                 "preload_rise_time_s": pre_rise, "preload_hold_s": pre_hold}
            out.append(test(f, suffix=f"_{j + 1:02d}" if len(blocks) > 1 else ""))
        return out
    if kind == "staircase":
        levels = _listed(entry["levels"], "length", where, "levels", units)
        f = {"levels_m": levels, "rise_time_s": positive("rise_time"),
             "dwell_s": _nonneg(q("dwell"), where, "dwell")}
        return [test(f)]
    # samples
    path = entry["file"]
    if not isinstance(path, str):
        raise BadInput(f"{where}: field 'file': expected a CSV file name")
    path = Path(path) if Path(path).is_absolute() else Path(base_dir) / path
    t, d = _read_samples_csv(path, entry.get("columns") or {}, entry.get("units") or {}, where)
    f = {"file": str(path), "duration_s": float(t[-1])}
    return [test(f, samples_t_s=t, samples_d_m=d)]


def _nonzero(x, where, key):
    if x == 0.0:
        raise BadInput(f"{where}: field '{key}': must not be zero")
    return x


def _bool(x, where, key):
    if not isinstance(x, bool):
        raise BadInput(f"{where}: field '{key}': expected true or false, got {x!r}")
    return x


def _count(x, where, key, integer):
    ok = (isinstance(x, (int, float)) and not isinstance(x, bool)
          and not (isinstance(x, int) and x.bit_length() > 1000) and math.isfinite(x) and x > 0)
    if ok and integer and x != int(x):
        ok = False
    if not ok:
        kind = "a positive whole number" if integer else "a positive number"
        raise BadInput(f"{where}: field '{key}': expected {kind}, got {short(x)}")
    return int(x) if integer else float(x)


def _listed(value, dim, where, key, units):
    items = value if isinstance(value, list) else [value]
    if not items:
        raise BadInput(f"{where}: field '{key}': empty list")
    return [quantity(v, dim, where, f"{key}[{k}]" if isinstance(value, list) else key, units)
            for k, v in enumerate(items)]


def _read_samples_csv(path: Path, columns, units, where):
    """A displacement history (time, displacement) from a CSV file, in SI."""
    if not isinstance(columns, dict) or not isinstance(units, dict):
        raise BadInput(f"{where}: fields 'columns'/'units': expected mappings")
    tcol = columns.get("time", "time_s")
    dcol = columns.get("displacement", "displacement_m")
    if not isinstance(tcol, str) or not isinstance(dcol, str):
        raise BadInput(f"{where}: field 'columns': column names must be strings")
    ut = quantity("1 " + str(units.get("time", "s")), "time", where, "units.time")
    ud = quantity("1 " + str(units.get("displacement", "m")), "length", where,
                  "units.displacement")
    raw = read_regular(path, MAX_SAMPLES_FILE_BYTES, f"samples file (field 'file' of {where})")
    try:
        rows = list(csv.DictReader(io.StringIO(raw.decode("utf-8"), newline="")))
    except (UnicodeDecodeError, csv.Error):
        raise BadInput(f"{where}: field 'file': {path} is not a UTF-8 CSV file") from None
    if not rows or tcol not in rows[0] or dcol not in rows[0]:
        raise BadInput(f"{where}: field 'file': {path} needs a header with columns "
                       f"'{tcol}' and '{dcol}' and at least two rows")
    try:
        t = np.array([float(r[tcol]) for r in rows]) * ut
        d = np.array([float(r[dcol]) for r in rows]) * ud
    except (TypeError, ValueError):
        raise BadInput(f"{where}: field 'file': {path} has a non-numeric value in "
                       f"'{tcol}' or '{dcol}'") from None
    if len(t) < 2 or not np.all(np.isfinite(t)) or not np.all(np.isfinite(d)):
        raise BadInput(f"{where}: field 'file': {path} needs >= 2 finite rows")
    if not np.all(np.diff(t) > 0):
        raise BadInput(f"{where}: field 'file': {path}: time must increase strictly")
    return t - t[0], d

