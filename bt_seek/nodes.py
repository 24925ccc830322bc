"""The control vocabulary of tree files: py_trees composites and decorators.

Each control node is declared once (type name, parameters, how to build it),
the same way behaviours declare their parameters, so loading, ``bt-seek list``
and the docs read the same table. Behaviours (leaves) come from plugins.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import py_trees

from .decorators import ClockTimeout
from .params import Param

Behaviour = py_trees.behaviour.Behaviour
Status = py_trees.common.Status

_MEMORY = Param("memory", bool, False, description=(
    "true: resume at the running child on the next tick; false: start again from the first "
    "child every tick (reactive), so earlier children are re-checked"))


@dataclass(frozen=True)
class ControlNode:
    """A control node of tree files: its type name, kind, parameters and how to build it."""
    type: str
    kind: str  # "composite" | "decorator" | "leaf"
    params: tuple[Param, ...]
    build: Callable[..., Behaviour]
    description: str


def _parallel(name: str, children: list[Behaviour], policy: str, memory: bool) -> Behaviour:
    pol = (py_trees.common.ParallelPolicy.SuccessOnAll(synchronise=memory) if policy == "all"
           else py_trees.common.ParallelPolicy.SuccessOnOne())
    return py_trees.composites.Parallel(name=name, policy=pol, children=children)


_STATUS = {"success": Status.SUCCESS, "failure": Status.FAILURE, "running": Status.RUNNING}
_ONESHOT = {"success": py_trees.common.OneShotPolicy.ON_SUCCESSFUL_COMPLETION,
            "completion": py_trees.common.OneShotPolicy.ON_COMPLETION}


def _simple(cls: type) -> Callable[..., Behaviour]:
    return lambda name, child: cls(name=name, child=child)


_D = py_trees.decorators
CONTROL_NODES: dict[str, ControlNode] = {n.type: n for n in [
    ControlNode("Sequence", "composite", (_MEMORY,),
                lambda name, children, memory: py_trees.composites.Sequence(name, memory, children),
                "tick children in order until one fails or runs; succeed when all succeed"),
    ControlNode("Selector", "composite", (_MEMORY,),
                lambda name, children, memory: py_trees.composites.Selector(name, memory, children),
                "tick children in order until one succeeds or runs (a fallback; first is highest priority)"),
    ControlNode("Parallel", "composite", (
        Param("policy", str, "all", choices=("all", "one"),
              description="succeed when all children have succeeded, or when one has"),
        Param("memory", bool, False, description=(
            "with policy all: children that already succeeded are not ticked again (synchronise)"))),
        _parallel, "tick every child every tick"),
    ControlNode("Inverter", "decorator", (), _simple(_D.Inverter), "swap success and failure"),
    ControlNode("SuccessIsFailure", "decorator", (), _simple(_D.SuccessIsFailure), "report success as failure"),
    ControlNode("FailureIsSuccess", "decorator", (), _simple(_D.FailureIsSuccess), "report failure as success"),
    ControlNode("SuccessIsRunning", "decorator", (), _simple(_D.SuccessIsRunning), "report success as running"),
    ControlNode("FailureIsRunning", "decorator", (), _simple(_D.FailureIsRunning), "report failure as running"),
    ControlNode("RunningIsFailure", "decorator", (), _simple(_D.RunningIsFailure), "report running as failure"),
    ControlNode("RunningIsSuccess", "decorator", (), _simple(_D.RunningIsSuccess), "report running as success"),
    ControlNode("PassThrough", "decorator", (), _simple(_D.PassThrough), "report the child's status unchanged"),
    ControlNode("Repeat", "decorator", (
        Param("num_success", int, -1, min=-1, description="successes before the decorator succeeds; -1 forever"),),
        lambda name, child, num_success: _D.Repeat(name=name, child=child, num_success=num_success),
        "tick the child again each time it succeeds; fail when it fails"),
    ControlNode("Retry", "decorator", (
        Param("num_failures", int, 3, min=1, description="failures tolerated before the decorator fails"),),
        lambda name, child, num_failures: _D.Retry(name=name, child=child, num_failures=num_failures),
        "tick the child again each time it fails; succeed when it succeeds"),
    ControlNode("OneShot", "decorator", (
        Param("on", str, "success", choices=tuple(_ONESHOT),
              description="latch after the first success, or after the first success or failure"),),
        lambda name, child, on: _D.OneShot(name=name, child=child, policy=_ONESHOT[on]),
        "run the child until it completes once, then keep reporting that result"),
    ControlNode("Condition", "decorator", (
        Param("status", str, "success", choices=tuple(_STATUS), description="the status to wait for"),),
        lambda name, child, status: _D.Condition(name=name, child=child, status=_STATUS[status]),
        "report running until the child returns `status`, then succeed"),
    ControlNode("AlwaysSuccess", "leaf", (), lambda name: py_trees.behaviours.Success(name=name),
                "succeed at once"),
    ControlNode("AlwaysFailure", "leaf", (), lambda name: py_trees.behaviours.Failure(name=name),
                "fail at once"),
    ControlNode("Timeout", "decorator", (
        Param("duration", float, None, unit="s", min=0.0, description="how long the child may run"),),
        lambda name, child, duration: ClockTimeout(name=name, child=child, duration=duration),
        "fail the child if it still runs after `duration` seconds on the run's clock"),
]}
#: BehaviorTree.CPP names accepted for the same nodes.
ALIASES = {"Fallback": "Selector"}

#: A tree is built with at most this many nodes (in XML, after SubTrees are instantiated; in YAML, after aliases).
MAX_TREE_NODES = 5_000
