"""Observers: everything that watches a run without steering it.

The runner's loop is perception -> tick -> observers. Whatever else happens at a
tick -- the CSV record, the Rerun recording, the progress line, tracking the source
declaration and the path, a user's own logger -- is an :class:`Observer`, in the
spirit of py_trees' visitors and post-tick handlers and BehaviorTree.CPP's loggers.

The protocol is three calls:

- ``on_start(start)`` once, before the first tick, with a :class:`RunStart`;
- ``on_tick(view)`` after every tick, with a :class:`TickView`;
- ``on_end(summary)`` once, after the world is closed, with the run's summary (a dict,
  the content of ``summary.json``), whatever ended the run: the source declared, the
  tree finished, a timeout, a fault, Ctrl-C, or an exception in a behaviour.

An observer may read everything it is given and write files of its own. It must not
command the world, write the blackboard, tick the tree or read the wall clock into
anything a simulated run compares, and it should be cheap per tick: it runs inside the
loop. Hand observers to :class:`bt_seek.Runner` (``observers=[...]``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..contracts.behaviour import Declaration
from ..outcomes import DeclaredAt, Verdict, judge  # noqa: F401  (the outcome rules live below run and engines; kept importable here)
from .perception import Perception
from ..contracts.world import GroundTruth, World

if TYPE_CHECKING:
    import py_trees

    from ..contracts.sensor import Sensor
    from ..tree.treefile import TreeFile

#: An event a behaviour reported: (time since the run started, kind, detail).
Event = tuple[float, str, str]


@dataclass(frozen=True)
class RunStart:
    """What an observer is told before the first tick.

    Attributes:
        tree_file: the loaded tree file (with its overrides).
        root: the root of the py_trees tree that is about to run.
        world: the world it runs in (for its scene and field; do not command it).
        sensor: the sensor the robot carries.
        record_dir: the run's record folder, or ``None`` when it keeps none.
        truth: the world's ground truth at the start, ``None`` where it has none.
    """

    tree_file: "TreeFile"
    root: "py_trees.behaviour.Behaviour"
    world: World
    sensor: "Sensor"
    record_dir: Path | None
    truth: GroundTruth | None

    def beam_threshold(self) -> float | None:
        """The range under which the tree treats a beam as an obstacle (the first node that has one)."""
        return next((v for n in self.root.iterate()
                     if (v := getattr(n, "beam_threshold", lambda: None)()) is not None), None)


@dataclass(frozen=True)
class TickView:
    """What one tick showed.

    Attributes:
        tick: the tick's number, from 0.
        t: the run's time at the tick (s).
        perception: what the tree saw (pose, beams, raw and filtered signal).
        prev: the value the last run-or-tumble decision compared against (``signal_prev``).
        action: the active motion (``run``, ``tumble``, ``avoid``, ``land``...), '' if none.
        node: the name of the active leaf ('' if none).
        feedback: the active leaf's feedback message.
        truth: the world's ground truth after the tick, ``None`` where it has none.
        events: what behaviours reported during this tick, times since the run started.
        declaration: the run's source declaration, once there is one.
        landing: True once the tree has ended and the runner is landing the robot (the tree
            is no longer ticked).
        decision: the decision the tree made at this tick (``run``, ``tumble``, ``avoid``,
            ``declare``: a decision node started), ``None`` if it made none.
        drone: which drone of a swarm this view is of (``scenario.drones``): every tick, each drone's view is
            shown in turn, drone 0's first, all with the same ``tick``; 0 for a one-drone run.
        packets: on drone 0's view of a swarm, what became of each radio packet since the last tick, as
            ``(sent_t, sender, receiver, outcome, bytes)`` (``delivered``, ``lost``, ``out_of_range``,
            ``over_budget``); empty otherwise.
    """

    tick: int
    t: float
    perception: Perception
    prev: float | None
    action: str
    node: str
    feedback: str
    truth: GroundTruth | None
    events: tuple[Event, ...] = ()
    declaration: Declaration | None = None
    landing: bool = False
    decision: str | None = None
    drone: int = 0
    packets: tuple[tuple[float, int, int, str, int], ...] = ()

    @property
    def xy(self) -> tuple[float, float]:
        """Where the robot is: the true position where the world knows it, else the estimate."""
        if self.truth is not None:
            return self.truth.x, self.truth.y
        return self.perception.pose.x, self.perception.pose.y


class Observer:
    """The base of observers: every hook does nothing, so a subclass overrides only what it needs."""

    def on_start(self, start: RunStart) -> None:
        """Called once before the first tick."""

    def on_tick(self, view: TickView) -> None:
        """Called after every tick, in order."""

    def on_end(self, summary: dict[str, Any]) -> None:
        """Called once when the run is over, with its summary; release what the observer holds."""


@dataclass
class Progress:
    """A progress report, about once per simulated second.

    Attributes:
        t: the run's time (s); max_time: when the run will stop at the latest (s, ``run.max_time``; a
            simulated battery lands the drone before it).
        ticks: ticks so far; distance: ground-truth distance to the source, if known.
        action: the active motion.
        battery: the charge left (a fraction), where the world knows it.
    """

    t: float
    max_time: float
    ticks: int
    distance: float | None
    action: str
    battery: float | None = None


class ProgressObserver(Observer):
    """Calls ``callback`` with a :class:`Progress` about once per simulated second."""

    def __init__(self, callback: Callable[[Progress], None]) -> None:
        self.callback = callback
        self._next = 0.0
        self._max_time = math.inf

    def on_start(self, start: RunStart) -> None:
        self._max_time = start.tree_file.run["max_time"]

    def on_tick(self, view: TickView) -> None:
        if view.drone == 0 and view.t >= self._next:  # a swarm's progress is drone 0's clock and place
            self._next += 1.0
            distance = view.truth.distance_to_source if view.truth is not None else None
            battery = getattr(view.perception, "battery", None)
            self.callback(Progress(view.t, self._max_time, view.tick + 1, distance, view.action, battery))


class DeclarationTracker(Observer):
    """Notes the first source declaration with the ground truth at that tick, for the judge."""

    def __init__(self) -> None:
        self.at: DeclaredAt | None = None
        self._origin = 0.0

    def origin(self, t0: float) -> None:
        """The clock's reading when the run started (declarations are timed from it)."""
        self._origin = t0

    def on_tick(self, view: TickView) -> None:
        if self.at is None and view.declaration is not None:
            truth = view.truth
            self.at = DeclaredAt(view.declaration.t - self._origin, truth.distance_to_source if truth else None,
                                 truth.success_radius if truth else None)


@dataclass
class PathMeter(Observer):
    """The length of the path flown (true positions where known, else the pose estimate)."""

    length: float = 0.0
    _last: tuple[float, float] | None = field(default=None, repr=False)
    #: a swarm's other drones: each one's path, and where it was last (the team's ``length`` is every drone's)
    lengths: dict[int, float] = field(default_factory=dict)
    _lasts: dict[int, tuple[float, float]] = field(default_factory=dict, repr=False)

    def on_start(self, start: RunStart) -> None:
        if start.truth is not None:
            self._last = (start.truth.x, start.truth.y)
        else:
            pose = start.world.pose()
            self._last = (pose.x, pose.y)

    def on_tick(self, view: TickView) -> None:
        x, y = view.xy
        if view.drone:
            last = self._lasts.get(view.drone)
            if last is not None:
                step = math.hypot(x - last[0], y - last[1])
                self.lengths[view.drone] = self.lengths.get(view.drone, 0.0) + step
                self.length += step
            self._lasts[view.drone] = (x, y)
            return
        if self._last is not None:
            step = math.hypot(x - self._last[0], y - self._last[1])
            self.length += step
            self.lengths[0] = self.lengths.get(0, 0.0) + step
        self._last = (x, y)


class ActivityMeter(Observer):
    """What the robot did: decisions by kind, seconds in each action, and when it first came within
    the success radius of the source (time and path flown by then), where the world knows the truth.

    It reads the path flown from ``path`` (a :class:`PathMeter` that observes the same run before it).
    """

    def __init__(self, path: PathMeter) -> None:
        self.path = path
        self.decisions: dict[str, int] = {}
        self.action_time: dict[str, float] = {}
        self.first_within: tuple[float, float] | None = None  # (t, path length)
        self._last: tuple[float, str] | None = None
        self._lasts: dict[int, tuple[float, str]] = {}  # a swarm's other drones' (every drone's actions count)

    def on_tick(self, view: TickView) -> None:
        if view.decision:
            self.decisions[view.decision] = self.decisions.get(view.decision, 0) + 1
        last = self._lasts.get(view.drone) if view.drone else self._last
        if last is not None and last[1]:
            self.action_time[last[1]] = self.action_time.get(last[1], 0.0) + view.t - last[0]
        if view.drone:
            self._lasts[view.drone] = (view.t, view.action)
        else:
            self._last = (view.t, view.action)
        truth = view.truth
        if (self.first_within is None and truth is not None and truth.success_radius is not None
                and truth.distance_to_source <= truth.success_radius):
            self.first_within = (view.t, self.path.length)

