"""Parameters of many joints in one node: `joints` plus `joint_params.<name>.*`.

Layout of a parameters file (ROS 2 `ros__parameters`; what rclpy hands the node is the same
mapping flattened to dotted names):

    bushing_node:
      ros__parameters:
        joints: [lca_front_left, strut_top_left, ...]
        units: {...}                 # optional: the node's own model, the joints' fallback
        model: {...}
        joint_params:
          lca_front_left:            # the same keys as a single-joint file, under the joint
            units: {displacement: mm, force: "N", time: s}
            model: {basis: [d, d3], calibrated_range: 4.0, d: {...}, d3: {...}}
          strut_top_left:
            params_file: strut_top.yaml   # or a single-joint file (relative to this file)

A joint without its own block uses the node's model (`units.*`/`model.*` at the top), or the
paper's Table 2 when there is none (the node's default). A joint's own block replaces the
fallback whole: nothing is merged key by key, so what a joint runs is what its block says.
"""

import re
from pathlib import Path

from ..paths import default_params
from .params import ParamsError, model_from_flat, read_ros_params_yaml

DEFAULT_JOINTS = ("axial",)
MAX_JOINTS = 10_000
# ROS parameter name tokens: the joint name becomes part of `joint_params.<name>.*`
_JOINT_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,63}$")
_OWN_KEYS = ("units.", "model.")


def load_joint_models(path_or_flat, node_name=None, source=None, base_dir=None):
    """(names, [BushingModel]) for the joints of a parameters file or flat parameter mapping.

    Every problem is one `ParamsError` line naming the file, the joint and the parameter.
    """
    if isinstance(path_or_flat, dict):
        flat = path_or_flat
        source = source or "<parameters>"
        base_dir = Path(base_dir) if base_dir is not None else Path.cwd()
    else:
        path = Path(path_or_flat)
        flat = read_ros_params_yaml(path, node_name)
        source = source or str(path)
        base_dir = path.parent
    names = joint_names(flat, source)
    blocks = _joint_blocks(flat, source, names)
    fallback = None
    models = []
    for name in names:
        own = blocks.get(name)
        if own is None:
            if fallback is None:
                fallback = _node_model(flat, source)
            models.append(fallback)
        else:
            models.append(_joint_model(own, source, name, base_dir))
    return names, models


def joint_names(flat: dict, source: str = "<parameters>") -> list:
    """The `joints` parameter: a list of distinct ROS-style names (default ['axial'])."""
    value = flat.get("joints")
    if value is None:
        return list(DEFAULT_JOINTS)
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, (list, tuple)) or not value:
        raise ParamsError(f"{source}: parameter 'joints': must be a non-empty list of joint "
                          f"names, got {_short(value)}")
    if len(value) > MAX_JOINTS:
        raise ParamsError(f"{source}: parameter 'joints': {len(value)} joints, over the limit "
                          f"{MAX_JOINTS}")
    for i, name in enumerate(value):
        if not isinstance(name, str) or not _JOINT_NAME.match(name):
            raise ParamsError(f"{source}: parameter 'joints[{i}]': {_short(name)} is not a joint "
                              "name (a letter, then letters, digits or _; at most 64)")
    seen = set()
    for name in value:
        if name in seen:
            raise ParamsError(f"{source}: parameter 'joints': names joint '{name}' twice")
        seen.add(name)
    return list(value)


def _joint_blocks(flat, source, names):
    """{joint: its flat keys with the `joint_params.<joint>.` prefix removed}."""
    known = set(names)
    blocks = {}
    for key, value in flat.items():
        if not key.startswith("joint_params."):
            continue
        parts = key.split(".", 2)
        if len(parts) < 3 or not parts[1]:
            raise ParamsError(f"{source}: parameter '{key}': expected "
                              "'joint_params.<joint>.<parameter>'")
        joint, rest = parts[1], parts[2]
        if joint not in known:
            more = ", ..." if len(names) > 8 else ""
            raise ParamsError(f"{source}: parameter '{key}': joint '{joint}' is not in "
                              f"'joints' ({', '.join(names[:8])}{more})")
        if rest != "params_file" and not rest.startswith(_OWN_KEYS):
            raise ParamsError(f"{source}: parameter '{key}': not a joint parameter (units.*, "
                              "model.* or params_file)")
        blocks.setdefault(joint, {})[rest] = value
    return blocks


def _joint_model(own, source, name, base_dir):
    where = f"{source}: joint '{name}' (joint_params.{name}.*)"
    file = own.get("params_file")
    if file is not None:
        if len(own) > 1:
            raise ParamsError(f"{where}: parameter 'params_file' excludes inline units.*/model.*")
        if not isinstance(file, str) or not file:
            raise ParamsError(f"{where}: parameter 'params_file': must be a file path, got "
                              f"{_short(file)}")
        path = Path(file) if Path(file).is_absolute() else base_dir / file
        try:
            flat = read_ros_params_yaml(path)
        except ParamsError as exc:
            raise ParamsError(f"{where}: {exc}") from None
        return model_from_flat(flat, source=f"{where}: {path}")
    if "model.basis" not in own:
        raise ParamsError(f"{where}: parameter 'model.basis': is required (a joint's own block "
                          "replaces the node's model whole)")
    return model_from_flat(own, source=where)


def _node_model(flat, source):
    own = {k: v for k, v in flat.items() if k.startswith(_OWN_KEYS)}
    if own:
        return model_from_flat(own, source=source)
    path = default_params()
    return model_from_flat(read_ros_params_yaml(path), source=str(path))


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def is_multi_joint(path, node_name=None) -> bool:
    """Does this parameters file name its joints (`joints`)? Single-joint files do not."""
    return "joints" in read_ros_params_yaml(path, node_name)


def load_joint_model(path, joint=None, node_name=None):
    """One joint's model: a single-joint file's model (whatever `joint`), or the named joint
    of a multi-joint file (ParamsError if it is not there, or if no joint is named)."""
    flat = read_ros_params_yaml(path, node_name)
    if "joints" not in flat:
        return model_from_flat(flat, source=str(path))
    names, models = load_joint_models(flat, source=str(path), base_dir=Path(path).parent)
    if joint is None and len(names) == 1:
        return models[0]
    if joint not in names:
        said = (f"joint '{joint}' is not in the file" if joint is not None
                else "a multi-joint file, and no joint named")
        raise ParamsError(f"{path}: {said} (joints: {', '.join(names[:20])}); pick one with "
                          "--joint NAME")
    return models[names.index(joint)]
