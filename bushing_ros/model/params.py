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
import warnings
from pathlib import Path

import numpy as np
import yaml

from ..files import write_text
from ..units import short as _short
from ..yaml_files import load_yaml_file
from . import family
from .basis import BASES, PARAMETRIC_BASES, make_basis
from .param_rules import (  # noqa: F401  (the unit tables and ParamsError are this API too)
    ANGLE_UNITS,
    DISPLACEMENT_UNITS,
    FORCE_UNITS,
    TIME_UNITS,
    TORQUE_UNITS,
    ParamsError,
    units_of,
)
from .param_rules import fail as _fail
from .param_rules import number as _number
from .param_rules import per_m as _per_m
from .pipkin_rogers import BushingModel, PronySeries, ViscoelasticTerm

MAX_FILE_BYTES = 4 * 1024 * 1024
MAX_PRONY_TERMS = 64  # per basis; the paper's model has 2, a fitted one rarely more than 6
DEFAULT_NODE_NAME = "bushing_node"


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


def _numbers(source, name, value, positive=False):
    if value is None:
        return ()
    if not isinstance(value, (list, tuple)):
        value = [value]
    return tuple(_number(source, f"{name}[{i}]", v, positive=positive)
                 for i, v in enumerate(value))


def model_from_flat(flat: dict, source: str = "<parameters>") -> BushingModel:
    """Validate a flat parameter mapping and build the SI model from it."""
    units = units_of(flat, source)
    per_m = _per_m(units["displacement"])
    n_per_unit = FORCE_UNITS[units["force"]]
    s_per_unit = TIME_UNITS[units["time"]]
    basis = flat.get("model.basis")
    if basis is None:
        _fail(source, "model.basis", "is required (a list of basis names, e.g. [d, d3])")
    if isinstance(basis, str):
        basis = [basis]
    if not isinstance(basis, (list, tuple)) or not basis:
        _fail(source, "model.basis", "must be a non-empty list of basis names")
    for i, name in enumerate(basis):
        if not isinstance(name, str):
            _fail(source, f"model.basis[{i}]", f"must be a basis name, got {_short(name)}")
    if len(set(basis)) != len(basis):
        _fail(source, "model.basis", f"names a basis twice: {list(basis)}")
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
        if len(tau) > MAX_PRONY_TERMS:
            _fail(source, f"{key}.tau", f"has {len(tau)} terms, more than {MAX_PRONY_TERMS}")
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
        si = (g_inf * scale, tuple(x * scale for x in g), tuple(x * s_per_unit for x in tau))
        if not all(math.isfinite(x) and (x == 0.0 or abs(x) > 1e-300)
                   for x in (si[0], *si[1], *si[2])):
            _fail(source, key, "a value is out of range once converted to SI (overflow or "
                  "underflow)")
        terms.append(ViscoelasticTerm(name, PronySeries(*si), law=law))
    rng = _number(source, "model.calibrated_range",
                  flat.get("model.calibrated_range", 8e-3 * per_m), positive=True)
    extensions = {}
    for member in family.with_kernel():
        ext = member.from_flat(flat, source, units)
        if ext is not None:
            extensions[member.name] = ext
    sections = {member.name for member in family.with_kernel()}
    known = {"units.displacement", "units.force", "units.time", "model.basis",
             "model.calibrated_range"}
    for name in basis:
        known |= {f"model.{name}.g_inf", f"model.{name}.g", f"model.{name}.tau"}
        if name in PARAMETRIC_BASES:
            known |= {f"model.{name}.{_file_key(p)}" for p in PARAMETRIC_BASES[name][1]}
    record = {member.name for member in family.record_level()}
    for key in flat:
        top = key.split(".")[1] if key.startswith("model.") and key.count(".") >= 1 else None
        if top in record:
            _fail(source, key, f"{top} acts on a record (a log), not on the specimen: it has "
                  "no parameter-file block (the node runs the material without it)")
        if key.startswith("model.") and key not in known and top not in sections:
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


def load_model(path, node_name=None) -> BushingModel:
    """Read and validate a parameter file into an SI model (ParamsError on any problem)."""
    return model_from_flat(read_ros_params_yaml(path, node_name), source=str(path))


def model_to_flat(model: BushingModel, units: str = "mm") -> dict:
    """The flat parameter mapping of a model, in displacement unit `units` and newtons."""
    per_m = _per_m(units)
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
    for name, ext in model.extensions.items():
        flat.update(family.get(name).to_flat(ext, units))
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
    return write_text(path, text, "parameter file")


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
