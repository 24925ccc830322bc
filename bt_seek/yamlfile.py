"""Reading YAML into :class:`Section` mappings that remember their lines.

Only YAML's plain data types are built (PyYAML's safe constructors): a tag that
asks for a Python object is an error, not code execution. Size, depth and the
number of nodes (after alias expansion) are bounded so a hostile file fails
quickly instead of exhausting memory.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from .section import Section, plain
from .errors import BtSeekError

#: A tree, scenario or parameters file is at most this many bytes.
MAX_BYTES = 1 << 20
#: Mappings and lists nest at most this deep.
MAX_DEPTH = 100
#: At most this many YAML nodes in a document, counted after aliases are expanded (a billion laughs stops here).
MAX_NODES = 50_000
#: A ``--set`` value or an XML configuration attribute is at most this many characters.
MAX_VALUE_CHARS = 64 * 1024
_PLAIN_TAGS = {"tag:yaml.org,2002:map", "tag:yaml.org,2002:seq"}


class LocatedList(list):  # type: ignore[type-arg]
    """A list from a YAML file, with the line of each item."""

    def __init__(self, items: list[Any], line: int, item_lines: list[int]) -> None:
        super().__init__(items)
        self.line = line
        self.item_lines = item_lines


def read_text(path: str | Path) -> str:
    """A tree file's text, refused clearly when missing, not a file, too large or not UTF-8."""
    p = Path(path)
    if not p.exists():
        raise BtSeekError("no such file", file=str(path))
    if not p.is_file():
        raise BtSeekError("not a file", file=str(path))
    size = p.stat().st_size
    if size > MAX_BYTES:
        raise BtSeekError(f"file is {size} bytes; tree files are limited to {MAX_BYTES} bytes", file=str(path))
    try:
        with p.open("rb") as f:
            data = f.read(MAX_BYTES + 1)  # bounded whatever the size says (a /proc file says 0)
    except OSError as exc:
        raise BtSeekError(f"cannot read it: {exc.strerror or exc}", file=str(path)) from None
    if len(data) > MAX_BYTES:
        raise BtSeekError(f"file is over {MAX_BYTES} bytes; tree files are limited to {MAX_BYTES} bytes", file=str(path))
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise BtSeekError(f"not UTF-8 text (byte {exc.start})", file=str(path)) from None


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader with YAML 1.2's booleans: only true and false (any case). ``on``, ``off``,
    ``yes`` and ``no`` are text, as in YAML 1.2 and BehaviorTree.CPP, so a key named ``on`` stays one."""


_Loader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag != "tag:yaml.org,2002:bool"]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver("tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"),
                              list("tTfF"))


#: The most digits an integer in a tree file, ``--set`` or ``--grid`` may have (Python converts at most 4300).
MAX_INT_DIGITS = 4300


def load_yaml(text: str, file: str) -> Any:
    """Parse one YAML document into Sections, LocatedLists and scalars."""
    loader = None
    try:
        loader = _Loader(text)
        node = loader.get_single_node()
        if node is None:
            raise BtSeekError("the file is empty", file=file, line=1)
        return _Builder(loader, file).build(node, 0, "")
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        what = exc.problem or exc.context or "invalid YAML"
        raise BtSeekError(f"invalid YAML: {what}", file=file, line=line) from None
    except yaml.YAMLError as exc:
        # a ReaderError (a control character, say) knows its character position, not its line
        pos = getattr(exc, "position", None)
        line = text.count("\n", 0, pos) + 1 if isinstance(pos, int) else None
        raise BtSeekError(f"invalid YAML: {str(exc).splitlines()[0]}", file=file, line=line) from None
    except RecursionError:
        raise BtSeekError("invalid YAML: nested too deep", file=file) from None
    finally:
        if loader is not None:
            loader.dispose()


def load_value(text: str, what: str) -> Any:
    """A short YAML value (a ``--set`` value, an XML configuration attribute) as plain data.

    The same bounds as a file (size, depth, nodes after aliases) apply; text that is not valid YAML
    stays text. ``what`` names the value in errors (``--set fwd_velocity``)."""
    if len(text) > MAX_VALUE_CHARS:
        raise BtSeekError(f"{what}: the value is {len(text)} characters; values are limited to {MAX_VALUE_CHARS}")
    if not text.strip():
        return ""
    loader = None
    try:
        loader = _Loader(text)
        node = loader.get_single_node()
        if node is None:
            return None
        return plain(_Builder(loader, None).build(node, 0, ""))
    except yaml.YAMLError:
        return text
    except RecursionError:
        raise BtSeekError(f"{what}: nested too deep; refusing") from None
    except BtSeekError as exc:
        raise BtSeekError(f"{what}: {exc.message}") from None
    finally:
        if loader is not None:
            loader.dispose()


class _Builder:
    def __init__(self, loader: yaml.SafeLoader, file: str | None) -> None:
        self.loader = loader
        self.file = file
        self.count = 0

    def build(self, node: yaml.Node, depth: int, where: str) -> Any:
        self.count += 1
        line = node.start_mark.line + 1
        if self.count > MAX_NODES:
            raise BtSeekError(f"more than {MAX_NODES} YAML nodes (after aliases); refusing", file=self.file,
                              line=line)
        if depth > MAX_DEPTH:
            raise BtSeekError(f"nested more than {MAX_DEPTH} deep; refusing", file=self.file, line=line)
        if isinstance(node, (yaml.MappingNode, yaml.SequenceNode)) and node.tag not in _PLAIN_TAGS:
            raise BtSeekError(f"unsupported YAML tag {node.tag!r} (tree files hold plain data only)",
                              file=self.file, line=line)
        if isinstance(node, yaml.MappingNode):
            own = sum(1 for k, _ in node.value if k.tag != "tag:yaml.org,2002:merge")
            self.loader.flatten_mapping(node)  # merge keys (<<): the merged pairs come first
            merged = len(node.value) - own
            data: dict[str, Any] = {}
            lines: dict[str, int] = {}
            cols: dict[str, int] = {}
            from_merge: set[str] = set()
            for index, (key_node, value_node) in enumerate(node.value):
                key = self._scalar(key_node)
                kline = key_node.start_mark.line + 1
                if not isinstance(key, str):
                    raise BtSeekError(f"keys must be text, not {key!r}", file=self.file, line=kline)
                if key in data and key not in from_merge:
                    raise BtSeekError(f"duplicate key '{key}' (first on line {lines[key]})", file=self.file,
                                      line=kline)
                path = f"{where}.{key}" if where else key
                data[key] = self.build(value_node, depth + 1, path)
                lines[key] = kline
                cols[key] = key_node.start_mark.column + 1
                if index < merged:
                    from_merge.add(key)  # a later merged pair or the mapping's own key may override it
                else:
                    from_merge.discard(key)
            return Section(data, file=self.file, line=line, key_lines=lines, where=where, key_cols=cols,
                           col=node.start_mark.column + 1)
        if isinstance(node, yaml.SequenceNode):
            items = [self.build(n, depth + 1, f"{where}[{i}]") for i, n in enumerate(node.value)]
            return LocatedList(items, line, [n.start_mark.line + 1 for n in node.value])
        return self._scalar(node)

    def _scalar(self, node: yaml.Node) -> Any:
        if not isinstance(node, yaml.ScalarNode):
            raise BtSeekError("keys must be plain text", file=self.file, line=node.start_mark.line + 1)
        try:
            return self.loader.construct_object(node, deep=True)
        except yaml.constructor.ConstructorError:
            raise BtSeekError(f"unsupported YAML tag {node.tag!r} (tree files hold plain data only)",
                              file=self.file, line=node.start_mark.line + 1) from None
        except ValueError:  # an integer longer than Python converts (4300 digits), or another unreadable scalar
            shown = str(node.value)
            what = (f"a number of {len(shown)} digits" if shown.lstrip("+-").replace("_", "").isdigit()
                    else f"the value {shown[:20]!r}...")
            raise BtSeekError(f"{what} is too long to read; write a number of at most {MAX_INT_DIGITS} digits",
                              file=self.file, line=node.start_mark.line + 1, column=node.start_mark.column + 1) from None
