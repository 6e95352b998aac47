"""ROS 2 message definitions for MCAP schemas, concatenated exactly as rosbag2 writes them.

rosbag2's LocalMessageDefinitionSource: the root .msg text first, then every dependency once,
depth first in sorted order, each after "\\n" + 80 '=' + "\\nMSG: <type as written>\\n".
The .msg files come from the ROS install or the pip ROS wheels (<prefix>/share/<pkg>/msg/),
with a vendored copy in this package as the fallback, so the offline tools need no ROS.
"""

import os
import re
import sys
from functools import cache
from pathlib import Path

_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+")
PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
              "int32", "uint32", "int64", "uint64", "string"}
DELIMITER = "=" * 80 + "\n"
VENDORED = Path(__file__).resolve().parent / "msg"


def _split(type_name: str):
    parts = type_name.split("/")
    if len(parts) == 2:
        return parts[0], parts[1]
    if len(parts) == 3 and parts[1] == "msg":
        return parts[0], parts[2]
    raise ValueError(f"not a message type name: {type_name!r}")


def _share_dirs():
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            yield Path(prefix) / "share"
    yield Path(sys.prefix) / "share"


@cache
def msg_file(type_name: str) -> Path:
    pkg, name = _split(type_name)
    for share in _share_dirs():
        p = share / pkg / "msg" / f"{name}.msg"
        if p.is_file():
            return p
    p = VENDORED / pkg / f"{name}.msg"
    if p.is_file():
        return p
    raise FileNotFoundError(f"no .msg definition found for {type_name}")


def _dependencies(text: str, package: str):
    deps = set()
    for m in _FIELD_TYPE.finditer(text):
        t = m.group(1)
        if t in PRIMITIVES:
            continue
        deps.add(t if "/" in t else f"{package}/{t}")
    return sorted(deps)


@cache
def full_text(type_name: str) -> str:
    """The `ros2msg` schema text of a type with all its dependencies."""
    seen = set()

    def append(t, depth):
        if depth <= 0:
            raise RuntimeError(f"message definition of {type_name} nests too deep")
        text = msg_file(t).read_text(encoding="utf-8")
        out = text
        for dep in _dependencies(text, _split(t)[0]):
            if dep not in seen:
                seen.add(dep)
                out += "\n" + DELIMITER + "MSG: " + dep + "\n" + append(dep, depth - 1)
        return out

    return append(type_name, 50)


@cache
def type_hash(type_name: str) -> str:
    """The RIHS01 type description hash (from the wheel's .json, else the vendored copy)."""
    pkg, name = _split(type_name)
    import json

    for share in _share_dirs():
        p = share / pkg / "msg" / f"{name}.json"
        if p.is_file():
            try:
                doc = json.loads(p.read_text(encoding="utf-8"))
                for h in doc.get("type_hashes", []):
                    if h.get("type_name") == f"{pkg}/msg/{name}":
                        return h["hash_string"]
            except (ValueError, KeyError):
                pass
    p = VENDORED / pkg / f"{name}.hash"
    return p.read_text(encoding="utf-8").strip() if p.is_file() else ""
