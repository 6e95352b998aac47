"""The candidate extensions of the discrepancy catalogue, as additions to a fitted structure.

A candidate says which columns it adds (`extend`), where its own shape parameters start and
how far they may go (`starts`, `bounds`), and how to read its fitted parameters back (`report`).
The shape ranges come from the data (shortest rise time, longest hold), not from the truth.
"""

from dataclasses import dataclass

import numpy as np

from . import columns
from .fit import Structure

MM = 1e-3


@dataclass(frozen=True)
class DataScales:
    """What the candidates' ranges are made from: the record's own time scales."""

    dt: float
    shortest_rise_s: float
    longest_hold_s: float
    record_s: float
    d_max_m: float = 8 * MM     # largest |d| of the record

    @property
    def d_factor(self) -> float:
        """How much larger than the paper's 8 mm the tested range is (>= 1): displacement
        ranges (slip, Mullins width) widen with it, the shift constant narrows with its
        square, so that a 400 mm elastomer test is searched as an 8 mm bushing is."""
        return max(1.0, self.d_max_m / (8 * MM))


class Candidate:
    name = ""
    adds = ""            # what the extension is, for the report

    def extend(self, structure: Structure) -> Structure:
        raise NotImplementedError

    def starts(self, structure: Structure, scales: DataScales) -> list:
        return [{}]

    def bounds(self, structure: Structure, scales: DataScales) -> dict:
        return {}

    def report(self, fit, structure_before: Structure) -> dict:
        raise NotImplementedError

    def admissible(self, params: dict) -> bool:
        """Physically possible fitted values (a candidate that needs others is rejected)."""
        return True


class _ExtraMode(Candidate):
    def extend(self, s):
        return s.extended(modes=s.modes + (("d", "d3"),))

    def _key(self, s):
        return f"tau[{len(s.modes)}]"

    def report(self, fit, before):
        k = len(before.modes)
        a = fit.amplitudes
        return {"tau_s": fit.shapes[f"tau[{k}]"],
                "g_d_N_per_m": a[f"d.g@tau[{k}]"], "g_d3_N_per_m3": a[f"d3.g@tau[{k}]"]}

    def admissible(self, p):
        # the mode must relax (R decreasing in time) over the tested range
        d = 8 * MM
        return p["g_d_N_per_m"] * d + p["g_d3_N_per_m3"] * d ** 3 > 0.0


class FastRelaxation(_ExtraMode):
    name = "fast_relaxation"
    adds = "an extra Prony mode (on d and d^3) faster than the shortest rise time"

    def starts(self, s, sc):
        top = sc.shortest_rise_s
        return [{self._key(s): top * q} for q in (0.2, 0.4, 0.7)]

    def bounds(self, s, sc):
        return {self._key(s): (0.5 * sc.dt, sc.shortest_rise_s)}


class SlowRelaxation(_ExtraMode):
    name = "slow_relaxation"
    adds = "an extra Prony mode (on d and d^3) slower than the holds of the calibration tests"

    def starts(self, s, sc):
        return [{self._key(s): sc.longest_hold_s * q} for q in (0.7, 1.5, 3.0)]

    def bounds(self, s, sc):
        return {self._key(s): (0.3 * sc.longest_hold_s, 20.0 * sc.record_s)}


class _ExtraElastic(Candidate):
    basis = ""

    def extend(self, s):
        return s.extended(elastic=s.elastic + (self.basis,))

    def report(self, fit, before):
        return {f"g_inf_{self.basis}_SI": fit.amplitudes[f"{self.basis}.g_inf"]}


class ElasticNonlinearity(_ExtraElastic):
    name = "elastic_nonlinearity"
    adds = "a d^5 term in the long-time (elastic) force"
    basis = "d5"


class Asymmetry(_ExtraElastic):
    name = "asymmetry"
    adds = "an even d^2 term: force not odd in d (tension and compression differ)"
    basis = "d2"


class AmplitudeDependentRelaxation(Candidate):
    name = "amplitude_dependent_relaxation"
    adds = "a shift factor log10 a(d) = -c (d / 8 mm)^2 on every relaxation time"

    def extend(self, s):
        return s.extended(shift=True)

    def starts(self, s, sc):
        return [{"shift_c": c / sc.d_factor ** 2} for c in (-0.4, 0.2, 0.5)]

    def bounds(self, s, sc):
        return {"shift_c": (-1.5 / sc.d_factor ** 2, 1.5 / sc.d_factor ** 2)}

    def report(self, fit, before):
        return {"c": fit.shapes["shift_c"], "d_ref_m": columns.D_REF_M}


class Friction(Candidate):
    name = "friction"
    adds = "a rate-independent friction element (Dahl) in parallel"

    def extend(self, s):
        return s.extended(friction=True)

    def starts(self, s, sc):
        return [{"friction_slip_m": y * MM * sc.d_factor} for y in (0.03, 0.1, 0.3)]

    def bounds(self, s, sc):
        return {"friction_slip_m": (0.003 * MM * sc.d_factor, 2.0 * MM * sc.d_factor)}

    def report(self, fit, before):
        return {"force_N": fit.amplitudes["friction.force_N"],
                "slip_m": fit.shapes["friction_slip_m"]}

    def admissible(self, params):
        return params["force_N"] > 0.0   # a slider dissipates


class Mullins(Candidate):
    name = "mullins"
    adds = "softening below the largest past displacement: 1 - s erf((d_max - |d|) / width)"

    def extend(self, s):
        return s.extended(mullins=True)

    def starts(self, s, sc):
        return [{"mullins_softening": e, "mullins_width_m": w * MM * sc.d_factor}
                for e in (0.05, 0.15) for w in (0.5, 2.0)]

    def bounds(self, s, sc):
        k = sc.d_factor
        return {"mullins_softening": (-0.5, 0.95),
                "mullins_width_m": (0.02 * MM * k, 20 * MM * k)}

    def report(self, fit, before):
        return {"softening": fit.shapes["mullins_softening"],
                "width_m": fit.shapes["mullins_width_m"]}

    def admissible(self, params):
        return params["softening"] > 0.0   # Mullins softens, it never stiffens


class SensorDrift(Candidate):
    name = "sensor_drift"
    adds = "a load-cell offset and a linear drift in time (instrument, not material)"

    def extend(self, s):
        return s.extended(drift=True)

    def report(self, fit, before):
        return {"offset_N": fit.amplitudes["drift.offset_N"],
                "rate_N_per_s": fit.amplitudes["drift.rate_N_per_s"]}


CANDIDATES = (FastRelaxation(), SlowRelaxation(), ElasticNonlinearity(), Asymmetry(),
              AmplitudeDependentRelaxation(), Friction(), Mullins(), SensorDrift())


def by_name(name: str) -> Candidate:
    for c in CANDIDATES:
        if c.name == name:
            return c
    raise KeyError(name)


def applicable(candidate: Candidate, structure: Structure) -> bool:
    """A candidate that is already in the structure is not offered again."""
    flags = {"amplitude_dependent_relaxation": structure.shift, "friction": structure.friction,
             "mullins": structure.mullins, "sensor_drift": structure.drift,
             "elastic_nonlinearity": "d5" in structure.elastic,
             "asymmetry": "d2" in structure.elastic}
    return not flags.get(candidate.name, False)


def baseline_structure() -> Structure:
    """The paper's model: d and d^3, two Prony modes each (Eq. 13, 16)."""
    return Structure()


def baseline_starts(scales: DataScales) -> list:
    """Generic starting time constants: one short, one long for each basis (no Table-2 hint)."""
    short = max(2.0 * scales.shortest_rise_s, 1.0)
    long_ = max(0.3 * scales.longest_hold_s, 5.0 * short)
    # the geometric middle as well: from the first two alone the fit can end with two nearly
    # equal d modes of cancelling amplitudes, ~7x the SSE of the proper optimum (seen at 20 Hz)
    mid = float(np.sqrt(short * long_))
    return [{"tau[0]": short, "tau[1]": long_, "tau[2]": short, "tau[3]": long_},
            {"tau[0]": 2 * short, "tau[1]": long_, "tau[2]": short, "tau[3]": long_},
            {"tau[0]": mid, "tau[1]": long_, "tau[2]": short, "tau[3]": mid}]


def baseline_bounds(scales: DataScales) -> dict:
    lo, hi = 0.5 * scales.dt, 20.0 * scales.record_s
    return {f"tau[{i}]": (lo, hi) for i in range(4)}

