"""A simulated Crazyflie 2.1 that speaks CRTP over UDP: ``bt-seek cfsim``.

Behind the socket is the tree file's simulated world (the ``sim`` world, found
through the registry like any other) carrying the tree's sensor deck. cflib's
``udp://`` driver sends one CRTP packet per datagram, so the real, unmodified
cflib connects to it as to a drone: link and platform services, log and
parameter tables of contents (v2), parameter read and write, log blocks at their
periods, no memories, supervisor state, commander setpoints and ping.

It behaves like the firmware where a client's safety depends on it:

- hover setpoints move the drone; with no setpoint for 500 ms it levels and
  hovers, with none for 2 s it cuts the motors (a crash, which stays until a
  supervisor recovery request);
- taking off needs a fresh setpoint stream (two setpoints within 500 ms), not a
  stray packet;
- a stop setpoint in the air cuts the motors (a fall, unless it is nearly down).

Faults can be injected for tests: packet loss, added latency, going silent
(still listening), dying (the socket closes), a low battery, a sensor deck that
stops reporting, and missing decks.

Time comes from an injected clock. :meth:`CrazyfliePeer.serve` needs the wall clock
(:class:`bt_seek.WallClock`, the default), because cflib on the other side runs in real
time; everything else -- the packet handlers, the firmware's watchdog, the faults, the
physics -- reads only ``self.clock``, so tests drive :meth:`CrazyfliePeer.handle` and
:meth:`CrazyfliePeer.step` on a :class:`bt_seek.SimClock` and check the firmware's timeouts
exactly, whatever the machine's load.
"""

from __future__ import annotations

import heapq
import math
from collections import deque
import select
import socket
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bt_seek import (RANGE_DIRECTIONS, BtSeekError, Clock, LogBinding, WallClock, World, load_tree_file, make_sensor, make_world,
                     write_atomic)

from . import crtp, highlevel, memory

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


class CrazyfliePeer:
    """A CRTP peer on ``host:port`` (port 0 picks a free one) in front of a simulated world.

    Args:
        world: a simulated world (normally the tree file's ``sim`` world).
        binding: the sensor deck's log variable and deck parameter.
        sensor_rate_hz: the deck's log rate.
        clock: the peer's clock (default: the wall clock, which :meth:`serve` needs).
    """

    def __init__(self, world: World, binding: LogBinding, *, sensor_rate_hz: float, host: str = "127.0.0.1",
                 port: int = 19850, seed: int = 0, faults: Faults | None = None,
                 battery_life: float = 420.0, clock: Clock | None = None, require_arming: bool = False) -> None:
        self.world = world
        self.binding = binding
        self.decks = ["deck.bcFlow2", "deck.bcMultiranger"] + ([binding.deck] if binding.deck else [])
        for name in (faults.missing_decks if faults else ()):
            if name not in self.decks:
                raise BtSeekError(f"--no-deck {name}: this drone has no such deck", choices=self.decks, wrong=name)
        self.sensor_rate_hz = sensor_rate_hz
        self.faults = faults or Faults()
        self.battery_life = battery_life
        self.rng = np.random.default_rng(seed)
        self.seed = seed
        self.clock = clock if clock is not None else WallClock()
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.bind((host, port))
        except OSError as exc:
            self.sock.close()
            raise BtSeekError(f"cfsim: cannot serve on {host}:{port}: {exc.strerror or exc}") from None
        self.sock.setblocking(False)
        self.host, self.port = self.sock.getsockname()[:2]
        #: called with one line for the first packet of each kind the peer does not serve or cannot
        #: parse (cfsim prints it on stderr), for at most WARN_KINDS kinds; all are counted
        self.warn: Any = None
        self.client: tuple[str, int] | None = None
        self._out: list[tuple[float, int, bytes]] = []  # delayed datagrams (due, order, bytes)
        self._in: list[tuple[float, int, bytes, Any]] = []
        self._order = 0
        self.stopped = False
        self.dead = False
        self.silent = False
        # flight state
        self.crashed = False
        self.take_offs = 0
        self.first_take_off: float | None = None
        self.flight_time = 0.0
        self._last_sp: Setpoint | None = None
        self._sp_stream = 0
        self._levelled = False
        self._z_target = 0.0
        self._stopped_motors = False
        # the supervisor: a Crazyflie 2.1 arms itself (auto arming, the firmware's default for it);
        # with require_arming (CONFIG_MOTORS_REQUIRE_ARMING, as on a brushless drone) a client must arm it
        self.require_arming = require_arming
        self.armed = not require_arming
        # the high-level commander: the plan it flies (None: idle) and the drone's group mask
        self._plan: highlevel.Plan | None = None
        self._position_target = (0.0, 0.0, 0.0, 0.0)  # the last position setpoint (x, y, z, yaw in degrees)
        self.hl_commands: dict[str, int] = {}
        self.setpoints: deque[Setpoint] = deque(maxlen=KEEP_SETPOINTS)
        self.setpoints_total = 0
        self.events: deque[PeerEvent] = deque(maxlen=KEEP_EVENTS)
        self.events_total = 0
        self.bad_packets: dict[str, int] = {}  # kind -> count; the first of each kind is also an event
        self.refused_packets = 0  # from an address other than the client's
        self.packets_in = 0
        self.packets_out = 0
        self.dropped = 0
        self.last_packet_in: float | None = None
        self._origin = (0.0, 0.0, 0.0)
        self._reset_origin()
        self._reset_at = self.clock.now()  # the Kalman filter's variances settle after a reset
        self.vbat = FULL_VBAT
        self._sensor_stalled = False
        self._battery_failed = False
        self._blocks: dict[int, crtp.LogBlock] = {}
        self._log_vars = self._make_log_table()
        self._params = self._make_param_table()
        self._param_by_name = {p.full: p for p in self._params}
        self._deck_memory = self._make_deck_memory()
        self._t_phys = 0.0
        self._handlers = {
            crtp.LINKCTRL: self._linkctrl, crtp.PLATFORM: self._platform, crtp.LOGGING: self._logging,
            crtp.PARAM: self._param, crtp.MEM: self._mem, crtp.COMMANDER_GENERIC: self._commander_generic,
            crtp.COMMANDER: self._commander_rpyt, crtp.SUPERVISOR: self._supervisor,
            crtp.SETPOINT_HL: self._high_level,
        }

    # -- tables ------------------------------------------------------------
    def _make_log_table(self) -> list[crtp.LogVar]:
        w = self.world

        def est(i: int):
            return lambda: self._estimate()[i]

        def rng(d: str):
            def read() -> float:
                r = w.ranges().get(d)
                return RANGE_NONE_MM if r is None else min(r * 1000.0, 65535)
            return read

        def signal() -> float:
            s = w.signal()
            if s is None:
                return math.nan
            return s.value / self.binding.scale

        v = [
            crtp.LogVar("stateEstimate", "x", "float", est(0)),
            crtp.LogVar("stateEstimate", "y", "float", est(1)),
            crtp.LogVar("stateEstimate", "z", "float", est(2)),
            crtp.LogVar("stateEstimate", "yaw", "float", est(3)),
            crtp.LogVar("stabilizer", "roll", "float", lambda: 0.0),
            crtp.LogVar("stabilizer", "pitch", "float", lambda: 0.0),
            crtp.LogVar("stabilizer", "yaw", "float", est(3)),
            crtp.LogVar("pm", "vbat", "float", lambda: self.vbat),
            crtp.LogVar("pm", "batteryLevel", "uint8_t",
                        lambda: 100 * (self.vbat - EMPTY_VBAT) / (FULL_VBAT - EMPTY_VBAT)),
            crtp.LogVar("pm", "state", "int8_t", lambda: 3 if self.vbat < 3.2 else 0),
            *(crtp.LogVar("range", d, "uint16_t", rng(d)) for d in RANGE_DIRECTIONS),
            crtp.LogVar("range", "zrange", "uint16_t", lambda: self.world.pose().z * 1000.0),
            crtp.LogVar("supervisor", "info", "uint16_t", lambda: self.supervisor_bits()),
            crtp.LogVar("stabilizer", "thrust", "float", lambda: 0.0 if self.world.landed else HOVER_THRUST),
            crtp.LogVar("stateEstimate", "roll", "float", lambda: 0.0),  # the simulated drone flies level
            crtp.LogVar("stateEstimate", "pitch", "float", lambda: 0.0),
            # the motors' PWM (motors.c): the hover thrust on each while flying
            *(crtp.LogVar("motor", f"m{i}", "uint16_t", self._thrust) for i in range(1, 5)),
            # the PID controller's commands (controller_pid.c): level flight at the hover thrust
            crtp.LogVar("controller", "cmd_thrust", "float", self._thrust),
            *(crtp.LogVar("controller", n, "float", lambda: 0.0)
              for n in ("cmd_roll", "cmd_pitch", "cmd_yaw", "r_roll", "r_pitch", "r_yaw", "roll", "pitch")),
            crtp.LogVar("controller", "accelz", "float", lambda: 1.0),
            crtp.LogVar("controller", "actuatorThrust", "float", self._thrust),
            crtp.LogVar("controller", "yaw", "float", est(3)),
            # the Flow deck's sensor (flowdeck_v1v2.c): motion seen while airborne; the raw flow is not simulated
            crtp.LogVar("motion", "motion", "uint8_t", lambda: 0 if self.world.landed else 0xB0),
            crtp.LogVar("motion", "deltaX", "int16_t", lambda: 0.0),
            crtp.LogVar("motion", "deltaY", "int16_t", lambda: 0.0),
            crtp.LogVar("motion", "shutter", "uint16_t", lambda: 1000.0),
            crtp.LogVar("motion", "squal", "uint8_t", lambda: 0 if self.world.landed else 100),
            crtp.LogVar("motion", "outlierCount", "uint8_t", lambda: 0.0),
            crtp.LogVar("motion", "std", "float", lambda: 2.0),
            # the Kalman estimator's group (estimator_kalman.c): the state is the estimate above; the
            # variances fall after a reset as the Flow deck's do, so cflib's reset_estimator() returns
            crtp.LogVar("kalman", "stateX", "float", est(0)),
            crtp.LogVar("kalman", "stateY", "float", est(1)),
            crtp.LogVar("kalman", "stateZ", "float", est(2)),
            *(crtp.LogVar("kalman", f"var{v}", "float", self._variance) for v in ("X", "Y", "Z", "PX", "PY", "PZ")),
            crtp.LogVar("kalman", "q0", "float", lambda: math.cos(math.radians(self._estimate()[3]) / 2)),
            crtp.LogVar("kalman", "q3", "float", lambda: math.sin(math.radians(self._estimate()[3]) / 2)),
        ]
        group, name = self.binding.variable.split(".", 1)
        v.append(crtp.LogVar(group, name, self.binding.ctype, signal))
        return v

    def _make_param_table(self) -> list[crtp.ParamVar]:
        p = [crtp.ParamVar(*d.split(".", 1), "uint8_t", 0 if d in self.faults.missing_decks else 1, read_only=True)
             for d in self.decks]
        p += [
            crtp.ParamVar("kalman", "resetEstimation", "uint8_t", 0, on_write=self._on_reset_estimation),
            crtp.ParamVar("stabilizer", "estimator", "uint8_t", 2),
            crtp.ParamVar("stabilizer", "controller", "uint8_t", 1),
            crtp.ParamVar("commander", "enHighLevel", "uint8_t", 0),
            crtp.ParamVar("motorPowerSet", "enable", "uint8_t", 0),
            crtp.ParamVar("cfsim", "seed", "uint32_t", self.seed & 0xFFFFFFFF, read_only=True),
            # the CPU group (platform.c): flash size in kB and the unique id, read-only
            crtp.ParamVar("cpu", "flash", "uint16_t", 1024, read_only=True),
            *(crtp.ParamVar("cpu", f"id{i}", "uint32_t", (self.seed * 2654435761 + i) & 0xFFFFFFFF, read_only=True)
              for i in range(3)),
        ]
        # the attitude and rate PID gains (attitude_pid_controller.c), at the firmware's defaults; the
        # simulated drone's response does not depend on them
        for group, gains in PID_DEFAULTS.items():
            p += [crtp.ParamVar(group, f"{axis}_{k}", "float", value)
                  for axis, row in gains.items() for k, value in zip(("kp", "ki", "kd", "kff"), row)]
        for group, entries in POSITION_CONTROLLER.items():
            p += [crtp.ParamVar(group, name, ctype, value) for name, (ctype, value) in entries.items()]
        # the high-level commander's (crtp_commander_high_level.c): default take-off and landing speeds, and the
        # group mask that set_group_mask sets too; the Flow deck's switch for the estimator
        p += [crtp.ParamVar("hlCommander", "vtoff", "float", 0.5), crtp.ParamVar("hlCommander", "vland", "float", 0.5),
              crtp.ParamVar("hlCommander", "groupmask", "uint8_t", 0),
              crtp.ParamVar("motion", "disable", "uint8_t", 0)]
        return p

    def _thrust(self) -> float:
        return 0.0 if self.world.landed or self.crashed else HOVER_THRUST

    def param(self, name: str) -> float:
        """The current value of the parameter ``group.name`` (as a client last set it)."""
        return self._param_by_name[name].value

    def _variance(self) -> float:
        """A position variance of the estimator: large after a reset, settled within about 1.5 s."""
        return VARIANCE_SETTLED + VARIANCE_RESET * math.exp(-(self.clock.now() - self._reset_at) / VARIANCE_TAU_S)

    def _on_reset_estimation(self, value: float) -> None:
        if value:
            self._reset_at = self.clock.now()
            self._reset_origin()
            self.event(self.clock.now(), "estimator reset")

    def _reset_origin(self) -> None:
        truth = self.world.ground_truth()
        if truth is not None:
            self._origin = (truth.x, truth.y, truth.yaw)
        else:
            p = self.world.pose()
            self._origin = (p.x, p.y, p.yaw)

    def _estimate(self) -> tuple[float, float, float, float]:
        """The flow deck's estimate: position and heading from where the estimator was last reset."""
        p = self.world.pose()
        x0, y0, yaw0 = self._origin
        c, s = math.cos(-yaw0), math.sin(-yaw0)
        dx, dy = p.x - x0, p.y - y0
        yaw = math.degrees(math.atan2(math.sin(p.yaw - yaw0), math.cos(p.yaw - yaw0)))
        return (c * dx - s * dy, s * dx + c * dy, p.z, yaw)

    def supervisor_bits(self) -> int:
        """The supervisor's state bitfield as the firmware reports it (supervisor.c's info field): can be armed
        (pre-flight checks passed, not armed), armed, auto arming, can fly, flying, locked and crashed, and the
        high-level commander's three bits (in control, its path finished, disabled by low-level setpoints)."""
        flying = not self.world.landed and not self.crashed
        bits = 0 if self.require_arming else 1 << crtp.BIT_AUTO_ARMED
        if self.armed:
            bits |= 1 << crtp.BIT_IS_ARMED
        elif not self.crashed:
            bits |= 1 << crtp.BIT_CAN_BE_ARMED
        if self.armed and not self.crashed:
            bits |= 1 << crtp.BIT_CAN_FLY
        if flying:
            bits |= 1 << crtp.BIT_IS_FLYING
        if self.crashed:
            bits |= (1 << crtp.BIT_IS_CRASHED) | (1 << crtp.BIT_IS_LOCKED)
        now = self.clock.now()
        if self._plan is not None and flying:
            bits |= 1 << crtp.BIT_HL_CONTROL_ACTIVE
        if self._plan is None or self._plan.finished(now):
            bits |= 1 << crtp.BIT_HL_TRAJ_FINISHED
        if self._low_level_active(now):
            bits |= 1 << crtp.BIT_HL_CONTROL_DISABLED
        return bits

    def _low_level_active(self, now: float) -> bool:
        """Whether low-level setpoints have the commander (the firmware gives them priority over the high-level
        commander until they stop for 2 s or the client sends notify_setpoint_stop)."""
        return self._last_sp is not None and not self._stopped_motors and now - self._last_sp.t < SETPOINT_CUT_S

    # -- the loop ----------------------------------------------------------
    def serve(self, duration: float | None = None, once: bool = False, idle_exit: float = 2.0) -> None:
        """Serve until :meth:`stop`, ``duration`` seconds, or (``once``) until a client that has flown
        has landed (or crashed) and then sent nothing for ``idle_exit`` seconds."""
        while not self.stopped:
            now = self.clock.now()
            if duration is not None and now >= duration:
                break
            if once and self.take_offs and (self.world.landed or self.crashed) and self.last_packet_in is not None \
                    and now - self.last_packet_in > idle_exit:
                break
            self.step(now)
            if self.dead:
                break
            wake = self._next_wake(now)
            timeout = max(0.0, wake - self.clock.now())
            try:
                ready, _, _ = select.select([self.sock], [], [], timeout)
            except (OSError, ValueError):  # socket closed under us
                break
            if ready:
                self._receive()
        self.close()

    def _next_wake(self, now: float) -> float:
        wake = now + PHYSICS_PERIOD
        for b in self._blocks.values():
            if b.started:
                wake = min(wake, b.next_due)
        if self._out:
            wake = min(wake, self._out[0][0])
        if self._in:
            wake = min(wake, self._in[0][0])
        return wake

    def step(self, now: float) -> None:
        """Advance the world to ``now``, apply firmware timeouts and faults, and send what is due."""
        self._faults(now)
        if self.dead:
            return
        while self._in and self._in[0][0] <= now:
            _, _, data, addr = heapq.heappop(self._in)
            self.handle(data, addr)
        self._watchdog(now)
        self._fly_plan(now)
        self._fly_position(now)
        if now > self._t_phys:
            airborne = not self.world.landed
            self.world.advance(now)
            if airborne:
                self.flight_time += now - self._t_phys
            self._t_phys = now
            self._plan_on_the_ground(now)
        self._battery(now)
        for b in self._blocks.values():
            if b.started and now >= b.next_due:
                self._send_block(b, now)
                b.next_due = b.next_due + b.period_ms / 1000.0
                if b.next_due < now:
                    b.next_due = now + b.period_ms / 1000.0
        while self._out and self._out[0][0] <= now:
            _, _, data = heapq.heappop(self._out)
            self._transmit(data)

    def _faults(self, now: float) -> None:
        f = self.faults
        if self.first_take_off is None:
            return
        since = now - self.first_take_off
        if f.silent_after is not None and since >= f.silent_after and not self.silent:
            self.silent = True
            self.event(now, "fault", "silent")
        if f.die_after is not None and since >= f.die_after and not self.dead:
            self.event(now, "fault", "died")
            self.dead = True
            self.sock.close()
        if f.low_battery_after is not None and since >= f.low_battery_after and not self._battery_failed:
            self._battery_failed = True
            self.event(now, "fault", "battery low")
        if f.sensor_stall_after is not None and since >= f.sensor_stall_after and not self._sensor_stalled:
            self._sensor_stalled = True
            self.event(now, "fault", "sensor deck stalled")

    def _battery(self, now: float) -> None:
        drain = (FULL_VBAT - EMPTY_VBAT) * self.flight_time / self.battery_life
        sag = 0.1 if not self.world.landed else 0.0  # voltage under load
        self.vbat = 2.9 if self._battery_failed else FULL_VBAT - drain - sag

    def _watchdog(self, now: float) -> None:
        if self.world.landed or self.crashed or self._last_sp is None or self._stopped_motors or \
                self._plan is not None:
            return
        age = now - self._last_sp.t
        if age > SETPOINT_CUT_S:
            self._crash(now, "no setpoint for 2 s: motors cut")
        elif age > SETPOINT_LEVEL_S and not self._levelled:
            self._levelled = True
            self.world.set_velocity(0.0, 0.0, 0.0)
            self.event(now, "watchdog", "no setpoint for 500 ms: levelling, hovering")

    def _crash(self, now: float, why: str) -> None:
        self.crashed = True
        self._plan = None
        self.world.land(5.0)  # a fall
        self.event(now, "crash", why)

    # -- packets -----------------------------------------------------------
    def _receive(self) -> None:
        for _ in range(256):  # then back to the physics and the log blocks, however fast datagrams come
            try:
                data, addr = self.sock.recvfrom(256)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:  # e.g. an ICMP error from a client that went away
                return
            if self._lossy():
                self.dropped += 1
                continue
            if self.faults.latency_ms:
                if len(self._in) >= 10_000:  # a flood under added latency: bounded like a full radio queue
                    self.dropped += 1
                    continue
                self._order += 1
                heapq.heappush(self._in, (self.clock.now() + self.faults.latency_ms / 1000.0, self._order, data, addr))
            else:
                self.handle(data, addr)

    def _lossy(self) -> bool:
        """Drop this packet? Only once the drone has taken off: cflib's udp driver never resends, so a
        table-of-contents packet lost while connecting stalls the connection for good (a real limit of
        cflib over UDP; over the radio, cflib resends)."""
        return bool(self.faults.loss) and self.first_take_off is not None and self.rng.random() < self.faults.loss

    def _send(self, port: int, channel: int, payload: bytes) -> None:
        if len(payload) > crtp.MAX_PAYLOAD:  # only a malformed request can ask for this: not answered
            raise _Refused(f"the answer would be {len(payload)} bytes")
        data = bytes([crtp.header(port, channel)]) + payload
        if self.faults.latency_ms:
            self._order += 1
            heapq.heappush(self._out, (self.clock.now() + self.faults.latency_ms / 1000.0, self._order, data))
        else:
            self._transmit(data)

    def _transmit(self, data: bytes) -> None:
        if self.client is None or self.silent or self.dead:
            return
        if self._lossy():
            self.dropped += 1
            return
        try:
            self.sock.sendto(data, self.client)
            self.packets_out += 1
        except OSError:
            pass

    def event(self, t: float, kind: str, detail: str = "") -> None:
        """Note something that happened (the most recent :data:`KEEP_EVENTS` are kept)."""
        self.events.append(PeerEvent(t, kind, detail))
        self.events_total += 1

    def malformed(self, now: float, kind: str, data: bytes) -> None:
        """Count a packet that is not what the firmware would accept; the first of each kind is an event."""
        n = self.bad_packets.get(kind, 0)
        if n == 0 and len(self.bad_packets) < 256:
            self.event(now, "bad packet", f"{kind}: {data[:40].hex()} (further ones are counted)")
            if self.warn is not None and len(self.bad_packets) < WARN_KINDS:
                name = PORT_NAMES.get(crtp.split_header(data[0])[0], "") if data else ""
                self.warn(f"cfsim: not served: {kind}{f' ({name})' if name else ''}: {data[:16].hex()}"
                          + (" (further ones are counted)" if len(self.bad_packets) < WARN_KINDS - 1 else
                             " (further kinds are only counted: cfsim --out DIR keeps them in peer.json)"))
        if n or len(self.bad_packets) < 256:
            self.bad_packets[kind] = n + 1
        else:
            self.bad_packets["other"] = self.bad_packets.get("other", 0) + 1

    def handle(self, data: bytes, addr: Any) -> None:
        """Take one datagram from ``addr`` (as if it had just arrived), at the clock's time.

        One client at a time: the first address that sends a CRTP packet (not a scan's null probe) is
        the client until it has been silent for :data:`CLIENT_IDLE_S`; packets from other addresses
        are counted and dropped. A packet that cannot be parsed is counted (and logged once per kind),
        never fatal."""
        if not data:
            return
        now = self.clock.now()
        probe = data[0] == 0xFF and len(data) == 1  # null packet: a scan probe or a radio poll
        if self.client != addr:
            idle = self.last_packet_in is None or now - self.last_packet_in > CLIENT_IDLE_S
            if self.client is not None and not idle and self._opens_link(data) and self.world.landed:
                # a new cflib opening its link while the drone is on the ground: the previous client has
                # closed its (cflib's udp:// driver says nothing when it does, and never resends)
                self.event(now, "handover", f"{addr[0]}:{addr[1]} opened a link; {self.client[0]}:{self.client[1]} "
                                          "is no longer served")
                self.client, idle = None, True
            if self.client is not None and not idle:
                self.refused_packets += 1
                if self.refused_packets == 1:
                    self.event(now, "refused", f"{addr[0]}:{addr[1]} while {self.client[0]}:{self.client[1]} "
                                               "is connected (further ones are counted)")
                return
            if probe:
                self._answer_probe(addr)
                return
            self.client = addr
            self.event(now, "client", f"{addr[0]}:{addr[1]}")
        self.packets_in += 1
        self.last_packet_in = now
        if probe:
            self._answer_probe(addr)
            return
        if len(data) > MAX_DATAGRAM:
            self.malformed(now, f"datagram of {len(data)} bytes", data)
            return
        port, channel = crtp.split_header(data[0])
        payload = data[1:]
        handler = self._handlers.get(port)
        if handler is None:
            self.malformed(now, f"port {port}", data)
            return
        try:
            handler(channel, payload, now)
        except _Refused as why:
            self.malformed(now, f"port {port} channel {channel}: {why}", data)
        except (IndexError, struct.error, ValueError, UnicodeDecodeError, OverflowError, KeyError):
            self.malformed(now, f"port {port} channel {channel}: cannot parse", data)

    @staticmethod
    def _opens_link(data: bytes) -> bool:
        """Whether a datagram is what cflib sends first when it opens a link: the link-source request (cflib
        asks what is at the other end), or the platform's protocol version request."""
        if len(data) < 2:
            return False
        port, channel = crtp.split_header(data[0])
        return (port == crtp.LINKCTRL and channel == crtp.LINK_SOURCE) or (
            port == crtp.PLATFORM and channel == crtp.PLATFORM_VERSION and data[1] == crtp.VERSION_GET_PROTOCOL)

    def _answer_probe(self, addr: Any) -> None:
        if not (self.silent or self.dead):
            try:
                self.sock.sendto(b"\xff", addr)
            except OSError:
                pass

    def _linkctrl(self, channel: int, payload: bytes, now: float) -> None:
        if channel == crtp.LINK_ECHO:
            self._send(crtp.LINKCTRL, crtp.LINK_ECHO, payload[:crtp.MAX_PAYLOAD])
        elif channel == crtp.LINK_SOURCE:
            self._send(crtp.LINKCTRL, crtp.LINK_SOURCE, crtp.LINK_MAGIC)
            self._console(f"bt-seek cfsim: simulated Crazyflie 2.1, Flow + Multi-ranger + "
                          f"{self.binding.variable.split('.')[0]} decks, seed {self.seed}\n")

    def _console(self, text: str) -> None:
        raw = text.encode()
        for i in range(0, len(raw), crtp.MAX_PAYLOAD):
            self._send(crtp.CONSOLE, 0, raw[i:i + crtp.MAX_PAYLOAD])

    def _platform(self, channel: int, payload: bytes, now: float) -> None:
        if channel == crtp.PLATFORM_VERSION:
            if payload[0] == crtp.VERSION_GET_PROTOCOL:
                self._send(crtp.PLATFORM, crtp.PLATFORM_VERSION, bytes([crtp.VERSION_GET_PROTOCOL,
                                                                       crtp.PROTOCOL_VERSION]))
            elif payload[0] == crtp.VERSION_GET_FIRMWARE:
                self._send(crtp.PLATFORM, crtp.PLATFORM_VERSION, bytes([crtp.VERSION_GET_FIRMWARE]) + b"bt-seek-cfsim")

    def _make_deck_memory(self) -> memory.DeckMemory:
        what = {"deck.bcFlow2": "position, heading and height (stateEstimate, kalman, range.zrange)",
                "deck.bcMultiranger": "five range beams (range.front, back, left, right, up)"}
        rate = f"{self.sensor_rate_hz:g} Hz"
        return memory.DeckMemory({
            name.split(".", 1)[1]: f"bt-seek cfsim simulates {what.get(name, f'{self.binding.variable} at {rate}')}"
            .encode() for name in self.decks if name not in self.faults.missing_decks})

    def _mem(self, channel: int, payload: bytes, now: float) -> None:
        """The memory port: one memory, the deck memory (see :mod:`.memory`); its reads, and refused writes."""
        mem = self._deck_memory
        if channel == crtp.MEM_INFO:
            if payload[0] == crtp.MEM_INFO_NUMBER:
                self._send(crtp.MEM, crtp.MEM_INFO, bytes([crtp.MEM_INFO_NUMBER, 1]))
            elif payload[0] == crtp.MEM_INFO_DETAILS:
                if payload[1] != 0:
                    raise _Refused(f"details of memory {payload[1]} (there is one, id 0)")
                self._send(crtp.MEM, crtp.MEM_INFO, bytes([crtp.MEM_INFO_DETAILS, 0, memory.TYPE_DECK_MEMORY])
                           + struct.pack("<I", mem.size) + bytes(8))
            else:
                raise _Refused(f"memory info command {payload[0]}")
        elif channel == crtp.MEM_READ:
            mem_id, address, length = struct.unpack("<BIB", payload[:6])
            data = mem.read(address, length) if mem_id == 0 else None
            status = memory.STATUS_OK if data is not None else memory.STATUS_EIO
            self._send(crtp.MEM, crtp.MEM_READ, bytes([mem_id]) + struct.pack("<IB", address, status) + (data or b""))
        elif channel == crtp.MEM_WRITE:
            mem_id, address = struct.unpack("<BI", payload[:5])
            self._send(crtp.MEM, crtp.MEM_WRITE, bytes([mem_id]) + struct.pack("<IB", address, memory.STATUS_EIO))
            raise _Refused("a memory write (the simulated decks' memories are read-only)")
        else:
            raise _Refused(f"memory channel {channel}")

    # table of contents, shared by the log and param ports
    def _toc(self, port: int, entries: list[Any], payload: bytes, type_id: Any) -> None:
        cmd = payload[0]
        if cmd == crtp.TOC_INFO_V2:
            self._send(port, 0, struct.pack("<BHIBB", cmd, len(entries), crtp.toc_crc(entries),
                                            crtp.LOG_MAX_BLOCKS, crtp.LOG_MAX_OPS))
        elif cmd == crtp.TOC_ITEM_V2:
            index = payload[1] | (payload[2] << 8)
            if index < len(entries):
                e = entries[index]
                self._send(port, 0, struct.pack("<BHB", cmd, index, type_id(e)) + crtp.toc_name(e.group, e.name))

    def _logging(self, channel: int, payload: bytes, now: float) -> None:
        if channel == 0:
            self._toc(crtp.LOGGING, self._log_vars, payload, lambda e: crtp.LOG_TYPES[e.ctype][0])
            return
        if channel != 1:
            return
        cmd = payload[0]
        if cmd == crtp.LOG_RESET:
            self._blocks.clear()
            self._send(crtp.LOGGING, 1, bytes([cmd, 0, 0]))
            return
        ident = payload[1]
        block = self._blocks.get(ident)
        if cmd == crtp.LOG_CREATE_V2:
            err = (crtp.EEXIST if block is not None else crtp.ENOMEM if len(self._blocks) >= crtp.LOG_MAX_BLOCKS
                   else self._add_to_block(crtp.LogBlock(ident), payload[2:]))
        elif cmd in (crtp.LOG_APPEND_V2, crtp.LOG_START, crtp.LOG_STOP, crtp.LOG_DELETE) and block is None:
            err = crtp.ENOENT
        elif cmd == crtp.LOG_APPEND_V2:
            err = self._add_to_block(block, payload[2:])
        elif cmd == crtp.LOG_START:
            block.period_ms, block.started, block.next_due = max(1, payload[2]) * 10, True, now
            err = 0
        elif cmd == crtp.LOG_STOP:
            block.started = False
            err = 0
        elif cmd == crtp.LOG_DELETE:
            del self._blocks[ident]
            err = 0
        else:  # the v1 commands (255-entry tables) are not served: this peer speaks protocol 12
            err = crtp.ENOEXEC
        self._send(crtp.LOGGING, 1, bytes([cmd, ident, err]))

    def _add_to_block(self, block: crtp.LogBlock, body: bytes) -> int:
        """Append (type, variable id) triples to ``block``; the firmware's errno, 0 when it fits."""
        items = list(block.items)
        for i in range(0, len(body) - 2, 3):
            fetch, var_id = body[i] & 0x0F, body[i + 1] | (body[i + 2] << 8)
            if var_id >= len(self._log_vars) or fetch not in crtp.LOG_TYPE_BY_ID:
                return crtp.ENOENT
            items.append((fetch, self._log_vars[var_id]))
        if crtp.block_size(items) > crtp.LOG_MAX_DATA:
            return crtp.E2BIG
        block.items = items
        self._blocks[block.ident] = block
        return 0

    def _send_block(self, block: crtp.LogBlock, now: float) -> None:
        if self._sensor_stalled and any(v.full == self.binding.variable for _, v in block.items):
            return
        ms = int(now * 1000) & 0xFFFFFF
        body = bytearray([block.ident, ms & 0xFF, (ms >> 8) & 0xFF, (ms >> 16) & 0xFF])
        for fetch, var in block.items:
            body += crtp.pack_value(crtp.LOG_TYPE_BY_ID[fetch][1], var.read())
        self._send(crtp.LOGGING, 2, bytes(body))

    def _param(self, channel: int, payload: bytes, now: float) -> None:
        if channel == crtp.PARAM_TOC:
            self._toc(crtp.PARAM, self._params, payload,
                      lambda e: crtp.PARAM_TYPES[e.ctype][0] | (crtp.PARAM_READ_ONLY if e.read_only else 0))
            return
        if channel == crtp.PARAM_MISC:
            if payload[0] == crtp.MISC_SETBYNAME:
                parts = payload[1:].split(b"\x00", 2)
                if len(parts) != 3:
                    raise _Refused("set-by-name without group and name")
                group, name, rest = parts
                target = next((p for p in self._params if p.group == group.decode("ascii")
                               and p.name == name.decode("ascii")), None)
                err = crtp.ENOENT if target is None else (crtp.EEXIST if target.read_only else 0)
                if target is not None and not target.read_only:
                    fmt = crtp.PARAM_TYPES[target.ctype][1]
                    self._write_param(target, struct.unpack(fmt, rest[1:1 + struct.calcsize(fmt)])[0])
                self._send(crtp.PARAM, crtp.PARAM_MISC, payload[:1] + group + b"\x00" + name + b"\x00" + bytes([err]))
            return
        index = payload[0] | (payload[1] << 8)
        if index >= len(self._params):
            if channel == crtp.PARAM_READ:
                self._send(crtp.PARAM, crtp.PARAM_READ, payload[:2] + bytes([crtp.ENOENT]))
            return
        p = self._params[index]
        fmt = crtp.PARAM_TYPES[p.ctype][1]
        if channel == crtp.PARAM_READ:
            self._send(crtp.PARAM, crtp.PARAM_READ, payload[:2] + b"\x00" + crtp.pack_value(fmt, p.value))
        elif channel == crtp.PARAM_WRITE:
            if not p.read_only:
                self._write_param(p, struct.unpack(fmt, payload[2:2 + struct.calcsize(fmt)])[0])
            self._send(crtp.PARAM, crtp.PARAM_WRITE, payload[:2] + crtp.pack_value(fmt, p.value))

    def _write_param(self, p: crtp.ParamVar, value: float) -> None:
        if isinstance(value, float) and not math.isfinite(value):
            raise _Refused(f"{p.full}={value}")
        p.value = value
        self.event(self.clock.now(), "param", f"{p.full}={value}")
        if p.on_write is not None:
            p.on_write(value)

    def _supervisor(self, channel: int, payload: bytes, now: float) -> None:
        cmd = payload[0]
        if channel == crtp.SUP_INFO and cmd == crtp.SUP_GET_STATE:
            self._send(crtp.SUPERVISOR, crtp.SUP_INFO, bytes([0x80 | cmd]) + struct.pack("<H", self.supervisor_bits()))
        elif channel == crtp.SUP_COMMAND:
            if cmd == crtp.SUP_ARM:
                self._arm(bool(payload[1]), now)
                self._send(crtp.SUPERVISOR, crtp.SUP_COMMAND, bytes([0x80 | cmd, 1, int(self.armed)]))
            elif cmd == crtp.SUP_RECOVER:
                ok = self.crashed and self.world.landed
                if ok:
                    self.crashed = False
                    self.event(now, "recovered")
                self._send(crtp.SUPERVISOR, crtp.SUP_COMMAND, bytes([0x80 | cmd, 1, int(not self.crashed)]))
            elif cmd == crtp.SUP_EMERGENCY_STOP:
                if not self.world.landed:
                    self._crash(now, "emergency stop")

    def _commander_rpyt(self, channel: int, payload: bytes, now: float) -> None:
        roll, pitch, yawrate, thrust = struct.unpack("<fffH", payload[:14])
        _finite(roll, pitch, yawrate)
        self._setpoint(Setpoint(now, "rpyt", 0.0, 0.0, _clamp(yawrate, MAX_YAW_RATE), 0.0), thrust=thrust)

    def _commander_generic(self, channel: int, payload: bytes, now: float) -> None:
        if channel == 1:  # meta commands
            if payload[0] == crtp.META_NOTIFY_SETPOINT_STOP:
                self._record_sp(Setpoint(now, "notify_stop"))
                self._stopped_motors = True  # hands over to the high-level commander: no watchdog
            return
        kind = payload[0]
        if kind == crtp.SP_STOP:
            self._setpoint(Setpoint(now, "stop"))
        elif kind == crtp.SP_HOVER:
            vx, vy, yawrate, z = _finite(*struct.unpack("<ffff", payload[1:17]))
            self._setpoint(Setpoint(now, "hover", _clamp(vx, MAX_VELOCITY), _clamp(vy, MAX_VELOCITY),
                                    _clamp(yawrate, MAX_YAW_RATE), _height(z)))
        elif kind == crtp.SP_VELOCITY_WORLD:
            vx, vy, vz, yawrate = _finite(*struct.unpack("<ffff", payload[1:17]))
            vx, vy, vz, yawrate = (_clamp(vx, MAX_VELOCITY), _clamp(vy, MAX_VELOCITY), _clamp(vz, MAX_VELOCITY),
                                   _clamp(yawrate, MAX_YAW_RATE))
            bx, by = highlevel.to_body(vx, vy, math.radians(self._estimate()[3]))
            z = _height(self.world.pose().z + vz * 0.1)
            self._setpoint(Setpoint(now, "velocity_world", bx, by, yawrate, z))
        elif kind == crtp.SP_POSITION:
            x, y, z, yaw = _finite(*struct.unpack("<ffff", payload[1:17]))
            self._position_target = (x, y, _height(z), yaw)
            bx, by, yaw_rate = self._towards(self._position_target)
            self._setpoint(Setpoint(now, "position", bx, by, yaw_rate, self._position_target[2]))
        else:  # a setpoint type the simulation does not fly: counted, not kept
            raise _Refused(f"setpoint type {kind} (not simulated)")

    def _towards(self, target: tuple[float, float, float, float]) -> tuple[float, float, float]:
        """Body-frame velocity and yaw rate (deg/s) toward a position setpoint (x, y, z, yaw in degrees, the
        estimator's frame), as the firmware's position controller steers: proportional (``posCtlPid.xKp``, ``yKp``),
        at most ``posCtlPid.xVelMax`` (1 m/s)."""
        ex, ey, _, eyaw = self._estimate()
        wx, wy = highlevel.clamp_speed(
            self.param("posCtlPid.xKp") * (target[0] - ex), self.param("posCtlPid.yKp") * (target[1] - ey),
            min(self.param("posCtlPid.xVelMax"), self.param("posCtlPid.yVelMax"), MAX_VELOCITY))
        turn = math.degrees(highlevel.wrap(math.radians(target[3] - eyaw)))
        return (*highlevel.to_body(wx, wy, math.radians(eyaw)), _clamp(YAW_GAIN * turn, MAX_YAW_RATE))

    def _fly_position(self, now: float) -> None:
        """Between position setpoints, keep steering toward the last one (the firmware's controller runs at 500 Hz)."""
        sp = self._last_sp
        if sp is None or sp.kind != "position" or self._levelled or self.crashed or self.world.landed:
            return
        bx, by, yaw_rate = self._towards(self._position_target)
        self.world.set_velocity(bx, by, math.radians(yaw_rate))

    def _record_sp(self, sp: Setpoint) -> None:
        self.setpoints.append(sp)
        self.setpoints_total += 1

    def _setpoint(self, sp: Setpoint, thrust: int | None = None) -> None:
        prev = self._last_sp
        fresh = prev is not None and sp.t - prev.t < SETPOINT_LEVEL_S
        self._sp_stream = self._sp_stream + 1 if fresh else 1
        self._last_sp = sp
        self._levelled = False
        self._record_sp(sp)
        w = self.world
        if self.crashed:
            return
        if self._plan is not None:
            self._plan = None  # low-level setpoints take the commander from the high-level one
            self.event(sp.t, "high-level", "overridden by low-level setpoints")
        if not self.armed and sp.kind not in ("stop", "rpyt"):
            raise _Refused("a setpoint while the supervisor is not armed (the motors stay off; arm first)")
        if sp.kind == "rpyt":
            if thrust == 0 and not w.landed:  # motors off in the air
                self._motors_off(sp.t)
            return
        if sp.kind == "stop":
            if not w.landed:
                self._motors_off(sp.t)
            return
        self._stopped_motors = False
        if w.landed:
            if sp.z > 0.05 and self._sp_stream >= 2:
                self._take_off(sp.t, sp.z, CLIMB_RATE)
                w.set_velocity(sp.vx, sp.vy, math.radians(sp.yaw_rate))
            return
        if sp.z < 0.03:
            if self._z_target >= 0.03:
                w.land(CLIMB_RATE)
                self.event(sp.t, "landing")
            self._z_target = sp.z
            return
        if abs(sp.z - self._z_target) > 0.002:
            w.take_off(sp.z, CLIMB_RATE)  # follow the commanded height
            self._z_target = sp.z
        w.set_velocity(sp.vx, sp.vy, math.radians(sp.yaw_rate))

    def _take_off(self, now: float, z: float, rate: float) -> None:
        self.world.take_off(z, rate)
        self._z_target = z
        self.take_offs += 1
        if self.first_take_off is None:
            self.first_take_off = now
        self.event(now, "take-off", f"to {z:.2f} m")

    def _arm(self, arm: bool, now: float) -> None:
        """An arming request, as the supervisor takes it: with auto arming a disarmed drone arms itself again at
        once; disarming in the air stops the motors."""
        if arm == self.armed or self.crashed:
            return
        if not arm and not self.world.landed:
            self._plan = None
            self._motors_off(now)
        self.armed = arm or not self.require_arming
        self.event(now, "supervisor", ("armed" if arm else "disarmed")
                   + ("" if self.armed == arm else "; auto arming armed it again"))

    # -- the high-level commander (CRTP port 8) ------------------------------------------------------
    def _high_level(self, channel: int, payload: bytes, now: float) -> None:
        try:
            c = highlevel.decode(payload)
        except highlevel.Refused as why:
            raise _Refused(str(why)) from None
        self.hl_commands[c.kind] = self.hl_commands.get(c.kind, 0) + 1
        if c.kind == "set_group_mask":  # the same setting as the parameter hlCommander.groupmask
            self._param_by_name["hlCommander.groupmask"].value = c.group_mask
            return
        if not highlevel.in_group(c.group_mask, int(self.param("hlCommander.groupmask")) & 0xFF):
            return  # addressed to other drones
        if self.crashed:
            raise _Refused(f"high-level {c.kind} while crashed (recover first)")
        if c.kind == "stop":
            self._plan = None
            self.event(now, "high-level", "stop: motors off")
            if not self.world.landed:
                self._motors_off(now)
            return
        if not self.armed:
            raise _Refused(f"high-level {c.kind} while the supervisor is not armed (arm first)")
        if self._low_level_active(now):
            raise _Refused(f"high-level {c.kind} while low-level setpoints have the commander "
                           "(send notify_setpoint_stop first)")
        getattr(self, f"_hl_{c.kind}")(c, now)

    def _goal(self, now: float) -> tuple[float, float, float, float]:
        """Where the commander is headed: the current plan's point, or where the drone is (yaw in radians)."""
        if self._plan is not None:
            return self._plan.at(now)[0]  # type: ignore[return-value]
        x, y, z, yaw = self._estimate()
        return (x, y, z, math.radians(yaw))

    def _hl_takeoff(self, c: highlevel.Command, now: float) -> None:
        if self._plan is not None and not self.world.landed:
            raise _Refused("high-level takeoff while a plan is flying (the firmware takes off only when idle)")
        x, y, z, yaw = self._goal(now)
        height = _height(c.z)
        self._plan = highlevel.Plan("takeoff", now, c.duration, (x, y, z, yaw),
                                    (x, y, height, yaw if c.current_yaw else c.yaw))
        if self.world.landed:
            self._take_off(now, height, max(height - z, 0.01) / c.duration)
        else:
            self._climb(height, c.duration)
        self.event(now, "high-level", f"takeoff to {height:.2f} m in {c.duration:g} s")

    def _hl_land(self, c: highlevel.Command, now: float) -> None:
        if self._plan is None or self.world.landed:
            raise _Refused("high-level land while not flying a plan (the firmware lands only from a plan)")
        x, y, z, yaw = self._goal(now)
        height = _height(c.z)
        self._plan = highlevel.Plan("land", now, c.duration, (x, y, z, yaw),
                                    (x, y, height, yaw if c.current_yaw else c.yaw))
        self._climb(height, c.duration, land=height < 0.03)
        self.event(now, "high-level", f"land to {height:.2f} m in {c.duration:g} s")

    def _hl_go_to(self, c: highlevel.Command, now: float) -> None:
        if self._plan is None or self.world.landed:
            raise _Refused("high-level go_to while not flying a plan (take off first)")
        start = self._goal(now)
        goal = (c.x, c.y, c.z, c.yaw)
        if c.relative:
            goal = tuple(a + b for a, b in zip(start, goal))  # type: ignore[assignment]
        height = _height(goal[2])
        goal = (goal[0], goal[1], height, goal[3])
        self._plan = highlevel.Plan("go_to", now, c.duration, start, goal)
        if abs(height - self._z_target) > 0.002:
            self._climb(height, c.duration)
        self.event(now, "high-level", f"go_to ({goal[0]:.2f}, {goal[1]:.2f}, {height:.2f}) m in {c.duration:g} s")

    def _climb(self, height: float, duration: float, land: bool = False) -> None:
        """Change height to ``height`` in ``duration`` s (``land``: down onto the ground)."""
        rate = max(abs(height - self.world.pose().z), 0.01) / duration
        if land:
            self.world.land(rate)
        else:
            self.world.take_off(height, rate)
        self._z_target = height

    def _fly_plan(self, now: float) -> None:
        """Steer the simulated drone along the high-level commander's plan; a landing plan ends on the ground."""
        plan = self._plan
        if plan is None or self.crashed or self._plan_on_the_ground(now):
            return
        if plan.kind == "land" and plan.goal[2] < 0.03:
            return  # straight down, at the current x-y
        vx, vy, yaw_rate = highlevel.follow(plan, now, self._estimate(), MAX_VELOCITY, MAX_YAW_RATE)
        self.world.set_velocity(vx, vy, math.radians(yaw_rate))

    def _plan_on_the_ground(self, now: float) -> bool:
        """End a plan whose landing is done (or whose take-off never left the ground): the commander is idle."""
        plan = self._plan
        if plan is None or not self.world.landed:
            return False
        if plan.kind == "land" or now > plan.t0 + 1.0:
            self._plan = None
            self.event(now, "high-level", "on the ground: idle")
        return True

    def _motors_off(self, now: float) -> None:
        if self.world.pose().z > 0.1:
            self._crash(now, f"motors stopped at {self.world.pose().z:.2f} m")
        else:
            self.world.land(5.0)
            self.event(now, "motors off", "on the ground")

    # -- the end -----------------------------------------------------------
    def stop(self) -> None:
        """Ask :meth:`serve` to return (from a signal handler or another thread)."""
        self.stopped = True

    def close(self) -> None:
        """Close the socket (safe to call twice)."""
        if not self.dead:
            try:
                self.sock.close()
            except OSError:
                pass

    def report(self) -> dict[str, Any]:
        """What happened, with the ground truth that only the simulation knows."""
        truth = self.world.ground_truth()
        return {
            "uri": f"udp://{self.host}:{self.port}",
            "clock_epoch": getattr(self.clock, "epoch", None),  # system monotonic time of t = 0 in the events and setpoints
            "seed": self.seed,
            "take_offs": self.take_offs,
            "crashed": self.crashed,
            "landed": self.world.landed,
            "flight_time_s": self.flight_time,
            "final": {"x": truth.x, "y": truth.y} if truth else None,
            "source": list(truth.source) if truth else None,
            "distance_to_source_m": truth.distance_to_source if truth else None,
            "success_radius_m": truth.success_radius if truth else None,
            "collisions": truth.collisions if truth else None,
            "packets_in": self.packets_in,
            "packets_out": self.packets_out,
            "packets_dropped": self.dropped,
            "setpoints": self.setpoints_total,
            "high_level_commands": dict(self.hl_commands),
            "armed": self.armed,
            "setpoints_kept": len(self.setpoints),
            "bad_packets": dict(self.bad_packets),
            "refused_packets": self.refused_packets,
            "events_total": self.events_total,
            "events": [{"t": e.t, "kind": e.kind, "detail": e.detail} for e in self.events],
        }

    def write_record(self, folder: Path) -> None:
        """Write ``peer.json`` (what happened, with ground truth) and ``setpoints.csv`` into ``folder``."""
        import json

        rows = ["t,kind,vx,vy,yaw_rate_deg_s,z"] + [
            f"{sp.t:.6f},{sp.kind},{sp.vx:.4f},{sp.vy:.4f},{sp.yaw_rate:.3f},{sp.z:.4f}" for sp in self.setpoints]
        try:
            folder.mkdir(parents=True, exist_ok=True)
            write_atomic(folder / "peer.json", json.dumps(self.report(), indent=2) + "\n")
            write_atomic(folder / "setpoints.csv", "\n".join(rows) + "\n")
        except OSError as exc:
            raise BtSeekError(f"cfsim --out {folder}: cannot write the record ({exc.strerror or exc})") from None


class _Refused(Exception):
    """A packet the peer does not accept (not fatal: it is counted as malformed)."""


def _finite(*values: float) -> tuple[float, ...]:
    if not all(math.isfinite(v) for v in values):
        raise _Refused("a value that is not finite")
    return values


def _clamp(v: float, limit: float) -> float:
    return min(max(v, -limit), limit)


def _height(z: float) -> float:
    """A commanded height, within what the simulated drone flies (0 to MAX_HEIGHT)."""
    return min(max(z, 0.0), MAX_HEIGHT)


def peer_for_tree(tree: str | Path, *, seed: int | None = None, overrides: list[str] | None = None,
                  scenario: str | None = None, **kwargs: Any) -> CrazyfliePeer:
    """A peer flying in the simulated world that ``tree``'s scenario describes, with its sensor deck."""
    tf = load_tree_file(tree, overrides=overrides, world="sim", seed=seed, scenario=scenario)
    sensor = make_sensor(tf)
    binding = sensor.binding("crazyflie")
    world = make_world(tf, sensor=sensor)
    return CrazyfliePeer(world, binding, sensor_rate_hz=sensor.rate_hz, seed=tf.run["seed"], **kwargs)
