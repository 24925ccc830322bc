"""A plugin's hand-written batch forms, as plugins wrote them before the batch engine ticked a behaviour's derived C.

bt-seek's built-in behaviours have none now (their C is derived from their Python and the batch engine ticks it); a
plugin that names ``batch_form`` keeps working on the numpy batch engine (the compatibility promise), and
``bt-seek check-behaviour`` still checks such a form. tests/test_behaviour_check.py plants faults in these three
(Run, SignalImproved, Tumble: the forms those built-ins had) to prove the check catches them.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from bt_seek import Batch, BatchLeaf, BatchStatus
from bt_seek_behaviours.motion import TURN_TOLERANCE

RUNNING, SUCCESS, FAILURE = BatchStatus.RUNNING, BatchStatus.SUCCESS, BatchStatus.FAILURE


def wrap(a: np.ndarray) -> np.ndarray:
    """Wrap angles to [-pi, pi) (the same arithmetic as ``_angles.wrap``)."""
    return np.mod(a + math.pi, 2.0 * math.pi) - math.pi


def _status(ok: np.ndarray, yes: int = SUCCESS, no: int = FAILURE) -> np.ndarray:
    return np.where(ok, yes, no).astype(np.int8)


class SignalImproved(BatchLeaf):
    """``conditions.SignalImproved`` for a batch of episodes."""

    def update(self, b: Batch, m: np.ndarray) -> np.ndarray:
        v = b.filtered
        prev = b.signal_prev.copy()
        b.signal_prev[m] = v[m]
        return _status(~np.isnan(v) & (np.isnan(prev) | (v > prev + self.p.margin)))



class _Timed(BatchLeaf):
    rows = ("end",)

    def __init__(self, node: Any, n: int) -> None:
        super().__init__(node, n)
        self.end = np.zeros(n)

    def done(self, b: Batch) -> np.ndarray:
        return b.t >= self.end - 1e-9


class Run(_Timed):
    """``motion.Run`` for a batch of episodes."""

    def initialise(self, b: Batch, m: np.ndarray) -> None:
        self.end[m] = b.t + self.p.run_time

    def update(self, b: Batch, m: np.ndarray) -> np.ndarray:
        b.world.set_velocity(m, self.p.fwd_velocity, 0.0, 0.0)
        return _status(self.done(b), SUCCESS, RUNNING)



class _Turning(BatchLeaf):
    rows = ("target", "limit")

    def __init__(self, node: Any, n: int) -> None:
        super().__init__(node, n)
        self.target = np.zeros(n)
        self.limit = np.zeros(n)

    def start_turn(self, b: Batch, m: np.ndarray, angle: np.ndarray) -> None:
        self.target[m] = wrap(b.world.yaw + angle)[m]
        self.limit[m] = (b.t + np.abs(angle) / math.radians(self.p.turn_rate) * 2.0 + 1.0)[m]

    def turn_step(self, b: Batch, m: np.ndarray, vx: float | np.ndarray = 0.0,
                  vy: float | np.ndarray = 0.0) -> np.ndarray:
        """Command one tick of the turn where ``m`` and not yet there; True where the heading is reached."""
        err = wrap(self.target - b.world.yaw)
        there = (np.abs(err) <= TURN_TOLERANCE) | (b.t >= self.limit)
        rate = math.radians(self.p.turn_rate)
        turn = m & ~there
        if turn.any():
            b.world.set_velocity(turn, vx, vy, np.maximum(-rate, np.minimum(rate, self.p.turn_gain * err)))
        return there

    def turn_then_go(self, b: Batch, m: np.ndarray) -> np.ndarray:
        """One tick of the turn where ``m``; where there, head off forward: SUCCESS there, RUNNING elsewhere."""
        there = self.turn_step(b, m)
        go = m & there
        if go.any():
            b.world.set_velocity(go, self.p.fwd_velocity, 0.0, 0.0)
        return _status(there, SUCCESS, RUNNING)


class Tumble(_Turning):
    """``motion.Tumble`` for a batch of episodes."""

    def initialise(self, b: Batch, m: np.ndarray) -> None:
        angle = np.zeros(self.n)
        for i in np.flatnonzero(m).tolist():  # each episode's own stream, drawn as the reference draws
            rng = b.rng(i, "Tumble", self.name)
            side = 1.0 if rng.random() < 0.5 else -1.0
            angle[i] = side * math.radians(rng.uniform(0.0, self.p.max_angle))
        self.start_turn(b, m, angle)

    def update(self, b: Batch, m: np.ndarray) -> np.ndarray:
        return self.turn_then_go(b, m)


