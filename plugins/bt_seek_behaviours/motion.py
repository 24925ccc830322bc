"""Run, tumble, avoid-obstacle and the settle stop: the paper's motions, non-blocking.

Each lasts a while on the run's clock and returns RUNNING meanwhile, so a
reactive parent re-checks its higher-priority conditions (obstacle near,
source reached) every tick and can pre-empt it.
"""

from __future__ import annotations

import math

from bt_seek import Param, SeekBehaviour, Status

from ._angles import wrap
from .conditions import OBST_THRESHOLD, nearest_beam

FWD_VELOCITY = Param("fwd_velocity", float, 0.1, unit="m/s", min=0.0, max=5.0,
                     description="forward speed of a run (the strafe speed when avoiding)")
TURN_RATE = Param("turn_rate", float, 90.0, unit="deg/s", min=1.0, max=720.0, description="yaw rate of turns")
TURN_GAIN = Param("turn_gain", float, 4.0, unit="1/s", min=0.1, max=1000.0,
                  description="yaw rate per radian still to turn, below turn_rate")
#: A turn ends within this of its heading (rad).
TURN_TOLERANCE = math.radians(1.0)


class _Turning(SeekBehaviour):
    """Shared turning logic: yaw towards a target on the pose estimate, slowing near it."""

    reads: tuple[str, ...] = ("pose",)

    def start_turn(self, angle: float) -> None:
        self._target = wrap(self.bb.pose.yaw + angle)
        self._turn_limit = self.now() + abs(angle) / math.radians(self.p.turn_rate) * 2.0 + 1.0

    def turn_step(self, vx: float = 0.0, vy: float = 0.0) -> bool:
        """Command one tick of the turn; True when the heading is reached."""
        err = wrap(self._target - self.bb.pose.yaw)
        if abs(err) <= TURN_TOLERANCE or self.now() >= self._turn_limit:
            return True
        rate = math.radians(self.p.turn_rate)
        # proportional near the heading (turn_gain), capped at turn_rate, so the turn lands on it
        self.command.set_velocity(vx, vy, max(-rate, min(rate, self.p.turn_gain * err)))
        return False

    def turn_then_go(self) -> Status:
        """One tick of the turn; once there, head off forward at ``fwd_velocity`` and succeed."""
        if self.turn_step():
            self.command.set_velocity(self.p.fwd_velocity, 0.0, 0.0)
            return Status.SUCCESS
        return Status.RUNNING


class Run(SeekBehaviour):
    """Move forward at ``fwd_velocity`` for ``run_time``, then succeed (still moving)."""

    params = (FWD_VELOCITY,
              Param("run_time", float, 1.0, unit="s", min=0.0, max=600.0, description="how long one run lasts"))
    action = "run"
    decision = "run"
    description = "move forward at fwd_velocity for run_time"

    def nominal_speed(self) -> float:
        """A run travels at ``fwd_velocity``."""
        return self.p.fwd_velocity

    def initialise(self) -> None:
        self._end = self.now() + self.p.run_time

    def update(self) -> Status:
        self.command.set_velocity(self.p.fwd_velocity, 0.0, 0.0)
        return Status.SUCCESS if self.now() >= self._end - 1e-9 else Status.RUNNING


class AdaptiveRun(Run):
    """A run that lasts longer the longer the signal has kept improving: run-length-adaptive chemotaxis.

    E. coli's runs last longer while it swims up an attractant gradient, so its tumbles come less often
    and its random walk is biased up the gradient (Berg and Brown, 1972). This run lasts ``run_time``
    after the first improving decision, and ``run_gain`` x ``run_time`` longer for each earlier one in
    a row (``improving_streak``, which :class:`SignalImproving` counts), up to ``max_run_time``. With
    ``run_gain`` 0 it is :class:`Run`.
    """

    params = (*Run.params,
              Param("run_gain", float, 0.5, min=0.0, max=10.0,
                    description="how much longer a run lasts for each earlier improving decision in a row "
                                "(a share of run_time)"),
              Param("max_run_time", float, 4.0, unit="s", min=0.0, max=600.0, description="the longest run"))
    reads = ("improving_streak",)
    description = "run for run_time x (1 + run_gain x earlier improving decisions in a row), at most max_run_time"

    def initialise(self) -> None:
        earlier = max(0, self.bb.improving_streak - 1)  # the streak counts the decision that started this run
        self._end = self.now() + min(self.p.max_run_time, self.p.run_time * (1.0 + self.p.run_gain * earlier))


class Settle(SeekBehaviour):
    """Hover still for ``settle_time`` so a lagging sensor catches up (heat seeking: 3 s)."""

    params = (Param("settle_time", float, 3.0, unit="s", min=0.0, max=600.0,
                    description="how long to hover after a run"),)
    action = "settle"
    description = "hover for settle_time"

    def initialise(self) -> None:
        self._end = self.now() + self.p.settle_time

    def update(self) -> Status:
        self.command.stop()
        return Status.SUCCESS if self.now() >= self._end - 1e-9 else Status.RUNNING


class Tumble(_Turning):
    """Turn left or right by a uniform random angle in [0, ``max_angle``], then head off forward.

    Algorithm 1's tumble: the direction is a fair coin, the angle uniform.
    When the turn is done the robot starts moving forward at
    ``fwd_velocity`` and the behaviour succeeds.
    """

    params = (FWD_VELOCITY, TURN_RATE, TURN_GAIN,
              Param("max_angle", float, 180.0, unit="deg", min=0.0, max=360.0,
                    description="largest tumble angle"))
    action = "tumble"
    decision = "tumble"
    description = "turn a random angle in [0, max_angle] left or right, then start forward"

    def on_setup(self) -> None:
        self._rng = self.context.rng("Tumble", self.name)

    def initialise(self) -> None:
        side = 1.0 if self._rng.random() < 0.5 else -1.0
        angle = side * math.radians(self._rng.uniform(0.0, self.p.max_angle))
        self.feedback_message = f"turn {math.degrees(angle):+.0f} deg"
        self.start_turn(angle)

    def update(self) -> Status:
        return self.turn_then_go()


#: The strafe direction (body frame, unit) away from an obstacle on each horizontal beam.
AWAY = {"front": (-1.0, 0.0), "back": (1.0, 0.0), "left": (0.0, -1.0), "right": (0.0, 1.0)}


class AvoidObstacle(_Turning):
    """Strafe away from the nearest beam for ``ao_time``, turn ``ao_angle`` away, head off forward.

    The strafe direction follows whichever beam is nearest while it is under
    ``obst_threshold`` (so a second obstacle met while strafing is avoided
    too). The turn is away from the side of the obstacle; for an obstacle in
    front or behind, towards the side with more room.
    """

    params = (FWD_VELOCITY, TURN_RATE, TURN_GAIN, OBST_THRESHOLD,
              Param("ao_time", float, 2.0, unit="s", min=0.0, max=60.0, description="how long to strafe away"),
              Param("ao_angle", float, 20.0, unit="deg", min=0.0, max=180.0,
                    description="how far to turn away after strafing"))
    reads = ("ranges", "pose")
    action = "avoid"
    decision = "avoid"
    description = "strafe away from the nearest obstacle for ao_time, then turn ao_angle away"

    def initialise(self) -> None:
        beam, _ = nearest_beam(self.bb.ranges)
        self._beam = beam or "front"
        self._end = self.now() + self.p.ao_time
        self._turning = False
        self.feedback_message = f"away from {self._beam}"

    def _turn_sign(self) -> float:
        if self._beam == "left":
            return -1.0
        if self._beam == "right":
            return 1.0
        ranges = self.bb.ranges
        left = ranges.get("left")
        right = ranges.get("right")
        left = math.inf if left is None else left
        right = math.inf if right is None else right
        return 1.0 if left >= right else -1.0

    def update(self) -> Status:
        if not self._turning:
            beam, dist = nearest_beam(self.bb.ranges)
            if beam is not None and dist < self.p.obst_threshold:
                self._beam = beam
            if self.now() < self._end - 1e-9:
                ax, ay = AWAY[self._beam]
                self.command.set_velocity(ax * self.p.fwd_velocity, ay * self.p.fwd_velocity, 0.0)
                return Status.RUNNING
            self._turning = True
            self.start_turn(self._turn_sign() * math.radians(self.p.ao_angle))
        if self.turn_step():
            self.command.set_velocity(self.p.fwd_velocity, 0.0, 0.0)
            return Status.SUCCESS
        return Status.RUNNING
