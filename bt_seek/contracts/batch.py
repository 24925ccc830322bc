"""The batch forms' contracts: what a world and a sensor model give the batch engine to run N episodes at once.

The batch engine (:mod:`bt_seek.engines.batch`, behind ``bt-seek sweep`` and ``tune``) steps N episodes of a tree
together: the tree's C ticks every episode in one call a tick, fed by a world's batch form. A world plugin gives
one through ``World.batch(options, scenario, sensor, seeds)`` (a :class:`BatchWorld`), a sensor model through
:meth:`bt_seek.FieldModel.batch` (a :class:`BatchField`, or :class:`PerEpisodeField` around reference models).
:class:`BatchDraws` fetches each episode's draws from its own stream in blocks, so that an episode's draws do not
depend on its batch. :class:`BatchLeaf` is the deprecated behaviour form (``batch_form``): the batch engine ticks
a tree's C, derived from its behaviours' Python, and runs no behaviour's batch form any more.
"""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np

__all__ = ["BatchDraws", "BatchField", "BatchLeaf", "BatchStatus", "BatchWorld", "CODES", "NAMES", "PerEpisodeField",
           "take_rows"]


class BatchStatus:
    """The status codes of batch arrays (int8): py_trees' four statuses."""

    INVALID, RUNNING, SUCCESS, FAILURE = 0, 1, 2, 3


#: status name -> code, and code -> name
CODES = {"INVALID": BatchStatus.INVALID, "RUNNING": BatchStatus.RUNNING, "SUCCESS": BatchStatus.SUCCESS,
         "FAILURE": BatchStatus.FAILURE}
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
    #: drones an episode (``scenario.drones``): a swarm's rows are drones, drone k of episode e at row e team + k,
    #: and the engine applies the runner's team rules and keeps an episode's rows together; 1 for one drone
    team: int = 1
    #: each row's drone number (0 .. team - 1), which keys its tree's random streams; ``None``: every row drone 0
    drone: np.ndarray | None = None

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

    def share(self, leaders: np.ndarray) -> None:
        """A swarm in a batch (``scenario.drones``): its rows are drones, and row ``i`` senses the field that row
        ``leaders[i]`` (its episode's drone 0) draws, as :meth:`bt_seek.FieldModel.share` gives a teammate's model
        drone 0's environment. Called before :meth:`reset`; what is shared is applied there. A world calls it only
        for a model that overrides ``FieldModel.share``. The default cannot share, and says so: a swarm of that
        sensor then runs on the reference engine."""
        raise NotImplementedError(f"{type(self).__name__} cannot share an episode's field between its drones")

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
        self._leaders: np.ndarray | None = None

    def share(self, leaders: np.ndarray) -> None:
        """Each row's model takes what its leader's drew (``FieldModel.share``), after the leader's reset."""
        self._leaders = np.asarray(leaders)

    def reset(self, rngs: list[np.random.Generator], t: float, x: np.ndarray, y: np.ndarray, z: np.ndarray,
              source: np.ndarray, line_of_sight: Any = None) -> None:
        for i, m in enumerate(self.models):
            m.noise_scale = self.noise_scale
            lead = i if self._leaders is None else int(self._leaders[i])
            if lead != i:  # a teammate: its leader (an earlier row) is reset already, as drone 0 is in the reference
                self.models[lead].share(m)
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
        from .sensor import Probe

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
    """A behaviour's batch form, as plugins wrote them before bt-seek 0.4 (deprecated: no engine runs it).

    The batch engine now ticks a tree's C, derived from its behaviours' Python, for every episode in one call a
    tick; a behaviour that names a form (``batch_form``) gets a deprecation warning at its class and runs in its
    derived C, or, where it has none, its tree runs on the reference engine. The class stays so that a plugin
    module that subclasses it still imports. ``initialise`` and ``update`` mirrored the reference behaviour's, for
    the episodes in the mask ``m``; ``update`` returned a status code array over all N."""

    #: the per-episode attributes, which :meth:`compact` keeps the rows of
    rows: tuple[str, ...] = ()

    def __init__(self, node: Any, n: int) -> None:
        self.node, self.name, self.n = node, node.name, n
        self.p = SimpleNamespace(**node.params)

    def compact(self, keep: np.ndarray) -> None:
        """Keep only the episodes ``keep`` (see :meth:`BatchWorld.compact`)."""
        take_rows(self, self.rows, keep)
        self.n = len(keep)

    def initialise(self, b: Any, m: np.ndarray) -> None:
        """Start the node where ``m`` (the reference's ``initialise``)."""

    def update(self, b: Any, m: np.ndarray) -> np.ndarray:
        """One tick where ``m``: the new status codes."""
        raise NotImplementedError

    def close(self) -> None:
        """The batch is over: let go of what the leaf holds outside itself (the default holds nothing)."""
