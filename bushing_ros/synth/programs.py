"""Test programs of synthetic campaigns: test kinds, the named programs, the rig's program form.

A `TestSpec` is one test as a piecewise-linear history from t = 0 (`waypoints`), or a sine that
is sampled exactly (`sine`). Two families of programs:
- the diagnosis programs (`reduced_program` = "table1+validation", `table1_program`,
  `small_program`): each test ends at zero and carries its own rest; `programs.program_yaml`
  writes them as a rig program that renders to the same samples;
- the lab-like campaign (`table1_specs` + `fast_history_specs`, "lab"): the paper's full
  Table 1 matrix, holds to a fixed end, then an unload ramp and a long rest between tests (the
  assembly adds both, `campaign.build_campaign`).
"""

from dataclasses import dataclass

import numpy as np

MM = 1e-3
TABLE1_AMPLITUDES_M = (4e-3, 5e-3, 6e-3, 7e-3, 8e-3)
TABLE1_RISE_TIMES_S = (8.0, 6.0, 4.0, 2.0, 1.0, 0.5)


@dataclass
class TestSpec:
    """One test of a synthetic program: id, kind, the displacement as breakpoints [(t s, d m)] from
    t = 0 (piecewise linear) or, for a sine, (amplitude m, frequency Hz, cycles) sampled
    exactly; its metadata (SI) and the rest that follows it (s)."""
    id: str
    kind: str
    waypoints: list            # [(t_s, d_m)] piecewise linear, from t = 0
    meta: dict
    rest_s: float = 20.0
    sine: tuple | None = None  # (amplitude_m, frequency_hz, cycles): sampled exactly

    __test__ = False

    @property
    def duration_s(self):
        if self.sine:
            return self.sine[2] / self.sine[1]
        return self.waypoints[-1][0]


# --- test kinds (each ends at zero, with its own rest) ------------------------------------

def ramp_hold(tid, amplitude_m, rise_time_s, hold_s, unload_s=1.0, rest_s=20.0):
    """A ramp-hold test (Eq. 12): d rises to amplitude_m (m) in rise_time_s, is held hold_s,
    returns to 0 in unload_s; rest_s of rest after it (all s)."""
    a, r = amplitude_m, rise_time_s
    return TestSpec(tid, "ramp_hold", [(0.0, 0.0), (r, a), (r + hold_s, a),
                                       (r + hold_s + unload_s, 0.0)],
                    {"amplitude_m": a, "rise_time_s": r, "hold_s": hold_s,
                     "unload_s": unload_s}, rest_s)


def triangle(tid, amplitude_m, rate_m_per_s, cycles=2, rest_s=20.0):
    """`cycles` load-unload triangles between 0 and amplitude_m (m) at rate_m_per_s (m/s), rest_s
    (s) after them."""
    half = abs(amplitude_m) / rate_m_per_s
    pts = [(0.0, 0.0)]
    for c in range(cycles):
        pts += [((2 * c + 1) * half, amplitude_m), ((2 * c + 2) * half, 0.0)]
    return TestSpec(tid, "triangle", pts, {"amplitude_m": amplitude_m,
                                           "rate_m_per_s": rate_m_per_s, "cycles": cycles},
                    rest_s)


def sine(tid, amplitude_m, frequency_hz, cycles, rest_s=20.0):
    """`cycles` cycles of amplitude_m sin(2 pi frequency_hz t) (m, Hz) from 0, rest_s (s) after
    them."""
    return TestSpec(tid, "sine", [(0.0, 0.0), (cycles / frequency_hz, 0.0)],
                    {"amplitude_m": amplitude_m, "frequency_hz": frequency_hz,
                     "cycles": cycles}, rest_s, sine=(amplitude_m, frequency_hz, cycles))


# --- breakpoints ----------------------------------------------------------------------------

def ramp_hold_points(amplitude_m, rise_time_s, end_s=120.0):
    """Breakpoints (t, d) of Eq. 12: ramp to amplitude in rise_time_s, hold until end_s."""
    return [(0.0, 0.0), (rise_time_s, amplitude_m), (end_s, amplitude_m)]


def triangle_points(amplitude_m, rate_m_per_s, cycles=1):
    """Breakpoints [(t s, d m)] of `cycles` triangles between 0 and amplitude_m at rate_m_per_s
    (m/s)."""
    half = abs(amplitude_m) / rate_m_per_s
    pts = [(0.0, 0.0)]
    for _ in range(cycles):
        pts += [(pts[-1][0] + half, amplitude_m), (pts[-1][0] + 2 * half, 0.0)]
    return pts


def sine_points(amplitude_m, frequency_hz, cycles, points_per_cycle=64):
    """Breakpoints [(t s, d m)] of `cycles` sine cycles, points_per_cycle per cycle (the
    piecewise-linear sine)."""
    n = int(cycles * points_per_cycle)
    t = np.arange(n + 1) / (frequency_hz * points_per_cycle)
    return list(zip(t.tolist(), (amplitude_m * np.sin(2 * np.pi * frequency_hz * t)).tolist()))


# --- named programs -------------------------------------------------------------------------

def reduced_program(table1_hold_s=60.0, long_hold_s=300.0) -> list:
    """A Table-1 subset plus the validation histories every catalogue entry needs."""
    tests = []
    for a in (4.0, 6.0, 8.0):
        for r in (4.0, 1.0, 0.5):
            tests.append(ramp_hold(f"T1_d{a:g}_r{r:g}", a * MM, r, table1_hold_s, rest_s=30.0))
    tests += [ramp_hold("neg_d4", -4 * MM, 1.0, 30.0), ramp_hold("neg_d8", -8 * MM, 1.0, 30.0)]
    tests += [triangle("tri_d6_fast", 6 * MM, 6 * MM), triangle("tri_d6_mid", 6 * MM, 1.5 * MM),
              triangle("tri_d6_slow", 6 * MM, 0.3 * MM, cycles=1),
              triangle("tri_d8_mid", 8 * MM, 2 * MM)]
    tests.append(sine("sine_d3_0.5Hz", 3 * MM, 0.5, 5))
    tests.append(ramp_hold("long_hold_d6", 6 * MM, 1.0, long_hold_s, rest_s=60.0))
    tests.append(ramp_hold("repeat_d4", 4 * MM, 1.0, 30.0))
    return tests


def table1_program(hold_s=60.0) -> list:
    """Table 1 alone at three amplitudes and three rise times: 9 ramp-holds."""
    return [ramp_hold(f"T1_d{a:g}_r{r:g}", a * MM, r, hold_s, rest_s=30.0)
            for a in (4.0, 6.0, 8.0) for r in (4.0, 1.0, 0.5)]


def small_program(hold_s=60.0) -> list:
    """Two ramp-holds, two triangles and a 1 Hz sine."""
    return [ramp_hold("rh_d4", 4 * MM, 1.0, hold_s), ramp_hold("rh_d8", 8 * MM, 1.0, hold_s),
            triangle("tri_fast", 6 * MM, 6 * MM), triangle("tri_slow", 6 * MM, 1.5 * MM),
            sine("sine_1Hz", 3 * MM, 1.0, 5)]


def fast_history_specs(amplitude_m=6e-3):
    """Triangles and sines faster than the paper's shortest rise time (validation histories)."""
    a = amplitude_m
    return [
        TestSpec("tri_fast", "triangle", triangle_points(a, 0.05, 2),
                 {"amplitude_m": a, "rate_m_per_s": 0.05}),
        TestSpec("tri_slow", "triangle", triangle_points(a, 0.002, 1),
                 {"amplitude_m": a, "rate_m_per_s": 0.002}),
        TestSpec("sine_2hz", "sine", sine_points(a / 2, 2.0, 10),
                 {"amplitude_m": a / 2, "frequency_hz": 2.0, "cycles": 10}),
    ]


def table1_specs(amplitudes_m=TABLE1_AMPLITUDES_M, rise_times_s=TABLE1_RISE_TIMES_S,
                 test_end_s=120.0):
    """The paper's Table 1 matrix, each ramp held until test_end_s (no unload: the lab-like
    assembly adds it)."""
    return [TestSpec(f"rh_{a * 1e3:g}mm_{r:g}s", "ramp_hold", ramp_hold_points(a, r, test_end_s),
                     {"amplitude_m": a, "rise_time_s": r, "hold_s": test_end_s - r})
            for a in amplitudes_m for r in rise_times_s]


def lab_program():
    """The lab-like campaign's tests: Table 1 in full plus the fast histories."""
    return table1_specs() + fast_history_specs()


# name -> (tests(hold_s), what it is); "lab" is assembled the lab way (campaign.build_campaign)
NAMED = {
    "table1+validation": (lambda hold: reduced_program(table1_hold_s=hold, long_hold_s=5 * hold),
                          "Table 1 subset (3 amplitudes x 3 rise times), negative ramp-holds, "
                          "triangles at 4 rates, a 0.5 Hz sine, a long hold, a repeat: 18 tests"),
    "table1": (table1_program, "Table 1 subset alone: 9 ramp-holds (4, 6, 8 mm; 4, 1, 0.5 s)"),
    "small": (small_program, "2 ramp-holds, 2 triangles, a 1 Hz sine"),
    "lab": (lambda hold: lab_program(),
            "the paper's Table 1 in full (30 ramp-holds to 120 s) and 3 fast histories, "
            "2 s unload and 300 s rest after each (lab-like; --hold does not apply)"),
}


def named_program(name: str, hold_s: float = 60.0) -> list:
    """The tests [TestSpec] of the program called `name` (NAMED), Table-1 holds of hold_s (s)."""
    return NAMED[name][0](hold_s)


def program_yaml(tests, rate_hz: float, name: str = "diagnosis_reduced",
                 lead_in_s: float = 5.0) -> str:
    """The same tests as a rig program (bushing_ros/rig/program.py format), for rig_emulator.

    Histories match `sampling.render`'s: a ramp-hold's unload is the program's return_time,
    each test's rest follows it. Sines start at d = 0 (offset 0), as the generated ones do.
    When the last test is not a ramp-hold the rig's record ends one sample later (its return
    to zero takes >= 1 sample, and its final rest is the lead-in, which cannot give it back).
    """
    lines = [f"name: {name}", f"sample_rate: {rate_hz:g} Hz", f"lead_in: {lead_in_s:g} s",
             "tests:"]
    for spec in tests:
        m = spec.meta
        head = f"  - {{id: {spec.id}, kind: {spec.kind}, "
        amp = f"amplitude: {m['amplitude_m'] / MM:.9g} mm"
        if spec.kind == "ramp_hold" and "unload_s" in m:
            body = (f"{amp}, rise_time: {m['rise_time_s']:g} s, hold: {m['hold_s']:g} s, "
                    f"return_time: {m['unload_s']:g} s")
        elif spec.kind == "triangle" and "cycles" in m:
            body = (f"{amp}, rate: {m['rate_m_per_s'] / MM:.9g} mm/s, "
                    f"cycles: {m['cycles']}")
        elif spec.kind == "sine" and spec.sine:
            body = f"{amp}, frequency: {m['frequency_hz']:g} Hz, cycles: {m['cycles']}"
        else:
            raise ValueError(f"{spec.id}: kind {spec.kind!r} has no program form here")
        rest_s = spec.rest_s
        if spec.kind != "ramp_hold":
            # the rig always returns to zero over >= 1 sample after the window; the
            # generated window already ends at zero, so that sample comes out of the rest
            body += f", return_time: {1.0 / rate_hz:.9g} s"
            rest_s -= 1.0 / rate_hz
        lines.append(head + body + f", rest: {rest_s:.9g} s}}")
    return "\n".join(lines) + "\n"
