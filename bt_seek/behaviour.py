"""The base class for bt-seek behaviours and the context they run in.

Behaviours are py_trees behaviours with two additions: they declare their
parameters once (``params``), and they reach the world, the clock and their
random stream through a :class:`RunContext` handed to ``setup()``. They never
block: something that lasts ``run_time`` returns RUNNING until the injected
clock says the time is over, so conditions higher in the tree are checked
every tick and can pre-empt it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any, ClassVar

import numpy as np
import py_trees

from .clock import Clock
from .params import Param
from .rng import stream
from .world import World

Status = py_trees.common.Status
READ = py_trees.common.Access.READ
WRITE = py_trees.common.Access.WRITE


@dataclass
class RunContext:
    """What every behaviour of one run shares.

    Attributes:
        world: the world the robot is in.
        clock: the run's clock (the world's).
        namespace: the run's blackboard namespace.
        seed: the run's seed.
        events: (t, kind, detail) tuples that behaviours report (for example a
            source declaration); the runner records them.
    """

    world: World
    clock: Clock
    namespace: str
    seed: int
    events: list[tuple[float, str, str]] = field(default_factory=list)

    def rng(self, *names: str) -> np.random.Generator:
        return stream(self.seed, "behaviour", *names)

    def report(self, kind: str, detail: str = "") -> None:
        self.events.append((self.clock.now(), kind, detail))


class SeekBehaviour(py_trees.behaviour.Behaviour):
    """A py_trees behaviour with declared parameters and a run context.

    Subclasses declare ``params`` and the blackboard keys they ``reads`` and
    ``writes``; they find their parameter values in ``self.p`` and, after
    ``setup()``, the world in ``self.world``, the clock in ``self.clock`` and
    the blackboard in ``self.bb``.

    Class attributes:
        params: the parameters this behaviour takes.
        reads, writes: blackboard keys (within the run's namespace).
        action: the name recorded as the active motion while this runs
            (``None`` for conditions and other instantaneous nodes).
        description: one line for ``bt-seek list`` and the docs.
        node_kind: ``"action"`` or ``"condition"`` (a check that takes one tick), as
            BehaviorTree.CPP's TreeNodesModel and Groot2 classify nodes.
    """

    params: ClassVar[tuple[Param, ...]] = ()
    node_kind: ClassVar[str] = "action"
    reads: ClassVar[tuple[str, ...]] = ()
    writes: ClassVar[tuple[str, ...]] = ()
    action: ClassVar[str | None] = None
    description: ClassVar[str] = ""

    def __init__(self, name: str, **values: Any) -> None:
        super().__init__(name=name)
        known = {p.name: p for p in self.params}
        unknown = set(values) - set(known)
        if unknown:
            raise TypeError(f"{type(self).__name__} has no parameter(s) {sorted(unknown)}")
        resolved = {p.name: p.default for p in self.params}
        resolved.update({k: known[k].coerce(v, k) for k, v in values.items()})
        missing = [k for k, v in resolved.items() if v is None and not known[k].optional]
        if missing:
            raise TypeError(f"{type(self).__name__} needs parameter(s) {missing}")
        self.p = SimpleNamespace(**resolved)
        self.world: World
        self.clock: Clock
        self.context: RunContext

    def setup(self, **kwargs: Any) -> None:
        context: RunContext = kwargs["context"]
        self.context = context
        self.world = context.world
        self.clock = context.clock
        self.bb = self.attach_blackboard_client(name=self.name, namespace=context.namespace)
        for key in self.reads:
            self.bb.register_key(key, access=READ)
        for key in self.writes:
            self.bb.register_key(key, access=WRITE)
        self.on_setup()

    def on_setup(self) -> None:
        """Hook for subclasses: runs once the context and blackboard are attached."""

    def now(self) -> float:
        return self.clock.now()
