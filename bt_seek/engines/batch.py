"""The batch engine: a tree's C ticked for many episodes at once, in a world's batch form.

The reference engine (py_trees and a world, one episode at a time) defines what a tree does. This engine runs the
same tree for N episodes at once: the tree's C (derived from its behaviours' Python, :mod:`bt_seek.engines.c`, and
built in double) ticks every episode's state in one call a tick (:class:`bt_seek.engines.c.batch_c.CMachine`), fed
by the world's batch form and handing back each episode's commands. The world and its sensor model supply their
batch forms through the public contracts (:mod:`bt_seek.contracts.batch`):

- a world class's ``batch(options, scenario, sensor, seeds)`` gives a :class:`~bt_seek.BatchWorld`;
- a sensor model's :meth:`~bt_seek.FieldModel.batch` gives a :class:`~bt_seek.BatchField` (or, for a model with
  none, :class:`~bt_seek.PerEpisodeField` runs one reference model per episode).

A tree with a node that has no C (a plugin behaviour outside the subset C is derived from, ``Parallel``) is not
run here: :func:`check_batch` says why, and a sweep runs it on the reference engine.

Each episode keeps its own random streams (the same ones a reference run of its seed would use), so an episode's
result is a function of its tree, world config and seed, whatever else runs in the same batch.
``docs/performance.md`` says which parts are proven equal to the reference episode by episode, or in distribution.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from .compiled import NotCompilable, Program, compile_tree
from ..outcomes import LANDING_LIMIT_S
from ..contracts.batch import (NAMES, BatchDraws, BatchField, BatchLeaf, BatchStatus, BatchWorld,
                               PerEpisodeField, take_rows)
from ..contracts.world import RANGE_DIRECTIONS
from ..errors import PluginError

__all__ = ["BatchDraws", "BatchField", "BatchLeaf", "BatchStatus", "BatchWorld", "Batch", "NotCompilable",
           "PerEpisodeField", "run_batch"]

SUCCESS, FAILURE = BatchStatus.SUCCESS, BatchStatus.FAILURE


class Batch:
    """What the engine keeps of each episode's flight between the world and the tree: the shared clock, the
    flight state as perceived at the start of a tick (what the tree's C reads as ``flying`` and ``landed``: a
    command earlier in the same tick does not change what a later node reads), the range readings, and the
    declarations (the first one is the one judged). The tree's C keeps its own perception (the moving
    average and the rest of the reference's :class:`~bt_seek.run.perception.Perceiver`)."""

    ROWS = ("ranges", "flying", "landed", "declared", "declared_t", "seeds", "ids")

    def __init__(self, world: BatchWorld, seeds: list[int]) -> None:
        n = world.n
        self.n, self.world, self.seeds = n, world, list(seeds)
        self.t = 0.0
        self.ranges = np.full((n, len(RANGE_DIRECTIONS)), np.nan)
        self.flying = np.zeros(n, dtype=bool)
        self.landed = np.ones(n, dtype=bool)
        self.declared = np.zeros(n, dtype=bool)
        self.declared_t = np.full(n, np.nan)
        self.ids = np.arange(n)  # each row's episode, through compaction

    def compact(self, keep: np.ndarray) -> None:
        """Keep only the episodes ``keep``, here and in the world."""
        take_rows(self, self.ROWS, keep)
        self.n = len(keep)
        self.world.compact(keep)

    def now(self) -> float:
        """The shared clock's time (s)."""
        return self.t

    def declare(self, m: np.ndarray) -> None:
        """The episodes in ``m`` declare the source here (the first declaration is the one judged)."""
        first = m & ~self.declared
        self.declared_t[first] = self.t
        self.declared |= m

    def sense(self, t: float) -> None:
        """Read the world's flight state and ranges for the tick at ``t``."""
        self.t = t
        self.ranges = self.world.ranges()
        self.flying = np.array(self.world.flying, dtype=bool)
        self.landed = np.array(self.world.landed, dtype=bool)


def _world_batch(tf: Any, reg: Any, sensor: Any, seeds: list[int]) -> BatchWorld:
    from ..tree.factory import make_batch_world

    world = make_batch_world(tf, reg, sensor, seeds)
    if world is None:
        has_form = getattr(reg.load("world", tf.world.name), "batch", None) is not None
        raise NotCompilable(f"world '{tf.world.name}' has no batch form"
                            + (f" for sensor '{tf.sensor.name}'" if has_form else ""))
    return world


def prepare(tf: Any, reg: Any = None) -> tuple[Any, Program, Any]:
    """Build ``tf``'s tree and sensor and compile the tree for its C; raises :class:`NotCompilable` when a node has
    no C (or no C compiler is found), so the caller can fall back to the reference engine."""
    from ..tree.builder import build_tree
    from ..contracts.registry import registry as default_registry
    from ..tree.factory import make_sensor
    from .c.build import find_compiler

    reg = reg or default_registry()
    built = build_tree(tf, reg)
    _warn_unused_batch_forms(built.root)
    program = compile_tree(built.root, form="c")
    if find_compiler() is None:
        raise NotCompilable("no C compiler here (bt-seek run --engine c says how to get one)")
    return built, program, make_sensor(tf, reg)


def check_batch(tf: Any, seed: int = 0, reg: Any = None) -> list[str]:
    """Raise :class:`NotCompilable` (naming the part) when the batch engine cannot run ``tf``: a node with no C,
    no C compiler, or a world or sensor with no batch form. Returns ``[]`` (it once listed the leaves run per
    episode inside a batch, which no engine does any more)."""
    from ..contracts.registry import registry as default_registry

    reg = reg or default_registry()
    built, program, sensor = prepare(tf, reg)
    _check_team(built, _world_batch(tf, reg, sensor, [seed]))
    return []


def _check_team(built: Any, world: BatchWorld) -> None:
    """A swarm in a batch flies the reference's radio (:class:`bt_seek.engines.batch_radio.BatchRadio`) between its
    drones' C: a tree's shares must fit a packet, as the runner refuses at load."""
    if getattr(world, "team", 1) < 2:
        return
    from ..radio import check_shares, tree_shares

    check_shares(tree_shares(built.root.iterate()), "the tree's shares")


_WARNED: set[type] = set()


def _warn_unused_batch_forms(root: Any) -> None:
    """A plugin behaviour that names a batch form: the form is not used (the tree's C is, or, where the behaviour
    has no C, the reference engine), and deprecated; a warning once per class, at the class (the compatibility
    promise: docs/plugins.md)."""
    from ..contracts.behaviour import SeekBehaviour
    from ..errors import warn_deprecated_at

    for node in root.iterate():
        cls = type(node)
        if cls in _WARNED or not isinstance(node, SeekBehaviour):
            continue
        if cls.batch is not SeekBehaviour.batch:  # a plugin written before batch_form: batch() overridden
            _WARNED.add(cls)
            warn_deprecated_at(cls, f"{cls.__name__} overrides batch() to give a batch form, but the batch engine now "
                                    "ticks the tree's C (derived from its Python): the form is not used, and "
                                    "deprecated; drop the override (docs/plugins.md, \"Batch forms\")")
            continue
        if getattr(cls, "batch_form", None) is None:
            continue
        _WARNED.add(cls)
        warn_deprecated_at(cls, f"{cls.__name__} names a batch form (batch_form = {cls.batch_form!r}), but the batch "
                                "engine now ticks the tree's C (derived from its Python): the batch form is not used, "
                                "and deprecated; drop batch_form (docs/plugins.md, \"Batch forms\")")


#: what ``run_batch``'s ``tree`` may be: every one is the tree's C now (``numpy`` named the numpy machine, gone)
TREE_FORMS = ("auto", "c")


def run_batch(tf: Any, seeds: list[int], reg: Any = None, with_scenes: bool = False,
              prepared: tuple[Any, Program, Any] | None = None,
              on_tick: Callable[[int], None] | None = None, tree: str = "auto") -> list[dict[str, Any]]:
    """Run ``tf`` once for each seed in ``seeds``, all at once; each episode's summary (the keys a
    sweep keeps, :data:`bt_seek.sweep.execution.EPISODE_KEYS`), in the order of ``seeds``. With
    ``with_scenes``, each also carries its world's ``static_scene()`` as ``scene``. ``prepared`` is
    what :func:`prepare` gave for ``tf``, when the caller has it already. ``on_tick(n)`` is called after
    each tick with the number of episodes it stepped (a sweep's progress counts episode-ticks). The tree's C
    ticks every episode in one call a tick (:class:`bt_seek.engines.c.batch_c.CMachine`); ``tree`` is kept for
    callers that named it (``"auto"`` or ``"c"``, the same now).

    Raises:
        NotCompilable: a node has no C, no C compiler is found, or the world or the sensor has no batch form.
    """
    from ..contracts.registry import registry as default_registry

    from ..errors import ReadingError

    if tree not in TREE_FORMS:
        raise ValueError(f"run_batch(tree={tree!r}): the batch engine ticks a tree's C only (valid: "
                         f"{', '.join(TREE_FORMS)}); the numpy machine is gone (CHANGELOG, 0.4)")
    reg = reg or default_registry()
    built, program, sensor = prepared or prepare(tf, reg)
    world = _world_batch(tf, reg, sensor, seeds)
    _check_team(built, world)
    team = getattr(world, "team", 1)  # BatchWorld.team; a world written before swarms has none
    episodes = _TeamEpisodes if team > 1 else _Episodes
    if team > 1 and on_tick is not None:  # progress counts episode-ticks: a swarm's rows are drone-ticks
        count = on_tick
        on_tick = lambda rows: count(rows // team)  # noqa: E731 - the live rows are whole episodes
    try:
        return episodes(tf, built, program, world, seeds, with_scenes).run(on_tick)
    except ReadingError as exc:  # a sensor model run per episode gave a non-number: the sensor's error, named
        where = f", from sample() at {exc.where}" if exc.where else ""
        raise PluginError(f"sensor '{tf.sensor.name}' {exc}{where} (in a batch of seeds {seeds[0]}..{seeds[-1]})") from exc


class _Episodes:
    """The runner's loop (:meth:`bt_seek.Runner._loop` and ``_end_of_tick``) over N episodes.

    Each episode's summary is made the tick it ends; once at most half of the rows are still live,
    the finished ones are dropped from every array (world, sensor, tree, perception, here), so
    the long episodes at the end of a batch step only themselves."""

    ROWS = ("ids", "live", "landing_since", "root_status", "has_flown", "path", "lx", "ly", "start_distance",
            "declared_distance", "first_within", "action_time", "last_action", "last_t", "decision_counts",
            "radius")
    #: below this many rows a batch is not compacted any further (the arrays' overhead is fixed)
    MIN_ROWS = 32

    def __init__(self, tf: Any, built: Any, program: Program, world: BatchWorld, seeds: list[int],
                 with_scenes: bool = False) -> None:
        n = world.n
        self.tf, self.program, self.world, self.n, self.with_scenes = tf, program, world, n, with_scenes
        from .c.batch_c import CMachine

        drones = getattr(world, "drone", None)  # a swarm's rows: each drone's number keys its streams
        self.machine = CMachine(program, n, seeds, tf.name, built.core["window"], built.followers, tf.run["tick_hz"],
                                None if drones is None else [int(k) for k in drones])
        self.b = Batch(world, seeds)
        self.results: list[dict[str, Any] | None] = [None] * n
        self.ids = np.arange(n)
        self.live = np.ones(n, dtype=bool)
        self.landing_since = np.full(n, np.nan)
        self.root_status = np.zeros(n, dtype=np.int8)
        self.has_flown = np.zeros(n, dtype=bool)
        self.path = np.zeros(n)
        x, y, d, _ = world.truth()
        self.lx, self.ly = x.copy(), y.copy()
        self.start_distance = d.copy()
        self.declared_distance = np.full(n, np.nan)
        self.first_within = np.full((n, 2), np.nan)
        self.actions = sorted({nd.action for nd in program.nodes if nd.action} | {"land"})
        self.action_of = np.array([self.actions.index(nd.action) if nd.action else -1 for nd in program.nodes]
                                  + [-1])  # [-1]: no tip
        self.action_time = np.zeros((n, len(self.actions)))
        self.last_action = np.full(n, -1)
        self.last_t = np.full(n, np.nan)
        self.kinds = sorted({nd.decision for nd in program.leaves if nd.counts_decision and nd.decision})
        self.kind_of = np.array([self.kinds.index(nd.decision) if nd.counts_decision and nd.decision else -1
                                 for nd in program.nodes] + [-1])
        self.decision_counts = np.zeros((n, len(self.kinds)), dtype=np.int64)
        self.radius = world.success_radius().copy()

    def run(self, on_tick: Callable[[int], None] | None = None) -> list[dict[str, Any]]:
        period_ns = round(1e9 / self.tf.run["tick_hz"])
        tick = 0
        while True:
            t = tick * period_ns * 1e-9
            stepped = int(self.live.sum()) if on_tick is not None else 0  # counted only for a sweep's progress
            self._tick(t, tick)
            if on_tick is not None:
                on_tick(stepped)
            left = int(self.live.sum())
            if not left:
                break
            if left <= self.n // 2 and self.n > self.MIN_ROWS:
                self._compact(np.flatnonzero(self.live))
            tick += 1
            self.world.advance(tick * period_ns * 1e-9)
        return [r for r in self.results if r is not None]

    def _compact(self, keep: np.ndarray) -> None:
        take_rows(self, self.ROWS, keep)
        self.machine.compact(keep)
        self.b.compact(keep)  # and the world
        self.n = len(keep)

    def _tick(self, t: float, tick: int) -> None:
        world, b, live = self.world, self.b, self.live
        b.sense(t)
        landing = ~np.isnan(self.landing_since)
        ticked = live & ~landing & self._flying_on()
        self._hear(t)
        status = self.machine.tick(b, ticked, live)
        self._tell(t, live)
        act = np.where(landing, self.actions.index("land"), np.where(ticked, self.action_of[self.machine.tip()], -1))
        decision = self.machine.decisions()
        self._observe(t, live, act, np.where(ticked, decision, -1))
        self.has_flown |= live & world.flying
        self._end_of_tick(t, tick, status, ticked, landing)

    def _flying_on(self) -> np.ndarray | bool:
        """The rows whose flight has not ended (one drone: its flight is its episode, which ``live`` says)."""
        return True

    def _hear(self, t: float) -> None:
        """Before the tick: what the radio brought (one drone: nothing)."""

    def _tell(self, t: float, live: np.ndarray) -> None:
        """After the tick: what each drone broadcasts (one drone: nothing)."""

    def _observe(self, t: float, live: np.ndarray, act: np.ndarray, decision: np.ndarray) -> None:
        """The observers the summary needs: path, action time, decisions, declaration, first within."""
        x, y, d, _ = self.world.truth()
        self.path[live] += np.hypot(x - self.lx, y - self.ly)[live]
        self.lx, self.ly = x.copy(), y.copy()
        rows = np.flatnonzero(live & (self.last_action >= 0))
        self.action_time[rows, self.last_action[rows]] += t - self.last_t[rows]
        self.last_action[live] = act[live]
        self.last_t[live] = t
        rows = np.flatnonzero(live & (decision >= 0))
        self.decision_counts[rows, self.kind_of[decision[rows]]] += 1
        newly = live & self.b.declared & np.isnan(self.declared_distance)
        self.declared_distance[newly] = d[newly]
        self._first_within(t, live, d)

    def _first_within(self, t: float, live: np.ndarray, d: np.ndarray) -> None:
        """The first tick the drone is within the success radius, and its path then."""
        within = live & np.isnan(self.first_within[:, 0]) & (d <= self.radius)
        self.first_within[within, 0] = t
        self.first_within[within, 1] = self.path[within]

    def _end_of_tick(self, t: float, tick: int, status: np.ndarray, ticked: np.ndarray,
                     landing: np.ndarray) -> None:
        """Why each live episode ends after this tick, and the landing that starts when the root ends."""
        world = self.world
        ended = self._flight_ends(t, status, ticked, landing, self.live.copy())
        if ended:
            _, _, d, coll = world.truth()
            for i, end in ended.items():
                row = self._summary(i, end, t, tick + 1, float(d[i]), int(coll[i]))
                if self.with_scenes:
                    row["scene"] = world.static_scene(i)
                self.results[int(self.ids[i])] = row
            self.live[list(ended)] = False

    def _flight_ends(self, t: float, status: np.ndarray, ticked: np.ndarray, landing: np.ndarray,
                     rest: np.ndarray) -> dict[int, str]:
        """Each row of ``rest`` whose flight ends after this tick, and why: the runner's ``_end_of_tick``, rule by
        rule and in its order. Starts the landing of a row whose root ended in the air."""
        world = self.world
        landed = world.landed
        ended: dict[int, str] = {}
        done = rest & self.b.declared & landed
        ended.update(dict.fromkeys(np.flatnonzero(done).tolist(), "declared"))
        rest = rest & ~done
        root_end = rest & ticked & ((status == SUCCESS) | (status == FAILURE))
        if root_end.any():
            self.root_status[root_end] = status[root_end]
            world.stop(root_end)
            for i in np.flatnonzero(root_end & landed).tolist():
                ended[i] = f"tree_{NAMES[int(status[i])].lower()}"
            up = root_end & ~landed
            if up.any():
                world.land(up, self.tf.run["land_velocity"])
                self.landing_since[up] = t
        rest &= ~root_end
        down = rest & landing & (landed | (t - self.landing_since >= LANDING_LIMIT_S))
        for i in np.flatnonzero(down).tolist():
            ended[i] = self._landed_end(i)
        rest &= ~landing
        came_down = rest & self.has_flown & landed
        if came_down.any():
            reasons = world.landing_reason()
            for i in np.flatnonzero(came_down).tolist():
                ended[i] = reasons[i] or "landed"
        rest &= ~came_down
        if t >= self.tf.run["max_time"]:
            ended.update(dict.fromkeys(np.flatnonzero(rest).tolist(), "timeout"))
        return ended

    def _landed_end(self, i: int) -> str:
        """Row ``i``'s end once the landing its root's end began is down."""
        return f"tree_{NAMES[int(self.root_status[i])].lower()}"

    def _summary(self, i: int, end: str, t: float, ticks: int, distance: float, collisions: int) -> dict[str, Any]:
        return self._summary_of(np.array([i]), i if self.b.declared[i] else None, end, t, ticks, distance, collisions)

    def _summary_of(self, rows: np.ndarray, first: int | None, end: str, t: float, ticks: int, distance: float,
                    collisions: int) -> dict[str, Any]:
        """An episode's summary over its drones' ``rows`` (one drone: one row), judged on row ``first``'s
        declaration (None: none); the path, decisions and action time are the rows' totals."""
        from ..outcomes import DeclaredAt, judge

        at = (DeclaredAt(float(self.b.declared_t[first]), float(self.declared_distance[first]),
                         float(self.radius[first])) if first is not None else None)
        verdict = judge(end, at)
        fw = self.first_within[rows[0]]
        return {
            "found": verdict.found,
            "outcome": verdict.outcome,
            "false_declaration": verdict.false_declaration,
            "declared_time_s": at.t if at else None,
            "sim_time_s": t,
            "ticks": ticks,
            "path_length_m": float(self.path[rows].sum()),
            "collisions": collisions,
            "start_distance_m": float(self.start_distance[rows[0]]),
            "final_distance_m": distance,
            "decisions": {k: int(c) for k, c in zip(self.kinds, self.decision_counts[rows].sum(axis=0)) if c},
            "action_time_s": {k: round(float(v), 6) for k, v in zip(self.actions, self.action_time[rows].sum(axis=0))
                              if v},
            "first_within_time_s": None if math.isnan(fw[0]) else float(fw[0]),
            "first_within_path_m": None if math.isnan(fw[1]) else float(fw[1]),
        }


class _TeamEpisodes(_Episodes):
    """:class:`_Episodes` for a swarm (the world's ``team``, N drones an episode): a row is a drone, drone k of
    episode e at row e N + k, and the runner's swarm rules (:meth:`bt_seek.Runner._end_of_tick` per drone, then
    ``_team_end``): a drone's flight ends by the one-drone rules and it stays down; once one drone has declared and
    landed the others stop and land (``team_declared``); the episode ends when every drone's flight has,
    ``declared`` if one declared, else as drone 0's ended. Its summary is the reference's swarm summary: the first
    declaration judged, the team's path and collisions, the nearest drone's distance, and ``team``."""

    ROWS = (*_Episodes.ROWS, "member_end", "team_landing")

    def __init__(self, tf: Any, built: Any, program: Program, world: BatchWorld, seeds: list[int],
                 with_scenes: bool = False) -> None:
        self.team = world.team
        super().__init__(tf, built, program, world, [s for s in seeds for _ in range(self.team)], with_scenes)
        self.episode_seeds = list(seeds)
        self.results = [None] * len(seeds)
        self.member_end = np.full(self.n, None, dtype=object)
        self.team_landing = np.zeros(self.n, dtype=bool)
        self.radio = None
        from ..radio import RadioSettings, tree_shares

        if tree_shares(built.root.iterate()):  # a tree that shares nothing sends nothing (as the runner's)
            from .batch_radio import BatchRadio

            section = tf.scenario.sub("radio") if "radio" in tf.scenario else None
            self.radio = BatchRadio(RadioSettings.parse(section), list(seeds), self.team)

    def _hear(self, t: float) -> None:
        if self.radio is not None:
            self.radio.deliver(t, self.machine)

    def _tell(self, t: float, live: np.ndarray) -> None:
        if self.radio is not None:
            self.radio.broadcast(t, round(t * 1e9), live & self._flying_on(), self.machine, self.world.x, self.world.y)

    def _compact(self, keep: np.ndarray) -> None:
        super()._compact(keep)
        if self.radio is not None:
            self.radio.compact(keep)

    def _flying_on(self) -> np.ndarray:
        """The drones whose own flight has not ended (an ended one stays down while its team flies on)."""
        return np.array([e is None for e in self.member_end.tolist()], dtype=bool)

    def _first_within(self, t: float, live: np.ndarray, d: np.ndarray) -> None:
        """The first tick any drone of an episode is within the success radius, and the team's path then."""
        n = self.team
        within = (live & (d <= self.radius)).reshape(-1, n).any(axis=1)
        fresh = within & np.isnan(self.first_within[::n, 0])
        if fresh.any():
            path = self.path.reshape(-1, n).sum(axis=1)
            rows = np.flatnonzero(fresh) * n
            self.first_within[rows, 0] = t
            self.first_within[rows, 1] = path[fresh]

    def _end_of_tick(self, t: float, tick: int, status: np.ndarray, ticked: np.ndarray,
                     landing: np.ndarray) -> None:
        world, n = self.world, self.team
        end = self.member_end
        for i, why in self._flight_ends(t, status, ticked, landing, self.live & self._flying_on()).items():
            end[i] = why
        # the team: a declaration lands the others; an episode ends when every drone's flight has
        ended_row = ~self._flying_on().reshape(-1, n)
        declared = (end == "declared").reshape(-1, n).any(axis=1)
        told = self.live & np.repeat(declared, n) & ~ended_row.ravel() & np.isnan(self.landing_since)
        if told.any():
            world.stop(told)
            world.land(told, self.tf.run["land_velocity"])
            self.landing_since[told] = t
            self.team_landing |= told
        over = self.live.reshape(-1, n)[:, 0] & ended_row.all(axis=1)
        if not over.any():
            return
        _, _, d, coll = world.truth()
        for e in np.flatnonzero(over).tolist():
            rows = np.arange(e * n, e * n + n)
            team_end = "declared" if declared[e] else str(end[rows[0]])
            row = self._team_summary(rows, team_end, t, tick + 1, d, coll)
            if self.with_scenes:
                row["scene"] = world.static_scene(int(rows[0]))
            self.results[int(self.ids[rows[0]]) // n] = row
            self.live[rows] = False

    def _landed_end(self, i: int) -> str:
        """A drone the team's declaration landed ends ``team_declared``."""
        return "team_declared" if self.team_landing[i] else super()._landed_end(i)

    def _team_summary(self, rows: np.ndarray, end: str, t: float, ticks: int, d: np.ndarray,
                      coll: np.ndarray) -> dict[str, Any]:
        dt = self.b.declared_t[rows]
        first = int(rows[int(np.nanargmin(dt))]) if np.isfinite(dt).any() else None  # a tie: the lowest drone
        team = [{"drone": k, "end": self.member_end[i], "path_length_m": float(self.path[i]),
                 "collisions": int(coll[i]), "final_distance_m": float(d[i]),
                 "declared_time_s": None if math.isnan(self.b.declared_t[i]) else float(self.b.declared_t[i])}
                for k, i in enumerate(rows.tolist())]
        return {**self._summary_of(rows, first, end, t, ticks, float(d[rows].min()), int(coll[rows].sum())),
                "drones": self.team, "team": team}
