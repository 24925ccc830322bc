"""The ``crazyflie`` world: a real Crazyflie 2.1 through cflib.

The tree file the simulation runs flies here unchanged. The world connects with
cflib (any URI cflib supports: ``radio://0/80/2M/E7E7E7E7E7``, ``udp://127.0.0.1:19850``,
``usb://0``), checks the decks the run needs, logs the state estimate, the
Multi-ranger and the sensor deck's variable, and flies by MotionCommander-style
hover setpoints (body-frame velocity, yaw rate, height) that it sends without
ever blocking the tick loop.

It keeps the drone safe on its own, because cflib does not: ``open_link`` waits
forever on a silent peer and nothing in cflib notices a UDP peer that goes
quiet. So there is a connect timeout and a link watchdog, and on link loss,
stale sensor data, a low battery, Ctrl-C or SIGTERM, or an exception anywhere in
the tree, the run stops and the drone lands (:meth:`CrazyflieWorld.close`, which
the runner always calls).
"""

from __future__ import annotations

import math
import os
from collections import deque
import sys
import threading
from pathlib import Path
from typing import Any

from bt_seek import (RANGE_DIRECTIONS, BtSeekError, FlightState, LogBinding, Param, Pose, SignalSample, WallClock,
                     World, WorldFault)

from .flightlog import FlightLogWriter

DEFAULT_URI = "radio://0/80/2M/E7E7E7E7E7"
MAX_TEAM = 16  # the drones one run flies, as the simulation's scenario.drones
REQUIRED_DECKS = (("deck.bcFlow2", "Flow deck v2"), ("deck.bcMultiranger", "Multi-ranger deck"))


def _cflib() -> Any:
    try:
        import cflib.crtp  # noqa: F401
        from cflib.crazyflie import Crazyflie
        from cflib.crazyflie.log import LogConfig
    except ImportError:
        raise BtSeekError("the crazyflie world needs cflib: pip install 'bt-seek[crazyflie]'") from None
    return cflib, Crazyflie, LogConfig


def _quiet_cflib() -> None:
    import logging

    if not logging.getLogger("cflib").handlers and logging.getLogger().level > logging.DEBUG:
        # cflib logs a failed connection with its traceback; the world's fault says it in one line
        logging.getLogger("cflib").setLevel(logging.CRITICAL)


def _toc_cache() -> str | None:
    """cflib's table-of-contents cache, under the user's cache folder (None where it cannot be made)."""
    cache = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "bt-seek" / "cflib-toc"
    try:
        cache.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return str(cache)


def split_uris(text: str) -> list[str]:
    """``world.uri``: one URI, or a swarm's, comma-separated; each drone its own (a URI is one radio address or
    UDP port, so two drones on one would both obey every setpoint)."""
    uris = [u.strip() for u in text.split(",")]
    if any(not u for u in uris):
        raise BtSeekError(f"world.uri = {text!r}: an empty URI (a swarm's URIs are comma-separated, "
                          "e.g. udp://127.0.0.1:19850,udp://127.0.0.1:19851)")
    seen: set[str] = set()
    for u in uris:
        if u in seen:
            raise BtSeekError(f"world.uri: {u} is given twice: two drones cannot share one URI (one radio "
                              "address or port per drone)", choices=[x for x in uris if x != u] or None)
        seen.add(u)
    if len(uris) > MAX_TEAM:
        raise BtSeekError(f"world.uri: {len(uris)} URIs: a swarm flies at most {MAX_TEAM} drones")
    return uris


def _starts(options: dict[str, Any], n: int) -> list[tuple[float, float, float] | None]:
    """Each drone's take-off pose in the arena's frame (x, y, yaw in radians), or None: its estimator's frame."""
    starts = options["starts"]
    if starts is None:
        if (options["start_x"] is None) != (options["start_y"] is None):
            raise BtSeekError("world.start_x and world.start_y go together: set both (the take-off point in the "
                              "arena's frame) or neither (the estimator's frame)")
        first = None if options["start_x"] is None else (options["start_x"], options["start_y"],
                                                         math.radians(options["start_yaw"]))
        if n > 1 and first is not None:
            raise BtSeekError("world.start_x/start_y place one drone: a swarm's take-off poses are world.starts, "
                              "one [x, y, yaw_deg] per URI")
        return [first] + [None] * (n - 1)
    if options["start_x"] is not None:
        raise BtSeekError("world.starts and world.start_x both place drone 0: give one of them")
    if len(starts) != n or not all(isinstance(p, list) and len(p) in (2, 3) and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and abs(v) <= 1000
            for v in p) for p in starts):
        raise BtSeekError(f"world.starts must be {n} take-off pose(s), one [x, y] or [x, y, yaw_deg] per URI in "
                          f"world.uri (|values| <= 1000), not {starts!r}")
    return [(float(p[0]), float(p[1]), math.radians(p[2]) if len(p) == 3 else 0.0) for p in starts]


#: The on-board app's log group (bt_seek_app.c): name, C type.
ONBOARD_LOG = (("phase", "uint8_t"), ("end", "uint8_t"), ("status", "int8_t"), ("action", "int16_t"),
               ("decision", "int16_t"), ("decisions", "uint32_t"))


def _running_state(z: float) -> FlightState:
    return FlightState.FLYING if z > 0.1 else FlightState.CLIMBING


#: The flight state the runner sees, by the app's btseek.phase (idle, running, landing, done) and the height.
_APP_STATES = (lambda z: FlightState.LANDED, _running_state, lambda z: FlightState.LANDING, lambda z: FlightState.LANDED)


class CrazyflieWorld(World):
    """A Crazyflie 2.1 with the Flow and Multi-ranger decks and one sensor deck, driven through cflib."""

    sensor_binding = "crazyflie"
    description = "a real Crazyflie 2.1 through cflib (Flow, Multi-ranger and a sensor deck)"
    params = (
        Param("uri", str, DEFAULT_URI, description=(
            "cflib URI of the drone (--uri sets it); a swarm: one URI per drone, comma-separated (--uri repeated), "
            "connected and landed together through cflib's Swarm")),
        Param("connect_timeout", float, 10.0, unit="s", min=0.1, max=120.0,
              description="give up connecting (and downloading the tables) after this long"),
        Param("link_timeout", float, 1.0, unit="s", min=0.05, max=10.0,
              description="no log data for this long: the link is lost, land"),
        Param("sensor_timeout", float, 3.0, unit="s", min=0.1, max=60.0,
              description="no new sensor reading for this long: stale sensor, land"),
        Param("min_vbat", float, 3.1, unit="V", min=0.0, max=4.2,
              description="battery voltage (averaged over 1 s) under which the run stops and lands"),
        Param("check_decks", bool, True,
              description="refuse to fly unless the Flow, Multi-ranger and sensor decks are found"),
        Param("setpoint_hz", float, 20.0, unit="Hz", min=5.0, max=200.0,
              description="hover setpoints are resent at least this often"),
        Param("state_period_ms", int, 10, unit="ms", min=10, max=2500, description="state estimate log period"),
        Param("range_period_ms", int, 20, unit="ms", min=10, max=2500, description="Multi-ranger log period"),
        Param("land_velocity", float, 0.3, unit="m/s", min=0.05, max=2.0,
              description="descent speed of a fail-safe landing"),
        Param("reset_estimator", bool, True, description="reset the Kalman estimator before flying"),
        Param("arm", bool, True, description="ask the supervisor to arm before flying (a Crazyflie 2.1 arms itself; "
                                            "a brushless one must be armed)"),
        Param("start_x", float, None, optional=True, unit="m", min=-1000.0, max=1000.0, description=(
            "where the drone takes off, in the arena's frame: with start_y (and start_yaw) the pose is in the "
            "arena's frame, as in the simulation; unset, in the estimator's (origin and heading 0 at take-off)")),
        Param("start_y", float, None, optional=True, unit="m", min=-1000.0, max=1000.0,
              description="where the drone takes off, in the arena's frame (with start_x)"),
        Param("start_yaw", float, 0.0, unit="deg", min=-360.0, max=360.0,
              description="the drone's heading at take-off in the arena's frame, counter-clockwise from +x (with start_x)"),
        Param("starts", list, None, optional=True, description=(
            "a swarm's take-off poses in the arena's frame, one [x, y, yaw_deg] per URI (cfsim --drones prints them): "
            "the drones' poses, and so the positions they share, are then in one frame")),
        Param("onboard", bool, False, description=(
            "the tree runs on the drone (its app: bt-seek export --format crazyflie-app, or cfsim --onboard): "
            "upload the tree's parameters, set btseek.run = 1, record the flight from the logs; no setpoint is sent "
            "(a swarm: every drone's app, drone K with btseek.drone = K and the seed + K)")),
    )

    def __init__(self, *, options: dict[str, Any], scenario: Any, sensor: Any, seed: int) -> None:
        super().__init__(options=options, scenario=scenario, sensor=sensor, seed=seed)
        uris = split_uris(options["uri"])
        starts = _starts(options, len(uris))
        self.clock = WallClock()
        self._link_state(uris[0], starts[0], sensor)
        self._team: list[CrazyflieWorld] = [self]
        self._swarm: Any = None
        if len(uris) == 1:
            self._connect()
            return
        for k, uri in enumerate(uris[1:], 1):
            mate = CrazyflieWorld.__new__(CrazyflieWorld)
            World.__init__(mate, options=options, scenario=scenario, sensor=sensor, seed=seed)
            mate.clock = self.clock  # one clock for the team: the run's time
            mate._link_state(uri, starts[k], sensor)
            mate._team, mate._swarm, mate._drone = [mate], None, k
            self._team.append(mate)
        self._connect_team()

    def _link_state(self, uri: str, start: tuple[float, float, float] | None, sensor: Any) -> None:
        """The state of one drone's link: its URI, where it took off, what it last logged and was sent."""
        self.binding: LogBinding = sensor.binding("crazyflie")
        self.uri = uri
        self._drone = 0
        self._where = f"crazyflie {self.uri}"  # errors before flight name the drone as others name a file
        self._lock = threading.Lock()
        self._fault: str | None = None
        self._closed = False
        self._pose = Pose(0.0, 0.0, 0.0, 0.0)  # the estimator's, in its own frame (origin and yaw 0 at take-off)
        self._start = start
        self.pose_frame = "takeoff" if start is None else "arena"
        self._ranges: dict[str, float | None] = {d: None for d in RANGE_DIRECTIONS}
        self._sample: SignalSample | None = None
        self._seq = 0
        self._vbat: deque[tuple[float, float]] = deque()  # (time, V) over the last second
        self._last_log = self._last_sensor = None
        self._cf_t: tuple[float, int] | None = None  # (our time, the drone's log ms) of the latest packet
        self._state = FlightState.LANDED
        self._cmd = [0.0, 0.0, 0.0]  # vx, vy (m/s, body), yaw rate (deg/s, CCW)
        self._z_from = self._z_to = 0.0
        self._z_t0 = 0.0
        self._z_rate = 0.3
        self._last_sent = -1.0
        self._ramp_done_at: float | None = None
        self._writer: FlightLogWriter | None = None
        self._app: dict[str, int] = {}  # the on-board app's btseek.* log values (world.onboard)

    def drones(self) -> list[World]:
        """The team, one drone per URI: this world (the first URI), then the others, which the first one's
        :meth:`advance` keeps flying."""
        return list(self._team)

    # -- connection ----------------------------------------------------------
    def _connect(self, cf: Any = None) -> None:
        """Open the link (to ``cf``, a Crazyflie a swarm made, or a new one), check the decks and start the logs."""
        cflib, Crazyflie, LogConfig = _cflib()
        if cf is None:
            _quiet_cflib()
            cflib.crtp.init_drivers()
            cf = Crazyflie(rw_cache=_toc_cache())
        self.cf = cf
        done = threading.Event()
        failure: list[str] = []
        cf.fully_connected.add_callback(lambda uri: done.set())
        cf.connection_failed.add_callback(lambda uri, msg: (failure.append(msg.splitlines()[0]), done.set()))
        cf.connection_lost.add_callback(lambda uri, msg: self._set_fault(f"link to {uri} lost: {msg.splitlines()[0]}"))
        cf.open_link(self.uri)
        t_end = self.clock.now() + self.options["connect_timeout"]
        while not done.is_set() and self.clock.now() < t_end:
            done.wait(0.05)
        if failure or not done.is_set():
            why = failure[0] if failure else (f"no answer within {self.options['connect_timeout']:g} s "
                                              "(is it switched on, the radio plugged in, the URI right?)")
            self._drop_link(wait=False)
            raise BtSeekError(f"cannot connect: {why}", file=self._where)
        try:
            self._check_decks()
            if self.options["onboard"] and not self._has_param("btseek.run"):
                raise BtSeekError("world.onboard: the drone runs no bt-seek app (no parameter btseek.run): flash the "
                                  "tree's app (bt-seek export TREE --format crazyflie-app) or serve cfsim --onboard",
                                  file=self._where)
            self._start_logs(LogConfig)
            if self.options["reset_estimator"] and self._has_param("kalman.resetEstimation"):
                cf.param.set_value("kalman.resetEstimation", "1")
                self.clock.wait_until(self.clock.now() + 0.1)
                cf.param.set_value("kalman.resetEstimation", "0")
            if self.options["arm"]:
                arming = getattr(cf, "supervisor", None) or cf.platform  # older cflib: the platform service
                arming.send_arming_request(True)
            self._wait_for_data()
        except BaseException:
            self._drop_link(wait=False)
            raise
        self._state = FlightState.LANDED

    def _connect_team(self) -> None:
        """Connect every drone at once, each in its own thread, through cflib's ``Swarm``; if one cannot be
        reached, the others' links close again and the first reason is raised."""
        cflib, _, _ = _cflib()
        from cflib.crazyflie.swarm import CachedCfFactory, Swarm

        _quiet_cflib()
        cflib.crtp.init_drivers()
        team = {m.uri: m for m in self._team}
        self._swarm = Swarm(list(team), factory=CachedCfFactory(rw_cache=_toc_cache()))
        try:
            self._swarm.parallel_safe(lambda scf, m: m._connect(scf.cf), {uri: [m] for uri, m in team.items()})
        except Exception as exc:  # noqa: BLE001 - Swarm wraps each thread's error; the first one is the reason
            for m in self._team:
                m._drop_link(wait=False)
            cause = exc.__cause__ or exc
            if isinstance(cause, BtSeekError):
                raise cause from None
            raise BtSeekError(f"cannot connect the swarm: {cause}", file=self._where) from None

    def _has_param(self, name: str) -> bool:
        group, _, var = name.partition(".")
        return self.cf.param.toc.get_element(group, var) is not None

    def _check_decks(self) -> None:
        decks = list(REQUIRED_DECKS)
        if self.binding.deck:
            decks.append((self.binding.deck, f"{type(self.sensor).__name__.lower()} sensor deck"))
        if not self.options["check_decks"]:
            return
        missing = []
        for param, what in decks:
            if not self._has_param(param) or str(self.cf.param.get_value(param)) not in ("1",):
                missing.append(f"{what} ({param})")
        if missing:
            raise BtSeekError(f"refusing to take off: not attached: {', '.join(missing)} "
                              "(world.check_decks=false skips this check)", file=self._where)

    def _start_logs(self, LogConfig: Any) -> None:
        toc = self.cf.log.toc
        wanted = {"stateEstimate.x", "stateEstimate.y", "stateEstimate.z", "stateEstimate.yaw", "pm.vbat",
                  *(f"range.{d}" for d in RANGE_DIRECTIONS), self.binding.variable}
        absent = sorted(v for v in wanted if toc.get_element_by_complete_name(v) is None)
        if absent:
            raise BtSeekError(f"the firmware logs no {', '.join(absent)} "
                              "(is the deck's driver built into the firmware?)", file=self._where)
        o = self.options
        state = LogConfig("bt-seek state", o["state_period_ms"])
        for v in ("stateEstimate.x", "stateEstimate.y", "stateEstimate.z", "stateEstimate.yaw", "pm.vbat"):
            state.add_variable(v, "float")
        ranges = LogConfig("bt-seek ranges", o["range_period_ms"])
        for d in RANGE_DIRECTIONS:
            ranges.add_variable(f"range.{d}", "uint16_t")
        period = max(10, min(2500, int(round(1000.0 / self.sensor.rate_hz / 10.0)) * 10))
        sensor = LogConfig("bt-seek sensor", period)
        sensor.add_variable(self.binding.variable, self.binding.ctype)
        confs = [(state, self._on_state), (ranges, self._on_ranges), (sensor, self._on_sensor)]
        if o["onboard"]:
            app = LogConfig("bt-seek on board", 20)
            for name, ctype in ONBOARD_LOG:
                app.add_variable(f"btseek.{name}", ctype)
            confs.append((app, self._on_app))
        for conf, cb in confs:
            try:
                self.cf.log.add_config(conf)
            except (KeyError, AttributeError) as exc:
                raise BtSeekError(f"cannot log {conf.name}: {exc}", file=self._where) from None
            conf.data_received_cb.add_callback(cb)
            conf.error_cb.add_callback(lambda c, msg: self._set_fault(f"log block {c.name}: {msg}"))
            conf.start()

    def _wait_for_data(self) -> None:
        t_end = self.clock.now() + self.options["connect_timeout"]
        while self.clock.now() < t_end:
            if self._last_log is not None and self._sample is not None and self._vbat:
                return
            self._check_faults()
            self.clock.wait_until(self.clock.now() + 0.02)
        raise BtSeekError("connected, but the log blocks never started", file=self._where)

    # -- log callbacks (cflib's thread) --------------------------------------
    def _stamp(self, timestamp: int) -> float:
        now = self.clock.now()
        self._last_log = now
        self._cf_t = (now, timestamp)
        return now

    def _on_state(self, timestamp: int, data: dict[str, float], conf: Any) -> None:
        now = self._stamp(timestamp)
        self._pose = Pose(data["stateEstimate.x"], data["stateEstimate.y"], data["stateEstimate.z"],
                          math.radians(data["stateEstimate.yaw"]))
        with self._lock:
            self._vbat.append((now, data["pm.vbat"]))
            while self._vbat and self._vbat[0][0] < now - 1.0:
                self._vbat.popleft()
        if self._writer is not None:
            self._writer.pos(timestamp, self._pose)

    def _on_ranges(self, timestamp: int, data: dict[str, float], conf: Any) -> None:
        self._stamp(timestamp)
        self._ranges = {d: (None if data[f"range.{d}"] >= 8000 else data[f"range.{d}"] / 1000.0) for d in RANGE_DIRECTIONS}
        if self._writer is not None:
            self._writer.ranges(timestamp, {d: data[f"range.{d}"] for d in RANGE_DIRECTIONS})

    def _on_app(self, timestamp: int, data: dict[str, float], conf: Any) -> None:
        self._stamp(timestamp)
        self._app = {name: int(data[f"btseek.{name}"]) for name, _ in ONBOARD_LOG}

    def _on_sensor(self, timestamp: int, data: dict[str, float], conf: Any) -> None:
        now = self._stamp(timestamp)
        value = data[self.binding.variable] * self.binding.scale
        self._seq += 1
        self._sample = SignalSample(value, now, self._seq)
        self._last_sensor = now
        if self._writer is not None:
            self._writer.sensor(timestamp, value)

    def _set_fault(self, message: str) -> None:
        if self._fault is None and not self._closed:
            self._fault = message

    # -- commands ---------------------------------------------------------------
    def take_off(self, height: float, velocity: float) -> None:
        if self.options["onboard"]:
            return  # the app flies
        self._check_faults()
        now = self.clock.now()
        self._ramp(now, height, velocity)
        self._state = FlightState.CLIMBING
        self._send(now)

    def land(self, velocity: float) -> None:
        if self._state is FlightState.LANDED or self.options["onboard"]:
            return
        now = self.clock.now()
        self._cmd = [0.0, 0.0, 0.0]
        self._ramp(now, 0.0, velocity)
        self._state = FlightState.LANDING
        self._send(now)

    def set_velocity(self, vx: float, vy: float, yaw_rate: float) -> None:
        if self._state not in (FlightState.CLIMBING, FlightState.FLYING) or self.options["onboard"]:
            return
        cmd = [vx, vy, math.degrees(yaw_rate)]
        if cmd != self._cmd:
            self._cmd = cmd
            self._send(self.clock.now())  # at once: the tick-to-setpoint latency is one UDP send

    def _ramp(self, now: float, target: float, rate: float) -> None:
        self._z_from = self._z_now(now)
        self._z_to = target
        self._z_rate = max(rate, 1e-3)
        self._z_t0 = now
        self._ramp_done_at = None

    def _z_now(self, now: float) -> float:
        dz = self._z_to - self._z_from
        step = self._z_rate * (now - self._z_t0)
        return self._z_to if abs(dz) <= step else self._z_from + math.copysign(step, dz)

    def _send(self, now: float) -> None:
        if self._state is FlightState.LANDED or self.cf.link is None:
            return
        sp = (self._cmd[0], self._cmd[1], self._cmd[2], self._z_now(now))
        self.cf.commander.send_hover_setpoint(*sp)
        self._last_sent = now

    def _motors_off(self) -> None:
        if self.cf.link is not None:
            self.cf.commander.send_stop_setpoint()
            # hand over to the high-level commander so the firmware's setpoint watchdog does not fire
            self.cf.commander.send_notify_setpoint_stop()

    # -- perception ---------------------------------------------------------------
    def pose(self) -> Pose:
        """The state estimate; with the take-off pose (world.start_x/start_y, or world.starts), turned and moved
        into the arena's frame."""
        p = self._pose
        if self._start is None:
            return p
        x0, y0, a = self._start
        c, s = math.cos(a), math.sin(a)
        yaw = (p.yaw + a + math.pi) % (2 * math.pi) - math.pi
        return Pose(x0 + c * p.x - s * p.y, y0 + s * p.x + c * p.y, p.z, yaw)

    def ranges(self) -> dict[str, float | None]:
        return dict(self._ranges)

    def signal(self) -> SignalSample | None:
        return self._sample

    @property
    def state(self) -> FlightState:
        if self.options["onboard"] and self._app:
            return _APP_STATES[min(self._app.get("phase", 0), 3)](self._pose.z)
        return self._state

    # -- the tree on board (world.onboard) --------------------------------------------
    def tree_on_board(self) -> Any:
        """This world itself, when the tree runs on the drone (``world.onboard``)."""
        return self if self.options["onboard"] else None

    def start(self, params: dict[str, float], seed: int) -> None:
        """Upload the tree's parameters and the seed, then set btseek.run = 1. A swarm's drone K gets ``seed + K`` and
        ``btseek.drone`` = K (the sender of its peer-to-peer packets), as examples/swarm_onboard.py sets them."""
        for key, value in sorted(params.items()):
            if self._has_param(f"btseek.{key}"):
                self.cf.param.set_value(f"btseek.{key}", repr(float(value)))
        if self._has_param("btseek.drone"):
            self.cf.param.set_value("btseek.drone", str(self._drone))
        self.cf.param.set_value("btseek.seed", str((int(seed) + self._drone) & 0xFFFFFFFF))
        self.cf.param.set_value("btseek.run", "1")
        self._app_started = True

    def landing_reason(self) -> str | None:
        """Why the drone came down by itself: on board, a teammate's declaration the app heard (btseek.end 9)."""
        return "team_declared" if self.options["onboard"] and self._app.get("end") == 9 else None

    def view(self) -> dict[str, int]:
        """The on-board app's latest btseek.* log values."""
        return dict(self._app)

    # -- time -----------------------------------------------------------------------
    def advance(self, until: float) -> None:
        """Wait (really) until ``until``, resending every drone's setpoint and watching its link, sensor and
        battery (a swarm's drones all through the first one's)."""
        if self._drone:
            raise RuntimeError("a swarm's drone does not keep the time: advance the world (drones()[0])")
        period = 1.0 / self.options["setpoint_hz"]
        onboard = self.options["onboard"]
        while True:
            now = self.clock.now()
            wake = until
            for m in self._team:
                m._check_faults(now)
                if onboard:
                    continue
                m._update_state(now)
                if m._state is not FlightState.LANDED:
                    if now - m._last_sent >= period:
                        m._send(now)
                    wake = min(wake, m._last_sent + period)
            if now >= until:
                return
            self.clock.wait_until(wake)

    def _update_state(self, now: float) -> None:
        z_sp = self._z_now(now)
        if self._state in (FlightState.CLIMBING, FlightState.LANDING) and z_sp == self._z_to and self._ramp_done_at is None:
            self._ramp_done_at = now
        if self._state is FlightState.CLIMBING and self._ramp_done_at is not None:
            if self._pose.z >= 0.85 * self._z_to or now - self._ramp_done_at > 2.0:
                self._state = FlightState.FLYING
        elif self._state is FlightState.LANDING and self._ramp_done_at is not None:
            if self._pose.z < 0.05 or now - self._ramp_done_at > 2.0:
                self._motors_off()
                self._state = FlightState.LANDED

    def _check_faults(self, now: float | None = None) -> None:
        now = self.clock.now() if now is None else now
        o = self.options
        if self._fault is None and self._last_log is not None and now - self._last_log > o["link_timeout"]:
            self._fault = f"link to {self.uri} lost: no log data for {now - self._last_log:.1f} s"
        if self._fault is None and self._last_sensor is not None and now - self._last_sensor > o["sensor_timeout"]:
            self._fault = (f"stale sensor: no {self.binding.variable} reading for {now - self._last_sensor:.1f} s "
                           f"(world.sensor_timeout={o['sensor_timeout']:g})")
        if self._fault is None and self._vbat and now - self._vbat[0][0] > 0.5:
            with self._lock:
                mean = sum(v for _, v in self._vbat) / len(self._vbat)
            if mean < o["min_vbat"]:
                self._fault = f"battery low: {mean:.2f} V < {o['min_vbat']:.2f} V (world.min_vbat)"
        if self._fault is not None:
            raise WorldFault(self._fault if self._swarm is None and not self._drone or self.uri in self._fault
                             else f"{self.uri}: {self._fault}")

    # -- records ------------------------------------------------------------------
    def record_flight(self, folder: Any) -> None:
        """The flight in the authors' layout: ``folder`` for drone 0, ``folder-K`` beside it for a swarm's drone K."""
        folder = Path(folder)
        for m in self._team:
            m._writer = FlightLogWriter(folder if not m._drone else folder.with_name(f"{folder.name}-{m._drone}"),
                                        self.binding.csv)

    def observe(self, t: float, action: str) -> None:
        if self._writer is not None and self._cf_t is not None:
            ours, ms = self._cf_t
            self._writer.action(int(ms + (self.clock.now() - ours) * 1000.0), action)

    def static_scene(self) -> dict[str, Any]:
        return {"uri": self.uri, "sensor_variable": self.binding.variable}

    # -- the end: always down ------------------------------------------------------
    def close(self) -> None:
        """Stop, land and disconnect every drone (a swarm's at once, one thread each). Safe to call more than once
        and after any failure."""
        if self._closed:
            return
        if self._swarm is None:
            self._close_one()
            return
        try:
            self._swarm.parallel_safe(lambda scf, m: m._close_one(), {m.uri: [m] for m in self._team})
        except Exception:  # noqa: BLE001 - each drone's landing is its own; one that failed must not stop the rest
            for m in self._team:
                if not m._closed:
                    m._close_one()

    def _close_one(self) -> None:
        if self._closed:
            return
        cf = getattr(self, "cf", None)
        who = f" {self.uri}" if self._swarm is not None or self._drone else ""
        try:
            if cf is not None and cf.link is not None and self.options["onboard"]:
                self._stop_app()
            elif cf is not None and cf.link is not None and self._state is not FlightState.LANDED:
                why = f" ({self._fault})" if self._fault else ""
                sys.stderr.write(f"bt-seek: crazyflie{who}: stopping and landing{why}\n")
                self._fail_safe_land()
        finally:
            self._closed = True
            if self._writer is not None:
                self._writer.close()
            self._drop_link()

    def _stop_app(self) -> None:
        """btseek.run = 0: the app lands the drone itself; wait (bounded) until it is down."""
        if not getattr(self, "_app_started", False):
            return
        running = self._app.get("phase") in (1, 2)
        if running:
            why = f" ({self._fault})" if self._fault else ""
            sys.stderr.write(f"bt-seek: crazyflie: btseek.run = 0: the app lands the drone{why}\n")
        self.cf.param.set_value("btseek.run", "0")
        t_end = self.clock.now() + max(self._pose.z, 0.0) / self.options["land_velocity"] + 5.0
        while running and self.clock.now() < t_end and self.cf.link is not None:
            self.clock.wait_until(self.clock.now() + 0.05)
            if self._app.get("phase") in (0, 3):
                break
        self.clock.wait_until(self.clock.now() + 0.2)  # the write and the last log packets

    def _fail_safe_land(self) -> None:
        now = self.clock.now()
        self._cmd = [0.0, 0.0, 0.0]
        self._state = FlightState.LANDING
        self._ramp(now, 0.0, self.options["land_velocity"])
        self._send(now)  # the stop: zero velocity, at once
        period = 1.0 / self.options["setpoint_hz"]
        t_end = now + self._z_from / self.options["land_velocity"] + 0.5
        while self.clock.now() < t_end and self.cf.link is not None:
            self.clock.wait_until(self.clock.now() + period)
            self._send(self.clock.now())
            if self._pose.z < 0.03 and self._z_now(self.clock.now()) == 0.0:
                break
        self._motors_off()
        self._state = FlightState.LANDED

    def _drop_link(self, wait: bool = True) -> None:
        """Close cflib's link; its threads take up to 2 s to notice, so a failure need not wait for them."""
        cf = getattr(self, "cf", None)
        if cf is None:
            return

        def close() -> None:
            try:
                cf.close_link()
            except Exception:  # noqa: BLE001 - closing a dead link must not hide why it died
                pass

        if wait:
            close()
        else:
            threading.Thread(target=close, name="bt-seek close link", daemon=True).start()
