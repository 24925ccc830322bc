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
from .build import build_library
from .generate import c_sources

OP_VELOCITY, OP_STOP, OP_TAKEOFF, OP_LAND, OP_DECLARE = 1, 2, 3, 4, 5
MAX_OPS = 8


def _structs(real: Any) -> tuple[type, type, type, type]:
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
                    ("declared", ctypes.c_uint8), ("count", ctypes.c_int32), ("head", ctypes.c_int32)]

    return Inputs, Op, Command, Perception


@dataclass
class CLibrary:
    """A built tree: the loaded library, its manifest and its struct types."""

    lib: Any
    manifest: dict[str, Any]
    real: str
    path: Path

    def __post_init__(self) -> None:
        self.ctype = ctypes.c_float if self.real == "float" else ctypes.c_double
        self.Inputs, self.Op, self.Command, self.Perception = _structs(self.ctype)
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
        for fn in (lib.bt_seek_tick, lib.bt_seek_decide):
            fn.argtypes = [ctypes.c_void_p, ctypes.POINTER(self.Inputs), ctypes.POINTER(self.Command)]
            fn.restype = ctypes.c_int8
        lib.bt_seek_sense.argtypes = [ctypes.c_void_p, ctypes.POINTER(self.Inputs)]
        lib.bt_seek_sense.restype = None
        lib.bt_seek_halt.argtypes = [ctypes.c_void_p]
        lib.bt_seek_halt.restype = None
        lib.bt_seek_set_param.argtypes = [ctypes.c_void_p, ctypes.c_char_p, ctypes.c_double]
        lib.bt_seek_set_param.restype = ctypes.c_int

    def new_state(self, seed: int) -> "CState":
        """A fresh run's state, initialised with ``seed``."""
        return CState(self, seed)


_LOADED: dict[tuple[str, str], CLibrary] = {}


def load(program: Any, tree_name: str, window: int, followers: dict[str, tuple[str, ...]] | None = None,
         real: str = "float", tick_hz: float | None = None) -> CLibrary:
    """Generate, build (cached) and load ``program``'s C."""
    sources = c_sources(program, tree_name, window, followers, tick_hz)
    path = build_library(sources, real)
    key = (str(path), real)
    if key not in _LOADED:
        _LOADED[key] = CLibrary(ctypes.CDLL(str(path)), json.loads(sources["bt_seek_tree.json"]), real, path)
    return _LOADED[key]


def _real(value: float | None) -> float:
    return math.nan if value is None else float(value)


class CState:
    """One run's tree in C: its state, the inputs it is given and the command it gives back."""

    def __init__(self, lib: CLibrary, seed: int) -> None:
        self.libc, self.lib = lib, lib.lib
        self.buf = (ctypes.c_uint64 * ((lib.state_size + 7) // 8))()  # aligned for int64 and double
        self.ptr = ctypes.cast(self.buf, ctypes.c_void_p)
        self.inputs = lib.Inputs()
        self.command = lib.Command()
        self.pc = lib.Perception.from_buffer(self.buf)  # the state's first member
        self.lib.bt_seek_init(self.ptr, int(seed) & 0xFFFFFFFFFFFFFFFF)
        self._in_ref, self._cmd_ref = ctypes.byref(self.inputs), ctypes.byref(self.command)

    def set_inputs(self, t: float, reading: float | None, new: bool, ranges: dict[str, float | None], pose: Any,
                   flying: bool, landed: bool, battery: float | None) -> None:
        """The inputs of the next tick (``None``: not known)."""
        i = self.inputs
        i.t_ns = round(t * 1e9)
        i.reading = _real(reading)
        i.reading_new = 1 if new else 0
        i.flying, i.landed = int(bool(flying)), int(bool(landed))
        for k, d in enumerate(RANGE_DIRECTIONS):
            i.ranges[k] = _real(ranges.get(d))
        i.x, i.y, i.z, i.yaw = pose.x, pose.y, pose.z, pose.yaw
        i.battery = _real(battery)

    def tick(self) -> int:
        """Perceive and tick once; the root's status code."""
        return self.lib.bt_seek_tick(self.ptr, self._in_ref, self._cmd_ref)

    def decide(self) -> int:
        """Tick once on the perception as it stands (tests set it directly)."""
        return self.lib.bt_seek_decide(self.ptr, self._in_ref, self._cmd_ref)

    def halt(self) -> None:
        """Stop every node (py_trees' ``root.stop(INVALID)``)."""
        self.lib.bt_seek_halt(self.ptr)

    def set_param(self, name: str, value: float) -> bool:
        """Set a tree parameter in every node that takes it; False for a name the tree lacks."""
        return self.lib.bt_seek_set_param(self.ptr, name.encode("utf-8"), float(value)) == 0

    def ops(self) -> list[tuple[int, int, float, float, float]]:
        """This tick's commands, in order: (op, node, a, b, c)."""
        c = self.command
        if c.overflow:
            raise BtSeekError(f"the tree gave more than {MAX_OPS} commands in one tick")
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
