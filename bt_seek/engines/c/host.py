"""The exported C, loaded on the host with ctypes: what ``bt-seek run --engine c`` ticks.

:class:`CTree` holds one run's ``bt_seek_state`` and ticks it with the inputs a world's perception
gives; the commands come back in the order the tree gave them, and the caller (the runner) replays
them on the world, exactly as the reference's behaviours call the world. The structs here mirror
``bt_seek.h``; their sizes are checked against the library's own (``bt_seek_sizeof``), so a mismatch is
an error, never a misread.
"""

from __future__ import annotations

import ctypes
import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ...contracts.world import RANGE_DIRECTIONS
from ...errors import BtSeekError
from .build import cache_dir, load_library
from .generate import FLOAT_MAX, c_sources, param_values
from .settings import APP_SETTINGS, in_range, sensor_period_ms

OP_VELOCITY, OP_STOP, OP_TAKEOFF, OP_LAND, OP_DECLARE = 1, 2, 3, 4, 5
MAX_OPS = 16  # BT_SEEK_MAX_OPS


def structs(real: Any) -> tuple[type, type, type, type]:
    """ctypes mirrors of ``bt_seek_inputs``, ``bt_seek_op``, ``bt_seek_command`` and ``bt_seek_perception`` for a
    build whose ``bt_real`` is ``real`` (ctypes.c_float or ctypes.c_double)."""
    class Inputs(ctypes.Structure):
        _fields_ = [("t_ns", ctypes.c_int64), ("reading", real), ("reading_new", ctypes.c_uint8),
                    ("flying", ctypes.c_uint8), ("landed", ctypes.c_uint8), ("ranges", real * len(RANGE_DIRECTIONS)),
                    ("x", real), ("y", real), ("z", real), ("yaw", real), ("battery", real)]

    class Op(ctypes.Structure):
        _fields_ = [("op", ctypes.c_uint8), ("node", ctypes.c_int16), ("a", real), ("b", real), ("c", real)]

    class Command(ctypes.Structure):
        _fields_ = [("n_ops", ctypes.c_uint8), ("overflow", ctypes.c_uint8), ("ops", Op * MAX_OPS),
                    ("has_velocity", ctypes.c_uint8), ("take_off", ctypes.c_uint8), ("land", ctypes.c_uint8),
                    ("declared", ctypes.c_uint8), ("vx", real), ("vy", real), ("yaw_rate", real), ("height", real),
                    ("velocity", real), ("status", ctypes.c_int8), ("tip", ctypes.c_int16), ("action", ctypes.c_int16),
                    ("decision", ctypes.c_int16), ("decision_node", ctypes.c_int16)]

    class Perception(ctypes.Structure):
        _fields_ = [("signal", real), ("filtered", ctypes.c_double), ("filtered_min", ctypes.c_double),
                    ("filtered_first", ctypes.c_double), ("signal_prev", ctypes.c_double), ("sum", ctypes.c_double),
                    ("declared", ctypes.c_uint8), ("count", ctypes.c_int32), ("head", ctypes.c_int32),
                    ("readings", ctypes.c_int32)]

    return Inputs, Op, Command, Perception


@dataclass
class CLibrary:
    """A built tree: the loaded library, its manifest and its struct types."""

    lib: Any
    manifest: dict[str, Any]
    real: str
    path: Path
    #: the tree's parameter values (:func:`~bt_seek.engines.c.generate.param_values`), set in every new state
    #: before ``bt_seek_init``; ``None``: the library has them written in (an export's sources)
    values: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        self.ctype = ctypes.c_float if self.real == "float" else ctypes.c_double
        self.Inputs, self.Op, self.Command, self.Perception = structs(self.ctype)
        lib = self.lib
        lib.bt_seek_sizeof.restype = ctypes.c_uint32
        lib.bt_seek_sizeof.argtypes = [ctypes.c_int]
        sizes = [lib.bt_seek_sizeof(k) for k in range(4)]
        mine = [ctypes.sizeof(self.Inputs), ctypes.sizeof(self.Command), None, ctypes.sizeof(self.ctype)]
        for k, what in enumerate(("bt_seek_inputs", "bt_seek_command", None, "bt_real")):
            if what and sizes[k] != mine[k]:
                raise BtSeekError(f"the C library's {what} is {sizes[k]} bytes, the host's {mine[k]}: "
                                  "bt_seek.h and bt_seek/engines/c/host.py disagree")
        self.state_size = sizes[2]
        lib.bt_seek_init.argtypes = [ctypes.c_void_p, ctypes.c_uint64]
        lib.bt_seek_init.restype = None
        lib.bt_seek_init_drone.argtypes = [ctypes.c_void_p, ctypes.c_uint64, ctypes.c_int32]
        lib.bt_seek_init_drone.restype = None
        for fn in (lib.bt_seek_tick, lib.bt_seek_decide):
            fn.argtypes = [ctypes.c_void_p, ctypes.POINTER(self.Inputs), ctypes.POINTER(self.Command)]
            fn.restype = ctypes.c_int8
        lib.bt_seek_sense.argtypes = [ctypes.c_void_p, ctypes.POINTER(self.Inputs)]
        lib.bt_seek_sense.restype = None
        lib.bt_seek_tick_many.argtypes = [ctypes.c_void_p, ctypes.c_uint32, ctypes.c_void_p, ctypes.c_void_p,
                                          ctypes.c_void_p, ctypes.c_int32]
        lib.bt_seek_tick_many.restype = None
        lib.bt_seek_halt.argtypes = [ctypes.c_void_p]
        lib.bt_seek_halt.restype = None
        lib.bt_seek_set_param.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_double]
        lib.bt_seek_set_param.restype = ctypes.c_int
        lib.bt_seek_node_status.argtypes = [ctypes.c_void_p, ctypes.c_int16]
        lib.bt_seek_node_status.restype = ctypes.c_int8
        lib.bt_seek_share.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint8)]
        lib.bt_seek_share.restype = ctypes.c_int32
        lib.bt_seek_hear.argtypes = [ctypes.c_void_p, ctypes.c_int64, ctypes.POINTER(ctypes.c_uint8), ctypes.c_int32]
        lib.bt_seek_hear.restype = ctypes.c_int
        lib.bt_seek_shared_many.argtypes = [ctypes.c_void_p, ctypes.c_uint32, ctypes.c_int32, ctypes.c_void_p]
        lib.bt_seek_shared_many.restype = None
        lib.bt_seek_team_many.argtypes = [ctypes.c_void_p, ctypes.c_uint32, ctypes.c_int32, ctypes.c_void_p,
                                          ctypes.c_void_p]
        lib.bt_seek_team_many.restype = None
        self._values = None
        if self.values is not None:
            lib.bt_seek_set_values.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
            lib.bt_seek_set_values.restype = None
            self._values = (ctypes.c_double * max(1, len(self.values)))(*self.values)

    def init_state(self, ptr: Any, seed: int, drone: int = 0) -> None:
        """Start a run's state at ``ptr``: its parameters' values (a host library), then ``bt_seek_init`` (for drone
        ``drone`` of a swarm, ``bt_seek_init_drone``: its streams keyed by its number, as the reference's)."""
        if self._values is not None:
            self.lib.bt_seek_set_values(ptr, self._values)
        if drone:
            self.lib.bt_seek_init_drone(ptr, int(seed) & 0xFFFFFFFFFFFFFFFF, int(drone))
        else:
            self.lib.bt_seek_init(ptr, int(seed) & 0xFFFFFFFFFFFFFFFF)

    def new_state(self, seed: int, drone: int = 0) -> "CState":
        """A fresh run's state, initialised with ``seed`` (for drone ``drone`` of a swarm: its streams keyed by it)."""
        return CState(self, seed, drone)


_LOADED: dict[tuple[str, str, str, str], tuple[Any, Path]] = {}


def load(program: Any, tree_name: str, window: int, followers: dict[str, tuple[str, ...]] | None = None,
         real: str = "float", tick_hz: float | None = None) -> CLibrary:
    """Generate, build (cached) and load ``program``'s C. The library is built for the tree's shape: the
    parameters' values are set in each new state (``bt_seek_set_values``), so every set of values of one tree
    (a sweep's grid, a tuning run's trials) shares one build."""
    sources = c_sources(program, tree_name, window, followers, tick_hz, values="table")
    key = (str(cache_dir()), sources["bt_seek_tree.c"], sources["bt_seek_tree.h"], real)
    if key not in _LOADED:
        _LOADED[key] = load_library(sources, real)
    lib, path = _LOADED[key]
    return CLibrary(lib, json.loads(sources["bt_seek_tree.json"]), real, path, tuple(param_values(program)))


def _real(value: float | None) -> float:
    return math.nan if value is None else float(value)


class CState:
    """One run's tree in C: its state, the inputs it is given and the command it gives back."""

    def __init__(self, lib: CLibrary, seed: int, drone: int = 0) -> None:
        self.libc, self.lib = lib, lib.lib
        self.buf = (ctypes.c_uint64 * ((lib.state_size + 7) // 8))()  # aligned for int64 and double
        self.ptr = ctypes.cast(self.buf, ctypes.c_void_p)
        self.inputs = lib.Inputs()
        self.command = lib.Command()
        self.pc = lib.Perception.from_buffer(self.buf)  # the state's first member
        lib.init_state(self.ptr, seed, drone)
        self._in_ref, self._cmd_ref = ctypes.byref(self.inputs), ctypes.byref(self.command)

    def set_inputs(self, t: float, reading: float | None, new: bool, ranges: dict[str, float | None], pose: Any,
                   flying: bool, landed: bool, battery: float | None) -> None:
        """The inputs of the next tick (``None``: not known)."""
        i = self.inputs
        i.t_ns = round(t * 1e9)
        if (self.libc.real == "float" and reading is not None and math.isfinite(reading)
                and abs(reading) > FLOAT_MAX):
            raise BtSeekError(f"at {t:.2f} s the sensor read {reading:g}, beyond the range of a float (at most "
                              f"{FLOAT_MAX:.4g} in size), which the tree's C in float (--engine c, the drone's "
                              "precision) cannot hold; run it with --engine c-double")
        i.reading = _real(reading)
        i.reading_new = 1 if new else 0
        i.flying, i.landed = int(bool(flying)), int(bool(landed))
        for k, d in enumerate(RANGE_DIRECTIONS):
            i.ranges[k] = _real(ranges.get(d))
        i.x, i.y, i.z, i.yaw = pose.x, pose.y, pose.z, pose.yaw
        i.battery = _real(battery)

    def sense(self) -> None:
        """Perceive the inputs set last (the filter takes a new reading), without ticking the tree."""
        self.lib.bt_seek_sense(self.ptr, self._in_ref)

    def tick(self) -> int:
        """Perceive and tick once; the root's status code."""
        return self.lib.bt_seek_tick(self.ptr, self._in_ref, self._cmd_ref)

    def decide(self) -> int:
        """Tick once on the perception as it stands (tests set it directly)."""
        return self.lib.bt_seek_decide(self.ptr, self._in_ref, self._cmd_ref)

    def halt(self) -> None:
        """Stop every node (py_trees' ``root.stop(INVALID)``)."""
        self.lib.bt_seek_halt(self.ptr)

    def statuses(self) -> list[int]:
        """Every node's status code, in pre-order."""
        return [self.lib.bt_seek_node_status(self.ptr, i) for i in range(len(self.libc.manifest["nodes"]))]

    def set_param(self, name: str, value: float) -> bool:
        """Set a tree parameter in every node that takes it; False for a name the tree lacks."""
        return self.lib.bt_seek_set_param(self.ptr, name.encode("utf-8"), float(value)) == 0

    def share(self) -> bytes:
        """This drone's packet of what its tree shares now (``bt_seek_share``: bt_seek.radio's format)."""
        buf = (ctypes.c_uint8 * P2P_MAX_DATA_SIZE)()
        return bytes(buf[:self.lib.bt_seek_share(self.ptr, buf)])

    def hear(self, sent_t: float, payload: bytes) -> bool:
        """A teammate's packet, sent at ``sent_t`` (s): kept as that drone's latest when it is one of this tree's
        (``bt_seek_hear``); False when it is not."""
        data = bytes(payload)[:P2P_MAX_DATA_SIZE + 1]
        buf = (ctypes.c_uint8 * max(1, len(data))).from_buffer_copy(data or b"\0")
        return bool(self.lib.bt_seek_hear(self.ptr, round(sent_t * 1e9), buf, len(data)))

    def ops(self) -> list[tuple[int, int, float, float, float]]:
        """This tick's commands, in order: (op, node, a, b, c)."""
        c = self.command
        if c.overflow:
            nodes = sorted({self.libc.manifest["nodes"][o.node]["name"] for o in c.ops[:c.n_ops]
                            if 0 <= o.node < len(self.libc.manifest["nodes"])})
            raise BtSeekError(f"at {self.inputs.t_ns / 1e9:.2f} s the tree gave more than {MAX_OPS} commands in one tick "
                              f"that could not be merged (from {', '.join(nodes)}); its C holds {MAX_OPS} "
                              "(docs/limits.md)")
        return [(o.op, o.node, o.a, o.b, o.c) for o in c.ops[:c.n_ops]]


def apply_ops(ops: list[tuple[int, int, float, float, float]], command: Any, ctx: Any, names: list[str]) -> None:
    """Replay one tick's commands on a world, in order, through a behaviour's command path
    (:class:`bt_seek.Command`); a declaration is reported to the run as the node that made it."""
    for op, node, a, b, c in ops:
        if op == OP_VELOCITY:
            command.set_velocity(a, b, c)
        elif op == OP_STOP:
            command.stop()
        elif op == OP_TAKEOFF:
            command.take_off(a, b)
        elif op == OP_LAND:
            command.land(a)
        elif op == OP_DECLARE:
            ctx.declare_source(names[node] if 0 <= node < len(names) else "?")
        else:
            raise BtSeekError(f"the tree's C gave an unknown command code {op}")


class Board(ctypes.Structure):
    """``bt_seek_board`` (bt_seek_flight.h): what the drone's log variables say at a tick."""

    _fields_ = [("run", ctypes.c_uint8), ("reading", ctypes.c_float), ("reading_new", ctypes.c_uint8),
                ("x", ctypes.c_float), ("y", ctypes.c_float), ("z", ctypes.c_float), ("yaw_deg", ctypes.c_float),
                ("range_mm", ctypes.c_uint16 * len(RANGE_DIRECTIONS)), ("vbat", ctypes.c_float)]


class Setpoint(ctypes.Structure):
    """``bt_seek_setpoint`` (bt_seek_flight.h): what to send this tick."""

    _fields_ = [("send", ctypes.c_uint8), ("motors_off", ctypes.c_uint8), ("vx", ctypes.c_float),
                ("vy", ctypes.c_float), ("yaw_rate_deg", ctypes.c_float), ("z", ctypes.c_float)]


#: bt_seek_flight_get's fields, by name.
FLIGHT_FIELDS = {"phase": 0, "end": 1, "state": 2, "status": 3, "ticks": 4, "decisions": 5, "decision": 6, "action": 7,
                 "heard": 8, "ignored": 9, "told": 10, "shared_heard": 11, "shared_told": 12}
PHASES = ("idle", "running", "landing", "done")
ENDS = ("none", "declared", "tree_success", "tree_failure", "stopped", "sensor", "battery", "timeout", "landed",
        "team_declared")
#: The most bytes of a peer-to-peer packet (the firmware's P2P_MAX_DATA_SIZE).
P2P_MAX_DATA_SIZE = 60


class OnboardFlight:
    """The on-board app's flight (bt_seek_flight.c around the tree's C), loaded on the host: what
    ``cfsim --onboard`` runs inside the simulated drone, and what the tests fly against a fake drone.
    The library is built in float, as the drone's."""

    def __init__(self, sources: dict[str, str], period_ms: int, max_time_ms: int,
                 params: dict[str, float] | None = None, sensor_period_ms: int = 200,
                 ranges: dict[str, tuple[float, float]] | None = None, land_velocity: float = 0.3) -> None:
        from .generate import runtime_text

        #: the app's own settings' defaults (btseek.max_time, ...), as bt_seek_app.c has them
        self.settings = {"max_time": max_time_ms / 1000.0, "sensor_timeout": 3.0, "min_vbat": 3.1,
                         "land_velocity": land_velocity}
        #: the tree's settable parameters and their defaults (the app's btseek.<name>), and their ranges
        self.params = dict(params or {})
        self.ranges = dict(ranges or {})
        self.period_ms, self.sensor_period_ms, self.max_time_ms = period_ms, sensor_period_ms, max_time_ms

        files = {k: v for k, v in sources.items() if not k.endswith(".json")}
        files["bt_seek_flight.h"] = runtime_text("bt_seek_flight.h")
        files["bt_seek_flight.c"] = runtime_text("bt_seek_flight.c")
        self.manifest = json.loads(sources["bt_seek_tree.json"])
        lib = self.lib = load_library(files, "float")[0]
        lib.bt_seek_flight_sizeof.restype = ctypes.c_uint32
        lib.bt_seek_flight_get.restype = ctypes.c_int32
        lib.bt_seek_flight_get.argtypes = [ctypes.c_void_p, ctypes.c_int]
        lib.bt_seek_flight_defaults.argtypes = [ctypes.c_void_p, ctypes.c_uint32, ctypes.c_uint32]
        lib.bt_seek_flight_start.argtypes = [ctypes.c_void_p, ctypes.c_uint64, ctypes.c_uint32]
        lib.bt_seek_flight_step.argtypes = [ctypes.c_void_p, ctypes.c_uint32, ctypes.POINTER(Board), ctypes.POINTER(Setpoint)]
        lib.bt_seek_flight_step.restype = ctypes.c_uint8
        lib.bt_seek_set_param.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_double]
        lib.bt_seek_set_param.restype = ctypes.c_int
        lib.bt_seek_flight_hear.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint8), ctypes.c_uint32]
        lib.bt_seek_flight_hear.restype = ctypes.c_int
        lib.bt_seek_flight_tell.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_uint8), ctypes.c_uint32]
        lib.bt_seek_flight_tell.restype = ctypes.c_uint32
        self.buf = (ctypes.c_uint64 * ((lib.bt_seek_flight_sizeof() + 7) // 8))()
        self.ptr = ctypes.cast(self.buf, ctypes.c_void_p)
        self.tree_offset = self._tree_offset()
        lib.bt_seek_flight_defaults(self.ptr, period_ms, max_time_ms)
        self.board, self.setpoint = Board(), Setpoint()

    def _tree_offset(self) -> int:
        # bt_seek_set_param takes the tree's state, which bt_seek_flight holds; its offset is found by
        # asking the library (the flight's first bytes are settings, the tree follows them)
        self.lib.bt_seek_flight_tree.restype = ctypes.c_void_p
        self.lib.bt_seek_flight_tree.argtypes = [ctypes.c_void_p]
        return int(self.lib.bt_seek_flight_tree(self.ptr)) - int(self.ptr.value)

    def start(self, seed: int, now_ms: int, params: dict[str, float] | None = None) -> None:
        """A new run, with the tree's parameters set as the app sets them from btseek.*."""
        self.lib.bt_seek_flight_start(self.ptr, int(seed) & 0xFFFFFFFFFFFFFFFF, now_ms)
        tree = ctypes.c_void_p(int(self.ptr.value) + self.tree_offset)
        for k, v in (params or {}).items():
            lo, hi = self.ranges.get(k, (-3.0e38, 3.0e38))
            value = in_range(float(v), lo, hi, self.params.get(k, 0.0))  # as the app does (bt_seek_app.c)
            if self.lib.bt_seek_set_param(tree, k.encode("utf-8"), value) != 0:
                raise BtSeekError(f"the tree has no parameter '{k}'")

    def step(self, now_ms: int) -> Setpoint:
        """One tick on ``self.board``; the setpoint to send."""
        self.lib.bt_seek_flight_step(self.ptr, now_ms, ctypes.byref(self.board), ctypes.byref(self.setpoint))
        return self.setpoint

    def hear(self, payload: bytes) -> int:
        """A teammate's peer-to-peer packet, as the app's P2P callback hands it over: 1 for a declaration (the run
        ends at the next step, landing), 2 for its shares (the tree's team from the next tick), 0 for anything else
        (counted: ``get("ignored")``)."""
        data = bytes(payload)[:P2P_MAX_DATA_SIZE + 1]  # one byte over: a packet too long stays too long
        buf = (ctypes.c_uint8 * max(1, len(data))).from_buffer_copy(data or b"\0")
        return int(self.lib.bt_seek_flight_hear(self.ptr, buf, len(data)))

    def tell(self) -> bytes:
        """The packet the app broadcasts after this step (its declaration, for a while after it declared), or b""."""
        buf = (ctypes.c_uint8 * P2P_MAX_DATA_SIZE)()
        n = self.lib.bt_seek_flight_tell(self.ptr, buf, P2P_MAX_DATA_SIZE)
        return bytes(buf[:n])

    def get(self, what: str) -> int:
        """A field of the flight: ``phase``, ``end``, ``state``, ``status``, ``ticks``, ``decisions``, ..."""
        return self.lib.bt_seek_flight_get(self.ptr, FLIGHT_FIELDS[what])

    @property
    def phase_name(self) -> str:
        """The flight's phase: ``idle``, ``running``, ``landing`` or ``done``."""
        return PHASES[self.get("phase")]

    @property
    def end_name(self) -> str:
        """Why the last run ended (``none`` while it goes on): ``declared``, ``stopped``, ``sensor``, ..."""
        return ENDS[self.get("end")]

    def perception(self) -> Any:
        """The tree's perception (its signal keys), read in place."""
        return structs(ctypes.c_float)[3].from_buffer(self.buf, self.tree_offset)

    def setting(self, name: str, value: float) -> float:
        """An app setting (``max_time``, ``sensor_timeout``, ``min_vbat``, ``land_velocity``) as the app takes it:
        ``value`` in its range, else its default."""
        lo, hi = APP_SETTINGS[name]
        return in_range(float(value), lo, hi, self.settings[name])

    def set(self, **settings: float) -> None:
        """The fail-safes' settings (sensor_timeout_ms, min_vbat, land_velocity, max_time_ms) and the drone's number in
        a team (drone), as numbers in range."""
        for k, v in settings.items():
            fn = getattr(self.lib, f"bt_seek_flight_set_{k}")
            fn.argtypes = [ctypes.c_void_p, ctypes.c_double]
            fn(self.ptr, float(v))


def onboard_flight(tf: Any, reg: Any = None) -> OnboardFlight:
    """The on-board app of tree file ``tf`` (its C and the flight around it), built for this machine and
    loaded: what a simulated drone runs as its app (``bt-seek cfsim --onboard``).

    Raises:
        BtSeekError: a node has no C form (named), or no C compiler (the message says what to install).
    """
    from ...contracts.registry import registry
    from ...tree.factory import make_sensor
    from .export import param_defaults, param_ranges, tree_sources

    reg = reg or registry()
    sources, _, program = tree_sources(tf, reg)
    sensor = make_sensor(tf, reg)
    period_ms = round(1000.0 / float(tf.run["tick_hz"]))
    sensor_ms = sensor_period_ms(sensor.rate_hz)
    defaults = param_defaults(sources, program)
    return OnboardFlight(sources, period_ms, int(float(tf.run["max_time"]) * 1000), defaults, sensor_ms,
                         param_ranges(program, defaults), float(tf.run["land_velocity"]))
