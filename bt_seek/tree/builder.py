"""Building the py_trees tree of a tree file: control nodes from :mod:`bt_seek.tree.nodes`, leaves from plugins.

The builder resolves every node's parameters (``--set`` first, then the node's own
value, then the tree file's shared ``parameters:``, then the declared default), gives
every node a stable, unique name, checks each leaf's declared blackboard reads against
what the runner and the tree's other nodes write, and reports every problem through a
:class:`~bt_seek.errors.Diagnostics`, so ``bt-seek validate`` can list them all at once.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import py_trees

from ..errors import BtSeekError, BtSeekWarning, Diagnostics
from .nodes import ALIASES, CONTROL_NODES, MAX_TREE_NODES
from ..params import Param
from ..contracts.registry import Registry
from ..section import Section
from .treefile import CORE_PARAMS, TreeFile
from ..yamlfile import MAX_DEPTH, LocatedList


class _TooBig(Exception):
    """A bound on the built tree was hit: the build stops (not one problem among others to collect)."""

    def __init__(self, error: BtSeekError) -> None:
        super().__init__(str(error))
        self.error = error

@dataclass
class BuiltTree:
    """A py_trees tree built from a tree file.

    Attributes:
        root: the root behaviour.
        core: the values of the core's own parameters (:data:`bt_seek.tree.treefile.CORE_PARAMS`).
        used: the shared parameters (``parameters:`` or ``--set``) that some node of the tree takes.
        followers: for each shared parameter, the nodes whose value is it (not their own): the nodes a
            back end sets when the parameter changes (the C back end's ``bt_seek_set_param``).
    """

    root: py_trees.behaviour.Behaviour
    core: dict[str, Any]
    used: frozenset[str] = frozenset()  # the shared parameters some node takes
    followers: dict[str, tuple[str, ...]] = field(default_factory=dict)
    lines: dict[str, int | None] = field(default_factory=dict)  # each node's line in the tree file, by name

    def early_end(self, path: str | None = None) -> str | None:
        """The warning for a tree that can end after its first decision with the drone in the air
        (:func:`bt_seek.tree.lifecycle.early_end`), or ``None``."""
        from .lifecycle import early_end

        return early_end(self.root, self.lines, path)


class _TreeBuilder:
    """Builds one tree file's tree; every problem goes to the tree file's diagnostics."""

    def __init__(self, tf: TreeFile, registry: Registry, diagnostics: Diagnostics) -> None:
        self.tf = tf
        self.registry = registry
        self.diag = diagnostics
        self.file = tf.path
        self.used: set[str] = set()
        self.followers: dict[str, list[str]] = {}
        self.names: dict[str, int | None] = {}
        self.counts: dict[str, int] = {}
        self.behaviour_params: dict[str, Param] = {p.name: p for p in CORE_PARAMS}
        self.leaves: list[tuple[type, str, tuple[int | None, int | None]]] = []  # (class, name, where)
        #: per shared parameter: its meanings (unit, default) -> the behaviour types that take it with that one
        self.meanings: dict[str, dict[tuple[str, str], list[str]]] = {}
        self.built = 0  # nodes built so far (a YAML alias repeats its nodes)

    def shared(self, param: Param) -> tuple[bool, Any]:
        """A value for ``param`` from --set or the parameters block, if either has one."""
        if param.name in self.tf.overrides:
            self.used.add(param.name)
            try:
                return True, param.coerce(self.tf.overrides[param.name], f"--set {param.name}")
            except BtSeekError as exc:
                raise BtSeekError(exc.message) from None
        if param.name in self.tf.parameters:
            self.used.add(param.name)
            return True, self.tf.parameters.value(param)
        return False, None

    def report(self, exc: BtSeekError) -> None:
        self.diag.report(exc)

    def build(self) -> BuiltTree:
        root = self.node(self.tf.tree, self.tf.tree_line, "tree", 0)
        self.check_keys()
        core = {}
        for p in CORE_PARAMS:
            try:
                found, value = self.shared(p)
            except BtSeekError as exc:
                self.report(exc)
                found, value = False, None
            core[p.name] = value if found else p.default
        known = sorted(self.behaviour_params)
        for key in self.tf.parameters:
            if key not in self.used and key not in self.tf.referenced:
                self.report(self.tf.parameters.error(
                    f"parameter '{key}' is not taken by any node in this tree", key, choices=known, wrong=key))
        for key in self.tf.overrides:
            if key not in self.used and key not in self.tf.referenced:
                self.report(BtSeekError(f"--set {key}: no node in this tree takes a parameter '{key}' "
                                        "(dotted keys reach scenario., sensor., world., run.)",
                                        choices=known, wrong=key))
        self.warn_meanings()
        return BuiltTree(root, core, frozenset(self.used), {k: tuple(v) for k, v in self.followers.items()},
                         dict(self.names))

    def warn_meanings(self) -> None:
        """A shared parameter (``parameters:`` or ``--set``) that behaviours declare with another unit or another
        default, so probably another meaning: one value sets them all, which is seldom meant (a swarm tree's
        ``margin`` once set SignalImproved's too: 0.0 against TeamBetter's 0.5). A warning at the key's line naming
        the types, not an error: a tree that means it keeps working. Set the value on each node instead. (A plugin's
        ``fwd_velocity`` in m/s with the built-ins' default is the same parameter, whatever its description.)"""
        import warnings

        for key, meanings in self.meanings.items():
            if len(meanings) < 2:
                continue
            kinds = [", ".join(k) for k in meanings.values()]
            line = self.tf.parameters.line_of(key) if key in self.tf.parameters else None
            where = f"--set {key}" if key in self.tf.overrides else f"parameters: {key}"
            warnings.warn_explicit(f"{where} is taken with different meanings by {' and by '.join(kinds)}: one value "
                                   "sets them all; set it on each node to give them their own",
                                   BtSeekWarning, str(self.file or "<tree>"), line or 0, registry=_WARNED)

    def check_keys(self) -> None:
        """Every blackboard key a node reads must be written by the runner or by a node of this tree."""
        from ..blackboard import PROVIDED_KEYS

        written = set(PROVIDED_KEYS)
        for cls, _, _ in self.leaves:
            written.update(getattr(cls, "writes", ()))
        for cls, name, loc in self.leaves:
            for key in getattr(cls, "reads", ()):
                if key not in written:
                    self.report(self.err(f"{cls.__name__} '{name}' reads blackboard key '{key}', which neither the "
                                         "runner nor any node of this tree writes", loc, choices=sorted(written),
                                         wrong=key))

    def node(self, spec: Any, line: int | None, where: str, depth: int) -> py_trees.behaviour.Behaviour:
        try:
            return self._node(spec, line, where, depth)
        except BtSeekError as exc:
            self.report(exc)
            return py_trees.behaviours.Dummy(name=f"<invalid {where}>")

    def _node(self, spec: Any, line: int | None, where: str, depth: int,
              col: int | None = None) -> py_trees.behaviour.Behaviour:
        if isinstance(spec, str):
            kind, body = spec, Section(file=self.file, line=line, where=where, col=col)
        elif isinstance(spec, Section) and len(spec) == 1:
            kind = next(iter(spec))
            body = spec[kind]
            line, col = spec.line_of(kind), spec.col_of(kind)
            if body is None:
                body = Section(file=self.file, line=line, where=where, col=col)
            if not isinstance(body, Section):
                raise BtSeekError(f"the body of '{kind}' must be a mapping of its settings, not {body!r}",
                                  file=self.file, line=line, column=col)
        else:
            found = ", ".join(map(str, spec)) if isinstance(spec, Section) else repr(spec)
            raise BtSeekError(f"a node is a node type, or a mapping with one key, the node type (found: {found})",
                              file=self.file, line=getattr(spec, "line", line), column=getattr(spec, "col", col))
        loc = (line, col)
        self.built += 1
        if self.built > MAX_TREE_NODES:
            raise _TooBig(self.err(f"the tree has more than {MAX_TREE_NODES} nodes; refusing", loc))
        if depth > MAX_DEPTH:
            raise _TooBig(self.err(f"the tree nests more than {MAX_DEPTH} deep; refusing", loc))
        kind = ALIASES.get(kind, kind)
        if kind in CONTROL_NODES:
            return self.control(kind, body, loc, depth)
        return self.leaf(kind, body, loc)

    def err(self, message: str, loc: tuple[int | None, int | None], **kwargs: Any) -> BtSeekError:
        return BtSeekError(message, file=self.file, line=loc[0], column=loc[1], **kwargs)

    def unique_name(self, body: Section, kind: str, line: int | None) -> str:
        name = body.get("name")
        if name is not None:
            if not isinstance(name, str) or not name:
                raise body.error("'name' must be non-empty text", "name")
            if name in self.names:
                raise body.error(f"duplicate node name '{name}' (first on line {self.names[name]})", "name")
        else:
            n = self.counts.get(kind, 0) + 1
            self.counts[kind] = n
            name = kind if n == 1 else f"{kind}#{n}"
            while name in self.names:
                n += 1
                name = f"{kind}#{n}"
            self.counts[kind] = n
        self.names[name] = line
        return name

    def _children(self, items: LocatedList, name: str, depth: int) -> list[py_trees.behaviour.Behaviour]:
        cols = getattr(items, "item_cols", [None] * len(items))
        out = []
        for i, c in enumerate(items):
            try:
                out.append(self._node(c, items.item_lines[i], f"{name}[{i}]", depth + 1, cols[i]))
            except BtSeekError as exc:
                self.report(exc)
                out.append(py_trees.behaviours.Dummy(name=f"<invalid {name}[{i}]>"))
        return out

    def control(self, kind: str, body: Section, loc: tuple[int | None, int | None],
                depth: int) -> py_trees.behaviour.Behaviour:
        spec = CONTROL_NODES[kind]
        structural = {"composite": ["children"], "decorator": ["child"]}.get(spec.kind, [])
        allowed = ["name", *structural] + [p.name for p in spec.params]
        body.check_keys(allowed)
        name = self.unique_name(body, kind, loc[0])
        values = {p.name: body.value(p) for p in spec.params}
        for p in spec.params:
            if values[p.name] is None and p.required:
                raise self.err(f"{kind} '{name}' needs '{p.name}'", loc)
        if spec.kind == "leaf":
            return spec.build(name=name, **values)
        if spec.kind == "composite":
            children_spec = body.get("children")
            if not isinstance(children_spec, LocatedList) or not children_spec:
                raise self.err(f"{kind} '{name}' needs 'children:', a list of nodes",
                               (body.line_of("children") or loc[0], body.col_of("children") or loc[1]))
            fewest, most = spec.children
            if not fewest <= len(children_spec) <= (most or len(children_spec)):
                count = f"{fewest} to {most}" if most else f"at least {fewest}"
                raise self.err(f"{kind} '{name}' takes {count} children, not {len(children_spec)}",
                               (body.line_of("children") or loc[0], body.col_of("children") or loc[1]))
            return spec.build(name=name, children=self._children(children_spec, name, depth), **values)
        child_spec = body.get("child")
        if child_spec is None:
            raise self.err(f"{kind} '{name}' needs 'child:', one node", loc)
        if isinstance(child_spec, LocatedList):
            raise self.err(f"{kind} '{name}' decorates one node: 'child:' must not be a list",
                           (body.line_of("child"), body.col_of("child")))
        child = self.node(child_spec, body.line_of("child"), f"{name}.child", depth + 1)
        return spec.build(name=name, child=child, **values)

    def leaf(self, kind: str, body: Section, loc: tuple[int | None, int | None]) -> py_trees.behaviour.Behaviour:
        """A behaviour from a plugin, with its parameters resolved; a placeholder after a problem."""
        cls = self.behaviour_class(kind, body, loc)
        if cls is None:
            return py_trees.behaviours.Dummy(name=f"<unknown {kind}>")
        params = {p.name: p for p in cls.params}
        self.behaviour_params.update(params)
        bad = False
        for key in body:
            if key != "name" and key not in params:
                self.report(body.error(f"{kind} has no parameter '{key}'", key, choices=["name", *params], wrong=key))
                bad = True
        name = self.unique_name(body, kind, loc[0])
        values: dict[str, Any] = {}
        for p in cls.params:
            try:
                if self.resolve(p, body, values, f"{kind} '{name}'", loc):
                    self.followers.setdefault(p.name, []).append(name)
                    kinds = self.meanings.setdefault(p.name, {}).setdefault((p.unit, repr(p.default)), [])
                    if kind not in kinds:
                        kinds.append(kind)
            except BtSeekError as exc:
                self.report(exc)
                bad = True
        if bad:
            return py_trees.behaviours.Dummy(name=f"<invalid {name}>")
        try:
            node = cls(name=name, **values)
        except (TypeError, ValueError) as exc:
            raise self.err(f"{kind} '{name}': {exc}", loc) from None
        self.leaves.append((cls, name, loc))
        return node

    def behaviour_class(self, kind: str, body: Section, loc: tuple[int | None, int | None]) -> Any:
        """The plugin class for ``kind``; ``None`` (reported) for an unknown type while validating."""
        try:
            return self.registry.load("behaviour", kind)
        except BtSeekError as exc:
            if exc.choices is None:  # a plugin that failed to load or to pass its checks
                raise exc.located(self.file, *loc) from None
            error = self.err(f"unknown node type '{kind}'", loc,
                             choices=list(exc.choices) + list(CONTROL_NODES) + list(ALIASES), wrong=kind)
            self.report(error)  # raises unless validating; then look inside it too
            nested = body.get("children")
            if isinstance(nested, LocatedList):
                self._children(nested, kind, 0)
            elif body.get("child") is not None:
                self.node(body["child"], body.line_of("child"), f"{kind}.child", 0)
            return None

    def resolve(self, p: Param, body: Section, values: dict[str, Any], what: str,
                loc: tuple[int | None, int | None]) -> bool:
        """``p``'s value, in order of precedence: ``--set``, the node's own, ``parameters:``, the default;
        whether it is the shared value (``--set`` or ``parameters:``)."""
        found, value = self.shared(p)
        if p.name in self.tf.overrides:
            values[p.name] = value
            return True
        if p.name in body:
            values[p.name] = body.value(p)
            return False
        if found:
            values[p.name] = value
            return True
        if p.required:
            raise self.err(f"{what} needs parameter '{p.name}' ({p.describe()}); set it on the node or in "
                           "'parameters:'", loc)
        return False


#: the meaning warnings given in this process (``warnings``' registry): a sweep builds a tree once an episode
_WARNED: dict = {}


def build_tree(tf: TreeFile, registry: Registry) -> BuiltTree:
    """Build the py_trees tree of ``tf`` with behaviours from ``registry``.

    Problems go to ``tf.diagnostics``: by default the first raises; a collecting one
    (``bt-seek validate``) gets every problem while the build goes on (invalid nodes become
    placeholders).
    """
    try:
        return _TreeBuilder(tf, registry, tf.diagnostics).build()
    except _TooBig as big:
        raise big.error from None
