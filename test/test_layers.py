"""The layers of docs/architecture.md, checked on the source: an ast scan of every module of
bushing_ros (imports at module level and inside functions, absolute and relative) against the
table "What each package may import" and the rclpy rule (only nodes/ talks ROS). Cycles are
test_imports.py's subject, not this file's."""

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = ROOT / "bushing_ros"
ARCHITECTURE = ROOT / "docs" / "architecture.md"
TABLE_HEADING = "## What each package may import"

# Import names that are ROS client libraries or ROS interface packages.
ROS_NAMES = {"rclpy", "rcl_interfaces", "builtin_interfaces", "launch", "launch_ros",
             "ament_index_python", "rosbag2_py", "message_filters", "tf2_ros"}


def is_ros(name: str) -> bool:
    top = name.split(".")[0]
    return (top in ROS_NAMES or top.endswith("_msgs") or top.endswith("_srvs")
            or top.startswith("rosidl"))


def read_rules(text: str):
    """({unit: units it may import}, {module: ROS packages it may import}) from the section.

    A unit is a package (`model/`) or top-level module (`errors`) of bushing_ros; a single
    module (`rig.program`) may be allowed on its own; the word base stands for the units that
    the section's line "**base** = ..." lists. A module named in the third column with its
    ROS packages may import those (`none`: a pure module of nodes/)."""
    if TABLE_HEADING not in text:
        raise AssertionError(f"{ARCHITECTURE}: no section '{TABLE_HEADING}'")
    section = text.split(TABLE_HEADING, 1)[1].split("\n## ", 1)[0]
    names = re.compile(r"`([\w.]+?)/?`")
    base = re.search(r"\*\*base\*\* = (.*)", section)
    base = set(names.findall(base.group(1))) if base else set()
    allowed, ros_ok = {}, {}
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) != 3 or not cells[0].startswith("`"):
            continue
        may = set(names.findall(cells[1])) | (base if re.search(r"\bbase\b", cells[1])
                                               else set())
        for unit in names.findall(cells[0]):
            allowed[unit] = may
        for mod, listed in re.findall(r"`([\w/]+\.py)`: ((?:`\w+`(?:, )?)+|none)", cells[2]):
            ros_ok[mod] = set(re.findall(r"`(\w+)`", listed))
    return allowed, ros_ok


def module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root.parent).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def imports_of(path: Path, root: Path):
    """(line, imported module) of every import statement in a file, relative ones resolved."""
    mod = module_name(path, root).split(".")
    package = mod if path.name == "__init__.py" else mod[:-1]
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield node.lineno, alias.name
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if node.module is None and node.level:   # from . import a, b: modules a and b
                for alias in node.names:
                    yield node.lineno, f"{target}.{alias.name}"
            else:
                yield node.lineno, target


def unit_of(module: str) -> str:
    """`bushing_ros.logs.mcap_reader` -> `logs`; `bushing_ros.errors` -> `errors`; the package
    itself -> `__init__`."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def violations(root: Path, allowed: dict, ros_ok: dict) -> list:
    out, unplaced = [], set()
    for path in sorted(root.rglob("*.py")):
        me = module_name(path, root)
        rel = path.relative_to(root).as_posix()
        unit = unit_of(me)
        if unit not in allowed:
            if unit not in unplaced:
                unplaced.add(unit)
                out.append(f"{rel}: package '{unit}' has no row in '{TABLE_HEADING}' "
                           f"({ARCHITECTURE.name}): give it its place in the layers")
            continue
        for line, target in imports_of(path, root):
            if is_ros(target):
                top = target.split(".")[0]
                if unit != "nodes" and top not in ros_ok.get(rel, ()):
                    out.append(f"{rel}:{line}: imports {target}: only nodes/ talks ROS")
                elif unit == "nodes" and rel in ros_ok and top not in ros_ok[rel]:
                    out.append(f"{rel}:{line}: imports {target}: this module is pure (no "
                               "rclpy), as architecture.md says")
                continue
            if target.split(".")[0] != root.name:
                continue
            other = unit_of(target)
            sub = ".".join(target.split(".")[1:3])
            if other == unit or other in allowed[unit] or sub in allowed[unit]:
                continue
            out.append(f"{rel}:{line}: imports {target}: {unit} may import only "
                       f"{', '.join(sorted(allowed[unit])) or 'nothing of bushing_ros'}")
    return out


@pytest.fixture(scope="module")
def rules():
    return read_rules(ARCHITECTURE.read_text(encoding="utf-8"))


def test_the_table_names_every_package_and_is_layered(rules):
    allowed, _ = rules
    units = {p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists()}
    units |= {p.stem for p in PACKAGE.glob("*.py") if p.stem != "__init__"}
    assert units <= set(allowed), sorted(units - set(allowed))
    assert allowed["model"] >= {"errors", "files"} and "logs" not in allowed["model"]
    # the batch's fleet package is pure: base only, below everything that uses it
    assert allowed["fleet"] == {"errors", "files", "yaml_files", "paths", "units"}
    assert "fleet" in allowed["cli"] and "fleet" in allowed["report"]
    # a package may import only packages strictly below it: no two allow each other
    for a, may in allowed.items():
        for b in may:
            assert a not in allowed.get(b, ()), f"{a} and {b} allow each other"


def test_every_import_of_the_package_keeps_to_its_layer(rules):
    found = violations(PACKAGE, *rules)
    assert not found, "imports against docs/architecture.md:\n" + "\n".join(found)


PLANTED = {
    "model/bad.py": "import rclpy\nfrom ..report import figures\n",
    "logs/ok.py": "from ..errors import BadInput\nfrom . import records\n",
    "logs/late.py": "def f():\n    from ..calibration.validation import model_forces\n",
    "nodes/pure_core.py": "from std_msgs.msg import Header\n",
    "newpkg/thing.py": "x = 1\n",
}


def test_the_scan_names_the_offending_module_and_import(tmp_path, rules):
    """The checker on a planted tree: each broken rule is reported with file, line and import;
    allowed imports are not."""
    allowed, ros_ok = rules
    root = tmp_path / "bushing_ros"
    for rel, text in PLANTED.items():
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text(text)
    for d in {p.parent for p in root.rglob("*.py")} | {root}:
        (d / "__init__.py").touch()
    found = violations(root, allowed, {**ros_ok, "nodes/pure_core.py": set()})
    assert any(f.startswith("model/bad.py:1: imports rclpy: only nodes/") for f in found)
    assert any(f.startswith("model/bad.py:2: imports bushing_ros.report: model may import "
                            "only ") for f in found)
    assert any(f.startswith("logs/late.py:2: imports bushing_ros.calibration.validation")
               for f in found)
    assert any(f.startswith("nodes/pure_core.py:1: imports std_msgs.msg: this module is pure")
               for f in found)
    assert any(f.startswith("newpkg/__init__.py: package 'newpkg' has no row") for f in found)
    assert not [f for f in found if f.startswith("logs/ok.py")]
    assert len(found) == 5, found
