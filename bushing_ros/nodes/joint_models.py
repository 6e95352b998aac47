"""Which model each joint of `bushing_node` runs, from the node's flat parameters (no ROS here).

- the node's model: `units.*` / `model.*` (a params file such as config/table2_axial.yaml),
  else the paper's Table 2;
- a joint's own model: inline `joint_params.<joint>.units.*` / `joint_params.<joint>.model.*`
  (a complete model in its own units, like a params file's block), or
  `joint_params.<joint>.params_file` (a params file of its own; its `bushing_node` or `/**`
  block); a joint without either runs the node's model.
"""

from ..errors import BadInput
from ..model.params import ParamsError, load_model, model_from_flat, read_ros_params_yaml
from ..paths import default_params

MODEL_PREFIXES = ("units.", "model.")
JOINT_PREFIX = "joint_params."


def _rcl_units(flat):
    # rcl's YAML parser reads a bare `N` (newton) as the YAML 1.1 boolean "no", where PyYAML
    # and the offline tools read the string "N".
    for name, value in flat.items():
        if name.endswith("units.force") and value is False:
            flat[name] = "N"
    return flat


def node_model(flat: dict, params_source=None, node_fqn="bushing_node"):
    """(model, where it came from) of the node's own `units.*`/`model.*` parameters."""
    own = _rcl_units({k: v for k, v in flat.items() if k.startswith(MODEL_PREFIXES)})
    if own:
        source = params_source or "node parameters"
        return model_from_flat(own, source=source), source
    if params_source and any(k.startswith(MODEL_PREFIXES) for k in _flat_of_file(params_source)):
        # The file has a model, but under a node name that did not match this node's
        # (e.g. after a namespace remap): running Table 2 instead would be a silent lie.
        raise ParamsError(
            f"{params_source}: no 'model.*' parameters reached node '{node_fqn}': the "
            "file's node key must match it (or use '/**')")
    path = default_params()
    return model_from_flat(read_ros_params_yaml(path), source=str(path)), str(path)


def joint_models(joints, flat: dict, default_model, default_source):
    """[(model, source)] for `joints`, in order; BadInput naming a bad joint parameter."""
    per_joint = {}
    for name, value in flat.items():
        if name.startswith(JOINT_PREFIX):
            rest = name[len(JOINT_PREFIX):]
            joint, _, key = rest.partition(".")
            if joint not in joints:
                raise BadInput(f"parameter '{name}': no joint '{joint}' in 'joints' "
                               f"{list(joints)}")
            per_joint.setdefault(joint, {})[key] = value
    out = []
    for joint in joints:
        own = per_joint.get(joint)
        if not own:
            out.append((default_model, default_source))
            continue
        where = f"{JOINT_PREFIX}{joint}"
        path = own.pop("params_file", None)
        unknown = [k for k in own if not k.startswith(MODEL_PREFIXES)]
        if unknown:
            raise BadInput(f"parameter '{where}.{unknown[0]}': unknown (a joint takes "
                           "'params_file' or 'units.*' / 'model.*')")
        if path is not None and own:
            raise BadInput(f"parameter '{where}.params_file': give a file or inline "
                           "'units.*'/'model.*' parameters, not both")
        if path is not None:
            if not isinstance(path, str) or not path:
                raise BadInput(f"parameter '{where}.params_file': must be a file path")
            out.append((load_model(path), path))
        else:
            out.append((model_from_flat(_rcl_units(own), source=f"parameters {where}.*"),
                        f"parameters {where}.*"))
    return out


def _flat_of_file(path) -> dict:
    try:
        return read_ros_params_yaml(path)
    except BadInput:
        return {}
