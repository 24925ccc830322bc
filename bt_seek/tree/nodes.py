"""The control vocabulary of tree files: py_trees composites and decorators.

Each control node is one entry of :data:`CONTROL_NODES`, holding every form of it: its name and
parameters in tree files, how to build its py_trees node, its BehaviorTree.CPP names and ports
(reading, export, Groot2), its compiled kind and its C form. The loaders, the exporters, the
monitor, the compiler and the C back end all read this table, so adding a control node is adding
an entry here (and its case in the C runtime's tick, if it has one). Behaviours (leaves) come from plugins.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import py_trees

from .decorators import ClockTimeout
from ..params import Param

Behaviour = py_trees.behaviour.Behaviour
Status = py_trees.common.Status

_MEMORY = Param("memory", bool, False, description=(
    "true: resume at the running child on the next tick; false: start again from the first "
    "child every tick (reactive), so earlier children are re-checked"))


@dataclass(frozen=True)
class Btcpp:
    """How a control node reads and writes as BehaviorTree.CPP v4 XML.

    Attributes:
        tags: the BT.CPP element names read as this node, each with the settings it fixes
            (``ReactiveSequence`` is a Sequence with ``memory: false``). An export writes the first
            tag whose fixed settings the node has; a tag BT.CPP does not register gets a model in
            the file's TreeNodesModel (the node's parameters as its ports).
        ports: BT.CPP ports spelt differently from bt-seek's parameters: port -> (parameter, its
            type, scale), the parameter being ``port * scale`` (``msec`` -> ``duration`` in s).
        write: the export where tags and ports cannot say it (Parallel's counts): takes the node's
            settings and the element's attributes, moves what it writes from one to the other, and
            gives the tag.
        literal: settings an export must write as values (the tag or a scaled port encodes them),
            not as ``{key}`` references.
    """

    tags: dict[str, dict[str, Any]]
    ports: dict[str, tuple[str, type, float]] = field(default_factory=dict)
    write: Callable[[dict[str, Any], dict[str, str]], str] | None = None
    literal: tuple[str, ...] = ()

    def tag_for(self, settings: dict[str, Any], attrs: dict[str, str], defaults: dict[str, Any]) -> str:
        """The tag an export writes for a node with ``settings``; moves them into ``attrs`` (and out of
        ``settings``) where BT.CPP spells them as ports."""
        if self.write is not None:
            return self.write(settings, attrs)
        tag = next(t for t, fixed in self.tags.items() if all(settings.get(k) == v for k, v in fixed.items()))
        for key in self.tags[tag]:
            settings.pop(key, None)
        for port, (param, _, scale) in self.ports.items():
            value = settings.pop(param, defaults.get(param))
            attrs[port] = str(round(value / scale)) if scale != 1 else str(value)
        return tag


@dataclass(frozen=True)
class ControlNode:
    """A control node of tree files, every form of it in one entry.

    Attributes:
        type: its name in tree files (and ``bt-seek list``).
        kind: ``composite``, ``decorator`` or ``leaf``.
        params: its settings, declared as behaviours declare theirs.
        build: makes the py_trees node (the reference form) from a name, the children (a composite),
            the child (a decorator) and the settings.
        description: one line for ``bt-seek list`` and the reference.
        built: the class ``build`` makes, by which a built tree's node is known again.
        read: the settings of a built node (the inverse of ``build``), for the back ends.
        btcpp: its BehaviorTree.CPP form (reading, export, Groot2's view).
        compiled: its kind in a compiled :class:`~bt_seek.engines.compiled.Program`; ``None``: it has none,
            and a sweep runs a tree holding it on the reference engine.
        c: the name of its C form, the ``BT_KIND_*`` case of the C runtime's iterative tick
            (``bt_seek/engines/c/runtime/bt_seek_runtime.c``), which the batch engine, ``--engine c`` and the
            drone run; ``None``: the C back end refuses a tree holding it.
        status_map: for a decorator that only maps its child's status, that map (child -> own).
        children: how many children a composite takes: (fewest, most; ``None``: no limit).
    """

    type: str
    kind: str  # "composite" | "decorator" | "leaf"
    params: tuple[Param, ...]
    build: Callable[..., Behaviour]
    description: str
    built: type
    btcpp: Btcpp
    read: Callable[[Behaviour], dict[str, Any]] = lambda b: {}
    compiled: str | None = None
    c: str | None = None
    status_map: dict[str, str] | None = None
    children: tuple[int, int | None] = (1, None)


def _parallel(name: str, children: list[Behaviour], policy: str, memory: bool) -> Behaviour:
    pol = (py_trees.common.ParallelPolicy.SuccessOnAll(synchronise=memory) if policy == "all"
           else py_trees.common.ParallelPolicy.SuccessOnOne())
    return py_trees.composites.Parallel(name=name, policy=pol, children=children)


def _read_parallel(b: Behaviour) -> dict[str, Any]:
    if isinstance(b.policy, py_trees.common.ParallelPolicy.SuccessOnOne):
        return {"policy": "one", "memory": False}
    return {"policy": "all", "memory": bool(getattr(b.policy, "synchronise", False))}


def _write_parallel(settings: dict[str, Any], attrs: dict[str, str]) -> str:
    """BT.CPP's Parallel counts where they say the same; bt-seek's own model where they cannot."""
    policy, memory = settings.pop("policy"), settings.pop("memory")
    if policy == "one":
        attrs.update(success_count="1", failure_count="1")
    elif memory:
        attrs.update(success_count="-1", failure_count="1")
    else:
        attrs.update(policy=policy, memory="false")
        return "BtSeekParallel"
    return "Parallel"


class IfThenElse(py_trees.composites.Composite):
    """BehaviorTree.CPP's IfThenElse: tick the first child (the condition) until it ends; on SUCCESS
    tick the second until it ends, on FAILURE the third (or fail, with two children). Its status is
    the branch's. Like BT.CPP's, the condition is not ticked again while the branch runs."""

    def tick(self) -> Iterator[Behaviour]:
        """Tick the condition, or the branch it chose."""
        if self.status != Status.RUNNING:
            self.current_child = self.children[0]
            for child in self.children:
                if child.status != Status.INVALID:
                    child.stop(Status.INVALID)
            self.initialise()
        if self.current_child is self.children[0]:
            condition = self.children[0]
            yield from condition.tick()
            if condition.status == Status.SUCCESS:
                self.current_child = self.children[1]
            elif condition.status == Status.FAILURE and len(self.children) == 3:
                self.current_child = self.children[2]
            else:
                self._end(condition.status)
                yield self
                return
        branch = self.current_child
        yield from branch.tick()
        self._end(branch.status)
        yield self

    def _end(self, status: Status) -> None:
        if status == Status.RUNNING:
            self.status = status
        else:
            self.stop(status)


_STATUS = {"success": Status.SUCCESS, "failure": Status.FAILURE, "running": Status.RUNNING}
_ONESHOT = {"success": py_trees.common.OneShotPolicy.ON_SUCCESSFUL_COMPLETION,
            "completion": py_trees.common.OneShotPolicy.ON_COMPLETION}
_D = py_trees.decorators


def _status_map(type_: str, cls: type, btcpp: str | None, status_map: dict[str, str], description: str) -> ControlNode:
    """A decorator whose whole meaning is a map of its child's status."""
    return ControlNode(type_, "decorator", (), lambda name, child: cls(name=name, child=child), description, cls,
                       Btcpp({btcpp or type_: {}}), compiled="map", c="bt_seek_map", status_map=status_map)


def _memory(b: Behaviour) -> dict[str, Any]:
    return {"memory": b.memory}


CONTROL_NODES: dict[str, ControlNode] = {n.type: n for n in [
    ControlNode("Sequence", "composite", (_MEMORY,),
                lambda name, children, memory: py_trees.composites.Sequence(name, memory, children),
                "tick children in order until one fails or runs; succeed when all succeed",
                py_trees.composites.Sequence,
                Btcpp({"Sequence": {"memory": True}, "SequenceWithMemory": {"memory": True},
                       "ReactiveSequence": {"memory": False}}, literal=("memory",)),
                read=_memory, compiled="sequence", c="bt_seek_sequence"),
    ControlNode("Selector", "composite", (_MEMORY,),
                lambda name, children, memory: py_trees.composites.Selector(name, memory, children),
                "tick children in order until one succeeds or runs (a fallback; first is highest priority)",
                py_trees.composites.Selector,
                Btcpp({"Fallback": {"memory": True}, "ReactiveFallback": {"memory": False}}, literal=("memory",)),
                read=_memory, compiled="selector", c="bt_seek_selector"),
    ControlNode("Parallel", "composite", (
        Param("policy", str, "all", choices=("all", "one"),
              description="succeed when all children have succeeded, or when one has"),
        Param("memory", bool, False, description=(
            "with policy all: children that already succeeded are not ticked again (synchronise)"))),
        _parallel, "tick every child every tick", py_trees.composites.Parallel,
        Btcpp({"Parallel": {}, "BtSeekParallel": {}}, write=_write_parallel, literal=("policy", "memory")),
        read=_read_parallel),
    ControlNode("IfThenElse", "composite", (), lambda name, children: IfThenElse(name, children),
                "tick the first child until it ends; then the second if it succeeded, else the third (or fail)",
                IfThenElse, Btcpp({"IfThenElse": {}}), compiled="if_then_else", c="bt_seek_if_then_else",
                children=(2, 3)),
    _status_map("Inverter", _D.Inverter, None, {"SUCCESS": "FAILURE", "FAILURE": "SUCCESS"},
                "swap success and failure"),
    _status_map("SuccessIsFailure", _D.SuccessIsFailure, "ForceFailure", {"SUCCESS": "FAILURE"},
                "report success as failure"),
    _status_map("FailureIsSuccess", _D.FailureIsSuccess, "ForceSuccess", {"FAILURE": "SUCCESS"},
                "report failure as success"),
    _status_map("SuccessIsRunning", _D.SuccessIsRunning, "KeepRunningUntilFailure", {"SUCCESS": "RUNNING"},
                "report success as running"),
    _status_map("FailureIsRunning", _D.FailureIsRunning, None, {"FAILURE": "RUNNING"}, "report failure as running"),
    _status_map("RunningIsFailure", _D.RunningIsFailure, None, {"RUNNING": "FAILURE"}, "report running as failure"),
    _status_map("RunningIsSuccess", _D.RunningIsSuccess, None, {"RUNNING": "SUCCESS"}, "report running as success"),
    _status_map("PassThrough", _D.PassThrough, None, {}, "report the child's status unchanged"),
    ControlNode("Repeat", "decorator", (
        Param("num_success", int, -1, min=-1, description="successes before the decorator succeeds; -1 forever"),),
        lambda name, child, num_success: _D.Repeat(name=name, child=child, num_success=num_success),
        "tick the child again each time it succeeds; fail when it fails", _D.Repeat,
        Btcpp({"Repeat": {}}, ports={"num_cycles": ("num_success", int, 1)}),
        read=lambda b: {"num_success": b.num_success}, compiled="repeat", c="bt_seek_repeat"),
    ControlNode("Retry", "decorator", (
        Param("num_failures", int, 3, min=1, description="failures tolerated before the decorator fails"),),
        lambda name, child, num_failures: _D.Retry(name=name, child=child, num_failures=num_failures),
        "tick the child again each time it fails; succeed when it succeeds", _D.Retry,
        Btcpp({"RetryUntilSuccessful": {}}, ports={"num_attempts": ("num_failures", int, 1)}),
        read=lambda b: {"num_failures": b.num_failures}, compiled="retry", c="bt_seek_retry"),
    ControlNode("OneShot", "decorator", (
        Param("on", str, "success", choices=tuple(_ONESHOT),
              description="latch after the first success, or after the first success or failure"),),
        lambda name, child, on: _D.OneShot(name=name, child=child, policy=_ONESHOT[on]),
        "run the child until it completes once, then keep reporting that result", _D.OneShot,
        Btcpp({"OneShot": {}}), read=lambda b: {"on": next(k for k, v in _ONESHOT.items() if v == b.policy)}),
    ControlNode("Condition", "decorator", (
        Param("status", str, "success", choices=tuple(_STATUS), description="the status to wait for"),),
        lambda name, child, status: _D.Condition(name=name, child=child, status=_STATUS[status]),
        "report running until the child returns `status`, then succeed", _D.Condition,
        # <Condition> is BT.CPP's explicit notation for a condition leaf: a model of that name would collide
        Btcpp({"BtSeekCondition": {}}),
        read=lambda b: {"status": next(k for k, v in _STATUS.items() if v == b.succeed_status)}),
    ControlNode("AlwaysSuccess", "leaf", (), lambda name: py_trees.behaviours.Success(name=name),
                "succeed at once", py_trees.behaviours.Success, Btcpp({"AlwaysSuccess": {}}),
                compiled="success", c="bt_seek_success"),
    ControlNode("AlwaysFailure", "leaf", (), lambda name: py_trees.behaviours.Failure(name=name),
                "fail at once", py_trees.behaviours.Failure, Btcpp({"AlwaysFailure": {}}),
                compiled="failure", c="bt_seek_failure"),
    ControlNode("Timeout", "decorator", (
        Param("duration", float, None, unit="s", min=0.0, description="how long the child may run"),),
        lambda name, child, duration: ClockTimeout(name=name, child=child, duration=duration),
        "fail the child if it still runs after `duration` seconds on the run's clock", ClockTimeout,
        Btcpp({"Timeout": {}}, ports={"msec": ("duration", float, 1e-3)}, literal=("duration",)),
        read=lambda b: {"duration": b.duration}, compiled="timeout", c="bt_seek_timeout"),
]}
#: Other names accepted for the same nodes in YAML.
ALIASES = {"Fallback": "Selector"}
#: A built node's entry, by the class its ``build`` makes.
BY_CLASS: dict[type, ControlNode] = {n.built: n for n in CONTROL_NODES.values()}

#: A tree is built with at most this many nodes (in XML, after SubTrees are instantiated; in YAML, after aliases).
MAX_TREE_NODES = 5_000
