"""`bushing_node`'s parameters: declared once here, as the node's descriptors and the README table.

`descriptor(setting)` builds the rcl_interfaces ParameterDescriptor the node declares; the
README's table is `markdown_table()`, printed from those same descriptors
(`python -m bushing_ros.nodes.node_parameters`); a test checks that the README holds it.
"""

from dataclasses import dataclass

from ..model.sample_guard import DISPLACEMENT_LIMIT_FACTOR

QOS_RELIABILITY = ("best_available", "reliable", "best_effort")
EXECUTORS = ("single_threaded", "events")
WRENCH_CHOICES = ("auto", "on", "off")


@dataclass(frozen=True)
class Setting:
    """One node parameter: name, default, unit (as the README table writes it), description; an
    inclusive range (low, high) for numbers or the allowed strings (choices); read_only
    unless it may change while the node runs."""
    name: str
    default: object
    unit: str
    description: str
    low: float = None          # inclusive range (numbers)
    high: float = None
    choices: tuple = None      # allowed strings
    read_only: bool = True


SETTINGS = (
    Setting("joints", ["axial"], "", "joints read from sensor_msgs/JointState (names matched, "
            "order free); one model and one gate each"),
    Setting("joint_name", "axial", "", "the single joint, when 'joints' is not given (older "
            "name of 'joints: [NAME]')"),
    Setting("frame_id", "bushing", "", "header.frame_id of the force (WrenchStamped) and "
            "effort messages", read_only=False),
    Setting("publish_effort", True, "", "publish sensor_msgs/JointState on 'effort' (names in "
            "the input's order, effort in N or N·m)"),
    Setting("publish_wrench", "auto", "", "WrenchStamped per joint on 'force' (one joint) or "
            "'force/<joint>'; auto = on for a single joint only", choices=WRENCH_CHOICES),
    Setting("qos_depth", 25000, "samples", "history depth of the displacement subscription "
            "and the output publishers (holds a burst from a reliable publisher)",
            low=1, high=1_000_000),
    Setting("qos_reliability", "best_available", "", "displacement subscription: "
            "best_available adapts to the publishers (re-created best effort when a "
            "best-effort one appears), or fixed reliable / best_effort",
            choices=QOS_RELIABILITY),
    Setting("enable_raw_input", False, "", "also subscribe std_msgs/Float64 "
            "'displacement_raw' (first joint, stamped on arrival with the node clock)"),
    Setting("time_jump_reset_s", 1.0, "s", "a stamp this far behind a joint's last one resets "
            "that joint (a restarted simulation); nearer ones are dropped as stale",
            low=0.0, high=1e9, read_only=False),
    Setting("displacement_limit_factor", 100.0, "", "hard limit on |d| = this x the joint "
            "model's calibrated range; beyond it a sample is dropped (absurd); at most the "
            "core's own backstop", low=1.0, high=DISPLACEMENT_LIMIT_FACTOR, read_only=False),
    Setting("speed_limit", 1000.0, "m/s (rad/s)", "a sample implying a faster move since the "
            "joint's last one is dropped (impossible speed)", low=1e-9, high=1e12,
            read_only=False),
    Setting("diagnostics_period_s", 1.0, "s", "period of /diagnostics and ~/stats (also "
            "published on a drop, a reset or a loss, at most 10 per second)",
            low=0.05, high=3600.0),
    Setting("executor", "single_threaded", "", "rclpy executor", choices=EXECUTORS),
)
BY_NAME = {s.name: s for s in SETTINGS}

# Parameters given by files, not declared from the table (shown in the README table too).
MODEL_ROWS = (
    ("units.*, model.*", "(file)", "", "Table 2", "the node's model (a params file, e.g. "
     "config/table2_axial.yaml); read-only"),
    ("joint_params.<joint>.units.*, .model.*", "(file)", "", "the node's model",
     "a joint's own model, inline; read-only"),
    ("joint_params.<joint>.params_file", "string", "", "", "a joint's own model from a params "
     "file; read-only"),
)


def descriptor(setting: Setting):
    """The rcl_interfaces ParameterDescriptor of a Setting: its description with the unit, its
    range (FloatingPointRange or IntegerRange) and read_only."""
    from rcl_interfaces.msg import (
        FloatingPointRange,
        IntegerRange,
        ParameterDescriptor,
        ParameterType,
    )

    kinds = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
             float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING,
             list: ParameterType.PARAMETER_STRING_ARRAY}
    d = ParameterDescriptor(name=setting.name, type=kinds[type(setting.default)],
                            description=setting.description, read_only=setting.read_only)
    if setting.choices:
        d.additional_constraints = "one of " + ", ".join(setting.choices)
    if isinstance(setting.default, float) and setting.low is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(setting.low),
                                                     to_value=float(setting.high), step=0.0)]
    elif isinstance(setting.default, int) and not isinstance(setting.default, bool) \
            and setting.low is not None:
        d.integer_range = [IntegerRange(from_value=int(setting.low), to_value=int(setting.high),
                                        step=1)]
    return d


def _cell(text):
    return text.replace("|", "\\|")


_TYPE_NAMES = {1: "bool", 2: "int", 3: "double", 4: "string", 9: "string[]"}


def markdown_table() -> str:
    """The README's parameter table, from the descriptors the node declares."""
    rows = ["| parameter | type | unit | default | range / values | read-only | meaning |",
            "|---|---|---|---|---|---|---|"]
    for s in SETTINGS:
        d = descriptor(s)
        if d.floating_point_range:
            r = d.floating_point_range[0]
            rng = f"{r.from_value:g} .. {r.to_value:g}"
        elif d.integer_range:
            r = d.integer_range[0]
            rng = f"{r.from_value} .. {r.to_value}"
        else:
            rng = d.additional_constraints.replace("one of ", "")
        default = s.default
        if isinstance(default, bool):
            default = str(default).lower()
        elif isinstance(default, list):
            default = "[" + ", ".join(default) + "]"
        rows.append(f"| `{d.name}` | {_TYPE_NAMES[d.type]} | {s.unit} | {default} | {rng} | "
                    f"{'yes' if d.read_only else 'no'} | {_cell(d.description)} |")
    for name, kind, unit, default, meaning in MODEL_ROWS:
        rows.append(f"| `{name}` | {kind} | {unit} | {default} |  | yes | {meaning} |")
    return "\n".join(rows) + "\n"


README_BEGIN = "<!-- bushing_node parameters: python -m bushing_ros.nodes.node_parameters -->"
README_END = "<!-- end of bushing_node parameters -->"


if __name__ == "__main__":
    print(markdown_table(), end="")
