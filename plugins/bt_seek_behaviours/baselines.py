"""Baseline behaviours for evaluation only. They read ground truth, which a real robot never has."""

from __future__ import annotations

import math

from bt_seek import Status

from ._angles import wrap
from .motion import FWD_VELOCITY, TURN_GAIN, TURN_RATE, _Turning


class OracleTurn(_Turning):
    """Turn to face the true source (ground truth), then head off forward. A baseline, not a strategy.

    Paired with Run, it gives the oracle that knows the gradient direction, so a sweep can say
    how much of the gap between a random walk and perfect knowledge a strategy closes. It fails
    in a world that reports no ground truth (a real drone).
    """

    params = (FWD_VELOCITY, TURN_RATE, TURN_GAIN)
    action = "tumble"
    decision = "tumble"
    description = "baseline: turn to face the true source (ground truth), then start forward"
    runs_per_episode = False  # it reads the world's ground truth, which a batch has no object for

    def initialise(self) -> None:
        truth = self.world.ground_truth()
        if truth is None:
            self._target_ok = False
            return
        self._target_ok = True
        bearing = math.atan2(truth.source[1] - truth.y, truth.source[0] - truth.x)
        self.start_turn(wrap(bearing - self.bb.pose.yaw))

    def update(self) -> Status:
        if not self._target_ok:
            self.feedback_message = "no ground truth in this world"
            return Status.FAILURE
        if self.turn_step():
            self.command.set_velocity(self.p.fwd_velocity, 0.0, 0.0)
            return Status.SUCCESS
        return Status.RUNNING
