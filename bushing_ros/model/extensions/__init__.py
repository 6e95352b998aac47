"""The extended bushing model family (issue 5): every entry of the discrepancy catalogue.

Full description, parameter-file keys and numerics: docs/model_family.md. In short, the force a
`BushingState` returns is the measured force

    F_meas = eta(|d|, d_max) * F_ve  +  F_friction  +  offset + rate * (t - t_first)

Parameter-file keys (file units; SI in the classes), each member off when its block is absent or
has `enabled: false`:

    model.basis: [d, d3, d5, d7, d2, d_abs_d, sinh]      bases; model.<basis>.{g_inf, g, tau}
    model.sinh.d_ref                                     > 0, displacement unit
    model.amplitude_dependent_relaxation.{c, d_ref}      log10 a(d) = -c (d/d_ref)^2, |c| <= 4
    model.friction.{force, slip}                         Dahl: force > 0 (force unit), slip > 0
    model.mullins.{softening, width}                     eta = 1 - softening erf((d_max-|d|)/width)
    model.sensor_drift.{offset, rate}                    force unit, force unit per time unit

Classes (frozen dataclasses, SI), stored in `BushingModel.extensions[name]`:

    ShiftFactor(c, d_ref_m)                   name 'amplitude_dependent_relaxation'
    DahlFriction(force_N, slip_m)             name 'friction'
    MullinsSoftening(softening, width_m)      name 'mullins'
    SensorDrift(offset_N, rate_N_per_s)       name 'sensor_drift'

Helpers: `with_member(model, name, member)`, `without_member(model, name)`,
`material_model(model)` (drops the instrument: what the specimen itself feels), `MEMBER_CLASSES`,
`MATERIAL_MEMBERS`, `INSTRUMENT_MEMBERS`. Bases with a parameter (`sinh`) live in
`ViscoelasticTerm.law`: `basis.make_basis("sinh", d_ref_m=...)`.
"""

from dataclasses import replace

from .friction import DahlFriction
from .mullins import MullinsSoftening
from .sensor_drift import SensorDrift
from .shift_factor import ShiftFactor

MEMBER_CLASSES = {
    "amplitude_dependent_relaxation": ShiftFactor,
    "friction": DahlFriction,
    "mullins": MullinsSoftening,
    "sensor_drift": SensorDrift,
}
MATERIAL_MEMBERS = ("amplitude_dependent_relaxation", "friction", "mullins")
INSTRUMENT_MEMBERS = ("sensor_drift",)


def with_member(model, name: str, member):
    """A copy of model with member `name` switched on (replaced if it was on)."""
    if name not in MEMBER_CLASSES:
        raise KeyError(f"unknown member {name!r} (known: {', '.join(MEMBER_CLASSES)})")
    return replace(model, extensions={**model.extensions, name: member})


def without_member(model, name: str):
    return replace(model, extensions={k: v for k, v in model.extensions.items() if k != name})


def material_model(model):
    """The model without instrument members: the force the specimen itself carries."""
    return replace(model, extensions={k: v for k, v in model.extensions.items()
                                      if k not in INSTRUMENT_MEMBERS})


def register(parsers: dict):
    """Add every member's parser to params.EXTENSION_PARSERS."""
    for name, cls in MEMBER_CLASSES.items():
        parsers[name] = cls.from_flat


__all__ = ["DahlFriction", "INSTRUMENT_MEMBERS", "MATERIAL_MEMBERS", "MEMBER_CLASSES",
           "MullinsSoftening", "SensorDrift", "ShiftFactor", "material_model", "register",
           "with_member", "without_member"]
