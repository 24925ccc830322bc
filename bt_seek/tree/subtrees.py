"""SubTrees: the named trees of a tree file, and their instances in the tree, expanded for the builder.

A tree file may hold, besides ``tree:``, a ``subtrees:`` mapping of ID to tree, and instance them
with ``{SubTree: {id: ID, name: ..., ports: {...}}}`` (in XML: ``<BehaviorTree ID>`` and
``<SubTree ID ... port="..."/>``). Both readers keep that structure in the document, so an
export writes it back; this module expands it, one way for YAML and XML, into the plain tree the
builder builds.

A setting written ``"{key}"`` is a reference. It reads the innermost SubTree instance's port
``key``, else the calling tree's (and so on out), else the shared parameter ``key`` (``--set``
first). An unmapped reference so resolves as BehaviorTree.CPP resolves it when every SubTree
passes it through (``key="{key}"``), which is what ``bt-seek export`` writes. Node names inside an
instance are prefixed with the instance's name (``first/go``), so every name stays unique.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from .btcpp import tree_id_problem
from ..errors import BtSeekError, Diagnostics
from .nodes import CONTROL_NODES, MAX_TREE_NODES
from ..contracts.registry import Registry
from ..section import Section
from ..yamlfile import MAX_DEPTH, LocatedList

SUBTREE = "SubTree"
#: the settings of a SubTree instance
SUBTREE_KEYS = ("id", "name", "autoremap", "ports")
_UNRESOLVED = object()
_DROP = object()


def reference(value: Any) -> str | None:
    """The key a ``"{key}"`` reference names (also YAML's unquoted ``{key}``, a one-key null mapping), else None."""
    if isinstance(value, str):
        text = value.strip()
        if len(text) >= 3 and text[0] == "{" and text[-1] == "}" and not set("{}") & set(text[1:-1]):
            return text[1:-1].strip() or None
    if isinstance(value, Section) and len(value) == 1 and next(iter(value.values())) is None:
        return str(next(iter(value)))
    return None


def node_kind(spec: Any) -> tuple[str | None, Any]:
    """A node's type and body (None, None for what is not a node; the builder says why)."""
    if isinstance(spec, str):
        return spec, None
    if isinstance(spec, Section) and len(spec) == 1:
        kind = next(iter(spec))
        return str(kind), spec[kind]
    return None, None


@dataclass
class _Scope:
    """The ports of one SubTree instance (values already resolved in the calling scope)."""
    ports: dict[str, Any]
    outer: _Scope | None = None
    read: set[str] = field(default_factory=set)


class _Expander:
    def __init__(self, doc: Section, registry: Registry | None, overrides: dict[str, Any],
                 diagnostics: Diagnostics) -> None:
        subtrees = doc.get("subtrees")
        if subtrees is not None and not isinstance(subtrees, Section):
            raise doc.error("'subtrees' must be a mapping of ID: tree", "subtrees")
        self.subtrees: Section = subtrees if subtrees is not None else Section()
        params = doc.get("parameters")
        self.parameters = params if isinstance(params, Section) else Section()
        self.overrides = overrides
        self.registry = registry
        self.diag = diagnostics
        self.referenced: set[str] = set()
        self.called: set[str] = set()
        self.count = 0

    def check_ids(self) -> None:
        """Subtree IDs are ones BehaviorTree.CPP accepts (the same rule as its XML reader)."""
        for sid in self.subtrees:
            why = tree_id_problem(str(sid), self.registry)
            if why is not None:
                self.diag.report(self.subtrees.error(f"subtree ID '{sid}' is not one BehaviorTree.CPP accepts: {why}",
                                                     sid))

    def expand(self, tree: Any) -> Any:
        if self.subtrees:
            self.check_ids()
        out = self.node(tree, None, (), "", 0)
        for sid in self.subtrees:
            if sid not in self.called:
                self.diag.report(self.subtrees.error(f"subtree '{sid}' is not used: no SubTree in the tree has "
                                                     f"id: {sid}", sid))
        return out

    # -- references -------------------------------------------------------------------------------
    def port(self, key: str, scope: _Scope | None) -> Any:
        """The value of port ``key`` in ``scope`` or, out through the calling scopes, theirs."""
        while scope is not None:
            if key in scope.ports:
                scope.read.add(key)
                return scope.ports[key]
            scope = scope.outer
        return _UNRESOLVED

    def parameter(self, key: str) -> Any:
        """The shared parameter ``key`` (``--set`` first), noted as referenced."""
        for source in (self.overrides, self.parameters):
            if key in source:
                self.referenced.add(key)
                return source[key]
        return _UNRESOLVED

    def visible(self, scope: _Scope | None) -> list[str]:
        out: list[str] = []
        while scope is not None:
            out += [k for k in scope.ports if k not in out]
            scope = scope.outer
        return out + [k for k in self.parameters if k not in out]

    def value(self, body: Section, key: str, raw: Any, scope: _Scope | None, leaf: bool) -> Any:
        ref = reference(raw)
        if ref is None:
            return raw
        value = self.port(ref, scope)
        if value is _UNRESOLVED:
            value = self.parameter(ref)
            if leaf and ref == key and value is not _UNRESOLVED:
                return _DROP  # the node's parameter of the same name: what leaving it out means
        if value is _UNRESOLVED:
            self.diag.report(body.error(f"unresolved blackboard reference {{{ref}}} in '{key}': no SubTree port and no "
                                        f"parameter '{ref}'", key, choices=self.visible(scope), wrong=ref))
        return value

    # -- nodes ------------------------------------------------------------------------------------
    def node(self, spec: Any, scope: _Scope | None, stack: tuple[str, ...], prefix: str, depth: int) -> Any:
        kind, body = node_kind(spec)
        if kind is None:
            return spec  # the builder reports it
        self.count += 1
        where = spec if isinstance(spec, Section) else None
        if self.count > MAX_TREE_NODES:
            raise _error(where, kind, f"the tree has more than {MAX_TREE_NODES} nodes once its SubTrees are "
                         "instantiated; refusing")
        if depth > MAX_DEPTH:
            raise _error(where, kind, f"the tree nests more than {MAX_DEPTH} deep through its SubTrees; refusing")
        if kind == SUBTREE:
            return self.instance(spec, body, scope, stack, prefix, depth)
        if not isinstance(body, Section):
            return spec
        leaf = kind not in CONTROL_NODES
        data: dict[str, Any] = {}
        for key, raw in body.items():
            if key == "children" and isinstance(raw, LocatedList):
                items = LocatedList([self.node(c, scope, stack, prefix, depth + 1) for c in raw], raw.line,
                                    raw.item_lines)
                items.item_cols = getattr(raw, "item_cols", [None] * len(raw))  # type: ignore[attr-defined]
                data[key] = items
            elif key == "child":
                data[key] = self.node(raw, scope, stack, prefix, depth + 1)
            elif key == "name" and prefix and isinstance(raw, str):
                data[key] = f"{prefix}{raw}"
            else:
                value = self.value(body, key, raw, scope, leaf)
                if value is not _DROP and value is not _UNRESOLVED:
                    data[key] = value
        inner = Section(data, file=body.file, line=body.line, key_lines=body.key_lines, key_cols=body.key_cols,
                        where=body.where, col=body.col)
        return Section({kind: inner}, file=spec.file, line=spec.line, key_lines=spec.key_lines,
                       key_cols=spec.key_cols, col=spec.col)

    def instance(self, spec: Any, body: Any, scope: _Scope | None, stack: tuple[str, ...], prefix: str,
                 depth: int) -> Any:
        """A SubTree instance: the subtree it names, its ports resolved in the calling scope."""
        where = spec if isinstance(spec, Section) else None
        if not isinstance(body, Section) or "id" not in body:
            raise _error(where, SUBTREE, "a SubTree needs 'id:', the subtree it instantiates",
                         choices=list(self.subtrees))
        body.check_keys(SUBTREE_KEYS)
        sid = body["id"]
        if not isinstance(sid, str) or sid not in self.subtrees:
            self.diag.report(body.error(f"SubTree id '{sid}' is not a subtree of this file", "id",
                                        choices=list(self.subtrees), wrong=str(sid)))
            return Section({"AlwaysFailure": None}, file=body.file, line=body.line, key_lines={"AlwaysFailure": body.line},
                           col=body.col)  # keeps validating the rest
        self.called.add(sid)
        if sid in stack:
            raise body.error(f"SubTree cycle: {' -> '.join((*stack, sid))}", "id")
        name = body.get("name", sid)
        if not isinstance(name, str) or not name:
            raise body.error("'name' must be non-empty text", "name")
        auto = body.get("autoremap", False)
        if not isinstance(auto, bool):
            raise body.error("'autoremap' must be true or false", "autoremap")
        ports = body.get("ports")
        if ports is not None and not isinstance(ports, Section):
            raise body.error("'ports' must be a mapping of port: value", "ports")
        resolved: dict[str, Any] = {}
        for key, raw in (ports or {}).items():
            value = self.value(ports, key, raw, scope, False)
            if value is not _UNRESOLVED:
                resolved[key] = value
        inner = _Scope(resolved, scope)
        out = self.node(self.subtrees[sid], inner, (*stack, sid), f"{prefix}{name}/", depth + 1)
        for key in resolved:
            if key not in inner.read:
                self.diag.report(ports.error(f"port '{key}' of SubTree '{name}' is read by no node of subtree "
                                             f"'{sid}' (a node reads it as \"{{{key}}}\")", key))
        return out


def _error(where: Section | None, kind: str, message: str, **kwargs: Any) -> BtSeekError:
    return where.error(message, kind, **kwargs) if where is not None else BtSeekError(message, **kwargs)


def expand_subtrees(doc: Section, registry: Registry | None = None, overrides: dict[str, Any] | None = None,
                    diagnostics: Diagnostics | None = None) -> tuple[Any, set[str]]:
    """The document's tree with every SubTree instance expanded and every ``{key}`` reference resolved,
    and the shared parameters the references read (``--set`` values in ``overrides`` first).

    Problems go to ``diagnostics`` (by default the first raises)."""
    expander = _Expander(doc, registry, dict(overrides or {}),
                         diagnostics if diagnostics is not None else Diagnostics())
    return expander.expand(doc["tree"]), expander.referenced
