"""The batch forms of the run-and-tumble behaviours: the same rules, for many episodes at once.

Each class mirrors the reference behaviour of the same name line for line (``motion.py``,
``conditions.py``, ``flight.py``), on arrays over the episodes in the mask it is given.
``tests/test_batch.py`` drives each pair with the same inputs and holds their statuses and
commands equal, tick for tick. Random draws (Tumble's angle) come from each episode's own stream,
the one the reference node draws from, so those are equal too.
"""

from __future__ import annotations

import math

import numpy as np

from typing import Any

from bt_seek import HORIZONTAL_BEAMS, RANGE_DIRECTIONS, Batch, BatchLeaf, BatchStatus

from .motion import AWAY, TURN_TOLERANCE
from .strategies import EXPLAINED, MIN_SPEED, fit_error, regressor

RUNNING, SUCCESS, FAILURE = BatchStatus.RUNNING, BatchStatus.SUCCESS, BatchStatus.FAILURE

_HORIZONTAL = [RANGE_DIRECTIONS.index(d) for d in HORIZONTAL_BEAMS]  # their columns in Batch.ranges
_AWAY = np.array([AWAY[d] for d in HORIZONTAL_BEAMS])  # by column of _HORIZONTAL
_FRONT, _BACK, _LEFT, _RIGHT = 0, 1, 2, 3


def wrap(a: np.ndarray) -> np.ndarray:
    """Wrap angles to [-pi, pi) (the same arithmetic as ``_angles.wrap``)."""
    return np.mod(a + math.pi, 2.0 * math.pi) - math.pi


def nearest_beam(ranges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The nearest horizontal beam's column (-1 for none) and reading (inf for none), per episode;
    ties go to the first beam in HORIZONTAL_BEAMS order, as in ``conditions.nearest_beam``."""
    h = ranges[:, _HORIZONTAL]
    filled = np.where(np.isnan(h), np.inf, h)
    col = np.argmin(filled, axis=1)
    dist = filled[np.arange(len(h)), col]
    return np.where(np.isfinite(dist), col, -1), dist


def _status(ok: np.ndarray, yes: int = SUCCESS, no: int = FAILURE) -> np.ndarray:
    return np.where(ok, yes, no).astype(np.int8)


class TakeOff(BatchLeaf):
    """``flight.TakeOff`` for a batch of episodes."""

    def update(self, b: Batch, m: np.ndarray) -> np.ndarray:
        flying = b.flying  # as perceived at the tick's start, as the reference reads its blackboard
        go = m & ~flying & b.landed
        if go.any():
            b.world.take_off(go, self.p.height, self.p.climb_velocity)
        return _status(flying, SUCCESS, RUNNING)


class Land(BatchLeaf):
    """``flight.Land`` for a batch of episodes."""

    def initialise(self, b: Batch, m: np.ndarray) -> None:
        go = m & ~b.landed
        if go.any():
            b.world.land(go, self.p.land_velocity)

    def update(self, b: Batch, m: np.ndarray) -> np.ndarray:
        return _status(b.landed, SUCCESS, RUNNING)


class SourceDeclared(BatchLeaf):
    """``flight.SourceDeclared`` for a batch of episodes."""

    def initialise(self, b: Batch, m: np.ndarray) -> None:
        b.declare(m)
        b.world.stop(m)
        b.world.land(m, self.p.land_velocity)

    def update(self, b: Batch, m: np.ndarray) -> np.ndarray:
        return _status(b.landed, SUCCESS, RUNNING)


class ObstacleNear(BatchLeaf):
    """``conditions.ObstacleNear`` for a batch of episodes."""

    def update(self, b: Batch, m: np.ndarray) -> np.ndarray:
        beam, dist = nearest_beam(b.ranges)
        return _status((beam >= 0) & (dist < self.p.obst_threshold))


class SignalAbove(BatchLeaf):
    """``conditions.SignalAbove`` for a batch of episodes."""

    def update(self, b: Batch, m: np.ndarray) -> np.ndarray:
        v = b.filtered
        return _status(~np.isnan(v) & (v >= self.p.stop_threshold))


class SignalRisen(BatchLeaf):
    """``conditions.SignalRisen`` for a batch of episodes."""

    def update(self, b: Batch, m: np.ndarray) -> np.ndarray:
        v = b.filtered
        base = b.filtered_min if self.p.baseline == "minimum" else b.filtered_first
        return _status(~np.isnan(v) & ~np.isnan(base) & (v >= base + self.p.stop_rise))


class SignalImproved(BatchLeaf):
    """``conditions.SignalImproved`` for a batch of episodes."""

    def update(self, b: Batch, m: np.ndarray) -> np.ndarray:
        v = b.filtered
        prev = b.signal_prev.copy()
        b.signal_prev[m] = v[m]
        return _status(~np.isnan(v) & (np.isnan(prev) | (v > prev + self.p.margin)))


class SignalImproving(SignalImproved):
    """``conditions.SignalImproving`` for a batch of episodes."""

    def update(self, b: Batch, m: np.ndarray) -> np.ndarray:
        status = super().update(b, m)
        streak = b.key("improving_streak", 0, np.int64)
        streak[m] = np.where(status[m] == SUCCESS, streak[m] + 1, 0)
        return status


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


class AdaptiveRun(Run):
    """``motion.AdaptiveRun`` for a batch of episodes."""

    def initialise(self, b: Batch, m: np.ndarray) -> None:
        earlier = np.maximum(0, b.key("improving_streak", 0, np.int64) - 1)
        self.end[m] = b.t + np.minimum(self.p.max_run_time, self.p.run_time * (1.0 + self.p.run_gain * earlier[m]))


class Settle(_Timed):
    """``motion.Settle`` for a batch of episodes."""

    def initialise(self, b: Batch, m: np.ndarray) -> None:
        self.end[m] = b.t + self.p.settle_time

    def update(self, b: Batch, m: np.ndarray) -> np.ndarray:
        b.world.stop(m)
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


class AvoidObstacle(_Turning):
    """``motion.AvoidObstacle`` for a batch of episodes."""

    rows = ("target", "limit", "beam", "end", "turning")

    def __init__(self, node: Any, n: int) -> None:
        super().__init__(node, n)
        self.beam = np.zeros(n, dtype=np.int64)
        self.end = np.zeros(n)
        self.turning = np.zeros(n, dtype=bool)

    def initialise(self, b: Batch, m: np.ndarray) -> None:
        beam, _ = nearest_beam(b.ranges)
        self.beam[m] = np.where(beam >= 0, beam, _FRONT)[m]
        self.end[m] = b.t + self.p.ao_time
        self.turning[m] = False

    def _turn_sign(self, b: Batch) -> np.ndarray:
        left = b.ranges[:, _HORIZONTAL[_LEFT]]
        right = b.ranges[:, _HORIZONTAL[_RIGHT]]
        left = np.where(np.isnan(left), np.inf, left)
        right = np.where(np.isnan(right), np.inf, right)
        side = np.where(left >= right, 1.0, -1.0)
        return np.where(self.beam == _LEFT, -1.0, np.where(self.beam == _RIGHT, 1.0, side))

    def update(self, b: Batch, m: np.ndarray) -> np.ndarray:
        out = np.full(self.n, RUNNING, dtype=np.int8)
        strafing = m & ~self.turning
        if strafing.any():
            beam, dist = nearest_beam(b.ranges)
            near = strafing & (beam >= 0) & (dist < self.p.obst_threshold)
            self.beam[near] = beam[near]
            still = strafing & (b.t < self.end - 1e-9)
            if still.any():
                away = _AWAY[self.beam] * self.p.fwd_velocity
                b.world.set_velocity(still, away[:, 0], away[:, 1], 0.0)
            begin = strafing & ~still
            if begin.any():
                self.turning[begin] = True
                self.start_turn(b, begin, self._turn_sign(b) * math.radians(self.p.ao_angle))
            m = m & ~still
        there = self.turn_step(b, m)
        go = m & there
        if go.any():
            b.world.set_velocity(go, self.p.fwd_velocity, 0.0, 0.0)
        out[go] = SUCCESS
        return out


# -- the paper's behaviours (paper.py) ------------------------------------------------------------------

_AUTHORS = [RANGE_DIRECTIONS.index(d) for d in ("left", "front", "right", "back")]  # paper.AUTHORS_BEAM_ORDER
_A_LEFT, _A_FRONT, _A_RIGHT, _A_BACK = range(4)


class AnyBeamWithin(BatchLeaf):
    """``paper.AnyBeamWithin`` for a batch of episodes."""

    def update(self, b: Batch, m: np.ndarray) -> np.ndarray:
        h = b.ranges[:, _HORIZONTAL]
        return _status((np.where(np.isnan(h), np.inf, h) <= self.p.obst_threshold).any(axis=1))


class RawAboveMean(BatchLeaf):
    """``paper.RawAboveMean`` for a batch of episodes."""

    def update(self, b: Batch, m: np.ndarray) -> np.ndarray:
        raw, mean = b.signal, b.filtered
        unknown = np.isnan(raw) | np.isnan(mean)
        return _status(unknown | (raw > mean))


class ReadingAbove(BatchLeaf):
    """``paper.ReadingAbove`` for a batch of episodes."""

    def update(self, b: Batch, m: np.ndarray) -> np.ndarray:
        raw = b.signal
        return _status(~np.isnan(raw) & (raw >= self.p.stop_threshold))


class _Phased(BatchLeaf):
    """``paper._Timed``: up to three (duration, command) phases per episode, flown in order; the last
    phase's command carries on when it is over."""

    rows = ("t0", "durations", "commands", "phases")

    def __init__(self, node: Any, n: int) -> None:
        super().__init__(node, n)
        self.t0 = np.zeros(n)
        self.durations = np.zeros((n, 3))
        self.commands = np.zeros((n, 3, 3))
        self.phases = np.ones(n, dtype=np.int64)

    def update(self, b: Batch, m: np.ndarray) -> np.ndarray:
        elapsed = b.t - self.t0
        cmd = self.commands[np.arange(self.n), self.phases - 1].copy()  # the last phase's, if all are over
        running = np.zeros(self.n, dtype=bool)
        for p in range(3):
            now = ~running & (p < self.phases) & (elapsed < self.durations[:, p] - 1e-9)
            cmd[now] = self.commands[now, p]
            running |= now
            elapsed = np.where(p < self.phases, elapsed - self.durations[:, p], elapsed)
        b.world.set_velocity(m, cmd[:, 0], cmd[:, 1], cmd[:, 2])
        return _status(running, RUNNING, SUCCESS)


class PaperTumble(_Phased):
    """``paper.PaperTumble`` for a batch of episodes."""

    def initialise(self, b: Batch, m: np.ndarray) -> None:
        rate = math.radians(self.p.turn_rate)
        for i in np.flatnonzero(m).tolist():  # each episode's own stream, drawn as the reference draws (side first)
            rng = b.rng(i, "PaperTumble", self.name)
            left = rng.random() <= 0.5
            angle = self.p.max_angle * rng.random()
            self.durations[i, :2] = (angle / self.p.turn_rate, self.p.tumble_time)
            self.commands[i, 0] = (0.0, 0.0, rate if left else -rate)
            self.commands[i, 1] = (self.p.fwd_velocity, 0.0, 0.0)
            self.phases[i] = 2
        self.t0[m] = b.t


class PaperAvoid(_Phased):
    """``paper.PaperAvoid`` for a batch of episodes."""

    def initialise(self, b: Batch, m: np.ndarray) -> None:
        h = b.ranges[:, _AUTHORS]
        beam = np.argmin(np.where(np.isnan(h), np.inf, h), axis=1)  # the first on a tie, as min() over the order
        v, turn, rate = self.p.strafe_velocity, self.p.ao_angle / self.p.turn_rate, math.radians(self.p.turn_rate)
        forward = (self.p.fwd_velocity, 0.0, 0.0)
        away = {_A_LEFT: ((0.0, -v, 0.0), -rate), _A_FRONT: ((-v, 0.0, 0.0), rate), _A_RIGHT: ((0.0, v, 0.0), rate)}
        for i in np.flatnonzero(m).tolist():
            k = int(beam[i])
            if k not in away:  # behind: go forward
                self.durations[i, 0], self.commands[i, 0], self.phases[i] = self.p.ao_time, forward, 1
                continue
            strafe, yaw = away[k]
            self.durations[i] = (self.p.strafe_time, turn, self.p.ao_time)
            self.commands[i] = (strafe, (0.0, 0.0, yaw), forward)
            self.phases[i] = 3
        self.t0[m] = b.t


# -- the strategies beyond the paper (strategies.py) -------------------------------------------------------

class SignalLost(BatchLeaf):
    """``strategies.SignalLost`` for a batch of episodes."""

    def update(self, b: Batch, m: np.ndarray) -> np.ndarray:
        v, w = b.filtered, b.world
        best, bx, by = b.key("best_signal"), b.key("best_x", 0.0), b.key("best_y", 0.0)
        armed = b.key("best_armed", False, bool)
        known = ~np.isnan(v)
        new = m & known & (np.isnan(best) | (v > best))
        best[new], bx[new], by[new], armed[new] = v[new], w.x[new], w.y[new], True
        return _status(known & ~new & armed & (v < best - self.p.lost_drop))


def _toward(dx: np.ndarray, dy: np.ndarray, yaw: np.ndarray, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """``strategies.toward`` on arrays."""
    dist = np.sqrt(dx * dx + dy * dy)
    ux, uy = dx / dist, dy / dist
    cy, sy = np.cos(yaw), np.sin(yaw)
    return speed * (ux * cy + uy * sy), speed * (uy * cy - ux * sy)


class ReturnToBest(BatchLeaf):
    """``strategies.ReturnToBest`` for a batch of episodes."""

    rows = ("limit",)

    def __init__(self, node: Any, n: int) -> None:
        super().__init__(node, n)
        self.limit = np.zeros(n)

    def _offset(self, b: Batch) -> tuple[np.ndarray, np.ndarray]:
        return b.key("best_x", 0.0) - b.world.x, b.key("best_y", 0.0) - b.world.y

    def initialise(self, b: Batch, m: np.ndarray) -> None:
        b.key("best_armed", False, bool)[m] = False
        dx, dy = self._offset(b)
        speed = max(self.p.fwd_velocity, MIN_SPEED)
        self.limit[m] = (b.t + (np.sqrt(dx * dx + dy * dy) / speed * 2.0 + 1.0))[m]

    def update(self, b: Batch, m: np.ndarray) -> np.ndarray:
        dx, dy = self._offset(b)
        there = (np.sqrt(dx * dx + dy * dy) <= self.p.arrive_radius) | (b.t >= self.limit)
        stop, go = m & there, m & ~there
        if stop.any():
            b.world.stop(stop)
        if go.any():
            with np.errstate(invalid="ignore", divide="ignore"):
                vx, vy = _toward(dx, dy, b.world.yaw, self.p.fwd_velocity)
            b.world.set_velocity(go, vx, vy, 0.0)
        return _status(there, SUCCESS, RUNNING)


class TurnBy(_Turning):
    """``strategies.TurnBy`` for a batch of episodes."""

    def initialise(self, b: Batch, m: np.ndarray) -> None:
        self.start_turn(b, m, np.full(self.n, math.radians(self.p.turn_angle)))

    def update(self, b: Batch, m: np.ndarray) -> np.ndarray:
        return self.turn_then_go(b, m)


_PROBE_KEYS = ("probe_best", "probe_best_x", "probe_best_y", "probe_worst", "probe_worst_x", "probe_worst_y")


def _probe(b: Batch) -> list[np.ndarray]:
    """The probe's keys: best, best x, best y, worst, worst x, worst y (NaN value: no sample)."""
    return [b.key(k, math.nan if k in ("probe_best", "probe_worst") else 0.0) for k in _PROBE_KEYS]


class ProbeMark(BatchLeaf):
    """``strategies.ProbeMark`` for a batch of episodes."""

    def update(self, b: Batch, m: np.ndarray) -> np.ndarray:
        v, w = b.filtered, b.world
        best, bx, by, worst, wx, wy = _probe(b)
        known = m & ~np.isnan(v)
        hi = known & (np.isnan(best) | (v > best))
        best[hi], bx[hi], by[hi] = v[hi], w.x[hi], w.y[hi]
        lo = known & (np.isnan(worst) | (v < worst))
        worst[lo], wx[lo], wy[lo] = v[lo], w.x[lo], w.y[lo]
        return np.full(self.n, SUCCESS, dtype=np.int8)


class _Facing(_Turning):
    """``strategies._Facing``: a turn whose ``initialise`` sets ``ok`` where it has a target; FAILURE elsewhere."""

    rows = ("target", "limit", "ok")

    def __init__(self, node: Any, n: int) -> None:
        super().__init__(node, n)
        self.ok = np.zeros(n, dtype=bool)

    def update(self, b: Batch, m: np.ndarray) -> np.ndarray:
        return np.where(self.ok, self.turn_then_go(b, m & self.ok), FAILURE).astype(np.int8)


class FaceProbeBest(_Facing):
    """``strategies.FaceProbeBest`` for a batch of episodes."""


    def initialise(self, b: Batch, m: np.ndarray) -> None:
        w, r = b.world, self.p.arrive_radius
        best, bx, by, worst, wx, wy = _probe(b)
        dx, dy = bx - w.x, by - w.y
        here = np.sqrt(dx * dx + dy * dy) <= r
        dx, dy = np.where(here, wx - w.x, dx), np.where(here, wy - w.y, dy)
        sign = np.where(here, -1.0, 1.0)
        ok = m & ~np.isnan(best) & (np.sqrt(dx * dx + dy * dy) > r)
        self.ok[m] = ok[m]
        if ok.any():
            self.start_turn(b, ok, wrap(np.arctan2(sign * dy, sign * dx) - w.yaw))
        best[m], worst[m] = math.nan, math.nan



class FitSource(BatchLeaf):
    """``strategies.FitSource`` for a batch of episodes."""

    rows = ("seen", "count", "sr", "srr", "sg", "sgg", "srg", "ox", "oy", "started")

    def __init__(self, node: Any, n: int) -> None:
        super().__init__(node, n)
        cells = self.p.grid_cells * self.p.grid_cells
        self.seen = np.full(n, -2, dtype=np.int64)  # never a sequence number (the first is -1 or more)
        self.count = np.zeros(n, dtype=np.int64)
        self.sr, self.srr = np.zeros(n), np.zeros(n)
        self.sg, self.sgg, self.srg = np.zeros((n, cells)), np.zeros((n, cells)), np.zeros((n, cells))
        self.ox, self.oy = np.zeros(n), np.zeros(n)
        self.started = np.zeros(n, dtype=bool)

    def update(self, b: Batch, m: np.ndarray) -> np.ndarray:
        new = m & (b.seq != self.seen)
        self.seen[new] = b.seq[new]
        take = new & ~np.isnan(b.signal)
        if take.any():
            w, p = b.world, self.p
            first = take & ~self.started
            self.ox[first], self.oy[first], self.started[first] = w.x[first], w.y[first], True
            i = np.flatnonzero(take)
            half, step = p.grid_half, 2.0 * p.grid_half / p.grid_cells
            k = np.arange(p.grid_cells * p.grid_cells)
            cx = self.ox[i, None] + ((k % p.grid_cells) + 0.5) * step - half
            cy = self.oy[i, None] + ((k // p.grid_cells) + 0.5) * step - half
            x, y, v = w.x[i, None], w.y[i, None], b.signal[i]
            g = regressor(np.sqrt((cx - x) ** 2 + (cy - y) ** 2), p.fit_model, p.fit_length)
            self.count[i] += 1
            self.sr[i] += v
            self.srr[i] += v * v
            self.sg[i] += g
            self.sgg[i] += g * g
            self.srg[i] += v[:, None] * g
            ready = self.count[i] >= p.min_samples
            if ready.any():
                self._estimate(b, i[ready], cx[ready], cy[ready])
        return np.full(self.n, SUCCESS, dtype=np.int8)

    def _estimate(self, b: Batch, i: np.ndarray, cx: np.ndarray, cy: np.ndarray) -> None:
        n, sr, srr = self.count[i][:, None], self.sr[i][:, None], self.srr[i][:, None]
        err = fit_error(n, sr, srr, self.sg[i], self.sgg[i], self.srg[i], self.p.fit_slope)
        k = np.argmin(err, axis=1)
        rows = np.arange(len(i))
        b.key("estimate_x", 0.0)[i] = cx[rows, k]
        b.key("estimate_y", 0.0)[i] = cy[rows, k]
        b.key("estimate_ok", False, bool)[i] = err[rows, k] < (1.0 - EXPLAINED) * (srr - sr * sr / n)[:, 0]


class FaceEstimate(_Facing):
    """``strategies.FaceEstimate`` for a batch of episodes."""


    def initialise(self, b: Batch, m: np.ndarray) -> None:
        w = b.world
        dx, dy = b.key("estimate_x", 0.0) - w.x, b.key("estimate_y", 0.0) - w.y
        ok = m & b.key("estimate_ok", False, bool) & (np.sqrt(dx * dx + dy * dy) > self.p.arrive_radius)
        self.ok[m] = ok[m]
        if ok.any():
            self.start_turn(b, ok, wrap(np.arctan2(dy, dx) - w.yaw))

