"""No import cycles in bushing_ros: the package's import graph, read from the source with ast.

Every `import` and `from ... import` counts, at module level and inside functions (a late
import is still a dependency; it only hides a cycle from Python's loader). Relative imports are
resolved against the importing module's package; `from pkg import name` is an edge to the
submodule pkg.name when there is one, else to pkg itself (its __init__). Imports of other
packages are left out.
"""

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "bushing_ros"


def module_files(root: Path, package: str) -> dict:
    """{dotted module name: path} of every .py file of the package."""
    out = {}
    for path in sorted((root / package).rglob("*.py")):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _resolve(module: str, is_package: bool, level: int, target: str | None) -> str:
    """The absolute name `from <level dots><target> import ...` means inside `module`."""
    if level == 0:
        return target or ""
    base = module.split(".") if is_package else module.split(".")[:-1]
    base = base[:len(base) - (level - 1)] if level > 1 else base
    return ".".join(base + ([target] if target else []))


def imports_of(module: str, path: Path, modules: dict) -> set:
    """Modules of the package that `module` imports, anywhere in its source."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    is_package = path.name == "__init__.py"
    found = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                name = alias.name
                while name and name not in modules:     # import a.b.c: the deepest module
                    name = name.rpartition(".")[0]
                if name:
                    found.add(name)
        elif isinstance(node, ast.ImportFrom):
            base = _resolve(module, is_package, node.level, node.module)
            for alias in node.names:
                sub = f"{base}.{alias.name}"
                if sub in modules:
                    found.add(sub)
                elif base in modules:
                    found.add(base)
    found.discard(module)
    return found


def import_graph(root: Path, package: str) -> dict:
    modules = module_files(root, package)
    return {m: imports_of(m, p, modules) for m, p in modules.items()}


def find_cycle(graph: dict) -> list | None:
    """One cycle [a, b, ..., a] of the graph, or None (iterative depth-first search)."""
    state = {}            # absent: new, 1: on the current path, 2: done
    for start in sorted(graph):
        if start in state:
            continue
        path, stack = [start], [iter(sorted(graph[start]))]
        state[start] = 1
        while stack:
            nxt = next(stack[-1], None)
            if nxt is None:
                state[path.pop()] = 2
                stack.pop()
            elif state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            elif nxt not in state:
                state[nxt] = 1
                path.append(nxt)
                stack.append(iter(sorted(graph.get(nxt, ()))))
    return None


@pytest.fixture(scope="module")
def graph():
    return import_graph(ROOT, PACKAGE)


def test_the_package_has_no_import_cycle(graph):
    assert len(graph) > 100     # the walk found the package
    cycle = find_cycle(graph)
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_the_family_and_parameter_files_import_one_way(graph):
    """The family and the parameter files import one way: params -> family -> members, never
    members -> params."""
    assert "bushing_ros.model.family" in graph["bushing_ros.model.params"]
    members = [m for m in graph if m.startswith("bushing_ros.model.members.")]
    assert len(members) >= 8
    for m in members + ["bushing_ros.model.family", "bushing_ros.model.member"]:
        assert "bushing_ros.model.params" not in graph[m], m


def _write(root: Path, files: dict):
    for rel, text in files.items():
        path = root / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")


def test_a_cycle_through_a_late_relative_import_is_found(tmp_path):
    _write(tmp_path, {
        "pkg/__init__.py": "",
        "pkg/a.py": "from .sub import b\n",
        "pkg/sub/__init__.py": "",
        "pkg/sub/b.py": "import os\nfrom ..c import helper\n",
        "pkg/c.py": "def helper():\n    from pkg import a\n    return a\n",
        "pkg/d.py": "import pkg.c\n",
    })
    graph = import_graph(tmp_path, "pkg")
    assert graph["pkg.sub.b"] == {"pkg.c"} and graph["pkg.d"] == {"pkg.c"}
    assert find_cycle(graph) == ["pkg.a", "pkg.sub.b", "pkg.c", "pkg.a"]


def test_a_package_without_a_cycle_passes(tmp_path):
    _write(tmp_path, {
        "pkg/__init__.py": "from .a import x\n",
        "pkg/a.py": "from . import b\nx = 1\n",
        "pkg/b.py": "from .c import *\n",
        "pkg/c.py": "import pkg.sub.deep\n",
        "pkg/sub/__init__.py": "",
        "pkg/sub/deep.py": "from ...other import thing\n",
    })
    graph = import_graph(tmp_path, "pkg")
    assert graph["pkg"] == {"pkg.a"} and graph["pkg.a"] == {"pkg.b"}
    assert graph["pkg.c"] == {"pkg.sub.deep"}
    assert find_cycle(graph) is None
