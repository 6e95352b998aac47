"""Reading YAML files from other labs: regular files only, bounded in size, nesting depth and
alias expansion, `yaml.SafeLoader` only, one-line errors.

PyYAML composes nested collections recursively (4 KB of `[` exhausts Python's stack) and lets
an alias stand for a whole subtree (a 1 KB "billion laughs" file expands to 10^9 nodes when
walked). The loader below counts depth as it composes and, before constructing anything, the
size of the document with every alias expanded; either over its bound is refused.
"""

import yaml

from .errors import BadInput
from .files import read_regular

MAX_DEPTH = 64              # nested collections; real parameter/program files use < 10
MAX_EXPANDED_NODES = 4_000_000  # nodes, aliases expanded (a 4 MB file spells < 2.1e6 itself)


class _TooDeep(Exception):
    pass


class _TooBig(Exception):
    pass


class _BoundedLoader(yaml.SafeLoader):
    def __init__(self, stream):
        super().__init__(stream)
        self._depth = 0

    def compose_node(self, parent, index):
        self._depth += 1
        try:
            if self._depth > MAX_DEPTH:
                raise _TooDeep(self.peek_event().start_mark.line)
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1


def _expanded_size(root, limit: int) -> int:
    """Nodes of the composed graph counted as if every alias were a copy (memoised per node,
    so linear in the graph however many times it is shared)."""
    sizes = {}
    stack = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        if key in sizes and not done:
            continue
        if isinstance(node, yaml.ScalarNode):
            sizes[key] = 1
            continue
        children = ([c for pair in node.value for c in pair]
                    if isinstance(node, yaml.MappingNode) else list(node.value))
        if not done:
            sizes[key] = None  # in progress: a cycle (a recursive alias) is refused below
            stack.append((node, True))
            for c in children:
                if id(c) not in sizes:
                    stack.append((c, False))
                elif sizes[id(c)] is None:
                    raise _TooBig("a recursive alias")
            continue
        total = 1 + sum(sizes[id(c)] or 0 for c in children)
        if total > limit:
            raise _TooBig(f"over {limit} nodes once its aliases are expanded")
        sizes[key] = total
    return sizes[id(root)]


def parse_yaml(text: str, where: str, what: str = "YAML file", error=BadInput):
    """The document in `text` (one document; None if empty), bounded as the module says."""
    loader = None
    try:
        loader = _BoundedLoader(text)  # checks the characters at once (yaml.ReaderError)
        try:
            node = loader.get_single_node()
        except _TooDeep as exc:
            raise error(f"{where}: {what} nested more than {MAX_DEPTH} deep "
                        f"(at line {int(exc.args[0]) + 1})") from None
        if node is None:
            return None
        try:
            _expanded_size(node, MAX_EXPANDED_NODES)
        except _TooBig as exc:
            raise error(f"{where}: {what} is too large ({exc.args[0]})") from None
        return loader.construct_document(node)
    except error:
        raise
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        line = getattr(mark, "line", None)
        at = f" at line {line + 1}" if line is not None else ""
        raise error(f"{where}: not valid YAML{at}") from None
    except (ValueError, TypeError, OverflowError, RecursionError) as exc:
        # e.g. a 5000-digit integer (Python's int-string limit), a timestamp 2001-13-45
        first = str(exc).splitlines()[0][:120] if str(exc) else type(exc).__name__
        raise error(f"{where}: {what} holds a value YAML cannot represent ({first})") from None
    finally:
        if loader is not None:
            loader.dispose()


def load_yaml_file(path, max_bytes: int, what: str, error=BadInput):
    """The document of a YAML file, or `error` naming the file and what is wrong with it.

    `what` names the kind of file in messages ("parameter file", "program file", ...).
    """
    raw = read_regular(path, max_bytes, what, error)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise error(f"{path}: {what} is not UTF-8 text") from None
    if "\x00" in text:
        raise error(f"{path}: {what} holds NUL bytes, not YAML text")
    return parse_yaml(text, str(path), what, error)
