"""Behaviours of a swarm (``scenario.drones``): what a drone shares over the radio, and how it uses what the others
shared (docs/swarms.md).

A drone learns of the others only through ``team``, the perception the radio brings (``{drone: {key: value,
'age_s': s}}``, read with ``self.heard(k, key)`` and ``self.heard_age(k)`` so that the C derives), and tells them
only what a behaviour declares in ``shares``. The pose they share is each drone's
own estimate, in the arena's frame (the sim world's; on real drones, a shared positioning system's).
"""

from __future__ import annotations

import math

from bt_seek import TEAM_MAX, Param, SeekBehaviour, Status

from .motion import FWD_VELOCITY
from .strategies import ARRIVE_RADIUS, FitSource, _FlyTo


class ShareBest(SeekBehaviour):
    """Keep this drone's best rise so far (its filtered reading above the lowest it has read, as ``SignalRisen``
    measures it) and where it was, and share them with the team.

    A rise, not the reading itself: each drone's sensor has its own offset and leaves the ground warm (the heat
    model's take-off warmth), so the highest reading of a flight is often its first, at the start; the rise above
    the drone's own lowest is zero there and grows toward the source, and it compares across drones. It succeeds
    every tick it is ticked (bookkeeping, not a check): put it first in a reactive Sequence so that it runs every
    tick that sequence does.
    """

    node_kind = "condition"
    reads = ("signal_filtered", "signal_filtered_min", "pose")
    writes = ("best_rise", "best_x", "best_y")
    shares = ("best_rise", "best_x", "best_y")
    description = "remember the best rise above the lowest reading and where (best_rise, best_x, best_y); share them"

    def on_setup(self) -> None:
        """No best yet."""
        self.bb.best_rise = None
        self.bb.best_x = 0.0
        self.bb.best_y = 0.0

    def update(self) -> Status:
        value, low = self.bb.signal_filtered, self.bb.signal_filtered_min
        if value is not None and low is not None:
            rise = value - low
            if self.bb.best_rise is None or rise > self.bb.best_rise:
                pose = self.bb.pose
                self.bb.best_rise, self.bb.best_x, self.bb.best_y = rise, pose.x, pose.y
        return Status.SUCCESS


class TeamBetter(SeekBehaviour):
    """Succeed when another drone shared a best rise (:class:`ShareBest`) above this drone's own by ``team_margin``, recently enough and far
    enough away to be worth flying to: the shared best, Sniffy Bug's swarm rule. The point to fly to (the best such
    drone's best, the lowest drone number on a tie) goes in ``team_x``, ``team_y``."""

    params = (Param("team_margin", float, 0.5, unit="signal units", min=0.0,
                    description="how far another drone's best rise must be above this drone's own to be joined"),
              Param("max_age", float, 3.0, unit="s", min=0.0, max=3600.0,
                    description="a teammate's packet older than this is not acted on"),
              Param("min_distance", float, 0.4, unit="m", min=0.0, max=100.0,
                    description="a teammate's best closer than this to the drone is not flown to (it is here)"))
    node_kind = "condition"
    reads = ("team", "best_rise", "pose")
    writes = ("team_x", "team_y")
    description = "another drone's shared best rise is above this drone's own by team_margin, fresh and far enough"

    def on_setup(self) -> None:
        """No point to fly to yet."""
        self.bb.team_x = 0.0
        self.bb.team_y = 0.0

    def update(self) -> Status:
        own = self.bb.best_rise
        pose = self.bb.pose
        who, best, bx, by = -1, 0.0, 0.0, 0.0
        for k in range(TEAM_MAX):  # the lowest drone number first: on a tie it stays chosen
            age = self.heard_age(k)
            value = self.heard(k, "best_rise")
            x = self.heard(k, "best_x")
            y = self.heard(k, "best_y")
            if age is not None and value is not None and x is not None and y is not None and age <= self.p.max_age:
                if own is None or value > own + self.p.team_margin:
                    if math.hypot(x - pose.x, y - pose.y) >= self.p.min_distance:
                        if who < 0 or value > best:
                            who, best, bx, by = k, value, x, y
        if who < 0:
            return Status.FAILURE
        self.bb.team_x, self.bb.team_y = bx, by
        self.feedback_message = f"drone {who}'s best {best:.4g}"
        return Status.SUCCESS


class JoinTeamBest(_FlyTo):
    """Fly straight to the point :class:`TeamBetter` chose (``team_x``, ``team_y``) at ``fwd_velocity``, keeping the
    heading; succeed, hovering, within ``arrive_radius``, or after twice the time the flight should take plus 1 s."""

    params = (FWD_VELOCITY, ARRIVE_RADIUS)
    reads = ("pose", "team_x", "team_y")
    action = "join"
    action_colour = "#fb8072"
    decision = "join"
    description = "fly to the teammate's best point chosen by TeamBetter (team_x, team_y), then hover"

    def initialise(self) -> None:
        pose = self.bb.pose
        self.start_flight(self.bb.team_x - pose.x, self.bb.team_y - pose.y)

    def update(self) -> Status:
        pose = self.bb.pose
        return self.fly(self.bb.team_x - pose.x, self.bb.team_y - pose.y)


class SharePlace(SeekBehaviour):
    """Share where this drone is now (``place_x``, ``place_y``: its pose's estimate), so that the team can keep apart
    (:class:`TeamTooClose`). It succeeds every tick it is ticked (bookkeeping, not a check): put it first in a
    reactive Sequence."""

    node_kind = "condition"
    reads = ("pose",)
    writes = ("place_x", "place_y")
    shares = ("place_x", "place_y")
    description = "share where this drone is (place_x, place_y)"

    def on_setup(self) -> None:
        """Nowhere shared yet."""
        self.bb.place_x = 0.0
        self.bb.place_y = 0.0

    def update(self) -> Status:
        pose = self.bb.pose
        self.bb.place_x, self.bb.place_y = pose.x, pose.y
        return Status.SUCCESS


class TeamTooClose(SeekBehaviour):
    """Succeed when a teammate's shared place (:class:`SharePlace`), recent enough, is closer than ``spacing``: two
    drones on the same ground search it twice, and meet. The point to move to, ``spacing`` from this drone straight
    away from the nearest such teammate (along +x on a tie of places), goes in ``apart_x``, ``apart_y``: the two are
    then about their distance plus ``spacing`` apart, beyond it. The drone keeps its own heading
    (:class:`MoveApart`)."""

    params = (Param("spacing", float, 0.5, unit="m", min=0.0, max=100.0,
                    description="a teammate closer than this is moved away from, this far"),
              Param("max_age", float, 3.0, unit="s", min=0.0, max=3600.0,
                    description="a teammate's packet older than this is not acted on"))
    node_kind = "condition"
    reads = ("team", "pose")
    writes = ("apart_x", "apart_y")
    description = "a teammate's fresh shared place is closer than spacing; the point away from it in apart_x, apart_y"

    def on_setup(self) -> None:
        """Nowhere to move to yet."""
        self.bb.apart_x = 0.0
        self.bb.apart_y = 0.0

    def update(self) -> Status:
        pose = self.bb.pose
        who, near, nx, ny = -1, 0.0, 0.0, 0.0
        for k in range(TEAM_MAX):  # the lowest drone number first: on a tie it stays the nearest
            age = self.heard_age(k)
            x = self.heard(k, "place_x")
            y = self.heard(k, "place_y")
            if age is not None and x is not None and y is not None and age <= self.p.max_age:
                d = math.hypot(pose.x - x, pose.y - y)
                if d < self.p.spacing and (who < 0 or d < near):
                    who, near, nx, ny = k, d, x, y
        if who < 0:
            return Status.FAILURE
        ux, uy = 1.0, 0.0
        if near > 1e-9:
            ux, uy = (pose.x - nx) / near, (pose.y - ny) / near
        self.bb.apart_x, self.bb.apart_y = pose.x + ux * self.p.spacing, pose.y + uy * self.p.spacing
        self.feedback_message = f"drone {who} {near:.2f} m away"
        return Status.SUCCESS


class MoveApart(_FlyTo):
    """Fly straight to the point :class:`TeamTooClose` chose (``apart_x``, ``apart_y``) at ``fwd_velocity``, keeping
    the heading; succeed, hovering, within ``arrive_radius``, or after twice the time the flight should take plus
    1 s."""

    params = (FWD_VELOCITY, ARRIVE_RADIUS)
    reads = ("pose", "apart_x", "apart_y")
    action = "apart"
    action_colour = "#bc80bd"
    decision = "apart"
    description = "fly away from the teammate TeamTooClose found, to apart_x, apart_y, then hover"

    def initialise(self) -> None:
        pose = self.bb.pose
        self.start_flight(self.bb.apart_x - pose.x, self.bb.apart_y - pose.y)

    def update(self) -> Status:
        pose = self.bb.pose
        return self.fly(self.bb.apart_x - pose.x, self.bb.apart_y - pose.y)


class ShareReading(SeekBehaviour):
    """Share this drone's latest reading, where it was read and its number (``reading``, ``reading_x``,
    ``reading_y``, ``reading_seq``), so that the team fits the source from every drone's readings
    (:class:`FitSourceTeam`). It succeeds every tick it is ticked (bookkeeping, not a check): put it first in a
    reactive Sequence, before the fit."""

    node_kind = "condition"
    reads = ("signal", "signal_seq", "pose")
    writes = ("reading", "reading_x", "reading_y", "reading_seq")
    shares = ("reading", "reading_x", "reading_y", "reading_seq")
    description = "share the latest reading, where it was read and its number (reading, reading_x/_y, reading_seq)"

    def on_setup(self) -> None:
        """No reading yet."""
        self.bb.reading = None
        self.bb.reading_x = 0.0
        self.bb.reading_y = 0.0
        self.bb.reading_seq = None

    def update(self) -> Status:
        value = self.bb.signal
        seq = self.bb.signal_seq
        if value is not None and (self.bb.reading_seq is None or seq != self.bb.reading_seq):
            pose = self.bb.pose
            self.bb.reading, self.bb.reading_x, self.bb.reading_y = value, pose.x, pose.y
            self.bb.reading_seq = seq
        return Status.SUCCESS


class FitSourceTeam(FitSource):
    """:class:`FitSource` over the team: this drone's readings and every teammate's (:class:`ShareReading`), each
    once, go into one fit of the field's shape, so that the estimate has readings from as many places as the team
    has drones. A teammate's reading joins once this drone has read its own first (the grid is centred there); one
    lost on the radio is not seen. The offset is one for all: the drones read one field, with sensors alike."""

    reads = ("signal", "signal_seq", "pose", "team")
    arrays = {**FitSource.arrays, "_heard_seq": TEAM_MAX}
    description = "fit the field's shape to this drone's and its teammates' shared readings; the best cell is the estimate"

    def on_setup(self) -> None:
        """No estimate yet, and no teammate's reading seen."""
        super().on_setup()
        self._heard_seq = [-1.0] * TEAM_MAX

    def update(self) -> Status:
        super().update()
        added = False
        if self._n > 0:  # the grid is centred where this drone's first reading is
            for k in range(TEAM_MAX):
                seq = self.heard(k, "reading_seq")
                value = self.heard(k, "reading")
                x = self.heard(k, "reading_x")
                y = self.heard(k, "reading_y")
                if seq is not None and value is not None and x is not None and y is not None:
                    if seq != self._heard_seq[k]:
                        self._heard_seq[k] = seq
                        self._add(value, x, y)
                        added = True
        if added and self._n >= self.p.min_samples:
            self._fit()
        return Status.SUCCESS
