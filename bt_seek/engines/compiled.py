"""A tree compiled to a flat program: the form a batch engine (or another back end) executes.

A :class:`Program` is plain data: the tree's nodes in pre-order, each with its kind, its children
(as indices), the settings its semantics need, and for a leaf its behaviour's parameters. Nothing
in it refers to py_trees, numpy or a world, so a back end other than :mod:`bt_seek.engines.batch` (C for
the drone's own microcontroller, say) can read the same program.

A control node compiles when its entry in :data:`bt_seek.tree.nodes.CONTROL_NODES` names a compiled
kind (every one does but ``Parallel``, ``OneShot`` and ``Condition``); a leaf compiles for C when its behaviour
has C (derived from its Python, :mod:`bt_seek.engines.c.derive`, or a plugin's ``c_form``).
:func:`compile_tree` raises :class:`NotCompilable`, naming the first node that does not, and the caller falls
back to the reference engine.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import py_trees

from ..errors import NotCompilable
from ..tree.lifecycle import decision_nodes
from ..tree.nodes import BY_CLASS


@dataclass
class Node:
    """One node of a compiled tree.

    Attributes:
        index: its place in :attr:`Program.nodes` (pre-order).
        kind: the control node's compiled kind (:attr:`bt_seek.tree.nodes.ControlNode.compiled`:
            ``sequence``, ``selector``, ``if_then_else``, ``map`` (a status-mapping decorator),
            ``repeat``, ``retry``, ``timeout``, ``success``, ``failure``), or ``leaf``.
        name: the node's name in the tree.
        children: indices of its children, in order.
        parent: index of its parent (-1 for the root).
        memory: for composites, whether they resume at the running child.
        settings: the node's settings but ``memory`` (:attr:`bt_seek.tree.nodes.ControlNode.read`:
            ``repeat``: ``num_success``; ``retry``: ``num_failures``; ``timeout``: ``duration``);
            for ``map``, the status map as ``map``.
        behaviour: for a leaf, its behaviour class's name; ``params`` its parameter values.
        action, decision: for a leaf, what the reference engine records while it runs and when it
            starts (see :class:`bt_seek.SeekBehaviour`).
        counts_decision: whether its start counts as a decision (the runner's rule: no earlier
            sibling in the same Sequence makes one).
        end: one past its last descendant: its subtree is the nodes ``index`` to ``end - 1``.
        source: the reference node it was compiled from (for back ends that want more).
    """

    index: int
    kind: str
    name: str
    children: list[int] = field(default_factory=list)
    parent: int = -1
    memory: bool = False
    settings: dict[str, Any] = field(default_factory=dict)
    behaviour: str | None = None
    params: dict[str, Any] = field(default_factory=dict)
    action: str | None = None
    decision: str | None = None
    counts_decision: bool = False
    end: int = 0
    source: Any = field(default=None, repr=False, compare=False)


@dataclass
class Program:
    """A compiled tree: its nodes in pre-order (the root first)."""

    nodes: list[Node]

    @property
    def leaves(self) -> list[Node]:
        """The leaves, in tree order."""
        return [n for n in self.nodes if n.kind == "leaf"]


def compile_tree(root: py_trees.behaviour.Behaviour, form: str = "plain") -> Program:
    """The built tree ``root`` as a :class:`Program`; with ``form="c"``, only if every leaf has C (the batch
    engine, ``--engine c`` and an export ask for it); ``plain`` (the default) checks the control nodes only. The
    old ``batch`` means ``plain`` (no leaf has a batch form any more).

    Raises:
        NotCompilable: a node has no compiled form, or no such form (the message names it).
    """
    counted = {id(n) for n in decision_nodes(root)}
    nodes: list[Node] = []

    def visit(b: py_trees.behaviour.Behaviour, parent: int) -> int:
        node = _node(b, len(nodes), form)
        node.parent = parent
        node.counts_decision = id(b) in counted
        nodes.append(node)
        for child in b.children:
            node.children.append(visit(child, node.index))
        node.end = len(nodes)
        return node.index

    visit(root, -1)
    return Program(nodes)


def _node(b: py_trees.behaviour.Behaviour, index: int, form: str = "batch") -> Node:
    from ..contracts.behaviour import SeekBehaviour

    name = b.name
    control = BY_CLASS.get(type(b))
    if control is not None:
        if control.compiled is None or (form == "c" and control.c is None):
            raise NotCompilable(f"node '{name}' ({control.type}) has no {'C' if form == 'c' else 'compiled'} form")
        settings = control.read(b)
        memory = bool(settings.pop("memory", False))
        if control.status_map is not None:
            settings = {"map": control.status_map}
        return Node(index, control.compiled, name, memory=memory, settings=settings)
    if isinstance(b, SeekBehaviour):
        if form == "c":
            from .c.derive import c_form_of  # the C back end, only when C is asked for

            c_form_of(b, name)
        return Node(index, "leaf", name, behaviour=type(b).__name__, params=dict(vars(b.p)), action=b.action,
                    decision=b.decision, source=b)
    raise NotCompilable(f"node '{name}' ({type(b).__name__}) has no compiled form")
