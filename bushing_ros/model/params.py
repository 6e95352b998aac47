"""Bushing parameter files: ROS 2 parameter YAML, read by the node and the offline tools alike.

Layout (values in the units named under `units`; the core converts to SI on load):

    bushing_node:
      ros__parameters:
        units: {displacement: mm, force: N, time: s}
        model:
          basis: [d, d3]
          calibrated_range: 8.0          # |d| beyond this warns (displacement unit)
          d:  {g_inf: 1.6222, g: [0.0586, 0.1860], tau: [33.9885, 2.8163]}
          d3: {g_inf: 2.0179, g: [0.1994, 0.2814], tau: [38.3531, 1.4039]}

The same flat mapping of dotted names (`model.d.g_inf`, ...) is what rclpy hands the node from
`--params-file`, so `model_from_flat` is the one validator for both paths. Every error names the
file, the parameter and the rule broken.
"""

import math
import re
import warnings
from pathlib import Path

import numpy as np
import yaml

from ..errors import BadInput
from ..yaml_files import load_yaml_file
from .basis import BASES, PARAMETRIC_BASES, make_basis
from .pipkin_rogers import BushingModel, PronySeries, ViscoelasticTerm

DISPLACEMENT_UNITS = {"m": 1.0, "mm": 1000.0, "um": 1e6, "in": 1.0 / 0.0254,
                      "rad": 1.0, "mrad": 1000.0, "deg": 180.0 / math.pi}
FORCE_UNITS = {"N": 1.0, "kN": 1e-3, "lbf": 1.0 / 4.4482216152605,
               "N.m": 1.0, "Nm": 1.0, "N·m": 1.0, "N.mm": 1000.0}
# A rotational joint (issue 15: a 6-DOF bushing is six joints): angle in, torque out (SI rad, N·m)
ANGLE_UNITS = ("rad", "mrad", "deg")
TORQUE_UNITS = ("N.m", "Nm", "N·m", "N.mm")
TIME_UNITS = {"s": 1.0, "ms": 1000.0}
MAX_FILE_BYTES = 4 * 1024 * 1024
DEFAULT_NODE_NAME = "bushing_node"

# Extension parsers (issue 5) register here: key -> callable(flat, source, units) -> object.
EXTENSION_PARSERS = {}


class ParamsError(BadInput):
    """A parameter file or mapping that breaks a rule; str() is one line for the user."""


def _fail(source, name, rule):
    raise ParamsError(f"{source}: parameter '{name}': {rule}")


def read_ros_params_yaml(path, node_name=None) -> dict:
    """Flat {dotted.name: value} of one node's `ros__parameters` in a ROS 2 params file."""
    path = Path(path)
    doc = load_yaml_file(path, MAX_FILE_BYTES, "parameter file", ParamsError)
    if not isinstance(doc, dict) or not doc:
        raise ParamsError(f"{path}: expected a mapping 'node_name: ros__parameters: ...'")
    names = [node_name] if node_name else [DEFAULT_NODE_NAME, "/**"] + list(doc)
    for name in names:
        block = doc.get(name)
        if isinstance(block, dict) and isinstance(block.get("ros__parameters"), dict):
            return flatten(block["ros__parameters"])
    raise ParamsError(f"{path}: no 'ros__parameters' block for node "
                      f"'{node_name or DEFAULT_NODE_NAME}'")


def flatten(tree: dict, prefix: str = "") -> dict:
    flat = {}
    for key, value in tree.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            flat.update(flatten(value, name + "."))
        else:
            flat[name] = value
    return flat


def unflatten(flat: dict) -> dict:
    tree = {}
    for name, value in flat.items():
        node = tree
        parts = name.split(".")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = value
    return tree


_YAML11_FLOAT = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+$")


def _number(source, name, value, positive=False, nonneg=False):
    if isinstance(value, str) and _YAML11_FLOAT.match(value.strip()):
        value = float(value)  # '1e-3': YAML 1.1 reads a string, rcl's parser a double
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        _fail(source, name, f"must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        _fail(source, name, f"must be finite, got {value!r}")
    if positive and not value > 0:
        _fail(source, name, f"must be > 0, got {value!r}")
    if nonneg and value < 0:
        _fail(source, name, f"must be >= 0, got {value!r}")
    return value


def _numbers(source, name, value, positive=False):
    if value is None:
        return ()
    if not isinstance(value, (list, tuple)):
        value = [value]
    return tuple(_number(source, f"{name}[{i}]", v, positive=positive)
                 for i, v in enumerate(value))


def _unit(source, flat, key, table, default):
    value = flat.get(key, default)
    if value not in table:
        _fail(source, key, f"unknown unit {value!r} (known: {', '.join(table)})")
    return value


def units_of(flat: dict, source: str) -> dict:
    units = {
        "displacement": _unit(source, flat, "units.displacement", DISPLACEMENT_UNITS, "mm"),
        "force": _unit(source, flat, "units.force", FORCE_UNITS, "N"),
        "time": _unit(source, flat, "units.time", TIME_UNITS, "s"),
    }
    if (units["displacement"] in ANGLE_UNITS) != (units["force"] in TORQUE_UNITS):
        _fail(source, "units.force", f"{units['force']!r} does not go with displacement unit "
              f"{units['displacement']!r} (an angle takes a torque: rad with N.m)")
    return units


def model_from_flat(flat: dict, source: str = "<parameters>") -> BushingModel:
    """Validate a flat parameter mapping and build the SI model from it."""
    units = units_of(flat, source)
    per_m = DISPLACEMENT_UNITS[units["displacement"]]
    n_per_unit = 1.0 / FORCE_UNITS[units["force"]]
    s_per_unit = 1.0 / TIME_UNITS[units["time"]]
    basis = flat.get("model.basis")
    if basis is None:
        _fail(source, "model.basis", "is required (a list of basis names, e.g. [d, d3])")
    if isinstance(basis, str):
        basis = [basis]
    if not isinstance(basis, (list, tuple)) or not basis:
        _fail(source, "model.basis", "must be a non-empty list of basis names")
    if len(set(basis)) != len(basis):
        _fail(source, "model.basis", f"names a basis twice: {list(basis)}")
    _register_members()
    terms = []
    for name in basis:
        if name not in BASES and name not in PARAMETRIC_BASES:
            known_names = ", ".join([*BASES, *PARAMETRIC_BASES])
            _fail(source, "model.basis", f"unknown basis {name!r} (known: {known_names})")
        key = f"model.{name}"
        law = _parametric_basis(flat, source, name, per_m) if name in PARAMETRIC_BASES else None
        if f"{key}.g_inf" not in flat:
            _fail(source, f"{key}.g_inf", "is required")
        g_inf = _number(source, f"{key}.g_inf", flat[f"{key}.g_inf"])
        g = _numbers(source, f"{key}.g", flat.get(f"{key}.g"))
        tau = _numbers(source, f"{key}.tau", flat.get(f"{key}.tau"), positive=True)
        if len(g) != len(tau):
            _fail(source, f"{key}.g", f"has {len(g)} values but {key}.tau has {len(tau)}: "
                  "each Prony term needs one g and one tau")
        if len(set(tau)) != len(tau):
            _fail(source, f"{key}.tau", f"repeats a time constant: {list(tau)}")
        if any(gk < 0 for gk in g):
            # R(d, t) must not grow with time (the paper: monotonically decreasing).
            warnings.warn(f"{source}: parameter '{key}.g' has a negative term {list(g)}: "
                          "the relaxation function is not monotonically non-increasing",
                          stacklevel=2)
        scale = (law or BASES.get(name)).unit_scale(per_m) * n_per_unit
        terms.append(ViscoelasticTerm(name, PronySeries(
            g_inf * scale, tuple(x * scale for x in g), tuple(x * s_per_unit for x in tau)),
            law=law))
    rng = _number(source, "model.calibrated_range",
                  flat.get("model.calibrated_range", 8e-3 * per_m), positive=True)
    extensions = {}
    for key, parser in EXTENSION_PARSERS.items():
        ext = parser(flat, source, units)
        if ext is not None:
            extensions[key] = ext
    known = {"units.displacement", "units.force", "units.time", "model.basis",
             "model.calibrated_range"}
    for name in basis:
        known |= {f"model.{name}.g_inf", f"model.{name}.g", f"model.{name}.tau"}
        if name in PARAMETRIC_BASES:
            known |= {f"model.{name}.{_file_key(p)}" for p in PARAMETRIC_BASES[name][1]}
    for key in flat:
        top = key.split(".")[1] if key.startswith("model.") and key.count(".") >= 1 else None
        if key.startswith("model.") and key not in known and top not in EXTENSION_PARSERS:
            _fail(source, key, "is not a known model parameter")
    return BushingModel(terms=tuple(terms), calibrated_range_m=rng / per_m,
                        extensions=extensions)


def _file_key(si_name: str) -> str:
    """Parameter-file name of a basis parameter: 'd_ref_m' (SI, metres) -> 'd_ref'."""
    return si_name[:-2] if si_name.endswith("_m") else si_name


def _parametric_basis(flat, source, name, per_m):
    """Build a basis with parameters (lengths in the file's displacement unit, > 0)."""
    values = {}
    for p in PARAMETRIC_BASES[name][1]:
        key = f"model.{name}.{_file_key(p)}"
        if key not in flat:
            _fail(source, key, f"is required for basis {name!r} (a length, > 0)")
        values[p] = _number(source, key, flat[key], positive=True) / per_m
    return make_basis(name, **values)


def _register_members():
    """Register the model family's member parsers (imported late: they use this module)."""
    if not _MEMBERS_REGISTERED:
        from .extensions import register
        register(EXTENSION_PARSERS)
        _MEMBERS_REGISTERED.append(True)


_MEMBERS_REGISTERED = []


def load_model(path, node_name=None) -> BushingModel:
    """Read and validate a parameter file into an SI model (ParamsError on any problem)."""
    return model_from_flat(read_ros_params_yaml(path, node_name), source=str(path))


def model_to_flat(model: BushingModel, units: str = "mm") -> dict:
    """The flat parameter mapping of a model, in displacement unit `units` and newtons."""
    per_m = DISPLACEMENT_UNITS[units]
    flat = {"units.displacement": units, "units.force": "N", "units.time": "s",
            "model.basis": [t.basis_name for t in model.terms],
            "model.calibrated_range": float(model.calibrated_range_m * per_m)}
    for term in model.terms:
        scale = term.basis.unit_scale(per_m)  # divide, so that mm -> SI -> mm is exact
        r = term.relaxation
        key = f"model.{term.basis_name}"
        flat[f"{key}.g_inf"] = float(r.g_inf / scale)
        if r.tau:
            flat[f"{key}.g"] = [float(x / scale) for x in r.g]
            flat[f"{key}.tau"] = [float(x) for x in r.tau]
        if term.law is not None:
            for p in PARAMETRIC_BASES[term.basis_name][1]:
                flat[f"{key}.{_file_key(p)}"] = float(getattr(term.law, p) * per_m)
    for ext in model.extensions.values():
        if hasattr(ext, "to_flat"):
            flat.update(ext.to_flat(units))
    return flat


def write_params_file(model: BushingModel, path, units: str = "mm",
                      node_name: str = DEFAULT_NODE_NAME, header: str = "",
                      extra: dict | None = None) -> Path:
    """Write a model as a ROS 2 params file that `bushing_node --params-file` loads."""
    flat = model_to_flat(model, units)
    if extra:
        flat.update(extra)
    doc = {node_name: {"ros__parameters": unflatten(_ros_safe(flat))}}
    text = yaml.dump(doc, Dumper=_ParamsDumper, sort_keys=False)
    if header:
        text = "".join(f"# {line}\n" for line in header.splitlines()) + text
    path = Path(path)
    path.write_text(text, encoding="utf-8")
    return path


class _ParamsDumper(yaml.SafeDumper):
    """Block mappings and flow lists: the layout rcl's parameter parser and people read best."""


_ParamsDumper.add_representer(
    dict, lambda d, v: d.represent_mapping("tag:yaml.org,2002:map", v, flow_style=False))
_ParamsDumper.add_representer(
    list, lambda d, v: d.represent_sequence("tag:yaml.org,2002:seq", v, flow_style=True))
# rcl's parser takes YAML 1.1 booleans in full, single letters too: `force: N` would read as
# false there. Quote every string that some YAML reader could take for a boolean.
_YAML11_BOOLS = {"y", "n", "yes", "no", "on", "off", "true", "false"}
_ParamsDumper.add_representer(
    str, lambda d, v: d.represent_scalar(
        "tag:yaml.org,2002:str", v, style='"' if v.lower() in _YAML11_BOOLS else None))


def _ros_safe(flat):
    """ROS parameter arrays must be homogeneous: write every number as a double."""
    out = {}
    for k, v in flat.items():
        if isinstance(v, (list, tuple)):
            v = [float(x) if isinstance(x, (int, float, np.floating)) and not isinstance(x, bool)
                 else x for x in v]
        elif isinstance(v, (np.floating, np.integer)):
            v = float(v)
        out[k] = v
    return out
