"""The Crazyflie's high-level commander (CRTP port 8) as cfsim serves it: the packets, and the planned paths.

The firmware's commander (crtp_commander_high_level.c, planner.c) turns take-off, land and go-to
commands into smooth paths the position controller follows. cfsim plans the same paths: from the
current goal to the new one in the given time, with zero velocity, acceleration and jerk at both
ends (the 7th-degree polynomial the firmware solves from hover), and flies the simulated drone
along them by velocity commands with position feedback. Trajectories uploaded to memory and
spirals are not simulated: the peer says so once, and the drone keeps its current plan.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass

# command numbers (the first payload byte), as in the firmware's crtp_commander_high_level.c
SET_GROUP_MASK, TAKEOFF, LAND, STOP, GO_TO, START_TRAJECTORY, DEFINE_TRAJECTORY = 0, 1, 2, 3, 4, 5, 6
TAKEOFF_2, LAND_2, TAKEOFF_WITH_VELOCITY, LAND_WITH_VELOCITY, SPIRAL, GO_TO_2, START_TRAJECTORY_2 = \
    7, 8, 9, 10, 11, 12, 13
ALL_GROUPS = 0
NAMES = {SET_GROUP_MASK: "set_group_mask", TAKEOFF: "takeoff", LAND: "land", STOP: "stop", GO_TO: "go_to",
         START_TRAJECTORY: "start_trajectory", DEFINE_TRAJECTORY: "define_trajectory", TAKEOFF_2: "takeoff",
         LAND_2: "land", TAKEOFF_WITH_VELOCITY: "takeoff_with_velocity", LAND_WITH_VELOCITY: "land_with_velocity",
         SPIRAL: "spiral", GO_TO_2: "go_to", START_TRAJECTORY_2: "start_trajectory"}
NOT_SIMULATED = (START_TRAJECTORY, DEFINE_TRAJECTORY, TAKEOFF_WITH_VELOCITY, LAND_WITH_VELOCITY, SPIRAL,
                 START_TRAJECTORY_2)
MAX_DURATION = 3600.0  # s: a longer (or non-positive) duration is refused
FEEDBACK = 1.0  # 1/s: how hard the velocity commands pull the drone back onto the planned path
LAG = 0.3  # s: the velocity response the commands lead by (the sim world's velocity_tau, its default)


class Refused(Exception):
    """A high-level packet the peer does not accept, with why (the peer counts it and says so once)."""


@dataclass(slots=True)
class Command:
    """One decoded high-level command. ``x, y, z, yaw`` are the target (yaw in radians); ``relative`` is
    go-to's flag; ``current_yaw`` is take-off's and land's "keep the current heading"."""
    kind: str
    group_mask: int
    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    yaw: float = 0.0
    duration: float = 0.0
    relative: bool = False
    current_yaw: bool = False


def decode(payload: bytes) -> Command:
    """The command in a port-8 payload; :class:`Refused` for a command that is not simulated or malformed."""
    if not payload:
        raise Refused("an empty high-level packet")
    cmd = payload[0]
    if cmd in NOT_SIMULATED:
        raise Refused(f"high-level {NAMES[cmd]} (not simulated)")
    if cmd == SET_GROUP_MASK:
        return Command("set_group_mask", payload[1])
    if cmd == STOP:
        return Command("stop", payload[1])
    if cmd in (TAKEOFF_2, LAND_2):
        mask, height, yaw, current, duration = struct.unpack("<BffBf", payload[1:15])
        return _checked(Command("takeoff" if cmd == TAKEOFF_2 else "land", mask, z=height, yaw=yaw,
                                duration=duration, current_yaw=bool(current)))
    if cmd in (TAKEOFF, LAND):  # the deprecated forms: height, yaw, duration
        mask, height, yaw, duration = struct.unpack("<Bfff", payload[1:14])
        return _checked(Command("takeoff" if cmd == TAKEOFF else "land", mask, z=height, yaw=yaw, duration=duration))
    if cmd == GO_TO:
        mask, relative, x, y, z, yaw, duration = struct.unpack("<BBfffff", payload[1:23])
        return _checked(Command("go_to", mask, x, y, z, yaw, duration, relative=bool(relative)))
    if cmd == GO_TO_2:  # the linear flag is accepted; the path is the smooth one either way
        mask, relative, _linear, x, y, z, yaw, duration = struct.unpack("<BBBfffff", payload[1:24])
        return _checked(Command("go_to", mask, x, y, z, yaw, duration, relative=bool(relative)))
    raise Refused(f"high-level command {cmd} (unknown)")


def _checked(c: Command) -> Command:
    if not all(math.isfinite(v) for v in (c.x, c.y, c.z, c.yaw, c.duration)):
        raise Refused(f"high-level {c.kind} with a value that is not finite")
    if not 0.0 < c.duration <= MAX_DURATION:
        raise Refused(f"high-level {c.kind} with a duration of {c.duration:g} s (0 < duration <= {MAX_DURATION:g})")
    return c


def in_group(command_mask: int, drone_mask: int) -> bool:
    """Whether a command addressed to ``command_mask`` applies to a drone in ``drone_mask`` (as the firmware)."""
    return command_mask == ALL_GROUPS or (command_mask & drone_mask) != 0


def smooth(tau: float) -> tuple[float, float, float]:
    """The share of the way done at ``tau`` (0..1 of the duration), and its first and second derivatives per
    unit ``tau``: the 7th-degree step with zero velocity, acceleration and jerk at both ends."""
    tau = min(max(tau, 0.0), 1.0)
    s = tau ** 4 * (35 - 84 * tau + 70 * tau ** 2 - 20 * tau ** 3)
    ds = 140 * tau ** 3 * (1 - tau) ** 3
    dds = 420 * tau ** 2 * (1 - tau) ** 2 * (1 - 2 * tau)
    return s, ds, dds


@dataclass(slots=True)
class Plan:
    """A planned path from ``start`` to ``goal`` ((x, y, z, yaw), yaw in radians) over ``duration`` from ``t0``."""
    kind: str
    t0: float
    duration: float
    start: tuple[float, float, float, float]
    goal: tuple[float, float, float, float]

    def at(self, t: float) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        """The planned (x, y, z, yaw), its velocity and its acceleration at time ``t`` (held at the goal after
        the end)."""
        s, ds, dds = smooth((t - self.t0) / self.duration)
        d = [g - a for a, g in zip(self.start, self.goal)]
        d[3] = wrap(d[3])
        pos = tuple(a + s * k for a, k in zip(self.start, d))
        vel = tuple(ds * k / self.duration for k in d)
        acc = tuple(dds * k / self.duration ** 2 for k in d)
        return pos, vel, acc

    def finished(self, t: float) -> bool:
        """Whether the path's time is over (the drone holds the goal)."""
        return t >= self.t0 + self.duration


def wrap(a: float) -> float:
    """An angle (rad) brought into (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


def to_body(wx: float, wy: float, yaw: float) -> tuple[float, float]:
    """A velocity in the estimator's frame turned into the body frame of a drone heading ``yaw`` (rad)."""
    c, s = math.cos(yaw), math.sin(yaw)
    return c * wx + s * wy, -s * wx + c * wy


def clamp_speed(wx: float, wy: float, limit: float) -> tuple[float, float]:
    """The velocity scaled down to ``limit`` m/s if it is faster."""
    speed = math.hypot(wx, wy)
    return (wx * limit / speed, wy * limit / speed) if speed > limit else (wx, wy)


def follow(plan: Plan, t: float, estimate: tuple[float, float, float, float],
           max_velocity: float, max_yaw_rate_deg: float) -> tuple[float, float, float]:
    """Body-frame velocity (m/s) and yaw rate (deg/s) that keep a drone at ``estimate`` (x, y, z, yaw in degrees,
    the estimator's frame) on ``plan`` at time ``t``: the plan's velocity, led by the drone's response lag,
    plus a pull back onto the path (critically damped with that lag, so it does not overshoot)."""
    (px, py, _, pyaw), (vx, vy, _, vyaw), (ax, ay, _, _) = plan.at(t)
    ex, ey, _, eyaw_deg = estimate
    eyaw = math.radians(eyaw_deg)
    wx, wy = clamp_speed(vx + LAG * ax + FEEDBACK * (px - ex), vy + LAG * ay + FEEDBACK * (py - ey), max_velocity)
    bx, by = to_body(wx, wy, eyaw)
    yaw_rate = math.degrees(vyaw + FEEDBACK * wrap(pyaw - eyaw))
    return bx, by, min(max(yaw_rate, -max_yaw_rate_deg), max_yaw_rate_deg)
