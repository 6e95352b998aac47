"""The units of every file a user writes: campaign programs, rig settings, parameter files, CSV
logs (`--units`). One table, one convention: each unit is its value in SI (1 mm = 1e-3 m,
1 kN = 1e3 N, 1 lbf = 4.4482216152605 N, 1 in = 0.0254 m, 1 deg = pi/180 rad).

A reader multiplies a file's number by its unit's value (`quantity`, `file_units`, the CSV's
`--units`); a parameter file's coefficients scale by the inverse, `per_si(unit)` (mm: 1000 per
m), which for every unit here is the decimal per-SI constant to the last bit.

Quantities in programs and rig files are numbers or "number unit" strings ("4 mm", "0.5 s",
"5 Hz"); a bare number is in the file's declared unit for its dimension (the `units:` mapping)
or SI.
"""

import math
import re
import sys

from .errors import BadInput

# dimension -> {unit: its value in SI}
UNITS = {
    "length": {"m": 1.0, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "cm": 1e-2, "in": 0.0254},
    "angle": {"rad": 1.0, "mrad": 1e-3, "deg": math.pi / 180.0},
    "time": {"s": 1.0, "ms": 1e-3, "min": 60.0, "h": 3600.0},
    "frequency": {"Hz": 1.0, "hz": 1.0, "kHz": 1e3, "mHz": 1e-3},
    "rate": {"m/s": 1.0, "mm/s": 1e-3, "um/s": 1e-6, "mm/min": 1e-3 / 60.0, "cm/s": 1e-2,
             "in/s": 0.0254},
    "force": {"N": 1.0, "kN": 1e3, "mN": 1e-3, "lbf": 4.4482216152605},
    "torque": {"N.m": 1.0, "Nm": 1.0, "N·m": 1.0, "N.mm": 1e-3},
    "count": {"": 1.0},
}
MM = UNITS["length"]["mm"]   # the millimetre in metres, for code that states sizes in mm

# the `units:` keys a program or rig file may use for bare numbers, per dimension
UNIT_KEYS = {"length": "displacement", "time": "time", "frequency": "frequency",
             "rate": "rate", "force": "force"}
MAX_QUANTITY_CHARS = 100
_QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([^\s\d].*?)?\s*$")
_EXAMPLE = {"length": "mm", "time": "s", "frequency": "Hz", "rate": "mm/s", "force": "N"}


def units_in(*dimensions: str) -> dict:
    """{unit: value in SI} of the named dimensions together (a joint's displacement is a
    length or an angle: `units_in("length", "angle")`)."""
    out = {}
    for dim in dimensions:
        out.update(UNITS[dim])
    return out


def per_si(unit: str, *dimensions: str) -> float:
    """How many `unit` make one SI unit (mm: 1000.0 per m), `unit` of `dimensions`."""
    return 1.0 / units_in(*dimensions)[unit]


def file_units(tree, where: str) -> dict:
    """{dimension: value in SI of the unit of bare numbers} from a file's optional `units:`
    mapping (e.g. displacement: mm); SI (1.0) for a dimension it does not name."""
    spec = tree.get("units", {}) if isinstance(tree, dict) else {}
    if spec is None:
        spec = {}
    if not isinstance(spec, dict):
        raise BadInput(f"{where}: field 'units': expected a mapping like {{displacement: mm}}")
    out = {dim: 1.0 for dim in UNITS}
    known = {v: k for k, v in UNIT_KEYS.items()}
    for key, unit in spec.items():
        dim = known.get(key)
        if dim is None:
            raise BadInput(f"{where}: field 'units.{key}': unknown; use one of "
                           f"{sorted(known)}")
        if not isinstance(unit, str) or unit not in UNITS[dim]:
            raise BadInput(f"{where}: field 'units.{key}': unknown unit {short(unit)}; use one "
                           f"of {sorted(UNITS[dim])}")
        out[dim] = UNITS[dim][unit]
    return out


def quantity(value, dimension: str, where: str, field: str, units=None) -> float:
    """The SI value of a number (in `units[dimension]`, from `file_units`, else SI) or of a
    "number unit" string; BadInput naming `where` and `field`."""
    table = UNITS[dimension]
    if isinstance(value, bool):
        raise BadInput(f"{where}: field '{field}': expected a {dimension}, got {value!r}")
    if isinstance(value, int) and abs(value) > 2 ** 1000:
        raise BadInput(f"{where}: field '{field}': out of range (an integer of "
                       f"{digits(value)} digits)")
    if isinstance(value, (int, float)):
        out = float(value) * (units or {}).get(dimension, 1.0)
    elif isinstance(value, str):
        if len(value) > MAX_QUANTITY_CHARS:  # and the regex below stays linear
            raise BadInput(f"{where}: field '{field}': a quantity of {len(value)} characters "
                           f"(at most {MAX_QUANTITY_CHARS})")
        m = _QUANTITY.match(value)
        unit = (m.group(2) or "") if m else None
        if m is None or unit not in table and not (unit == "" and dimension == "count"):
            if m is not None and unit == "":
                out = float(m.group(1)) * (units or {}).get(dimension, 1.0)
                return _finite(out, where, field)
            raise BadInput(f"{where}: field '{field}': cannot read {short(value)} as a "
                           f"{dimension} (write e.g. '4 {_EXAMPLE.get(dimension, '')}'; units "
                           f"{sorted(table)})")
        out = float(m.group(1)) * table[unit]
    else:
        raise BadInput(f"{where}: field '{field}': expected a {dimension}, got {short(value)}")
    return _finite(out, where, field)


def digits(n: int) -> str:
    """How many decimal digits an integer has ("over 4300" past Python's int-string limit)."""
    try:
        return str(len(str(abs(n))))
    except ValueError:
        return f"over {sys.get_int_max_str_digits()}"


def short(value) -> str:
    """repr of a user's value, cut to one short line."""
    try:
        text = repr(value)
    except ValueError:  # an int over Python's int-string limit
        return f"a {type(value).__name__}"
    text = text.replace("\n", " ")
    return text if len(text) <= 60 else text[:57] + "..."


def _finite(x, where, field):
    if not math.isfinite(x):
        raise BadInput(f"{where}: field '{field}': must be finite, got {x!r}")
    return x
