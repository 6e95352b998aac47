"""The rules every parameter-file value is read with: units, numbers, bounds, member blocks.

One place for the base model (`params.py`) and every member of the family (`members/`), so a
bound is written once and every error names the file, the parameter and the rule broken.
"""

import math
import re

from ..errors import BadInput
from ..rig.units import digits
from ..rig.units import short as _short

DISPLACEMENT_UNITS = {"m": 1.0, "mm": 1000.0, "um": 1e6, "in": 1.0 / 0.0254,
                      "rad": 1.0, "mrad": 1000.0, "deg": 180.0 / math.pi}
FORCE_UNITS = {"N": 1.0, "kN": 1e-3, "lbf": 1.0 / 4.4482216152605,
               "N.m": 1.0, "Nm": 1.0, "N·m": 1.0, "N.mm": 1000.0}
# A rotational joint (a 6-DOF bushing is six joints): angle in, torque out (SI rad, N·m)
ANGLE_UNITS = ("rad", "mrad", "deg")
TORQUE_UNITS = ("N.m", "Nm", "N·m", "N.mm")
TIME_UNITS = {"s": 1.0, "ms": 1000.0}


class ParamsError(BadInput):
    """A parameter file or mapping that breaks a rule; str() is one line for the user."""


def fail(source, name, rule):
    raise ParamsError(f"{source}: parameter '{name}': {rule}")


_YAML11_FLOAT = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+$")


def number(source, name, value, positive=False, nonneg=False):
    if isinstance(value, str) and _YAML11_FLOAT.match(value.strip()):
        value = float(value)  # '1e-3': YAML 1.1 reads a string, rcl's parser a double
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        fail(source, name, f"must be a number, got {_short(value)}")
    try:
        value = float(value)
    except OverflowError:  # an integer of hundreds of digits
        fail(source, name, f"is out of range (an integer of {digits(value)} digits)")
    if not math.isfinite(value):
        fail(source, name, f"must be finite, got {value!r}")
    if positive and not value > 0:
        fail(source, name, f"must be > 0, got {value!r}")
    if nonneg and value < 0:
        fail(source, name, f"must be >= 0, got {value!r}")
    return value


def bounded(source, name, value, bound, unit=""):
    """A number inside `bound` (a `member.Bound`); the message gives the bound in file units."""
    v = number(source, name, value)
    unit = f" {unit}" if unit else ""
    lo, hi = bound.lo, bound.hi
    if lo is not None and (v < lo or (bound.lo_open and v == lo)):
        fail(source, name, f"must be {'>' if bound.lo_open else '>='} {lo:g}{unit}, got {v!r}")
    if hi is not None and (v > hi or (bound.hi_open and v == hi)):
        fail(source, name, f"must be {'<' if bound.hi_open else '<='} {hi:g}{unit}, got {v!r}")
    return v


def member_block(flat: dict, source: str, member: str, known: tuple):
    """A member's {key: value} (without prefix), or None when absent or `enabled: false`."""
    prefix = f"model.{member}."
    sub = {k[len(prefix):]: v for k, v in flat.items() if k.startswith(prefix)}
    if not sub:
        return None
    for key in sub:
        if key not in known and key != "enabled":
            fail(source, prefix + key, f"is not a parameter of {member} "
                 f"(known: {', '.join(known)}, enabled)")
    enabled = sub.pop("enabled", True)
    if not isinstance(enabled, bool):
        fail(source, prefix + "enabled", f"must be true or false, got {enabled!r}")
    if not enabled:
        return None
    for key in known:
        if key not in sub:
            fail(source, prefix + key, f"is required when {member} is on")
    return sub


def unit(source, flat, key, table, default):
    value = flat.get(key, default)
    if not isinstance(value, str) or value not in table:
        fail(source, key, f"unknown unit {_short(value)} (known: {', '.join(table)})")
    return value


def units_of(flat: dict, source: str) -> dict:
    units = {
        "displacement": unit(source, flat, "units.displacement", DISPLACEMENT_UNITS, "mm"),
        "force": unit(source, flat, "units.force", FORCE_UNITS, "N"),
        "time": unit(source, flat, "units.time", TIME_UNITS, "s"),
    }
    if (units["displacement"] in ANGLE_UNITS) != (units["force"] in TORQUE_UNITS):
        fail(source, "units.force", f"{units['force']!r} does not go with displacement unit "
             f"{units['displacement']!r} (an angle takes a torque: rad with N.m)")
    return units
