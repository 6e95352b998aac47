""""Measured" campaigns with a hidden effect: the test bench of the diagnosis.

Truth = the paper's Table-2 bushing plus zero, one or two effects of the discrepancy catalogue
(or backlash in the fixture, which is outside it), each at a magnitude drawn from a realistic
range with a seed; the load cell adds white noise. The truth runs through the core model family
(`BushingState` with the members switched on), not through the vectorised columns the
diagnosis fits with (`columns.py`), so a diagnosis test compares two codes.
"""

from dataclasses import dataclass, field

import numpy as np

from ..logs.records import Campaign, TestRecord
from ..model.extensions import (
    DahlFriction,
    MullinsSoftening,
    SensorDrift,
    ShiftFactor,
    with_member,
)
from ..model.members.amplitude_dependent_relaxation import D_REF_M
from ..model.pipkin_rogers import (
    BushingModel,
    BushingState,
    PronySeries,
    ViscoelasticTerm,
    paper_model,
)

MM = 1e-3
CATALOGUE = ("fast_relaxation", "slow_relaxation", "elastic_nonlinearity", "asymmetry",
             "amplitude_dependent_relaxation", "friction", "mullins", "sensor_drift")
OUTSIDE = ("backlash",)


# --- programs ---------------------------------------------------------------------------

@dataclass
class TestSpec:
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


def ramp_hold(tid, amplitude_m, rise_time_s, hold_s, unload_s=1.0, rest_s=20.0):
    a, r = amplitude_m, rise_time_s
    return TestSpec(tid, "ramp_hold", [(0.0, 0.0), (r, a), (r + hold_s, a),
                                       (r + hold_s + unload_s, 0.0)],
                    {"amplitude_m": a, "rise_time_s": r, "hold_s": hold_s,
                     "unload_s": unload_s}, rest_s)


def triangle(tid, amplitude_m, rate_m_per_s, cycles=2, rest_s=20.0):
    half = abs(amplitude_m) / rate_m_per_s
    pts = [(0.0, 0.0)]
    for c in range(cycles):
        pts += [((2 * c + 1) * half, amplitude_m), ((2 * c + 2) * half, 0.0)]
    return TestSpec(tid, "triangle", pts, {"amplitude_m": amplitude_m,
                                           "rate_m_per_s": rate_m_per_s, "cycles": cycles},
                    rest_s)


def sine(tid, amplitude_m, frequency_hz, cycles, rest_s=20.0):
    return TestSpec(tid, "sine", [(0.0, 0.0), (cycles / frequency_hz, 0.0)],
                    {"amplitude_m": amplitude_m, "frequency_hz": frequency_hz,
                     "cycles": cycles}, rest_s, sine=(amplitude_m, frequency_hz, cycles))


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


def render(tests, rate_hz: float, lead_rest_s: float = 5.0):
    """Sample times (int ns) and commanded displacement (m), plus each test's sample range."""
    dt_ns = int(round(1e9 / rate_hz))
    pieces_d, windows = [], []
    n0 = 0
    t_start = lead_rest_s
    n_lead = int(round(lead_rest_s * rate_hz))
    pieces_d.append(np.zeros(n_lead))
    n0 = n_lead
    for spec in tests:
        n_test = int(round(spec.duration_s * rate_hz)) + 1
        tt = np.arange(n_test) / rate_hz
        if spec.sine:
            a, fr, _ = spec.sine
            dd = a * np.sin(2 * np.pi * fr * tt)
            dd[-1] = 0.0
        else:
            wt, wd = zip(*spec.waypoints)
            dd = np.interp(tt, wt, wd)
        # the rig rests lead_in after the last test, whatever the test's own rest
        rest_s = lead_rest_s if spec is tests[-1] else spec.rest_s
        n_rest = int(round(rest_s * rate_hz))
        windows.append((spec, n0, n0 + n_test))
        pieces_d += [dd, np.zeros(n_rest)]
        n0 += n_test + n_rest
        t_start += spec.duration_s + spec.rest_s
    d = np.concatenate(pieces_d)
    t_ns = np.arange(len(d), dtype=np.int64) * dt_ns
    return t_ns, d, windows


# --- truth ------------------------------------------------------------------------------

@dataclass
class Truth:
    """The hidden model: Table 2 plus effects, each with its parameters (SI)."""

    effects: dict = field(default_factory=dict)   # name -> {param: value}
    noise_n: float = 0.5

    def describe(self) -> str:
        parts = [f"{k}({', '.join(f'{p}={v:.4g}' for p, v in ps.items())})"
                 for k, ps in self.effects.items()]
        return " + ".join(parts) if parts else "clean"


def draw_truth(effects, rng, noise_n=0.5) -> Truth:
    """Magnitudes drawn from ranges that a real bushing or rig shows, loud enough to matter."""
    base = paper_model()
    g1, g3 = base.terms[0].relaxation.g_inf, base.terms[1].relaxation.g_inf
    out = {}
    for name in effects:
        u = rng.uniform
        if name == "fast_relaxation":
            rho = u(0.10, 0.25)
            out[name] = {"tau_s": u(0.15, 0.35), "g_d": rho * g1, "g_d3": rho * g3}
        elif name == "slow_relaxation":
            # below ~8 % the baseline's own longest mode takes up most of it (its held-out
            # error is then under 2x the noise floor, too close for a 50 % gain to show)
            rho = u(0.08, 0.15)
            out[name] = {"tau_s": u(250.0, 600.0), "g_d": rho * g1, "g_d3": rho * g3}
        elif name == "elastic_nonlinearity":
            # a d^5 stiffening worth 4..10 % of the force at 8 mm
            share = u(0.04, 0.10)
            out[name] = {"g_inf_d5": share * g3 * (8 * MM) ** 3 / (8 * MM) ** 5}
        elif name == "asymmetry":
            share = u(0.04, 0.10) * rng.choice([-1.0, 1.0])
            out[name] = {"g_inf_d2": share * g3 * (8 * MM) ** 3 / (8 * MM) ** 2}
        elif name == "amplitude_dependent_relaxation":
            out[name] = {"c": u(0.35, 0.7), "d_ref_m": D_REF_M}
        elif name == "friction":
            out[name] = {"force_N": u(8.0, 20.0), "slip_m": u(0.05, 0.15) * MM}
        elif name == "mullins":
            out[name] = {"softening": u(0.08, 0.2), "width_m": u(1.0, 3.0) * MM}
        elif name == "sensor_drift":
            # a 25 kN cell's zero moves ~5 N per degree C: offsets of a few N and a drift of
            # ~10 N over the campaign. Below ~4 N the paper model absorbs part of it (a d mode
            # of ~800 s with a negative g_inf), and the held-out error is then within 2x of
            # the noise floor, where a 50 % gain cannot be shown.
            out[name] = {"offset_N": u(4.0, 10.0) * rng.choice([-1.0, 1.0]),
                         "rate_N_per_s": u(4e-3, 8e-3) * rng.choice([-1.0, 1.0])}
        elif name == "backlash":
            out[name] = {"gap_m": u(0.15, 0.3) * MM}
        else:
            raise ValueError(f"unknown effect {name!r}")
    return Truth(out, noise_n)


def truth_model(truth: Truth) -> BushingModel:
    """The truth as a model of the family (extra modes and bases, members switched on)."""
    base = paper_model()
    terms = {t.basis_name: [t.relaxation.g_inf, list(t.relaxation.g), list(t.relaxation.tau)]
             for t in base.terms}
    eff = truth.effects
    for name in ("fast_relaxation", "slow_relaxation"):
        if name in eff:
            for b in ("d", "d3"):
                terms[b][1].append(eff[name][f"g_{b}"])
                terms[b][2].append(eff[name]["tau_s"])
    if "elastic_nonlinearity" in eff:
        terms["d5"] = [eff["elastic_nonlinearity"]["g_inf_d5"], [], []]
    if "asymmetry" in eff:
        terms["d2"] = [eff["asymmetry"]["g_inf_d2"], [], []]
    model = BushingModel(terms=tuple(
        ViscoelasticTerm(b, PronySeries(v[0], tuple(v[1]), tuple(v[2])))
        for b, v in terms.items()))
    members = {"amplitude_dependent_relaxation": lambda p: ShiftFactor(p["c"], p["d_ref_m"]),
               "friction": lambda p: DahlFriction(p["force_N"], p["slip_m"]),
               "mullins": lambda p: MullinsSoftening(p["softening"], p["width_m"]),
               "sensor_drift": lambda p: SensorDrift(p["offset_N"], p["rate_N_per_s"])}
    for name, make in members.items():
        if name in eff:
            model = with_member(model, name, make(eff[name]))
    return model


def _play(d, gap):
    """Backlash: the specimen follows the actuator only after the gap is taken up."""
    out = np.empty(len(d))
    s = 0.0
    half = 0.5 * gap
    for i, x in enumerate(d.tolist()):
        s = min(max(s, x - half), x + half)
        out[i] = s
    return out


def true_force(truth: Truth, t_ns, d_actuator):
    """Noise-free force (N) the load cell sees, and the displacement the specimen saw."""
    eff = truth.effects
    d = _play(d_actuator, eff["backlash"]["gap_m"]) if "backlash" in eff else d_actuator
    return BushingState(truth_model(truth)).simulate_ns(t_ns, d), d


def thin_rests(t_ns, d, windows, rate_hz, rest_rate_hz):
    """The record with its rests logged at rest_rate_hz (every k-th sample of the test rate,
    k = round(rate / rest_rate)); tests keep every sample. Windows are re-indexed."""
    k = max(1, int(round(rate_hz / float(rest_rate_hz))))
    keep = np.zeros(len(t_ns), dtype=bool)
    keep[::k] = True
    for _spec, i0, i1 in windows:
        keep[max(i0 - 1, 0):i1] = True     # with the rest sample just before the test
    keep[-1] = True
    new_index = np.cumsum(keep) - 1
    windows = [(spec, int(new_index[i0]), int(new_index[i1 - 1]) + 1)
               for spec, i0, i1 in windows]
    return t_ns[keep], d[keep], windows


def generate(effects=(), seed=0, rate_hz=20.0, tests=None, noise_n=0.5, truth=None,
             rest_rate_hz=None):
    """A measured campaign (in memory) and the truth behind it. rest_rate_hz: log the rests
    at that lower rate (a mixed-rate record, as labs log them)."""
    rng = np.random.default_rng(seed)
    truth = truth or draw_truth(effects, rng, noise_n)
    tests = tests or reduced_program()
    t_ns, d_cmd, windows = render(tests, rate_hz)
    if rest_rate_hz is not None:
        t_ns, d_cmd, windows = thin_rests(t_ns, d_cmd, windows, rate_hz, rest_rate_hz)
    f_true, _ = true_force(truth, t_ns, d_cmd)
    f = f_true + rng.normal(0.0, truth.noise_n, len(f_true))
    records = [TestRecord(spec.id, spec.kind, t_ns[i0:i1], d_cmd[i0:i1], f[i0:i1],
                          dict(spec.meta)) for spec, i0, i1 in windows]
    meta = {"program": "diagnosis_reduced", "sample_rate_hz": rate_hz}
    if rest_rate_hz is not None:
        meta["rest_rate_hz"] = float(rest_rate_hz)
    camp = Campaign(t_ns, d_cmd, f, records, meta=meta)
    return camp, truth


def write_mcap(campaign, path) -> int:
    """Record a generated campaign as the rig does (same MCAP layout, via logs.mcap_io)."""
    from ..logs.mcap_io import write_campaign_file

    return write_campaign_file(path, campaign)


def program_yaml(tests, rate_hz: float, name: str = "diagnosis_reduced",
                 lead_in_s: float = 5.0) -> str:
    """The same tests as a rig program (bushing_ros/rig/program.py format), for rig_emulator.

    Histories match the generator's: a ramp-hold's unload is the program's return_time, each
    test's rest follows it. Sines start at d = 0 (offset 0), as the generator's do.
    """
    lines = [f"name: {name}", f"sample_rate: {rate_hz:g} Hz", f"lead_in: {lead_in_s:g} s",
             "tests:"]
    for spec in tests:
        m = spec.meta
        head = f"  - {{id: {spec.id}, kind: {spec.kind}, "
        amp = f"amplitude: {m['amplitude_m'] / MM:.9g} mm"
        if spec.kind == "ramp_hold":
            body = (f"{amp}, rise_time: {m['rise_time_s']:g} s, hold: {m['hold_s']:g} s, "
                    f"return_time: {m['unload_s']:g} s")
        elif spec.kind == "triangle":
            body = (f"{amp}, rate: {m['rate_m_per_s'] / MM:.9g} mm/s, "
                    f"cycles: {m['cycles']}")
        elif spec.kind == "sine":
            body = f"{amp}, frequency: {m['frequency_hz']:g} Hz, cycles: {m['cycles']}"
        else:
            raise ValueError(f"{spec.id}: kind {spec.kind!r} has no program form here")
        rest_s = spec.rest_s
        if spec.kind != "ramp_hold":
            # the rig always returns to zero over >= 1 sample after the window; the
            # generator's window already ends at zero, so that sample comes out of the rest
            body += f", return_time: {1.0 / rate_hz:.9g} s"
            rest_s -= 1.0 / rate_hz
        lines.append(head + body + f", rest: {rest_s:.9g} s}}")
    return "\n".join(lines) + "\n"
