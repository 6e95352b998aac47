"""What a member of the model family declares about itself (one `Member` per file in members/).

A member is the one place that knows its name, its parameters (units, bounds), its kernel, how
it reads and writes its block of a parameter file, how the diagnosis offers it as a candidate,
the evidence it reports and the sentence the report prints. Everything else asks the registry
(`family.py`) and treats members alike.

Kernels (the class stored in `BushingModel.extensions[name]`) act on the force at one `stage`:

    clock     the material clock of every Prony mode: `reduced_step(dt, d0, d1)`, `a(d)`
    scale     multiplies the viscoelastic force:      `act(memory, d0, d1, f, elapsed)`
    parallel  an element in parallel:                 `act(memory, d0, d1, f, elapsed)`
    reading   the instrument, after the material:     `act(memory, d0, d1, f, elapsed)`
    record    the record, not the specimen (a tare per test, a delay between the channels):
              no kernel in `BushingModel.extensions` and no parameter-file block (the node
              runs the material without it); its record kernel (`record_kernel`) acts on a
              whole record with its tests, and its candidate on the diagnosis's columns

`act` takes one sample (floats), `act_array` a record (arrays) with the same float operations
sample by sample; both return (force, memory). `memory` is a material member's own state in a
`BushingState` (0.0 after every reset; read there with `memory_of(memory_name)`);
`elapsed` (s since the first sample) is given to `reading` members only (None otherwise).
"""

import math
from dataclasses import dataclass

import numpy as np

from . import param_rules
from .record_rules import mad_sigma

# what a parameter is, for its unit in the file: a length, a force, a force per time, a force
# per length, or a pure number (`_to_si`); a file is written in its displacement unit, N and s
# (record-level members also declare "time", s: never read from a file)
QUANTITIES = ("displacement", "force", "force_rate", "stiffness", "time", "")


@dataclass(frozen=True)
class Bound:
    """The one form of a parameter's bounds: loading, validation and fitting all use it."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False

    @property
    def positive(self) -> bool:
        return self.lo == 0.0 and self.lo_open and self.hi is None

    def closed(self) -> tuple:
        """(lo, hi) for a bounded optimiser: an open end one ulp inside."""
        lo = -np.inf if self.lo is None else (np.nextafter(self.lo, np.inf) if self.lo_open
                                              else self.lo)
        hi = np.inf if self.hi is None else (np.nextafter(self.hi, -np.inf) if self.hi_open
                                             else self.hi)
        return float(lo), float(hi)


@dataclass(frozen=True)
class Parameter:
    key: str                  # the parameter-file key under model.<member>.
    field: str                # the kernel's SI attribute
    quantity: str = ""        # one of QUANTITIES: the unit it is written in
    bound: Bound = Bound()
    fitted: bool = True       # member_fit fits it (False: held, e.g. only c / d_ref^2 shows)

    @property
    def transform(self) -> str:
        """member_fit's coordinate: log of a positive scale, a bounded value, or scaled."""
        if self.bound.positive:
            return "log"
        if self.bound.lo is not None or self.bound.hi is not None:
            return "lin"
        return "scaled"


def _to_si(p: Parameter, v: float, units: dict) -> float:
    """File value -> SI (file displacement units per metre, newtons per force unit, seconds
    per time unit)."""
    if p.quantity == "displacement":
        return v / param_rules.per_m(units["displacement"])
    n_per = param_rules.FORCE_UNITS[units["force"]]
    if p.quantity == "force":
        return v * n_per
    if p.quantity == "force_rate":
        return v * n_per / param_rules.TIME_UNITS[units["time"]]
    if p.quantity == "stiffness":
        return v * n_per * param_rules.per_m(units["displacement"])
    return v


@dataclass(frozen=True)
class Member:
    name: str
    kind: str                 # "structure" (bases, modes) | "material" | "instrument"
    where: str                # where the data show it (design.md): the report's sentence
    adds: str                 # what it adds to the paper's model
    kernel: type | None = None
    stage: str = ""           # the kernel's stage (module docstring)
    parameters: tuple = ()
    memory_name: str = ""     # its state's name in a BushingState (material members)
    linearised: bool = False  # dynamic_stiffness covers it (no first harmonic, or a clock)
    candidate: object = None  # the diagnosis's view (diagnosis/candidates.py: `Candidate`)
    describe: object = None   # describe(ctx): its evidence figures (diagnosis/evidence.py)
    figure: object = None     # figure(ctx) -> (file, caption) | None (report/diagnosis_report)
    check: object = None      # check(ctx) -> Check: what the record shows of the fit's claim
    record_kernel: type | None = None   # stage `record`: acts on a whole record (synth, tests)
    signature: object = None  # signature(rec, ...) -> its own signature measured, or None

    def __post_init__(self):
        for p in self.parameters:
            if p.quantity not in QUANTITIES:
                raise ValueError(f"member {self.name!r}: parameter {p.key!r}: unknown quantity "
                                 f"{p.quantity!r} (known: {QUANTITIES})")
        if self.stage not in ("", "clock", "scale", "parallel", "reading", "record"):
            raise ValueError(f"member {self.name!r}: unknown stage {self.stage!r}")
        if self.stage == "record" and self.kernel is not None:
            raise ValueError(f"member {self.name!r}: a record-level member has no kernel in "
                             "a model (its parameters are declared, never read from a file)")
        if self.candidate is not None:   # the candidate speaks for its member
            self.candidate.name = self.name
            self.candidate.adds = self.adds

    @property
    def keys(self) -> tuple:
        return tuple(p.key for p in self.parameters)

    def from_flat(self, flat: dict, source: str, units: dict):
        """The kernel from its parameter-file block (file units), or None when it is off."""
        block = param_rules.member_block(flat, source, self.name, self.keys)
        if block is None:
            return None
        values = {}
        for p in self.parameters:
            label = {"displacement": units["displacement"], "force": units["force"],
                     "stiffness": f"{units['force']}/{units['displacement']}"}.get(p.quantity, "")
            key = f"model.{self.name}.{p.key}"
            si = _to_si(p, param_rules.bounded(source, key, block[p.key], p.bound, label), units)
            if not math.isfinite(si):
                param_rules.fail(source, key, "is out of range once converted to SI (overflow)")
            values[p.field] = si
        return self.kernel(**values)

    def to_flat(self, kernel, displacement_unit: str) -> dict:
        """Its block of a parameter file: displacement in `displacement_unit`, N, s."""
        per_m = param_rules.per_m(displacement_unit)
        out = {}
        for p in self.parameters:
            v = getattr(kernel, p.field)
            if p.quantity == "displacement":
                v = v * per_m
            elif p.quantity == "stiffness":
                v = v / per_m
            out[f"model.{self.name}.{p.key}"] = float(v)
        return out


SHOWN, CONTRADICTED, NO_PLACE = "shown", "contradicted", "no place"


@dataclass(frozen=True)
class Check:
    """What the record itself shows of a fitted candidate's claim, at the member's own place
    in the record (rests for an offset, repeats for Mullins, slow loops for friction, ...).

    status: SHOWN (measured there, with the sign and size the fit claims), CONTRADICTED (the
    place is in the record and does not show it: the candidate is not named) or NO_PLACE (the
    record has no sample that could show it: `inconclusive`, with `decide_with`). `figures`
    are evidence figures (`diagnosis.evidence.figure`), each written in `text`.
    """

    status: str
    text: str
    figures: tuple = ()
    decide_with: str = ""

    def __post_init__(self):
        if self.status not in (SHOWN, CONTRADICTED, NO_PLACE):
            raise ValueError(f"unknown check status {self.status!r}")


class Candidate:
    """How the diagnosis offers a member: the structure it adds to, where its shape parameters
    start and how far they may go (ranges from the data: `DataScales`), how its fitted values
    read back (`report`) and which are physically possible (`admissible`).

    A member with a kernel is in `Structure.members`; it also gives the diagnosis its linear
    form for fixed shapes: `shapes` ((name, searched in log?), ...), and by its stage
    `inverse_clock(shapes)` (1/a(d) on arrays, None when a == 1), `factor(rec, shapes)` or
    `columns(rec, shapes)` ([(amplitude name, column)]), and `kernel_from_fit(amplitudes,
    shapes)`. A `record` member (no kernel) may also give `delay_s(shapes)` (the material
    columns are evaluated at t + delay: the displacement channel stamped that much late) and
    `read(rec, x, names, coef, mask)` (the amplitudes the fit rows do not determine, read
    from the record's own samples, e.g. a held-out test's zero-displacement samples),
    `record_factor(rec, shapes)` (a factor on the material's force per sample) and
    `offered(rec)` (False where the record cannot carry it).
    """

    name = ""
    adds = ""
    shapes = ()
    # fit the candidate from the baseline's generic mode starts too, every start refined: for
    # a member that changes what the modes had to take up everywhere (a factor per specimen)
    restart_modes = False

    def extend(self, structure):
        return structure.with_member(self.name)

    def present(self, structure) -> bool:
        return self.name in structure.members

    def starts(self, structure, scales) -> list:
        return [{}]

    def bounds(self, structure, scales) -> dict:
        return {}

    def report(self, fit, structure_before) -> dict:
        raise NotImplementedError

    def delay_s(self, shapes) -> float:
        return 0.0

    def record_factor(self, rec, shapes):
        """A `record` member's factor on the material's force per sample, or None."""
        return None

    def offered(self, rec) -> bool:
        """Whether the record can carry this candidate at all (e.g. two specimens declared)."""
        return True

    def read(self, rec, x, names, coef, mask):
        return coef

    def admissible(self, params: dict) -> bool:
        """Physically possible fitted values (a candidate that needs others is rejected)."""
        return True


def record_spans(windows, n: int) -> list:
    """Each test's span of a record for record-level members: from the end of the test before
    it (the rest where a lab zeroes its load cell, then the test's own first samples) to its
    own end, the last one to the record's end. windows: [(test_id, start, stop)] sample
    indices; returns [(test_id, i0, i1)] in time order, covering 0..n."""
    rows = sorted(windows, key=lambda w: w[1])
    out, prev = [], 0
    for j, (tid, _start, stop) in enumerate(rows):
        end = n if j == len(rows) - 1 else int(stop)
        out.append((tid, prev, max(end, prev)))
        prev = max(end, prev)
    return out


ZERO_D_M = 1e-6          # |d| below this (m) is zero displacement (the rest phase's rule)
STILL_M_PER_S = 1e-5     # and |dd/dt| below this (m/s) is still


def spans_of(rec) -> list:
    """`record_spans` of a diagnosis record (its test windows), cached on it."""
    return rec.cached(("record_spans",), lambda: record_spans(
        [(tid, sl.start, sl.stop) for tid, sl in rec.windows.items()], len(rec.t)))


def zero_rows(rec) -> np.ndarray:
    """Samples of a record at zero displacement and still: where a load cell reads its zero
    (rests, a file's first samples before the displacement moves)."""
    def make():
        d = np.asarray(rec.d, dtype=float)
        if d.size < 2:
            return np.zeros(d.size, bool)
        v = np.gradient(d, np.asarray(rec.t, dtype=float))
        return (np.abs(d) < ZERO_D_M) & (np.abs(v) < STILL_M_PER_S)
    return rec.cached(("zero_rows",), make)


def beyond_one_line(rec, residual, base_per_span: bool, extra, min_samples: int = 3):
    """How far per-test terms fitted to a record's zero-displacement samples go beyond what
    one line in time (one offset and one drift for the whole campaign) explains, in noise
    standard errors of the chi-square gain: z = (dSSE / s^2 - k) / sqrt(2 k), s^2 the
    residual variance of the richer fit, k its extra parameters. residual: measured minus the
    model's material force (N, per sample); base_per_span: the base fit has one constant per
    test (else one for all); extra(t_from_span_start) -> column per test added (None: a
    constant per test). None where fewer than two tests have `min_samples` zero samples."""
    zero = zero_rows(rec)
    groups = []
    for _tid, i0, i1 in spans_of(rec):
        rows = np.flatnonzero(zero[i0:i1]) + i0
        if rows.size >= min_samples:
            groups.append((rows, rec.t[i0]))
    if len(groups) < 2:
        return None
    n = sum(g[0].size for g in groups)
    idx = np.concatenate([g[0] for g in groups])
    t = np.asarray(rec.t, dtype=float)[idx]
    y = np.asarray(residual, dtype=float)[idx]

    def per_span(fun):
        cols, k = [], 0
        for rows, t0 in groups:
            c = np.zeros(n)
            c[k:k + rows.size] = fun(np.asarray(rec.t, dtype=float)[rows] - t0)
            cols.append(c)
            k += rows.size
        return cols

    ones = per_span(np.ones_like)
    base = ones + [t - t.mean()] if base_per_span else [np.ones(n), t - t.mean()]
    rich = (ones if extra is None else base[:-1] + per_span(extra)) + [t - t.mean()]

    def sse(cols):
        a = np.column_stack(cols)
        coef, *_ = np.linalg.lstsq(a, y, rcond=None)
        r = y - a @ coef
        return float(r @ r), np.linalg.matrix_rank(a)

    sse_a, p_a = sse(base)
    sse_b, p_b = sse(rich)
    k = p_b - p_a
    if k <= 0 or n <= p_b:
        return None
    s2 = max(sse_b / (n - p_b), 1e-300)
    return float(((sse_a - sse_b) / s2 - k) / np.sqrt(2.0 * k))


def steps_about_one_line(rec, residual, min_samples: int = 3):
    """(RMS of each test's mean zero-displacement residual about one line in time (N), the
    load-cell noise of one sample there (N): robust, from second differences of the
    measured force at zero displacement, `mad_sigma` / sqrt(6)); None with fewer than three
    tests that have zero-displacement samples."""
    zero = zero_rows(rec)
    t_mean, r_mean, d2 = [], [], []
    f = np.asarray(rec.f, dtype=float)
    for _tid, i0, i1 in spans_of(rec):
        rows = np.flatnonzero(zero[i0:i1]) + i0
        if rows.size >= min_samples:
            t_mean.append(float(np.mean(rec.t[rows])))
            r_mean.append(float(np.mean(np.asarray(residual)[rows])))
            runs = np.split(rows, np.flatnonzero(np.diff(rows) != 1) + 1)
            d2 += [np.diff(f[run], 2) for run in runs if run.size >= 3]
    if len(r_mean) < 3 or not d2:
        return None
    line = np.polyval(np.polyfit(t_mean, r_mean, 1), t_mean)
    dd = np.concatenate(d2)
    sigma = float(mad_sigma(dd) / np.sqrt(6.0))
    return float(np.sqrt(np.mean((np.array(r_mean) - line) ** 2))), sigma
