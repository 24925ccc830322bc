"""What every service of the peer shares: the firmware's timeouts and limits, the bounds on what it
keeps, the records of setpoints and events, and the checks on values a packet carries."""

from __future__ import annotations

import math
from dataclasses import dataclass

from .. import crtp

SETPOINT_LEVEL_S = 0.5  # firmware COMMANDER_WDT_TIMEOUT_STABILIZE
SETPOINT_CUT_S = 2.0  # firmware COMMANDER_WDT_TIMEOUT_SHUTDOWN
CLIMB_RATE = 1.0  # m/s the simulated height follows a hover setpoint's height at (at most)
PHYSICS_PERIOD = 0.005  # s between world updates
FULL_VBAT, EMPTY_VBAT = 4.15, 3.0
RANGE_NONE_MM = 8191  # what an out-of-range beam reads; cflib's Multiranger maps >= 8000 to None
#: stabilizer.thrust while flying: about what a Crazyflie 2.1 with three decks needs to hover
HOVER_THRUST = 40000.0
#: kalman.var*: the settled value, the value just after a reset, and how fast it falls (m^2, m^2, s)
VARIANCE_SETTLED, VARIANCE_RESET, VARIANCE_TAU_S = 1e-4, 0.5, 0.2
#: the firmware's default attitude and rate PID gains (platform_defaults.h): axis -> (kp, ki, kd, kff)
PID_DEFAULTS = {
    "pid_attitude": {"roll": (6.0, 3.0, 0.0, 0.0), "pitch": (6.0, 3.0, 0.0, 0.0), "yaw": (6.0, 1.0, 0.35, 0.0)},
    "pid_rate": {"roll": (250.0, 500.0, 2.5, 0.0), "pitch": (250.0, 500.0, 2.5, 0.0), "yaw": (120.0, 16.7, 0.0, 0.0)},
}
#: the position controller's groups (position_controller_pid.c) at the Crazyflie 2's defaults
#: (platform_defaults_cf2.h): (type, value); posCtlPid's x/y gains and velocity limits steer position setpoints
POSITION_CONTROLLER = {
    "velCtlPid": {f"{a}K{k}": ("float", v) for a, gains in (("vx", (25.0, 1.0, 0.0, 0.0)), ("vy", (25.0, 1.0, 0.0, 0.0)),
                                                           ("vz", (25.0, 15.0, 0.0, 0.0)))
                  for k, v in zip(("p", "i", "d", "FF"), gains)},
    "posCtlPid": {**{f"{a}K{k}": ("float", v) for a, gains in (("x", (2.0, 0.0, 0.0, 0.0)), ("y", (2.0, 0.0, 0.0, 0.0)),
                                                              ("z", (2.0, 0.5, 0.0, 0.0)))
                    for k, v in zip(("p", "i", "d", "ff"), gains)},
                  "thrustBase": ("uint16_t", 36000), "thrustMin": ("uint16_t", 20000), "rLimit": ("float", 20.0),
                  "pLimit": ("float", 20.0), "xVelMax": ("float", 1.0), "yVelMax": ("float", 1.0),
                  "zVelMax": ("float", 1.0)},
}
#: the values a client may write to each writable parameter that is not a flag: a drone's controller has a
#: working range, and a value outside it (a negative speed limit, a gain of 1e30) is refused and the value kept,
#: as the firmware's own bounds checks would, rather than flown. Prefix match on ``group.name``.
PARAM_LIMITS: dict[str, tuple[float, float]] = {
    "stabilizer.estimator": (0, 3), "stabilizer.controller": (0, 4), "kalman.resetEstimation": (0, 1),
    "commander.enHighLevel": (0, 1), "motorPowerSet.enable": (0, 1), "motion.disable": (0, 1),
    "pid_attitude.": (0.0, 10_000.0), "pid_rate.": (0.0, 10_000.0), "velCtlPid.": (0.0, 10_000.0),
    "posCtlPid.xK": (0.0, 100.0), "posCtlPid.yK": (0.0, 100.0), "posCtlPid.zK": (0.0, 100.0),
    "posCtlPid.xVelMax": (0.0, 10.0), "posCtlPid.yVelMax": (0.0, 10.0), "posCtlPid.zVelMax": (0.0, 10.0),
    "posCtlPid.rLimit": (0.0, 90.0), "posCtlPid.pLimit": (0.0, 90.0),
    "hlCommander.vtoff": (0.01, 5.0), "hlCommander.vland": (0.01, 5.0),
}


def param_limits(full: str) -> tuple[float, float] | None:
    """The range :data:`PARAM_LIMITS` gives the parameter ``group.name``, or ``None`` (its C type's)."""
    return next((r for prefix, r in PARAM_LIMITS.items() if full == prefix or (prefix.endswith((".", "K"))
                                                                              and full.startswith(prefix))), None)


# -- the peer as a network service: what it accepts and how much it keeps
MAX_DATAGRAM = 1 + crtp.MAX_PAYLOAD  # a CRTP packet over UDP: a header byte and at most 30 bytes of payload
MAX_VELOCITY = 1.0  # m/s: hover setpoints are clamped to the firmware position controller's xVelMax/yVelMax
MAX_YAW_RATE = 720.0  # deg/s: clamped (the firmware's rate controller saturates well before)
YAW_GAIN = 6.0  # 1/s: the attitude controller's yaw gain (pid_attitude.yaw_kp)
MAX_HEIGHT = 3.0  # m: a hover height above this is clamped (the Flow deck measures up to about 4 m)
CLIENT_IDLE_S = 2.0  # another address may take over once the client has sent nothing for this long
KEEP_SETPOINTS = 100_000  # the most recent setpoints kept for the record (about 8 MB); older ones are counted
KEEP_EVENTS = 10_000  # likewise for events (a malformed packet is an event once per kind, then a count)


@dataclass
class Faults:
    """What can go wrong, for tests. Times are seconds after the first take-off."""

    loss: float = 0.0  # probability each packet, either way, is lost once flying (see _lossy)
    latency_ms: float = 0.0  # added one-way delay, each way
    silent_after: float | None = None  # stop transmitting (still receives and flies)
    die_after: float | None = None  # close the socket and stop
    low_battery_after: float | None = None  # battery drops to 2.9 V
    sensor_stall_after: float | None = None  # the sensor deck's log block stops
    missing_decks: tuple[str, ...] = ()  # deck parameters that read 0 (e.g. deck.bcFlow2)


@dataclass(slots=True)
class Setpoint:
    """A setpoint the peer received, at its clock's time (for the record and the tests)."""
    t: float
    kind: str  # hover | position (vx, vy: the commanded body velocity) | stop | notify_stop | velocity_world | rpyt
    vx: float = 0.0
    vy: float = 0.0
    yaw_rate: float = 0.0  # deg/s, counter-clockwise positive (as MotionCommander sends it)
    z: float = 0.0


@dataclass(slots=True)
class PeerEvent:
    """Something that happened at the peer: a client, a take-off, a watchdog, a fault, a crash."""
    t: float
    kind: str
    detail: str = ""


#: how many kinds of unserved or unparsable packet the peer reports as they come (all are counted)
WARN_KINDS = 20
#: CRTP ports by number, as the firmware names them, for the peer's warnings
PORT_NAMES = {0: "console", 2: "parameters", 3: "commander", 4: "memory", 5: "logging", 6: "localization",
              7: "generic commander", 8: "high-level commander", 9: "supervisor", 13: "platform", 15: "link control"}


class PacketRefused(Exception):
    """A packet the peer does not accept (not fatal: it is counted as malformed)."""


def finite(*values: float) -> tuple[float, ...]:
    """The values, if every one is a finite number; else the packet that carried them is refused."""
    if not all(math.isfinite(v) for v in values):
        raise PacketRefused("a value that is not finite")
    return values


def clamp(v: float, limit: float) -> float:
    """``v`` within ``-limit`` and ``limit``."""
    return min(max(v, -limit), limit)


def flight_height(z: float) -> float:
    """A commanded height, within what the simulated drone flies (0 to MAX_HEIGHT)."""
    return min(max(z, 0.0), MAX_HEIGHT)
