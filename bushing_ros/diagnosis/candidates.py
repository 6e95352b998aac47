"""The candidate extensions of the discrepancy catalogue, as additions to a fitted structure.

A candidate says which columns it adds (`extend`), where its own shape parameters start and
how far they may go (`starts`, `bounds`), and how to read its fitted parameters back (`report`).
The shape ranges come from the data (shortest rise time, longest hold), not from the truth.
"""

from dataclasses import dataclass

import numpy as np

from .fit import Structure

MM = 1e-3


@dataclass(frozen=True)
class DataScales:
    """What the candidates' ranges are made from: the record's own time scales."""

    dt: float
    shortest_rise_s: float
    longest_hold_s: float
    record_s: float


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
    adds = "a shift factor a(d) = exp(-beta (d / 8 mm)^2) on every relaxation time"

    def extend(self, s):
        return s.extended(shift=True)

    def starts(self, s, sc):
        return [{"shift_beta": b} for b in (-0.8, 0.5, 1.2)]

    def bounds(self, s, sc):
        return {"shift_beta": (-3.0, 3.0)}

    def report(self, fit, before):
        return {"shift_beta": fit.shapes["shift_beta"]}


class Friction(Candidate):
    name = "friction"
    adds = "a rate-independent friction element (spring + slider, Jenkins/Berg type)"

    def extend(self, s):
        return s.extended(friction=True)

    def starts(self, s, sc):
        return [{"friction_yield_m": y * MM} for y in (0.05, 0.2, 0.6)]

    def bounds(self, s, sc):
        return {"friction_yield_m": (0.005 * MM, 3.0 * MM)}

    def report(self, fit, before):
        return {"force_N": fit.amplitudes["friction.force_N"],
                "yield_m": fit.shapes["friction_yield_m"]}


class Mullins(Candidate):
    name = "mullins"
    adds = "softening below the largest past displacement: factor 1 - eta (1 - |d| / d_max)"

    def extend(self, s):
        return s.extended(mullins=True)

    def starts(self, s, sc):
        return [{"mullins_eta": e} for e in (0.1, 0.3)]

    def bounds(self, s, sc):
        return {"mullins_eta": (-0.5, 0.9)}

    def report(self, fit, before):
        return {"eta": fit.shapes["mullins_eta"]}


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
    return [{"tau[0]": short, "tau[1]": long_, "tau[2]": short, "tau[3]": long_},
            {"tau[0]": 2 * short, "tau[1]": long_, "tau[2]": short, "tau[3]": long_}]


def baseline_bounds(scales: DataScales) -> dict:
    lo, hi = 0.5 * scales.dt, 20.0 * scales.record_s
    return {f"tau[{i}]": (lo, hi) for i in range(4)}


assert np  # numpy is used by callers through this module's ranges
