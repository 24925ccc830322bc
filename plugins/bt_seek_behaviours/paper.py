"""The paper's flight logic as behaviours: what the authors' flight scripts did, detail for detail.

The authors flew run-and-tumble with cflib's MotionCommander in a blocking loop (their light and
temperature scripts in thecountoftuscany/crazyflie-run-and-tumble; see docs/algorithm.md for the
decision-by-decision comparison). Their rules, as these behaviours do them:

- declare: the loop runs while the latest **raw** reading is below the maximum (``ReadingAbove``);
- avoid: if any of the four horizontal beams reads at or under the threshold (``AnyBeamWithin``),
  take the beam with the smallest reading, in the order left, front, right, back (the first on a
  tie), and do that beam's manoeuvre (``PaperAvoid``);
- run or tumble: run if the latest raw reading is above the mean of the last N readings, the
  latest included (``RawAboveMean``); else tumble (``PaperTumble``): a fair coin for the side, a
  uniform 0-180 deg angle at MotionCommander's default 72 deg/s, then forward for 0.5 s;
- every manoeuvre is blocking: no check runs until it is over (in a tree: a memory Selector).

Turns are open loop, as MotionCommander's are: the yaw-rate setpoint for angle / rate seconds.
"""

from __future__ import annotations

import math

from bt_seek import HORIZONTAL_BEAMS, Param, SeekBehaviour, Status

from .conditions import OBST_THRESHOLD
from .motion import FWD_VELOCITY

#: MotionCommander's default turn rate (360 deg / 5 s), which the authors' scripts used.
MC_TURN_RATE = Param("turn_rate", float, 72.0, unit="deg/s", min=1.0, max=720.0,
                     description="yaw rate of the open-loop turns (cflib MotionCommander's default: 72)")
#: The order in which the authors' scripts took the beams (numpy.argmin: the first on a tie).
AUTHORS_BEAM_ORDER = ("left", "front", "right", "back")


def _far(r: float | None) -> float:
    return math.inf if r is None else r


class AnyBeamWithin(SeekBehaviour):
    """Succeed when any horizontal beam reads at or under ``obst_threshold`` (the authors' avoid test).

    The authors avoided unless all four beams read strictly more than the threshold; a beam that
    reads nothing (out of range) is far.
    """

    params = (OBST_THRESHOLD,)
    node_kind = "condition"
    reads = ("ranges",)
    description = "any horizontal beam <= obst_threshold (the authors' test)"

    def beam_threshold(self) -> float:
        """Beams at or under ``obst_threshold`` count as obstacles."""
        return self.p.obst_threshold

    def update(self) -> Status:
        ranges = self.bb.ranges
        near = False
        for d in HORIZONTAL_BEAMS:
            if _far(ranges.get(d)) <= self.p.obst_threshold:
                near = True
        if near:
            self.feedback_message = ", ".join(f"{d} {ranges[d]:.2f} m" for d in HORIZONTAL_BEAMS
                                              if _far(ranges.get(d)) <= self.p.obst_threshold)
            return Status.SUCCESS
        return Status.FAILURE


class RawAboveMean(SeekBehaviour):
    """Succeed when the latest raw reading is above the filtered signal (the mean of the last ``window``
    readings, the latest included): the authors' run-or-tumble rule.

    Before the first reading it succeeds: the authors' scripts started with a reading above its mean.
    """

    node_kind = "condition"
    reads = ("signal", "signal_filtered")
    description = "latest raw reading > mean of the last window readings (the authors' rule)"

    def update(self) -> Status:
        raw, mean = self.bb.signal, self.bb.signal_filtered
        if raw is None or mean is None:
            return Status.SUCCESS
        self.feedback_message = f"{raw:.4g} vs mean {mean:.4g}"
        return Status.SUCCESS if raw > mean else Status.FAILURE


class ReadingAbove(SeekBehaviour):
    """Succeed when the latest raw reading has reached ``stop_threshold`` (the authors' declare rule)."""

    params = (Param("stop_threshold", float, None, unit="signal units",
                    description="the reading at which the source is declared"),)
    node_kind = "condition"
    reads = ("signal",)
    description = "latest raw reading >= stop_threshold (the authors' declare rule)"

    def update(self) -> Status:
        raw = self.bb.signal
        return Status.SUCCESS if raw is not None and raw >= self.p.stop_threshold else Status.FAILURE


#: The most phases a manoeuvre has (the avoidance's strafe, turn and forward).
MAX_PHASES = 3


class _Timed(SeekBehaviour):
    """A manoeuvre of up to :data:`MAX_PHASES` phases, each a duration (s) and a velocity (vx, vy, yaw rate rad/s),
    flown in order; :meth:`plan` sets them (:meth:`phase`) at each start."""

    arrays = {"_durations": MAX_PHASES, "_vx": MAX_PHASES, "_vy": MAX_PHASES, "_yaw_rate": MAX_PHASES}
    doubles = ("_durations",)  # the phases end when the reference's do, on the drone too

    def on_setup(self) -> None:
        """No phases yet."""
        self._durations = [0.0] * MAX_PHASES
        self._vx = [0.0] * MAX_PHASES
        self._vy = [0.0] * MAX_PHASES
        self._yaw_rate = [0.0] * MAX_PHASES
        self._count = 0
        self._t0 = 0.0

    def plan(self) -> None:
        """Set the phases of this start of the manoeuvre (:meth:`phase`) and how many there are (``_count``)."""
        raise NotImplementedError

    def phase(self, k: int, duration: float, vx: float, vy: float, yaw_rate: float) -> None:
        """Phase ``k``: ``duration`` seconds at (vx, vy, yaw_rate)."""
        self._durations[k] = duration
        self._vx[k] = vx
        self._vy[k] = vy
        self._yaw_rate[k] = yaw_rate

    def initialise(self) -> None:
        self.plan()
        self._t0 = self.now()

    def update(self) -> Status:
        elapsed = self.now() - self._t0
        for k in range(MAX_PHASES):
            if k < self._count:
                if elapsed < self._durations[k] - 1e-9:
                    self.command.set_velocity(self._vx[k], self._vy[k], self._yaw_rate[k])
                    return Status.RUNNING
                elapsed -= self._durations[k]
        last = self._count - 1  # the last phase's motion carries on, as start_forward's does
        self.command.set_velocity(self._vx[last], self._vy[last], self._yaw_rate[last])
        return Status.SUCCESS


class PaperTumble(_Timed):
    """The authors' tumble: a fair coin for left or right, a uniform angle in [0, ``max_angle``] turned at
    ``turn_rate`` on the spot, then forward at ``fwd_velocity`` for ``tumble_time``."""

    params = (FWD_VELOCITY, MC_TURN_RATE,
              Param("max_angle", float, 180.0, unit="deg", min=0.0, max=360.0, description="largest tumble angle"),
              Param("tumble_time", float, 0.5, unit="s", min=0.0, max=60.0,
                    description="how long to go forward after the turn"))
    action = "tumble"
    decision = "tumble"
    description = "the authors' tumble: coin, U(0, max_angle) at turn_rate, forward tumble_time"

    def on_setup(self) -> None:
        super().on_setup()
        self._rng = self.context.rng("PaperTumble", self.name)

    def plan(self) -> None:
        """Draw the side and the angle, as the authors' script did (side first): turn, then forward."""
        left = self._rng.random() <= 0.5
        angle = self.p.max_angle * self._rng.random()
        rate = math.radians(self.p.turn_rate)
        self.feedback_message = f"turn {'left' if left else 'right'} {angle:.0f} deg"
        self.phase(0, angle / self.p.turn_rate, 0.0, 0.0, rate if left else -rate)
        self.phase(1, self.p.tumble_time, self.p.fwd_velocity, 0.0, 0.0)
        self._count = 2


class PaperAvoid(_Timed):
    """The authors' obstacle avoidance, decided once from the beams at its start.

    The nearest beam (left, front, right, back; the first on a tie) picks the manoeuvre: left:
    strafe right, turn right ``ao_angle``; front: back up, turn left; right: strafe left, turn
    left (strafing at ``strafe_velocity`` for ``strafe_time``); back: nothing but forward. Every
    case ends going forward at ``fwd_velocity`` for ``ao_time``.
    """

    params = (FWD_VELOCITY, MC_TURN_RATE, OBST_THRESHOLD,
              Param("strafe_velocity", float, 0.1, unit="m/s", min=0.0, max=2.0, description="strafe speed"),
              Param("strafe_time", float, 1.0, unit="s", min=0.0, max=60.0, description="how long to strafe"),
              Param("ao_angle", float, 20.0, unit="deg", min=0.0, max=180.0, description="turn after strafing"),
              Param("ao_time", float, 0.5, unit="s", min=0.0, max=60.0,
                    description="how long to go forward at the end"))
    reads = ("ranges",)
    action = "avoid"
    decision = "avoid"
    description = "the authors' avoidance: by the nearest beam, strafe away, turn ao_angle, forward ao_time"

    def plan(self) -> None:
        """The nearest beam's manoeuvre: strafe away, turn, forward (behind: only forward)."""
        ranges = self.bb.ranges
        beam = "left"  # AUTHORS_BEAM_ORDER's first
        nearest = _far(ranges.get(beam))
        for d in AUTHORS_BEAM_ORDER:  # the first of the nearest, as numpy.argmin takes it
            r = _far(ranges.get(d))
            if r < nearest:
                beam, nearest = d, r
        self.feedback_message = f"nearest {beam}"
        v, turn = self.p.strafe_velocity, self.p.ao_angle / self.p.turn_rate
        rate = math.radians(self.p.turn_rate)
        count = 3
        if beam == "left":  # strafe right, turn right
            self.phase(0, self.p.strafe_time, 0.0, -v, 0.0)
            self.phase(1, turn, 0.0, 0.0, -rate)
        elif beam == "front":  # back up, turn left
            self.phase(0, self.p.strafe_time, -v, 0.0, 0.0)
            self.phase(1, turn, 0.0, 0.0, rate)
        elif beam == "right":  # strafe left, turn left
            self.phase(0, self.p.strafe_time, 0.0, v, 0.0)
            self.phase(1, turn, 0.0, 0.0, rate)
        else:  # behind: only forward
            count = 1
        self.phase(count - 1, self.p.ao_time, self.p.fwd_velocity, 0.0, 0.0)
        self._count = count
