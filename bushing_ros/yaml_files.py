"""Reading YAML files from other labs: bounded in size, `yaml.safe_load` only, one-line errors."""

from pathlib import Path

import yaml

from .errors import BadInput


def load_yaml_file(path, max_bytes: int, what: str, error=BadInput):
    """The document of a YAML file, or `error` naming the file and what is wrong with it.

    `what` names the kind of file in messages ("parameter file", "program file", ...).
    """
    path = Path(path)
    try:
        size = path.stat().st_size
    except OSError as exc:
        raise error(f"{path}: cannot read {what} ({exc.strerror})") from None
    if size > max_bytes:
        raise error(f"{path}: {what} is {size} bytes, over {max_bytes}")
    try:
        return yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise error(f"{path}: cannot read {what} ({exc.strerror})") from None
    except (yaml.YAMLError, UnicodeDecodeError) as exc:
        line = getattr(getattr(exc, "problem_mark", None), "line", None)
        where = f" at line {line + 1}" if line is not None else ""
        raise error(f"{path}: not valid YAML{where}") from None
