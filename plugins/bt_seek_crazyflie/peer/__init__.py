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

The peer is one class assembled from one mixin per CRTP service (``link``, ``log``, ``param``,
``commander``, ``high_level``, ``memory_service``, ``supervisor``); ``common`` holds what they share.
"""

from __future__ import annotations

import socket
from collections import deque
from pathlib import Path
from typing import Any

import numpy as np

from bt_seek import BtSeekError, Clock, LogBinding, WallClock, World, load_tree_file, make_sensor, make_world, write_atomic

from .. import crtp, highlevel
from .commander import CommanderService
from .common import (
    CLIENT_IDLE_S,
    CLIMB_RATE,
    EMPTY_VBAT,
    FULL_VBAT,
    HOVER_THRUST,
    KEEP_EVENTS,
    KEEP_SETPOINTS,
    MAX_DATAGRAM,
    MAX_HEIGHT,
    MAX_VELOCITY,
    MAX_YAW_RATE,
    PHYSICS_PERIOD,
    PID_DEFAULTS,
    PORT_NAMES,
    POSITION_CONTROLLER,
    RANGE_NONE_MM,
    SETPOINT_CUT_S,
    SETPOINT_LEVEL_S,
    VARIANCE_RESET,
    VARIANCE_SETTLED,
    VARIANCE_TAU_S,
    WARN_KINDS,
    YAW_GAIN,
    Faults,
    PacketRefused,
    PeerEvent,
    Setpoint,
    clamp,
    finite,
    flight_height,
)
from .high_level import HighLevelService
from .link import LinkService
from .log import LogService
from .memory_service import MemoryService
from .onboard import OnboardService
from .param import ParamService
from .supervisor import SupervisorService

__all__ = ["CrazyfliePeer", "peer_for_tree", "CLIENT_IDLE_S", "CLIMB_RATE", "EMPTY_VBAT", "FULL_VBAT", "Faults",
           "HOVER_THRUST", "KEEP_EVENTS", "KEEP_SETPOINTS", "MAX_DATAGRAM", "MAX_HEIGHT", "MAX_VELOCITY",
           "MAX_YAW_RATE", "PHYSICS_PERIOD", "PID_DEFAULTS", "PORT_NAMES", "POSITION_CONTROLLER", "PacketRefused",
           "PeerEvent", "RANGE_NONE_MM", "SETPOINT_CUT_S", "SETPOINT_LEVEL_S", "Setpoint", "VARIANCE_RESET",
           "VARIANCE_SETTLED", "VARIANCE_TAU_S", "WARN_KINDS", "YAW_GAIN", "clamp", "finite", "flight_height"]


class CrazyfliePeer(LinkService, LogService, ParamService, CommanderService, HighLevelService, MemoryService, SupervisorService,
                    OnboardService):
    """A CRTP peer on ``host:port`` (port 0 picks a free one) in front of a simulated world.

    Args:
        world: a simulated world (normally the tree file's ``sim`` world).
        binding: the sensor deck's log variable and deck parameter.
        sensor_rate_hz: the deck's log rate.
        clock: the peer's clock (default: the wall clock, which :meth:`serve` needs).
        onboard: the tree's app (:func:`bt_seek.onboard_flight`), to run on board (``cfsim --onboard``), or None.
        drone: its number in a swarm (``cfsim --drones``), the default of its app's ``btseek.drone``.
    """


    def __init__(self, world: World, binding: LogBinding, *, sensor_rate_hz: float, host: str = "127.0.0.1",
                 port: int = 19850, seed: int = 0, faults: Faults | None = None,
                 battery_life: float = 420.0, clock: Clock | None = None, require_arming: bool = False,
                 onboard: Any = None, drone: int = 0) -> None:
        self.world = world
        self.drone = drone  # its number in a swarm (cfsim --drones): its app's btseek.drone
        self.p2p: Any = None  # a swarm's peer-to-peer radio between the apps (swarm.P2PHub), or None
        self.onboard = onboard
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
        self._onboard_setup()
        self._log_vars = self._make_log_table() + self._onboard_logs()
        self._params = self._make_param_table() + self._onboard_params()
        self._param_by_name = {p.full: p for p in self._params}
        self._deck_memory = self._make_deck_memory()
        self._t_phys = 0.0
        self._handlers = {
            crtp.LINKCTRL: self._linkctrl, crtp.PLATFORM: self._platform, crtp.LOGGING: self._logging,
            crtp.PARAM: self._param, crtp.MEM: self._mem, crtp.COMMANDER_GENERIC: self._commander_generic,
            crtp.COMMANDER: self._commander_rpyt, crtp.SUPERVISOR: self._supervisor,
            crtp.SETPOINT_HL: self._high_level,
        }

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

    def fly_onboard(self, limit_s: float, step_ns: int = 5_000_000) -> dict[str, Any]:
        """Start the on-board app (``btseek.run = 1``, as a cflib script would) and step the drone on its own clock,
        which must be a :class:`bt_seek.SimClock`, until the app's run is over and the drone is down, or ``limit_s``
        of that clock: ``cfsim --onboard`` flown faster than real time, with nothing on the link (tests,
        ``bench/onboard_rate.py``). The report (:meth:`report`)."""
        clock = self.clock
        if not hasattr(clock, "advance_ns"):
            raise BtSeekError("fly_onboard steps the drone's clock itself: give the peer a bt_seek.SimClock")
        self._write_param(self._param_by_name["btseek.run"], 1)
        for _ in range(int(limit_s * 1e9 / step_ns)):
            clock.advance_ns(step_ns)
            self.step(clock.now())
            if self.onboard is not None and self.onboard.end_name not in (None, "", "none") and self.world.landed:
                break
        return self.report()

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
            "onboard": self.onboard_report(),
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


def peer_for_tree(tree: str | Path, *, seed: int | None = None, overrides: list[str] | None = None,
                  scenario: str | None = None, onboard: bool = False, **kwargs: Any) -> CrazyfliePeer:
    """A peer flying in the simulated world that ``tree``'s scenario describes, with its sensor deck; with
    ``onboard``, running the tree's C as its app (the tree's ``--set`` parameters are the app's defaults)."""
    tf = load_tree_file(tree, overrides=overrides, world="sim", seed=seed, scenario=scenario)
    if onboard:
        from bt_seek import onboard_flight

        kwargs["onboard"] = onboard_flight(tf)
    sensor = make_sensor(tf)
    binding = sensor.binding("crazyflie")
    world = make_world(tf, sensor=sensor)
    return CrazyfliePeer(world, binding, sensor_rate_hz=sensor.rate_hz, seed=tf.run["seed"], **kwargs)
