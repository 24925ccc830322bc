"""The base class for bt-seek behaviours and the context they run in.

Behaviours are py_trees behaviours with two additions: they declare their
parameters once (``params``), and they reach the world, the clock and their
random stream through a :class:`RunContext` handed to ``setup()``. They never
block: something that lasts ``run_time`` returns RUNNING until the injected
clock says the time is over, so conditions higher in the tree are checked
every tick and can pre-empt it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from types import SimpleNamespace
from typing import Any, ClassVar

import numpy as np
import py_trees

from ..clock import Clock
from ..params import Param
from ..rng import stream
from .world import World

Status = py_trees.common.Status
READ = py_trees.common.Access.READ
WRITE = py_trees.common.Access.WRITE


@dataclass(frozen=True)
class Declaration:
    """A behaviour's claim that the source is here.

    Attributes:
        t: when it was made, on the run's clock.
        by: the name of the node that made it.
    """

    t: float
    by: str


#: The event kind that :meth:`RunContext.declare_source` reports.
DECLARED = "declared"


@dataclass
class RunContext:
    """What every behaviour of one run shares.

    Attributes:
        world: the world the robot is in.
        clock: the run's clock (the world's).
        namespace: the run's blackboard namespace.
        seed: the run's seed.
        events: (t, kind, detail) tuples that behaviours report; the runner records them.
        declaration: the run's first source declaration, once one is made.
        drone: which drone of a swarm this context is (``scenario.drones``; 0, the default, for one drone): each
            drone has its own context, blackboard namespace, random streams and declaration.
    """

    world: World
    clock: Clock
    namespace: str
    seed: int
    events: list[tuple[float, str, str]] = field(default_factory=list)
    declaration: Declaration | None = None
    drone: int = 0

    def rng(self, *names: str) -> np.random.Generator:
        """A random stream of its own for one behaviour, derived from the run's seed and ``names`` (and, past a
        swarm's first drone, from the drone's number: each drone draws its own)."""
        if self.drone:
            return stream(self.seed, "behaviour", "drone", str(self.drone), *names)
        return stream(self.seed, "behaviour", *names)

    def report(self, kind: str, detail: str = "") -> None:
        """Record an event (``kind``, ``detail``) at the clock's time; it goes into the record."""
        self.events.append((self.clock.now(), kind, detail))

    def declare_source(self, by: str) -> None:
        """Claim the source is where the robot is now. The first claim is the one judged: the run
        ends once the robot has landed, and the metrics compare the place with the true source."""
        if self.declaration is None:
            self.declaration = Declaration(self.clock.now(), by)
        self.report(DECLARED, by)


class Command:
    """The one way a behaviour moves the robot: MotionCommander-like setpoints, never blocking.

    ``self.command`` of every :class:`SeekBehaviour`. On the reference engine it forwards to the
    world; a back end without a world object (the batch engine, C on the drone) gives its behaviours'
    forms the same four commands. What the robot perceives comes back through the blackboard
    (``pose``, ``flying``, ``landed``, ``battery``, ``ranges``, the signal keys), never from here.
    """

    __slots__ = ("_world",)

    def __init__(self, world: World) -> None:
        self._world = world

    def take_off(self, height: float, velocity: float) -> None:
        """Start climbing to ``height`` m at ``velocity`` m/s."""
        self._world.take_off(height, velocity)

    def land(self, velocity: float) -> None:
        """Start descending to the ground at ``velocity`` m/s."""
        self._world.land(velocity)

    def set_velocity(self, vx: float, vy: float, yaw_rate: float) -> None:
        """Body-frame velocity setpoint: forward m/s, left m/s, yaw rate rad/s (counter-clockwise). Each must be a
        finite number (a NaN or infinite one is the calling behaviour's error)."""
        if not (math.isfinite(vx) and math.isfinite(vy) and math.isfinite(yaw_rate)):
            raise ValueError(f"set_velocity({vx!r}, {vy!r}, {yaw_rate!r}): the setpoint must be finite numbers")
        self._world.set_velocity(vx, vy, yaw_rate)

    def stop(self) -> None:
        """Hover in place."""
        self._world.stop()


class BehaviourBoard(py_trees.blackboard.Client):
    """``self.bb`` of a :class:`SeekBehaviour`: a py_trees blackboard client in the run's namespace, holding the
    keys the behaviour declares in ``reads`` (read access) and ``writes`` (write access). A key it did not
    declare fails with an AttributeError that says which declaration to add, instead of py_trees' own
    "does not have read/write access" text.

    Args:
        owner: the behaviour's class name, for the messages.
        name, namespace: as for :class:`py_trees.blackboard.Client`.
    """

    def __init__(self, owner: str, *, name: str, namespace: str) -> None:
        super().__init__(name=name, namespace=namespace)
        object.__setattr__(self, "_owner", owner)

    def __getattr__(self, key: str) -> Any:
        try:
            return super().__getattr__(key)
        except AttributeError as exc:
            if "does not have read/write access" not in str(exc):
                raise
            owner = object.__getattribute__(self, "_owner")
            raise AttributeError(f"behaviour {owner} (node '{self.name}') reads blackboard key '{key}' without "
                                 f"declaring it: add '{key}' to its reads (reads = (..., \"{key}\"))") from None

    def __setattr__(self, key: str, value: Any) -> None:
        try:
            super().__setattr__(key, value)
        except AttributeError as exc:
            if "does not have write access" not in str(exc):
                raise
            owner = object.__getattribute__(self, "_owner")
            raise AttributeError(f"behaviour {owner} (node '{self.name}') writes blackboard key '{key}' without "
                                 f"declaring it: add '{key}' to its writes (writes = (..., \"{key}\"))") from None


def _checked_update(update: Any) -> Any:
    """``update`` that raises a TypeError naming the node when it returns anything but a py_trees Status:
    py_trees itself would log it and go on with the node INVALID, and the run would end at its timeout as if
    nothing had happened. The error ends the run as the behaviour plugin's (``plugin_error``)."""
    import functools

    from .sensor import code_location

    @functools.wraps(update)
    def checked(self: Any) -> Any:
        status = update(self)
        if type(status) is not Status:
            where = code_location(update)
            raise TypeError(f"update(){f' at {where}' if where else ''} returned {status!r}, not a py_trees Status "
                            "(Status.SUCCESS, FAILURE or RUNNING)")
        return status

    checked.__code__ = checked.__code__.replace(co_name="update")  # tracebacks and messages name update()
    checked._bt_seek_checked = True  # type: ignore[attr-defined]
    return checked


class SeekBehaviour(py_trees.behaviour.Behaviour):
    """A py_trees behaviour with declared parameters and a run context.

    Subclasses declare ``params`` and the blackboard keys they ``reads`` and
    ``writes``; they find their parameter values in ``self.p`` and, after
    ``setup()``, the blackboard in ``self.bb`` (what the robot perceives:
    :data:`bt_seek.blackboard.PERCEPTION_KEYS`), the command path in
    ``self.command`` (:class:`Command`), the clock in ``self.clock`` and the run
    context in ``self.context``. ``self.world`` is the world itself: for baselines
    that read ground truth, not for perception or commands.

    Attributes:
        params: the parameters this behaviour takes.
        reads, writes: blackboard keys (within the run's namespace).
        action: the name recorded as the active motion while this runs
            (``None`` for conditions and other instantaneous nodes).
        phases: further actions this behaviour shows while it runs, beside ``action`` (``("cast",)`` for one
            that surges and casts): :meth:`show_action` switches between them, and each is recorded, timed and
            shaded as an action of its own. On the batch engine and in C a node's time counts under ``action``.
        action_colour: the colour summary.png shades ``action`` with (``"#rrggbb"`` or a matplotlib colour
            name), or a dict of colours by action for a behaviour with ``phases``; ``None``: the built-in
            actions' own, or a stable colour picked by the action's name.
        decision: the kind of decision starting this node is, so a tree's choices can be recorded, counted and
            compared with a flight log's; ``None`` if starting it is not a decision. Any lowercase name
            (``[a-z][a-z0-9_]*``, at most 32 characters) is allowed and is counted as given (``cast``,
            ``surge``); four have a meaning beyond that: ``run``, ``tumble`` and ``avoid`` are the paper's
            decisions, compared with the authors' flight logs, and ``declare`` is a source declaration, which a
            tree may end after (the others warn: :func:`bt_seek.tree.lifecycle`). In a memory Sequence only
            the first decision node counts (``[Tumble, Run]`` is one tumble).
        description: one line for ``bt-seek list`` and the docs.
        node_kind: ``"action"`` or ``"condition"`` (a check that takes one tick), as
            BehaviorTree.CPP's TreeNodesModel and Groot2 classify nodes.
        batch_form: deprecated (bt-seek 0.4): where a batch form lived, as ``"module:Class"``. The batch
            engine ticks a tree's C, derived from its behaviours' Python, and uses no batch form; one named
            here gets a deprecation warning at the class and is not imported.
        runs_per_episode: whether the behaviour keeps to perception and ``self.command`` (True, the default),
            so that it can run where there is no world object (its derived C: the batch engine, the drone); a
            behaviour that reads ``self.world`` (ground truth) sets False, and a tree that uses it runs on the
            reference engine only.
        c_form: where its C form lives, likewise (``".c_forms:RUN"``, a :class:`bt_seek.CForm`);
            ``None``: it has none, and a tree that uses it cannot be exported to C or run with
            ``--engine c`` (the refusal names the node).
        arrays: the fixed-size arrays its state keeps, for the C derived from its Python: each state field that
            holds a list or a numpy array (``self._sums = np.zeros(n)``) named with the most elements it ever
            holds (``{"_sums": MAX_CELLS}``), so that the drone's RAM for it is fixed at export (docs/onboard.md,
            "A behaviour's C"). The reference ignores it.
        shares: blackboard keys it writes that a swarm's drone sends to the others over the radio
            (``scenario.drones``, ``scenario.radio``), as numbers (a float32 each; None or NaN is not sent): the others
            read them in ``team`` (``{drone: {key: value, 'age_s': s}}``). Nothing passes between drones' trees any
            other way. Each must be in ``writes``, and a tree's shares must fit one 60-byte packet (11 values).
        doubles: the state fields (numbers or arrays) the derived C keeps in double precision in the float build
            too (the drone's): each a place where exactness needs it (a running sum of squares), counted by
            ``bt-seek check-behaviour``. The double build keeps every number in double anyway.

    What a behaviour may and must not do:

    - ``update()`` never blocks and never sleeps: something that lasts returns RUNNING until
      :meth:`now` says it is over, so higher-priority branches are re-checked every tick;
    - time comes from :meth:`now` (the injected clock), randomness from ``context.rng(...)``;
    - it reads and writes only the blackboard keys it declares in ``reads`` and ``writes``
      (checked when the plugin is registered and when a tree is built);
    - it sees perception only, through the blackboard (``pose``, ``flying``, ``landed`` and
      ``battery`` included), and moves the robot only through ``self.command``: that is what
      lets the same tree run where there is no world object (on the drone's microcontroller);
      the world's ``ground_truth()`` is for metrics and baselines;
    - a source declaration goes through ``context.declare_source()``.
    """

    params: ClassVar[tuple[Param, ...]] = ()
    node_kind: ClassVar[str] = "action"
    reads: ClassVar[tuple[str, ...]] = ()
    writes: ClassVar[tuple[str, ...]] = ()
    action: ClassVar[str | None] = None
    phases: ClassVar[tuple[str, ...]] = ()
    action_colour: ClassVar[str | dict[str, str] | None] = None
    decision: ClassVar[str | None] = None
    description: ClassVar[str] = ""
    batch_form: ClassVar[str | None] = None
    runs_per_episode: ClassVar[bool] = True
    c_form: ClassVar[str | None] = None
    arrays: ClassVar[dict[str, int]] = {}
    doubles: ClassVar[tuple[str, ...]] = ()
    shares: ClassVar[tuple[str, ...]] = ()
    #: How many times this node has started (py_trees called ``initialise``); the runner reads it.
    starts: int = 0

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        update = vars(cls).get("update")
        if update is not None and not getattr(update, "_bt_seek_checked", False):
            cls.update = _checked_update(update)  # type: ignore[method-assign]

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
        self.command: Command
        self.clock: Clock
        self.context: RunContext

    def setup(self, **kwargs: Any) -> None:
        """Attach the run context (``context=``) and register the declared blackboard keys.

        Subclasses extend :meth:`on_setup` rather than this."""
        context: RunContext = kwargs["context"]
        self.context = context
        self.world = context.world
        self.command = Command(context.world)
        self.clock = context.clock
        self.bb = BehaviourBoard(type(self).__name__, name=self.name, namespace=context.namespace)
        self.blackboards.append(self.bb)
        for key in self.reads:
            self.bb.register_key(key, access=READ)
        for key in self.writes:
            self.bb.register_key(key, access=WRITE)
        self.on_setup()

    def on_setup(self) -> None:
        """Hook for subclasses: runs once the context and blackboard are attached."""

    def tick(self) -> Any:
        """py_trees' tick, counting the starts (a tick from any status but RUNNING initialises the node)."""
        if self.status != Status.RUNNING:
            self.starts += 1
        yield from super().tick()

    def show_action(self, name: str) -> None:
        """Show ``name`` (the class's ``action`` or one of its ``phases``) as this node's action from this tick on:
        a behaviour with phases (surge, cast) shows each in the record, summary.png and Rerun. The phase stays
        until another is shown, across pre-emption too; ``initialise()`` is where to choose the first."""
        allowed = (type(self).action, *self.phases)
        if name not in allowed:
            raise ValueError(f"{type(self).__name__}.show_action({name!r}): not its action or one of its phases "
                             f"(valid: {', '.join(str(a) for a in allowed)})")
        self.action = name  # type: ignore[misc]  # the instance's current phase shadows the class's first

    def now(self) -> float:
        """The run's time (s) on the injected clock; never the wall clock."""
        return self.clock.now()

    def heard(self, drone: int, key: str) -> float | None:
        """The value drone ``drone`` shared under ``key`` in the latest packet this drone heard from it (a float32, as
        the radio carries it); None when nothing was heard from it, when that packet carried no ``key``, and for this
        drone itself. The behaviour reads ``team`` (``reads = ("team", ...)``); ``key`` is a constant string. Loop
        over the team as ``for k in range(TEAM_MAX):`` (``bt_seek.TEAM_MAX``) and the behaviour's C derives."""
        team = self.bb.team
        shared = team.get(drone) if team else None
        return None if shared is None else shared.get(key)

    def heard_age(self, drone: int) -> float | None:
        """How long ago (s) drone ``drone`` sent the latest packet this drone heard from it; None when none was heard
        (and for this drone itself). Reads ``team``, as :meth:`heard` does."""
        team = self.bb.team
        shared = team.get(drone) if team else None
        return None if shared is None else shared["age_s"]

    def batch(self) -> Any:
        """Deprecated (bt-seek 0.4): the batch form :attr:`batch_form` names (a :class:`bt_seek.BatchLeaf`
        subclass), or ``None``. No engine calls it any more: the batch engine ticks the tree's C."""
        if self.batch_form is None:
            return None
        return self._form(self.batch_form)

    def c(self) -> Any:
        """This behaviour's C form, a :class:`bt_seek.CForm`, imported from :attr:`c_form`; ``None`` when it
        has none."""
        return None if self.c_form is None else self._form(self.c_form)

    def _form(self, spec: str) -> Any:
        import importlib

        module, _, attr = spec.partition(":")
        package = type(self).__module__.rpartition(".")[0] if module.startswith(".") else None
        return getattr(importlib.import_module(module, package), attr)

    def nominal_speed(self) -> float | None:
        """The ground speed this node moves at when it travels (m/s), if it is the tree's travel
        motion; sweeps divide the shortest path by the first one found to get T*."""
        return None

    def beam_threshold(self) -> float | None:
        """The range (m) under which this node treats a beam as an obstacle, if it has one;
        recordings colour beams under it."""
        return None

    def picture(self) -> tuple[Any, tuple[float, float, float, float]] | None:
        """An image this node shows under the drone on the map (a belief over the room): (values H x W, row 0 at
        the bottom, and its extent (x0, x1, y0, y1) in the world), or ``None`` (the default, and while it has
        none). Rerun draws it as the run goes; only the reference engine's nodes hold one."""
        return None
