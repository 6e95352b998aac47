"""Rig settings (actuator, load cell, limits), from a YAML file with units; all off by default.

    actuator: {natural_frequency: 15 Hz, damping_ratio: 0.7}   # absent: actual = command
    load_cell: {noise_sigma: 0.2 N, resolution: 0.05 N}
    limits: {stroke: 25 mm, force: 1500 N}
    abort_return_time: 1 s       # how fast the rig returns to zero when it aborts a test
"""

from dataclasses import asdict, dataclass
from pathlib import Path

from ..errors import BadInput
from ..yaml_files import load_yaml_file
from .actuator import SecondOrderActuator
from .loadcell import LoadCell
from .units import file_units, quantity, short

MAX_RIG_BYTES = 1024 * 1024
# Largest value each setting can mean, SI (beyond them the actuator's discretisation overflows,
# or an abort's return ramp would need more samples than any campaign holds)
MAX_SI = {"actuator.natural_frequency": 1e6, "actuator.damping_ratio": 1e3,
          "load_cell.noise_sigma": 1e9, "load_cell.resolution": 1e9, "limits.stroke": 100.0,
          "limits.force": 1e12, "abort_return_time": 1e5}


@dataclass(frozen=True)
class RigConfig:
    """The rig's settings in SI: actuator natural frequency (Hz, None: the actual displacement
    is the command) and damping ratio, load-cell noise sigma and resolution (N, 0: off),
    stroke and force limits (m, N, None: none) and the time of the return to zero after an
    abort (s)."""
    actuator_natural_frequency_hz: float | None = None
    actuator_damping_ratio: float = 0.7
    noise_sigma_N: float = 0.0
    resolution_N: float = 0.0
    stroke_limit_m: float | None = None
    force_limit_N: float | None = None
    abort_return_time_s: float = 1.0

    @property
    def actuator(self) -> SecondOrderActuator | None:
        if self.actuator_natural_frequency_hz is None:
            return None
        return SecondOrderActuator(self.actuator_natural_frequency_hz, self.actuator_damping_ratio)

    @property
    def load_cell(self) -> LoadCell:
        return LoadCell(self.noise_sigma_N, self.resolution_N)

    def metadata(self) -> dict:
        """Flat string values for the `bushing_ros.campaign` record ('none' = off)."""
        return {f"rig.{k}": ("none" if v is None else repr(float(v)))
                for k, v in asdict(self).items()}


def rig_config_from_dict(doc: dict, source: str = "<rig>") -> RigConfig:
    """A RigConfig from a rig file's parsed YAML (sections actuator, load_cell, limits and
    abort_return_time; quantities with units, bare numbers in the file's `units`); None gives
    the all-off rig. BadInput naming `source` and the field for an unknown key or a bad
    value."""
    if doc is None:
        return RigConfig()
    if not isinstance(doc, dict):
        raise BadInput(f"{source}: expected a mapping (actuator, load_cell, limits)")
    units = file_units(doc, source)
    sections = {"actuator": {"natural_frequency", "damping_ratio", "enabled"},
                "load_cell": {"noise_sigma", "resolution"}, "limits": {"stroke", "force"}}
    for key in doc:
        if key not in sections and key not in ("abort_return_time", "units"):
            raise BadInput(f"{source}: field '{key}': unknown; rig fields are "
                           f"{sorted(sections) + ['abort_return_time', 'units']}")
    values = {}
    for name, allowed in sections.items():
        sec = doc.get(name) or {}
        if not isinstance(sec, dict):
            raise BadInput(f"{source}: field '{name}': expected a mapping")
        for key in sec:
            if key not in allowed:
                raise BadInput(f"{source}: field '{name}.{key}': unknown; use {sorted(allowed)}")
        values[name] = sec

    def q(section, key, dim, positive=True):
        where_field = f"{section}.{key}"
        x = quantity(values[section][key], dim, source, where_field, units)
        if (x <= 0) if positive else (x < 0):
            raise BadInput(f"{source}: field '{where_field}': must be "
                           f"{'> 0' if positive else '>= 0'}, got {short(values[section][key])}")
        hi = MAX_SI[where_field]
        if x > hi:
            raise BadInput(f"{source}: field '{where_field}': {x:g} is beyond what a rig can "
                           f"mean (at most {hi:g} in SI units)")
        return x

    act = values["actuator"]
    kw = {}
    if act and act.get("enabled", True) is not False and "natural_frequency" in act:
        kw["actuator_natural_frequency_hz"] = q("actuator", "natural_frequency", "frequency")
    elif act.get("enabled") is True:
        raise BadInput(f"{source}: field 'actuator.natural_frequency': required when enabled")
    if "damping_ratio" in act:
        kw["actuator_damping_ratio"] = q("actuator", "damping_ratio", "count")
    if "noise_sigma" in values["load_cell"]:
        kw["noise_sigma_N"] = q("load_cell", "noise_sigma", "force", positive=False)
    if "resolution" in values["load_cell"]:
        kw["resolution_N"] = q("load_cell", "resolution", "force", positive=False)
    if "stroke" in values["limits"]:
        kw["stroke_limit_m"] = q("limits", "stroke", "length")
    if "force" in values["limits"]:
        kw["force_limit_N"] = q("limits", "force", "force")
    if "abort_return_time" in doc:
        x = quantity(doc["abort_return_time"], "time", source, "abort_return_time", units)
        if not 0 <= x <= MAX_SI["abort_return_time"]:
            raise BadInput(f"{source}: field 'abort_return_time': must be from 0 to "
                           f"{MAX_SI['abort_return_time']:g} s, got {x:g} s")
        kw["abort_return_time_s"] = x
    return RigConfig(**kw)


def load_rig_config(path) -> RigConfig:
    """The RigConfig of the rig YAML file at `path` (bounded read, see rig_config_from_dict)."""
    path = Path(path)
    doc = load_yaml_file(path, MAX_RIG_BYTES, "rig file")
    return rig_config_from_dict(doc, str(path))
