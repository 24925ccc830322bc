"""Perception: what the robot knows at a tick, made from what its world reports.

This is the one place where world readings become the blackboard values the tree
decides on. The runner, the replay and the test harness all call
:meth:`Perceiver.sense` and :meth:`Board.write`, so none of them can drift from the
others (which key holds what is listed in :data:`bt_seek.blackboard.PERCEPTION_KEYS`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import py_trees

from ..filters import MovingAverage
from ..contracts.world import Pose, World


@dataclass(frozen=True)
class Perception:
    """What the robot perceives at one tick.

    Attributes:
        t: the run's time (s).
        signal: the latest raw reading, ``None`` before the first.
        filtered: the moving average of the last ``window`` readings, ``None`` before the first.
        seq: how many readings have arrived, minus one (-1 before the first).
        ranges: range beams by direction (m), ``None`` where out of range.
        pose: the robot's own pose estimate.
        flying: whether the robot is airborne at its height.
        filtered_min: the lowest filtered value so far in the run, ``None`` before the first.
        filtered_first: the run's first filtered value, ``None`` before it.
        landed: whether the robot is on the ground.
        battery: the charge left (a fraction), ``None`` where the world does not know it.
    """

    t: float
    signal: float | None
    filtered: float | None
    seq: int
    ranges: dict[str, float | None]
    pose: Pose
    flying: bool
    filtered_min: float | None = None
    filtered_first: float | None = None
    landed: bool = False
    battery: float | None = None


class Perceiver:
    """Turns a world's readings into a :class:`Perception`, filtering each new reading once.

    A reading that is not a finite number never reaches the filter: it is skipped (and counted in
    :attr:`dropped`) when ``may_drop`` says the sensor may drop samples, and otherwise ``on_bad``
    is called with it (the runner raises a :class:`~bt_seek.errors.PluginError` naming the sensor).

    Args:
        window: the moving-average window (samples) of the filtered signal.
        may_drop: the sensor declares it may give non-finite readings for dropped samples.
        on_bad: called with a non-finite reading the sensor may not give.
    """

    def __init__(self, window: int, may_drop: bool = False,
                 on_bad: Callable[[float, float], None] | None = None) -> None:
        self.filter = MovingAverage(window)
        self.lowest: float | None = None  # of the filtered values, each reading counted once: the same
        self.first: float | None = None   # whether the tree is ticked every tick or only at decisions
        self.last_seq = -1
        self.may_drop = may_drop
        self.on_bad = on_bad
        self.dropped = 0

    def sense(self, world: World, t: float) -> Perception:
        """Read the world once for the tick at time ``t``; a reading already seen is not filtered again."""
        sample = world.signal()
        value = sample.value if sample is not None else None
        if sample is not None and sample.seq != self.last_seq:
            self.last_seq = sample.seq
            if math.isfinite(sample.value):
                f = self.filter.push(sample.value)
                if self.first is None:
                    self.first = f
                if self.lowest is None or f < self.lowest:
                    self.lowest = f
            elif self.may_drop:
                self.dropped += 1
                value = None  # a dropped sample: the tree sees no new reading
            elif self.on_bad is not None:
                self.on_bad(sample.value, t)
        return Perception(t, value, self.filter.value, self.last_seq, world.ranges(), world.pose(), world.flying,
                          self.lowest, self.first, world.landed, world.battery())


class Board:
    """Writes perceptions into one run's blackboard namespace.

    The keys are registered once with a py_trees client (so its tooling sees the writer); each
    tick's values then go straight into the namespace's storage, which skips the client's
    per-write bookkeeping (a fifth of a tick otherwise).
    """

    KEYS = ("t", "signal", "signal_filtered", "signal_seq", "ranges", "pose", "flying", "signal_filtered_min",
            "signal_filtered_first", "landed", "battery")

    def __init__(self, namespace: str) -> None:
        self.client = py_trees.blackboard.Client(name="runner", namespace=namespace)
        for key in (*self.KEYS, "signal_prev", "declared", "team"):
            self.client.register_key(key, access=py_trees.common.Access.WRITE)
        self.client.signal_prev = None
        self.client.declared = False
        if f"{namespace}/team" not in py_trees.blackboard.Blackboard.storage:  # a plugin's own "team" key stays
            self.client.team = None  # one drone; a swarm's runner writes what the radio brought (write_team)
        self.storage = py_trees.blackboard.Blackboard.storage
        self._keys = tuple(f"{namespace}/{k}" for k in self.KEYS)
        self._prev = f"{namespace}/signal_prev"
        self._team = f"{namespace}/team"

    def write(self, p: Perception) -> None:
        """Put ``p`` on the blackboard for the next tick of the tree."""
        s, (kt, ks, kf, kq, kr, kp, kfly, kmin, kfirst, kland, kbat) = self.storage, self._keys
        s[kt] = p.t
        s[ks] = p.signal
        s[kf] = p.filtered
        s[kq] = p.seq
        s[kr] = p.ranges
        s[kp] = p.pose
        s[kfly] = p.flying
        s[kmin] = p.filtered_min
        s[kfirst] = p.filtered_first
        s[kland] = p.landed
        s[kbat] = p.battery

    def write_team(self, team: dict[int, dict[str, float]]) -> None:
        """Put what the other drones of a swarm last shared on the blackboard (``team``)."""
        self.storage[self._team] = team

    @property
    def signal_prev(self) -> float | None:
        """The value the last run-or-tumble decision compared against (written by behaviours)."""
        return self.storage.get(self._prev)
