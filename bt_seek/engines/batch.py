"""The batch engine: a compiled tree stepped for many episodes at once, in a world's batch form.

The reference engine (py_trees and a world, one episode at a time) defines what a tree does. This
engine runs the same :class:`~bt_seek.engines.compiled.Program` for N episodes at once: every node keeps
its status (and a composite its current child) as an array over the episodes, and a tick visits
each node once for all the episodes that reach it, with py_trees' semantics kept rule for rule
(initialise on a tick from any status but RUNNING, stop and invalidate dangling children, a
reactive composite restarting from its first child, a Selector stopping the lower-priority
children when a new one takes over). The leaves, the world and its sensor model supply their own
batch forms through the public API:

- a behaviour's :meth:`~bt_seek.SeekBehaviour.batch` gives a :class:`BatchLeaf`;
- a world class's ``batch(options, scenario, sensor, seeds)`` gives a :class:`BatchWorld`;
- a sensor model's :meth:`~bt_seek.FieldModel.batch` gives a :class:`BatchField`.

Each episode keeps its own random streams (the same ones a reference run of its seed would use,
where the draws can be shared), so an episode's result is a function of its tree, world config and
seed, whatever else runs in the same batch. ``docs/performance.md`` says which parts are proven
equal to the reference node by node, episode by episode, or in distribution.
"""

from __future__ import annotations

import functools
import importlib
import math
import os
from collections.abc import Callable
from functools import partial
from types import SimpleNamespace
from typing import Any

import numpy as np

from .compiled import NotCompilable, Node, Program, compile_tree
from ..outcomes import LANDING_LIMIT_S
from ..tree.nodes import CONTROL_NODES
from ..rng import stream
from ..contracts.behaviour import Command, Declaration, RunContext, Status
from ..contracts.world import RANGE_DIRECTIONS, Pose
from ..errors import PluginError

__all__ = ["BatchDraws", "BatchField", "BatchLeaf", "BatchStatus", "BatchWorld", "Batch", "Machine", "NotCompilable",
           "PerEpisodeField", "PerEpisodeLeaf", "run_batch"]


class BatchStatus:
    """The status codes of batch arrays (int8): py_trees' four statuses."""

    INVALID, RUNNING, SUCCESS, FAILURE = 0, 1, 2, 3


INVALID, RUNNING, SUCCESS, FAILURE = (BatchStatus.INVALID, BatchStatus.RUNNING, BatchStatus.SUCCESS,
                                      BatchStatus.FAILURE)
CODES = {"INVALID": INVALID, "RUNNING": RUNNING, "SUCCESS": SUCCESS, "FAILURE": FAILURE}
NAMES = {v: k for k, v in CODES.items()}



def take_rows(obj: Any, names: tuple[str, ...], keep: np.ndarray) -> None:
    """Keep only the episodes ``keep`` (indices) in the per-episode attributes ``names`` of ``obj``
    (arrays by their first axis, lists by item)."""
    for name in names:
        v = getattr(obj, name)
        setattr(obj, name, v[keep] if isinstance(v, np.ndarray) else [v[i] for i in keep.tolist()])


class BatchWorld:
    """A world's batch form: N episodes of it, stepped together on one clock.

    Commands take a boolean mask over the episodes (only those episodes obey). Readings are arrays
    over all N episodes; a beam with nothing in range reads ``nan``. Subclasses set ``n``, the pose
    arrays ``x``, ``y``, ``z``, ``yaw``, and implement the methods below.
    """

    n: int
    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    yaw: np.ndarray
    #: the per-episode attributes, which :meth:`compact` keeps the rows of
    rows: tuple[str, ...] = ()

    def compact(self, keep: np.ndarray) -> None:
        """Keep only the episodes ``keep`` (indices, in order): the engine drops finished episodes
        so that the rest step faster. Extend it for per-episode state that is not in ``rows``."""
        take_rows(self, self.rows, keep)
        self.n = len(keep)

    def take_off(self, m: np.ndarray, height: float, velocity: float) -> None:
        """Start climbing to ``height`` at ``velocity`` where ``m``."""
        raise NotImplementedError

    def land(self, m: np.ndarray, velocity: float) -> None:
        """Start descending where ``m``."""
        raise NotImplementedError

    def set_velocity(self, m: np.ndarray, vx: Any, vy: Any, yaw_rate: Any) -> None:
        """Body-frame velocity setpoints where ``m`` (scalars or arrays over all N)."""
        raise NotImplementedError

    def stop(self, m: np.ndarray) -> None:
        """Hover in place where ``m``."""
        self.set_velocity(m, 0.0, 0.0, 0.0)

    @property
    def flying(self) -> np.ndarray:
        """Airborne at the commanded height, per episode."""
        raise NotImplementedError

    @property
    def landed(self) -> np.ndarray:
        """On the ground, per episode."""
        raise NotImplementedError

    def advance(self, until: float) -> None:
        """Run every episode until ``until`` seconds on the shared clock."""
        raise NotImplementedError

    def signal(self) -> tuple[np.ndarray, np.ndarray]:
        """The latest sample's value and sequence number per episode (seq -1 before the first)."""
        raise NotImplementedError

    def ranges(self) -> np.ndarray:
        """Range readings, shape (N, len(RANGE_DIRECTIONS)), metres, ``nan`` where out of range."""
        raise NotImplementedError

    def truth(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Ground truth per episode: true x, y, distance to the source, collisions so far."""
        raise NotImplementedError

    def success_radius(self) -> np.ndarray:
        """How close a declaration must be to count, per episode."""
        raise NotImplementedError

    def landing_reason(self) -> list[str | None]:
        """Why each episode's drone came down by itself (``battery``), or None."""
        return [None] * self.n

    def battery(self) -> np.ndarray | None:
        """The charge left per episode (a fraction, as :meth:`bt_seek.World.battery`), or ``None`` (the default)
        where the world does not know it."""
        return None

    def static_scene(self, i: int) -> dict[str, Any]:
        """Episode ``i``'s arena, obstacles, source and start, as the reference world's."""
        raise NotImplementedError


class BatchField:
    """A sensor model's batch form: one field per episode, sampled for all at once.

    ``reset`` gets each episode's own random stream (the one the reference model would get).
    """

    #: the per-episode attributes, which :meth:`compact` keeps the rows of
    rows: tuple[str, ...] = ()
    noise_scale: float = 1.0
    #: As :attr:`bt_seek.FieldModel.obstacle_at`, for rows of points: ``obstacle_at(x, y)`` with ``x`` and ``y``
    #: (episodes, k), row e episode e's points, in the batch's current order (``rows=`` picks episodes).
    obstacle_at: Any = None

    def compact(self, keep: np.ndarray) -> None:
        """Keep only the episodes ``keep`` (see :meth:`BatchWorld.compact`)."""
        take_rows(self, self.rows, keep)
        self.n = len(keep)

    def reset(self, rngs: list[np.random.Generator], t: float, x: np.ndarray, y: np.ndarray, z: np.ndarray,
              source: np.ndarray, line_of_sight: Any = None) -> None:
        """Start every episode's field; ``source`` is (N, 3); ``line_of_sight`` as for :meth:`sample`."""
        raise NotImplementedError

    def sample(self, t: float, x: np.ndarray, y: np.ndarray, z: np.ndarray, source: np.ndarray,
               line_of_sight: Any = None) -> np.ndarray:
        """One reading per episode at time ``t``.

        ``line_of_sight(a, b, rows=None)``, where the world gives it, says for each of the segments
        from ``a[k]`` to ``b[k]`` (arrays of (x, y) points, one per episode, or one per episode in
        ``rows``) whether no obstacle lies on it (shadows)."""
        raise NotImplementedError


class PerEpisodeField(BatchField):
    """Any sensor model in a batch: one reference model per episode, sampled in turn.

    A world uses it for a model without a batch form of its own. Its readings are the reference's
    own, draw for draw (the same model, the same stream); it costs what the reference model
    costs, for the sensor only, while the tree and the world still step as arrays.

    Args:
        models: one fresh :class:`~bt_seek.FieldModel` per episode (the sensor's sim binding).
    """

    rows = ("models",)

    def __init__(self, models: list[Any]) -> None:
        self.models, self.n = list(models), len(models)

    def reset(self, rngs: list[np.random.Generator], t: float, x: np.ndarray, y: np.ndarray, z: np.ndarray,
              source: np.ndarray, line_of_sight: Any = None) -> None:
        for i, m in enumerate(self.models):
            m.noise_scale = self.noise_scale
            if self.obstacle_at is not None:  # episode i's obstacles, for its own model (its row, as rows drop)
                m.obstacle_at = self._obstacles_of(m, i)
            m.reset(rngs[i], self._probe(i, t, x, y, z, source, line_of_sight))

    def sample(self, t: float, x: np.ndarray, y: np.ndarray, z: np.ndarray, source: np.ndarray,
               line_of_sight: Any = None) -> np.ndarray:
        return np.array([m.read(self._probe(i, t, x, y, z, source, line_of_sight))
                         for i, m in enumerate(self.models)])

    def compact(self, keep: np.ndarray) -> None:
        super().compact(keep)
        for i, m in enumerate(self.models):  # each model's episode is now row i
            if hasattr(m, "_bt_seek_row"):
                m._bt_seek_row[0] = i

    def _obstacles_of(self, model: Any, i: int) -> Any:
        row = model._bt_seek_row = [i]
        at = self.obstacle_at

        def obstacle_at(px: Any, py: Any) -> Any:
            return at(np.asarray(px, float)[None], np.asarray(py, float)[None], rows=row)[0]

        return obstacle_at

    @staticmethod
    def _probe(i: int, t: float, x: Any, y: Any, z: Any, source: Any, line_of_sight: Any) -> Any:
        from ..contracts.sensor import Probe

        def clear(a: tuple[float, float], b: tuple[float, float]) -> bool:
            if line_of_sight is None:
                return True
            return bool(line_of_sight(np.array([a], dtype=float), np.array([b], dtype=float), rows=[i])[0])

        return Probe(t, float(x[i]), float(y[i]), float(z[i]), tuple(float(v) for v in source[i]), clear)


class BatchDraws:
    """One kind of draw for each episode, from each episode's own stream, fetched in blocks.

    ``take(k)`` gives the next ``k`` draws of every episode, shape (N, k): the same values, in the
    same order, as drawing them one at a time, so an episode's draws do not depend on its batch.

    Args:
        gens: one generator per episode.
        kind: the generator method that draws (``random``, ``standard_normal``, ...).
    """

    BLOCK = 512  # draws per episode fetched at a time

    def __init__(self, gens: list[np.random.Generator], kind: str) -> None:
        self.gens, self.kind = list(gens), kind
        self.buf = np.empty((len(self.gens), 0))
        self.pos = 0

    def take(self, k: int) -> np.ndarray:
        """The next ``k`` draws of every episode."""
        if self.pos + k > self.buf.shape[1]:
            size = max(self.BLOCK, k)
            fresh = np.array([getattr(g, self.kind)(size) for g in self.gens]).reshape(len(self.gens), size)
            self.buf, self.pos = np.concatenate([self.buf[:, self.pos:], fresh], axis=1), 0
        out = self.buf[:, self.pos:self.pos + k]
        self.pos += k
        return out

    def compact(self, keep: np.ndarray) -> None:
        """Keep only the episodes ``keep``."""
        self.gens = [self.gens[i] for i in keep.tolist()]
        self.buf = self.buf[keep]


class BatchLeaf:
    """A behaviour's batch form. ``initialise`` and ``update`` mirror the reference behaviour's,
    for the episodes in the mask ``m``; ``update`` returns a status code array over all N (only
    the entries in ``m`` are read). Parameters are in ``self.p``, as in the reference node."""

    #: the per-episode attributes, which :meth:`compact` keeps the rows of
    rows: tuple[str, ...] = ()

    def __init__(self, node: Node, n: int) -> None:
        self.node, self.name, self.n = node, node.name, n
        self.p = SimpleNamespace(**node.params)

    def compact(self, keep: np.ndarray) -> None:
        """Keep only the episodes ``keep`` (see :meth:`BatchWorld.compact`)."""
        take_rows(self, self.rows, keep)
        self.n = len(keep)

    def initialise(self, b: "Batch", m: np.ndarray) -> None:
        """Start the node where ``m`` (the reference's ``initialise``)."""

    def update(self, b: "Batch", m: np.ndarray) -> np.ndarray:
        """One tick where ``m``: the new status codes."""
        raise NotImplementedError

    def close(self) -> None:
        """The batch is over: let go of what the leaf holds outside itself (the default holds nothing)."""


class _Clock:
    """The batch's shared clock, as a behaviour's ``self.clock``."""

    def __init__(self, batch: Any) -> None:
        self.batch = batch

    def now(self) -> float:
        """The batch's time (s)."""
        return float(self.batch.t)


class _Row:
    """One episode's row of the batch world, as the world a :class:`~bt_seek.Command` forwards to."""

    def __init__(self, leaf: "PerEpisodeLeaf", batch: Any) -> None:
        self.leaf, self.batch = leaf, batch

    def _mask(self) -> np.ndarray:
        m = np.zeros(self.batch.world.n, dtype=bool)
        m[self.leaf.row] = True
        return m

    def take_off(self, height: float, velocity: float) -> None:
        """Climb, in this episode only."""
        self.batch.world.take_off(self._mask(), height, velocity)

    def land(self, velocity: float) -> None:
        """Descend, in this episode only."""
        self.batch.world.land(self._mask(), velocity)

    def set_velocity(self, vx: float, vy: float, yaw_rate: float) -> None:
        """A body-frame velocity setpoint, in this episode only."""
        self.batch.world.set_velocity(self._mask(), float(vx), float(vy), float(yaw_rate))

    def stop(self) -> None:
        """Hover, in this episode only."""
        self.batch.world.stop(self._mask())

    def __getattr__(self, name: str) -> Any:
        raise PluginError(f"behaviour {self.leaf.behaviour} (node '{self.leaf.name}') uses self.world.{name}, which "
                          "the batch engine has no object for; a behaviour that needs the world itself declares "
                          "runs_per_episode = False (its trees then run on the reference engine), or use --engine "
                          "reference")


class _EpisodeContext(RunContext):
    """A :class:`~bt_seek.RunContext` for one episode of a batch: declarations go to the batch's arrays, and
    events are not kept (a batch records none)."""

    leaf: Any = None

    def report(self, kind: str, detail: str = "") -> None:
        """Events are not recorded in a batch."""

    def declare_source(self, by: str) -> None:
        """This episode declares the source here (the batch's :meth:`~bt_seek.Batch.declare`)."""
        batch = self.leaf.batch
        if self.declaration is None:
            self.declaration = Declaration(batch.t, by)
        m = np.zeros(batch.n, dtype=bool)
        m[self.leaf.row] = True
        batch.declare(m)


def _none(v: float) -> float | None:
    return None if math.isnan(v) else v


class PerEpisodeLeaf(BatchLeaf):
    """A leaf without a batch form, run as one reference node per episode.
    The batch engine steps the tree, the world and the sensor as arrays. A leaf whose behaviour has no batch
    form of its own (a plugin's, typically) need not send the whole sweep back to the reference engine: it
    runs as :class:`PerEpisodeLeaf`, which keeps one copy of the reference node for each episode, set up in a
    per-episode context, and calls its ``initialise()`` and ``update()`` for the episodes the machine ticks
    it for. It is what :class:`~bt_seek.engines.batch.PerEpisodeField` is to sensor models.

    Each episode's node sees what the reference node would: its own blackboard namespace holding the
    perception of that episode (written from the batch's arrays before each call), the batch's clock, its
    random streams from the episode's seed (``context.rng``), and a :class:`~bt_seek.Command` whose setpoints
    go to that episode's row of the batch world. What it writes to ``signal_prev`` (and to any key a batch
    form also uses) goes back into the batch's arrays, so the leaves around it see it. Two things the
    reference engine has and a batch has not: ``self.world`` (a behaviour that reads ground truth declares
    ``runs_per_episode = False``, and a tree that uses it runs on the reference engine), and ``terminate()``
    on pre-emption (it is called when the node ends by itself, SUCCESS or FAILURE, as py_trees does).

    Args:
        node: the compiled leaf (its ``source`` is the reference node, copied once per episode).
        n: the number of episodes.
    """

    rows = ("nodes", "spaces")

    def __init__(self, node: Any, n: int) -> None:
        super().__init__(node, n)
        self.behaviour = type(node.source).__name__
        self.nodes: list[Any] = []
        self.spaces: list[str] = []
        self.batch: Any = None
        self.row = 0

    def _setup(self, b: Any) -> None:
        """Make the episodes' nodes, on first use (when the batch, its seeds and its world are known)."""
        src = self.node.source
        self.batch, base = b, b.episode_space()
        for i, seed in enumerate(b.seeds):  # noqa: B007
            space = f"{base}/e{int(b.ids[i])}"
            node = type(src)(src.name, **vars(src.p))
            ctx = _EpisodeContext(world=None, clock=_Clock(b), namespace=space, seed=int(seed))  # type: ignore[arg-type]
            ctx.leaf = self
            node.setup(context=ctx)
            node.world = _Row(self, b)
            node.command = Command(node.world)  # its setpoints go to this episode's row
            self.nodes.append(node)
            self.spaces.append(space)

    def _perceive(self, i: int) -> None:
        """Write episode ``i``'s perception into its namespace, as :class:`~bt_seek.run.perception.Board` does."""
        from py_trees.blackboard import Blackboard

        b, w, s, ns = self.batch, self.batch.world, Blackboard.storage, self.spaces[i]
        battery = w.battery()
        ranges = b.ranges[i]
        s[f"{ns}/t"] = float(b.t)
        s[f"{ns}/signal"] = _none(float(b.signal[i]))
        s[f"{ns}/signal_filtered"] = _none(float(b.filtered[i]))
        s[f"{ns}/signal_seq"] = int(b.seq[i])
        s[f"{ns}/ranges"] = {d: _none(float(ranges[k])) for k, d in enumerate(RANGE_DIRECTIONS)}
        s[f"{ns}/pose"] = Pose(float(w.x[i]), float(w.y[i]), float(w.z[i]), float(w.yaw[i]))
        s[f"{ns}/flying"] = bool(b.flying[i])
        s[f"{ns}/signal_filtered_min"] = _none(float(b.filtered_min[i]))
        s[f"{ns}/signal_filtered_first"] = _none(float(b.filtered_first[i]))
        s[f"{ns}/landed"] = bool(b.landed[i])
        s[f"{ns}/battery"] = None if battery is None else _none(float(battery[i]))
        s[f"{ns}/signal_prev"] = _none(float(b.signal_prev[i]))
        s[f"{ns}/declared"] = bool(b.declared[i])
        for key in type(self.nodes[i]).reads:
            if key in b.shared_keys():
                s[f"{ns}/{key}"] = _none(float(b.key(key)[i]))

    def _written(self, i: int) -> None:
        """Carry what episode ``i``'s node wrote back into the batch's arrays."""
        from py_trees.blackboard import Blackboard

        b, s, ns = self.batch, Blackboard.storage, self.spaces[i]
        for key in type(self.nodes[i]).writes:
            value = s.get(f"{ns}/{key}")
            if key == "signal_prev":
                b.signal_prev[i] = math.nan if value is None else float(value)
            elif key in b.shared_keys() and isinstance(value, (int, float)):
                b.key(key)[i] = float(value)

    def initialise(self, b: Any, m: np.ndarray) -> None:
        """Start the episodes' nodes where ``m``."""
        if self.batch is None:
            self._setup(b)
        for i in np.flatnonzero(m).tolist():
            self.row = i
            self._perceive(i)
            node = self.nodes[i]
            node.starts += 1
            node.initialise()
            self._written(i)

    def update(self, b: Any, m: np.ndarray) -> np.ndarray:
        """Tick the episodes' nodes where ``m``; their statuses as codes."""
        if self.batch is None:
            self._setup(b)
        out = np.zeros(self.n, dtype=np.int8)
        for i in np.flatnonzero(m).tolist():
            self.row = i
            self._perceive(i)
            node = self.nodes[i]
            status = node.update()
            node.status = status
            if status in (Status.SUCCESS, Status.FAILURE):
                node.terminate(status)
            self._written(i)
            out[i] = CODES[status.name]
        return out

    def close(self) -> None:
        """Forget the episodes' blackboard clients: the batch is over (:meth:`Batch.close` forgets the keys)."""
        import py_trees

        for node in self.nodes:
            for client in node.blackboards:
                py_trees.blackboard.Blackboard.clients.pop(client.unique_identifier, None)
        self.nodes, self.spaces = [], []


class Batch:
    """What the leaves of a batch see and reach: the shared clock, the world, and perception.

    Perception mirrors :class:`bt_seek.run.perception.Perceiver` exactly: each new finite reading
    goes into a moving average of ``window`` readings (summed oldest first, as the reference
    does, so the filtered values are the same numbers), and the lowest and first filtered values
    are kept. Arrays hold ``nan`` where the reference holds ``None``.
    """

    def __init__(self, world: BatchWorld, seeds: list[int], window: int) -> None:
        n = world.n
        self.n, self.world, self.seeds, self.window = n, world, list(seeds), window
        self.t = 0.0
        self.signal = np.full(n, np.nan)
        self.filtered = np.full(n, np.nan)
        self.filtered_min = np.full(n, np.nan)
        self.filtered_first = np.full(n, np.nan)
        self.seq = np.full(n, -1, dtype=np.int64)
        self.ranges = np.full((n, len(RANGE_DIRECTIONS)), np.nan)
        # the flight state as perceived at the start of the tick (the reference's blackboard ``flying`` and
        # ``landed``, the C's inputs): a command earlier in the same tick does not change what a later node reads
        self.flying = np.zeros(n, dtype=bool)
        self.landed = np.ones(n, dtype=bool)
        self.signal_prev = np.full(n, np.nan)
        self.declared = np.zeros(n, dtype=bool)
        self.declared_t = np.full(n, np.nan)
        self._buf = np.zeros((n, window))  # newest in the last column
        self._count = np.zeros(n, dtype=np.int64)
        self._rngs: dict[tuple[str, ...], list[np.random.Generator]] = {}
        self._keys: dict[str, np.ndarray] = {}
        self.ids = np.arange(n)  # each row's episode, through compaction
        self._space: str | None = None

    ROWS = ("signal", "filtered", "filtered_min", "filtered_first", "seq", "ranges", "flying", "landed", "signal_prev",
            "declared", "declared_t", "_buf", "_count", "seeds", "ids")

    def episode_space(self) -> str:
        """The blackboard namespace under which each episode's per-episode nodes keep their keys (one
        ``/e<k>`` per episode, shared by all of that episode's :class:`PerEpisodeLeaf` nodes)."""
        if self._space is None:
            from ..blackboard import new_namespace

            self._space = new_namespace()
        return self._space

    def shared_keys(self) -> set[str]:
        """The blackboard keys batch forms keep as arrays (:meth:`key`)."""
        return set(self._keys)

    def close(self) -> None:
        """The batch is over: forget the per-episode namespaces."""
        if self._space is not None:
            from ..blackboard import clear_namespace

            clear_namespace(self._space)
            self._space = None

    def compact(self, keep: np.ndarray) -> None:
        """Keep only the episodes ``keep``, here and in the world."""
        take_rows(self, self.ROWS, keep)
        self._keys = {name: values[keep] for name, values in self._keys.items()}
        for names, gens in self._rngs.items():
            self._rngs[names] = [gens[i] for i in keep.tolist()]
        self.n = len(keep)
        self.world.compact(keep)

    def now(self) -> float:
        """The shared clock's time (s)."""
        return self.t

    def key(self, name: str, fill: float = math.nan, dtype: Any = float) -> np.ndarray:
        """A blackboard key a behaviour writes (beyond ``signal_prev``), as one value per episode: made on
        first use, filled with ``fill``, and kept through compaction. Leaves that share the key share
        the array, as reference nodes share the blackboard."""
        values = self._keys.get(name)
        if values is None:
            values = self._keys[name] = np.full(self.n, fill, dtype=dtype)
        return values

    def rng(self, i: int, *names: str) -> np.random.Generator:
        """Episode ``i``'s random stream ``names``: the one the reference behaviour draws from."""
        gens = self._rngs.get(names)
        if gens is None:
            gens = self._rngs[names] = [stream(s, "behaviour", *names) for s in self.seeds]
        return gens[i]

    def declare(self, m: np.ndarray) -> None:
        """The episodes in ``m`` declare the source here (the first declaration is the one judged)."""
        first = m & ~self.declared
        self.declared_t[first] = self.t
        self.declared |= m

    def sense(self, t: float) -> None:
        """Read the world for the tick at ``t`` (the reference's :meth:`Perceiver.sense`)."""
        self.t = t
        value, seq = self.world.signal()
        self.signal = value.astype(float, copy=True)
        new = (seq != self.seq) & (seq >= 0)
        self.seq = np.where(new, seq, self.seq)
        new &= np.isfinite(value)
        if new.any():
            self._push(new, value)
        self.ranges = self.world.ranges()
        self.flying = np.array(self.world.flying, dtype=bool)
        self.landed = np.array(self.world.landed, dtype=bool)

    def _push(self, new: np.ndarray, value: np.ndarray) -> None:
        w = self.window
        buf = self._buf
        buf[new, :-1] = buf[new, 1:]
        buf[new, -1] = value[new]
        self._count[new] = np.minimum(self._count[new] + 1, w)
        count = self._count[new]
        # the sum oldest first, as Python's sum over the reference's deque: a cumulative sum adds in order,
        # and the slots not filled yet (on the left) hold zeros
        total = np.cumsum(buf[new], axis=1)[:, -1]
        f = total / count
        self.filtered[new] = f
        first = new & np.isnan(self.filtered_first)
        self.filtered_first[first] = self.filtered[first]
        low = new & ~(self.filtered_min <= self.filtered)  # nan: no lowest yet
        self.filtered_min[low] = self.filtered[low]


class Machine:
    """A :class:`Program`'s state for N episodes, and its tick (py_trees' semantics, per episode)."""

    def __init__(self, program: Program, n: int) -> None:
        self.program, self.n = program, n
        k = len(program.nodes)
        self.status = np.zeros((k, n), dtype=np.int8)
        self.current = np.full((k, n), -1, dtype=np.int16)  # a composite's current child (position), -1: none
        self.count = np.zeros((k, n), dtype=np.int64)  # Repeat's successes, Retry's failures
        self.deadline = np.zeros((k, n))  # Timeout's
        self.started = np.zeros((k, n), dtype=bool)  # leaves that started during this tick
        self.leaves: dict[int, BatchLeaf] = {nd.index: (nd.source.batch() or PerEpisodeLeaf)(nd, n)
                                             for nd in program.leaves}
        self._ticks = [partial(batch_form(nd.kind), self) for nd in program.nodes]

    def compact(self, keep: np.ndarray) -> None:
        """Keep only the episodes ``keep``, in every node's state and every leaf's."""
        for name in ("status", "current", "count", "deadline", "started"):
            setattr(self, name, getattr(self, name)[:, keep])
        for leaf in self.leaves.values():
            leaf.compact(keep)
        self.n = len(keep)

    # -- the tick --------------------------------------------------------------------------
    def tick(self, b: Batch, m: np.ndarray, live: np.ndarray | None = None) -> np.ndarray:
        """Tick the root for the episodes in ``m``; the root's status codes."""
        if not m.any():  # no episode's tree ticks (``live`` ones landing: perception is Batch's, done already)
            return np.zeros(self.n, dtype=np.int8)
        for leaf in self.leaves.values():  # every per-episode node set up before the first tick, in tree order, as
            if isinstance(leaf, PerEpisodeLeaf) and leaf.batch is None:  # py_trees' setup (its on_setup's first values)
                leaf._setup(b)
        self.started[:] = False
        return self._tick(0, b, m)

    def _tick(self, i: int, b: Batch, m: np.ndarray) -> np.ndarray:
        out = self._ticks[i](i, b, m)
        np.copyto(self.status[i], out, where=m, casting="unsafe")
        return out

    def _invalidate(self, i: int, m: np.ndarray, upto: int | None = None) -> None:
        """``stop(INVALID)`` of node ``i``'s subtree where ``m`` (bt-seek's leaves have no terminate); with
        ``upto``, of the nodes ``i`` to ``upto`` - 1 (in pre-order a subtree, and a run of siblings' subtrees,
        are rows in a row)."""
        end = self.program.nodes[i].end if upto is None else upto
        self.status[i:end, m] = INVALID
        self.current[i:end, m] = -1

    def _invalidate_children(self, i: int, m: np.ndarray, after: int = -1, before: np.ndarray | None = None) -> None:
        """Invalidate the children of ``i`` at positions > ``after`` (or < ``before``) where ``m``."""
        children = self.program.nodes[i].children
        if before is None:
            if after + 1 < len(children) and m.any():
                self._invalidate(children[after + 1], m, upto=self.program.nodes[i].end)
            return
        for pos, c in enumerate(children[1:], 1):  # where the current child is at pos: children 0 .. pos - 1
            sel = m & (before == pos)
            if sel.any():
                self._invalidate(children[0], sel, upto=c)

    def _leaf(self, i: int, b: Batch, m: np.ndarray) -> np.ndarray:
        leaf = self.leaves[i]
        fresh = m & (self.status[i] != RUNNING)
        if fresh.any():
            self.started[i] |= fresh
            leaf.initialise(b, fresh)
        return leaf.update(b, m)

    def _fixed(self, i: int, b: Batch, m: np.ndarray) -> np.ndarray:
        code = SUCCESS if self.program.nodes[i].kind == "success" else FAILURE
        return np.full(self.n, code, dtype=np.int8)

    def _sequence(self, i: int, b: Batch, m: np.ndarray) -> np.ndarray:
        node = self.program.nodes[i]
        cur = self.current[i]
        fresh = m & (self.status[i] != RUNNING)
        if fresh.any():
            self._invalidate_children(i, fresh)
        start = np.where(fresh | (not node.memory), 0, cur)
        cur[m] = start[m]
        out = np.full(self.n, SUCCESS, dtype=np.int8)
        active = m.copy()
        last = len(node.children) - 1
        for pos, c in enumerate(node.children):
            sel = active & (cur == pos)
            if not sel.any():
                continue
            s = self._tick(c, b, sel)
            won = s == SUCCESS
            halt = sel & ~won
            if not node.memory and pos < last:
                self._invalidate_children(i, halt, after=pos)
            np.copyto(out, s, where=halt)
            active &= ~halt
            if pos < last:
                cur[sel & won] = pos + 1
        return out

    def _selector(self, i: int, b: Batch, m: np.ndarray) -> np.ndarray:
        node = self.program.nodes[i]
        cur = self.current[i]
        fresh = m & (self.status[i] != RUNNING)
        cur[fresh] = 0
        if node.memory:
            self._invalidate_children(i, m & (cur > 0), before=cur)
            start = cur.copy()
        else:
            start = np.zeros(self.n, dtype=np.int16)
        previous = cur.copy()
        out = np.full(self.n, FAILURE, dtype=np.int8)
        active = m.copy()
        for pos, c in enumerate(node.children):
            sel = active & (start <= pos)
            if not sel.any():
                continue
            s = self._tick(c, b, sel)
            hit = sel & (s != FAILURE) & (s != INVALID)
            cur[hit] = pos
            self._invalidate_children(i, hit & (previous != pos), after=pos)
            np.copyto(out, s, where=hit)
            active &= ~hit
        cur[active] = len(node.children) - 1
        return out

    def _if_then_else(self, i: int, b: Batch, m: np.ndarray) -> np.ndarray:
        """:class:`bt_seek.tree.nodes.IfThenElse`: the condition (position 0) until it ends, then the branch it chose."""
        node = self.program.nodes[i]
        cur = self.current[i]
        fresh = m & (self.status[i] != RUNNING)
        if fresh.any():
            self._invalidate_children(i, fresh)
        cur[fresh] = 0
        out = np.full(self.n, FAILURE, dtype=np.int8)
        asking = m & (cur == 0)
        if asking.any():
            s = self._tick(node.children[0], b, asking)
            np.copyto(out, s, where=asking)  # RUNNING, or FAILURE with no third child
            cur[asking & (s == SUCCESS)] = 1
            if len(node.children) == 3:
                cur[asking & (s == FAILURE)] = 2
        for pos in range(1, len(node.children)):
            sel = m & (cur == pos)
            if sel.any():
                np.copyto(out, self._tick(node.children[pos], b, sel), where=sel)
        return out

    def _map(self, i: int, b: Batch, m: np.ndarray) -> np.ndarray:
        node = self.program.nodes[i]
        s = self._tick(node.children[0], b, m)
        out = s.copy()
        for a, z in node.settings["map"].items():
            out[s == CODES[a]] = CODES[z]
        self._stop_running_child(node, m & (out != RUNNING))
        return out

    def _stop_running_child(self, node: Node, done: np.ndarray) -> None:
        """A decorator that ends while its child still runs stops the child (py_trees' Decorator.stop)."""
        c = node.children[0]
        self._invalidate(c, done & (self.status[c] == RUNNING))

    def _counted(self, i: int, b: Batch, m: np.ndarray) -> np.ndarray:
        node = self.program.nodes[i]
        fresh = m & (self.status[i] != RUNNING)
        self.count[i, fresh] = 0
        s = self._tick(node.children[0], b, m)
        out = np.full(self.n, RUNNING, dtype=np.int8)
        if node.kind == "repeat":  # fail on failure; succeed on the n-th success
            out[s == FAILURE] = FAILURE
            won = m & (s == SUCCESS)
            self.count[i, won] += 1
            out[won & (self.count[i] == node.settings["num_success"])] = SUCCESS
        else:  # retry: succeed on success; fail on the n-th failure
            out[s == SUCCESS] = SUCCESS
            lost = m & (s == FAILURE)
            self.count[i, lost] += 1
            out[lost & (self.count[i] >= node.settings["num_failures"])] = FAILURE
        self._stop_running_child(node, m & (out != RUNNING))
        return out

    def _timeout(self, i: int, b: Batch, m: np.ndarray) -> np.ndarray:
        node = self.program.nodes[i]
        fresh = m & (self.status[i] != RUNNING)
        self.deadline[i, fresh] = b.t + node.settings["duration"]
        c = node.children[0]
        s = self._tick(c, b, m)
        out = s.copy()
        late = m & (s == RUNNING) & (b.t >= self.deadline[i] - 1e-9)
        out[late] = FAILURE
        self._stop_running_child(node, m & (out != RUNNING))
        return out

    # -- what the runner records --------------------------------------------------------------
    def tip(self) -> np.ndarray:
        """Each episode's tip node index (py_trees' ``tip()``), -1 for none: a composite's is its current
        child's tip, a decorator's its child's while the child is not INVALID, a node's own else (if it
        is not INVALID). Computed bottom-up over the nodes in reverse pre-order."""
        nodes = self.program.nodes
        tips: list[np.ndarray] = [None] * len(nodes)  # type: ignore[list-item]
        for i in range(len(nodes) - 1, -1, -1):
            node = nodes[i]
            own = np.where(self.status[i] != INVALID, i, -1)
            if not node.children:
                tips[i] = own
            elif node.kind in _COMPOSITES:
                cur = self.current[i]
                out = own
                for pos, c in enumerate(node.children):
                    out = np.where(cur == pos, tips[c], out)
                tips[i] = out
            else:
                c = node.children[0]
                tips[i] = np.where(self.status[c] != INVALID, tips[c], own)
        return tips[0]

    def decisions(self) -> np.ndarray:
        """Each episode's decision this tick: the index of the first counted decision leaf that
        started (tree order), -1 for none."""
        out = np.full(self.n, -1, dtype=np.int64)
        for nd in reversed(self.program.leaves):
            if nd.counts_decision:
                out = np.where(self.started[nd.index], nd.index, out)
        return out


#: The compiled kinds whose tip is their current child's (py_trees' Composite.tip).
_COMPOSITES = frozenset(n.compiled for n in CONTROL_NODES.values() if n.kind == "composite" and n.compiled)


@functools.cache
def batch_form(kind: str) -> Callable[..., np.ndarray]:
    """The batch form of a compiled kind: a leaf's is the machine's; a control node's is named by its entry."""
    if kind == "leaf":
        return Machine._leaf
    spec = next(n.batch for n in CONTROL_NODES.values() if n.compiled == kind)
    module, _, attr = spec.partition(":")
    value: Any = importlib.import_module(module)
    for part in attr.split("."):
        value = getattr(value, part)
    return value


def _world_batch(tf: Any, reg: Any, sensor: Any, seeds: list[int]) -> BatchWorld:
    from ..tree.factory import make_batch_world

    world = make_batch_world(tf, reg, sensor, seeds)
    if world is None:
        has_form = getattr(reg.load("world", tf.world.name), "batch", None) is not None
        raise NotCompilable(f"world '{tf.world.name}' has no batch form"
                            + (f" for sensor '{tf.sensor.name}'" if has_form else ""))
    return world


def prepare(tf: Any, reg: Any = None) -> tuple[Any, Program, Any]:
    """Build ``tf``'s tree and sensor and compile the tree; raises :class:`NotCompilable` when any part
    (a node, the world, the sensor model) has no batch form, so the caller can fall back."""
    from ..tree.builder import build_tree
    from ..contracts.registry import registry as default_registry
    from ..tree.factory import make_sensor

    reg = reg or default_registry()
    built = build_tree(tf, reg)
    return built, compile_tree(built.root), make_sensor(tf, reg)


def check_batch(tf: Any, seed: int = 0, reg: Any = None) -> list[str]:
    """Raise :class:`NotCompilable` (naming the part) when the batch engine cannot run ``tf``; else the leaves
    it runs per episode (:class:`PerEpisodeLeaf`), as ``'name' (Behaviour)``."""
    from ..contracts.registry import registry as default_registry

    reg = reg or default_registry()
    _, program, sensor = prepare(tf, reg)
    _world_batch(tf, reg, sensor, [seed])
    return [f"'{nd.name}' ({type(nd.source).__name__})" for nd in program.leaves if nd.source.batch() is None]


_WARNED: set[type] = set()


def _warn_unused_batch_forms(program: Program) -> None:
    """A plugin behaviour that names a batch form, in a tree the batch engine ticks in C: the form is not used (its C
    is), and deprecated; a warning once per class, at the class (the compatibility promise: docs/plugins.md)."""
    from ..errors import warn_deprecated_at

    for nd in program.leaves:
        cls = type(nd.source)
        if cls in _WARNED or getattr(cls, "batch_form", None) is None:
            continue
        _WARNED.add(cls)
        warn_deprecated_at(cls, f"{cls.__name__} names a batch form (batch_form = {cls.batch_form!r}), but the batch "
                                "engine now ticks the tree's C (derived from its Python): the batch form is not used, "
                                "and deprecated; drop batch_form (docs/plugins.md, \"Batch forms\")")


def tree_in_c(program: Program) -> str | None:
    """Why the batch engine cannot tick ``program`` in C (no C compiler; a node with no C form), or None when it can."""
    from .c.build import find_compiler
    from .c.derive import c_form_of

    if find_compiler() is None:
        return "no C compiler here (bt-seek run --engine c says how to get one)"
    for nd in program.leaves:
        try:
            c_form_of(nd.source, nd.name)
        except NotCompilable as exc:
            return str(exc)
    return None


def run_batch(tf: Any, seeds: list[int], reg: Any = None, with_scenes: bool = False,
              prepared: tuple[Any, Program, Any] | None = None,
              on_tick: Callable[[int], None] | None = None, tree: str = "auto") -> list[dict[str, Any]]:
    """Run ``tf`` once for each seed in ``seeds``, all at once; each episode's summary (the keys a
    sweep keeps, :data:`bt_seek.sweep.execution.EPISODE_KEYS`), in the order of ``seeds``. With
    ``with_scenes``, each also carries its world's ``static_scene()`` as ``scene``. ``prepared`` is
    what :func:`prepare` gave for ``tf``, when the caller has it already. ``on_tick(n)`` is called after
    each tick with the number of episodes it stepped (a sweep's progress counts episode-ticks). ``tree`` is what
    ticks the tree: ``"c"`` (its C, every episode in one call a tick: :class:`bt_seek.engines.c.batch_c.CMachine`;
    a node with no C form is refused), ``"numpy"`` (:class:`Machine`: a leaf's batch form where a plugin names one,
    else the leaf per episode, :class:`PerEpisodeLeaf`), or ``"auto"`` (the default): its C where every node has C
    and a C compiler is found (:func:`tree_in_c`), else numpy.

    Raises:
        NotCompilable: the tree, the world or the sensor has no batch form.
    """
    from ..contracts.registry import registry as default_registry

    from ..errors import ReadingError

    reg = reg or default_registry()
    built, program, sensor = prepared or prepare(tf, reg)
    world = _world_batch(tf, reg, sensor, seeds)
    try:
        return _Episodes(tf, built, program, world, seeds, with_scenes, tree).run(on_tick)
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
                 with_scenes: bool = False, tree: str = "numpy") -> None:
        n = world.n
        self.tf, self.program, self.world, self.n, self.with_scenes = tf, program, world, n, with_scenes
        if tree == "auto":  # BT_SEEK_BATCH_TREE=numpy: the numpy machine, to compare with (bench/batch_c.py)
            tree = os.environ.get("BT_SEEK_BATCH_TREE", "")
            tree = tree if tree in ("numpy", "c") else "c" if tree_in_c(program) is None else "numpy"
        if tree == "c":
            _warn_unused_batch_forms(program)
            from .c.batch_c import CMachine

            self.machine: Any = CMachine(program, n, seeds, tf.name, built.core["window"], built.followers,
                                         tf.run["tick_hz"])
        else:
            self.machine = Machine(program, n)
        self.b = Batch(world, seeds, built.core["window"])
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
        try:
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
        finally:
            for leaf in self.machine.leaves.values():
                leaf.close()
            self.b.close()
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
        ticked = live & ~landing
        status = self.machine.tick(b, ticked, live)
        act = np.where(landing, self.actions.index("land"), self.action_of[self.machine.tip()])
        decision = self.machine.decisions()
        self._observe(t, live, act, np.where(ticked, decision, -1))
        self.has_flown |= live & world.flying
        self._end_of_tick(t, tick, status, ticked, landing)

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
        within = live & np.isnan(self.first_within[:, 0]) & (d <= self.radius)
        self.first_within[within, 0] = t
        self.first_within[within, 1] = self.path[within]

    def _end_of_tick(self, t: float, tick: int, status: np.ndarray, ticked: np.ndarray,
                     landing: np.ndarray) -> None:
        """Why each live episode ends after this tick (the runner's ``_end_of_tick``, rule by rule and
        in its order), and the landing that starts when the root ends."""
        world = self.world
        landed = world.landed
        ended: dict[int, str] = {}
        rest = self.live.copy()
        done = rest & self.b.declared & landed
        ended.update(dict.fromkeys(np.flatnonzero(done).tolist(), "declared"))
        rest &= ~done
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
            ended[i] = f"tree_{NAMES[int(self.root_status[i])].lower()}"
        rest &= ~landing
        came_down = rest & self.has_flown & landed
        if came_down.any():
            reasons = world.landing_reason()
            for i in np.flatnonzero(came_down).tolist():
                ended[i] = reasons[i] or "landed"
        rest &= ~came_down
        if t >= self.tf.run["max_time"]:
            ended.update(dict.fromkeys(np.flatnonzero(rest).tolist(), "timeout"))
        if ended:
            _, _, d, coll = world.truth()
            for i, end in ended.items():
                row = self._summary(i, end, t, tick + 1, float(d[i]), int(coll[i]))
                if self.with_scenes:
                    row["scene"] = world.static_scene(i)
                self.results[int(self.ids[i])] = row
            self.live[list(ended)] = False

    def _summary(self, i: int, end: str, t: float, ticks: int, distance: float, collisions: int) -> dict[str, Any]:
        from ..outcomes import DeclaredAt, judge

        declared = bool(self.b.declared[i])
        at = (DeclaredAt(float(self.b.declared_t[i]), float(self.declared_distance[i]), float(self.radius[i]))
              if declared else None)
        verdict = judge(end, at)
        fw = self.first_within[i]
        return {
            "found": verdict.found,
            "outcome": verdict.outcome,
            "false_declaration": verdict.false_declaration,
            "declared_time_s": at.t if at else None,
            "sim_time_s": t,
            "ticks": ticks,
            "path_length_m": float(self.path[i]),
            "collisions": collisions,
            "start_distance_m": float(self.start_distance[i]),
            "final_distance_m": distance,
            "decisions": {k: int(c) for k, c in zip(self.kinds, self.decision_counts[i]) if c},
            "action_time_s": {k: round(float(v), 6) for k, v in zip(self.actions, self.action_time[i]) if v},
            "first_within_time_s": None if math.isnan(fw[0]) else float(fw[0]),
            "first_within_path_m": None if math.isnan(fw[1]) else float(fw[1]),
        }
