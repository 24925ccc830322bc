"""A tree compiled to a flat program: the form a batch engine (or another back end) executes.

A :class:`Program` is plain data: the tree's nodes in pre-order, each with its kind, its children
(as indices), the settings its semantics need, and for a leaf its behaviour's parameters. Nothing
in it refers to py_trees, numpy or a world, so a back end other than :mod:`bt_seek.batch` (C for
the drone's own microcontroller, say) can read the same program.

Every control node that tree files offer has a kind here except ``Parallel``, ``OneShot`` and
``Condition``; a leaf compiles when its behaviour says how it runs in a batch
(:meth:`bt_seek.SeekBehaviour.batch`). :func:`compile_tree` raises :class:`NotCompilable`, naming
the first node that does not, and the caller falls back to the reference engine.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import py_trees

#: Decorators whose whole semantics is a map of the child's status (child status -> own status).
STATUS_MAPS: dict[type, dict[str, str]] = {
    py_trees.decorators.Inverter: {"SUCCESS": "FAILURE", "FAILURE": "SUCCESS"},
    py_trees.decorators.SuccessIsFailure: {"SUCCESS": "FAILURE"},
    py_trees.decorators.FailureIsSuccess: {"FAILURE": "SUCCESS"},
    py_trees.decorators.SuccessIsRunning: {"SUCCESS": "RUNNING"},
    py_trees.decorators.FailureIsRunning: {"FAILURE": "RUNNING"},
    py_trees.decorators.RunningIsFailure: {"RUNNING": "FAILURE"},
    py_trees.decorators.RunningIsSuccess: {"RUNNING": "SUCCESS"},
    py_trees.decorators.PassThrough: {},
}


class NotCompilable(Exception):
    """The tree has a node with no compiled form; the message names it and why."""


@dataclass
class Node:
    """One node of a compiled tree.

    Attributes:
        index: its place in :attr:`Program.nodes` (pre-order).
        kind: ``sequence``, ``selector``, ``map`` (a status-mapping decorator), ``repeat``,
            ``retry``, ``timeout``, ``success``, ``failure`` or ``leaf``.
        name: the node's name in the tree.
        children: indices of its children, in order.
        parent: index of its parent (-1 for the root).
        memory: for composites, whether they resume at the running child.
        settings: what the kind needs (``map``: the status map; ``repeat``: ``num_success``;
            ``retry``: ``num_failures``; ``timeout``: ``duration``).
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


def compile_tree(root: py_trees.behaviour.Behaviour) -> Program:
    """The built tree ``root`` as a :class:`Program`.

    Raises:
        NotCompilable: a node has no compiled form (the message names it).
    """
    from .runner import decision_nodes

    counted = {id(n) for n in decision_nodes(root)}
    nodes: list[Node] = []

    def visit(b: py_trees.behaviour.Behaviour, parent: int) -> int:
        node = _node(b, len(nodes))
        node.parent = parent
        node.counts_decision = id(b) in counted
        nodes.append(node)
        for child in b.children:
            node.children.append(visit(child, node.index))
        node.end = len(nodes)
        return node.index

    visit(root, -1)
    return Program(nodes)


def _node(b: py_trees.behaviour.Behaviour, index: int) -> Node:
    from .behaviour import SeekBehaviour
    from .decorators import ClockTimeout

    comp, deco = py_trees.composites, py_trees.decorators
    name = b.name
    if isinstance(b, comp.Sequence):
        return Node(index, "sequence", name, memory=b.memory)
    if isinstance(b, comp.Selector):
        return Node(index, "selector", name, memory=b.memory)
    if type(b) in STATUS_MAPS:
        return Node(index, "map", name, settings={"map": STATUS_MAPS[type(b)]})
    if isinstance(b, deco.Repeat):
        return Node(index, "repeat", name, settings={"num_success": b.num_success})
    if isinstance(b, deco.Retry):
        return Node(index, "retry", name, settings={"num_failures": b.num_failures})
    if isinstance(b, ClockTimeout):
        return Node(index, "timeout", name, settings={"duration": b.duration})
    if type(b) is py_trees.behaviours.Success:
        return Node(index, "success", name)
    if type(b) is py_trees.behaviours.Failure:
        return Node(index, "failure", name)
    if isinstance(b, SeekBehaviour):
        if b.batch() is None:
            raise NotCompilable(f"node '{name}' ({type(b).__name__}) has no batch form")
        return Node(index, "leaf", name, behaviour=type(b).__name__, params=dict(vars(b.p)), action=b.action,
                    decision=b.decision, source=b)
    raise NotCompilable(f"node '{name}' ({type(b).__name__}) has no compiled form")
