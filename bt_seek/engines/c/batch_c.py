"""The batch engine's tree as C: N runs of the tree's C, ticked in one call a tick.

:class:`CMachine` is what ticks the tree in a batch (:mod:`bt_seek.engines.batch`): it is given the
batch's perception inputs (from the numpy batch world), ticks every episode's ``bt_seek_state`` in one call
(``bt_seek_tick_many``), and replays each episode's commands on the batch world in the order the tree gave them,
op slot by op slot, so that every episode's world sees its commands as the reference's world does. The C is
built in double: ``--engine c-double`` gives the reference's statuses and commands bit for bit, so the batch's
episodes are the reference's. Every behaviour's C is its derived or named C form; a tree with a node that has
none is refused (:class:`~bt_seek.errors.NotCompilable`), and a sweep then runs it on the reference engine.
"""

from __future__ import annotations

import ctypes
from typing import Any

import numpy as np

from ...contracts.world import RANGE_DIRECTIONS
from ...errors import BtSeekError
from ..compiled import Program
from .host import MAX_OPS, OP_DECLARE, OP_LAND, OP_STOP, OP_TAKEOFF, OP_VELOCITY, CLibrary, load


class CMachine:
    """A :class:`Program`'s C for N episodes: the state of every episode's tree, and their tick."""

    def __init__(self, program: Program, n: int, seeds: list[int], tree_name: str, window: int,
                 followers: dict[str, tuple[str, ...]] | None = None, tick_hz: float | None = None,
                 drones: list[int] | None = None) -> None:
        self.program, self.n = program, n
        self.libc: CLibrary = load(program, tree_name, window, followers, real="double", tick_hz=tick_hz)
        self.words = (self.libc.state_size + 7) // 8  # each state aligned for int64 and double
        self.states = np.zeros((n, self.words), dtype=np.uint64)
        for i, seed in enumerate(seeds):  # a swarm's row: its drone's number keys its streams
            self.libc.init_state(ctypes.c_void_p(self.states[i].ctypes.data), seed, drones[i] if drones else 0)
        self.inputs = np.zeros(n, dtype=np.dtype(self.libc.Inputs))  # the C's structs, field for field
        self.cmds = np.zeros(n, dtype=np.dtype(self.libc.Command))
        self.cmds["tip"] = -1
        self.cmds["decision_node"] = -1
        self._seq = np.full(n, -1, dtype=np.int64)
        self.names = [nd.name for nd in program.nodes]

    def compact(self, keep: np.ndarray) -> None:
        """Keep only the episodes ``keep``."""
        self.states = np.ascontiguousarray(self.states[keep])
        self.inputs = self.inputs[keep]
        self.cmds = self.cmds[keep]
        self._seq = self._seq[keep]
        self.n = len(keep)

    def tick(self, b: Any, m: np.ndarray, live: np.ndarray) -> np.ndarray:
        """Perceive every ``live`` episode (the C keeps its own perception) and tick those in ``m``; the root's
        statuses."""
        self._inputs(b)
        what = np.where(m, 2, np.where(live, 1, 0)).astype(np.uint8)
        self.cmds["decision_node"] = -1
        self.libc.lib.bt_seek_tick_many(ctypes.c_void_p(self.states.ctypes.data), self.words * 8,
                                        ctypes.c_void_p(self.inputs.ctypes.data), ctypes.c_void_p(self.cmds.ctypes.data),
                                        ctypes.c_void_p(what.ctypes.data), self.n)
        self._apply(b, m)
        return self.cmds["status"].astype(np.int8)

    def _inputs(self, b: Any) -> None:
        w, i = b.world, self.inputs
        i["t_ns"] = round(b.t * 1e9)
        value, seq = w.signal()
        i["reading"] = value
        i["reading_new"] = seq != self._seq  # as the runner's C tree: a reading is new when its sequence moved
        self._seq = np.array(seq, dtype=np.int64)
        i["flying"], i["landed"] = b.flying, b.landed
        i["ranges"] = b.ranges[:, :len(RANGE_DIRECTIONS)]
        i["x"], i["y"], i["z"], i["yaw"] = w.x, w.y, w.z, w.yaw
        battery = w.battery()
        i["battery"] = np.nan if battery is None else battery

    def _apply(self, b: Any, m: np.ndarray) -> None:
        """Each ticked episode's commands, op slot by op slot: every episode's in its own order."""
        c, world = self.cmds, b.world
        if np.any(c["overflow"][m]):
            first = int(np.flatnonzero(m & (c["overflow"] != 0))[0])
            raise BtSeekError(f"at {b.t:.2f} s an episode's tree gave more than {MAX_OPS} commands in one tick "
                              f"(episode row {first}); its C holds {MAX_OPS} (docs/limits.md)")
        n_ops = np.where(m, c["n_ops"], 0)
        ops = c["ops"]
        for k in range(int(n_ops.max(initial=0))):
            slot = ops[:, k]
            here = n_ops > k
            code = np.where(here, slot["op"], 0)
            a, bb, cc = slot["a"], slot["b"], slot["c"]
            rows = code == OP_VELOCITY
            if rows.any():
                world.set_velocity(rows, a, bb, cc)
            rows = code == OP_STOP
            if rows.any():
                world.stop(rows)
            for op, call in ((OP_TAKEOFF, world.take_off), (OP_LAND, world.land)):
                rows = code == op
                if rows.any():
                    _by_value(rows, a if op == OP_LAND else np.stack([a, bb], axis=1), call)
            rows = code == OP_DECLARE
            if rows.any():
                b.declare(rows)

    def tip(self) -> np.ndarray:
        """Each episode's tip node index (-1: none), as the C's command reports it."""
        return self.cmds["tip"].astype(np.int64)

    def decisions(self) -> np.ndarray:
        """Each episode's decision this tick: the first counted decision leaf that started, -1 for none."""
        return self.cmds["decision_node"].astype(np.int64)


def _by_value(rows: np.ndarray, values: np.ndarray, call: Any) -> None:
    """``call(mask, *value)`` once per distinct value among ``rows`` (take-off and land take scalars)."""
    picked = values[rows]
    for v in np.unique(picked, axis=0):
        same = rows.copy()
        same[rows] = np.all(picked == v, axis=1) if picked.ndim > 1 else picked == v
        call(same, *(float(x) for x in np.atleast_1d(v)))
