"""The sim world's batch form: N episodes of the arena stepped together in numpy.

What is the same as the reference world (``world.py``), and what is not:

- **The same:** each episode's scenario (``scenario.parse`` with its seed: arena, obstacles,
  start, source), the clock and its schedules (50 Hz physics split into sub-steps of at most
  ``max_step_distance``, beams at ``range_hz``, the sensor at its rate), the first-order yaw and
  velocity responses, climbs, landings and the battery, and the beams' geometry
  (``raycast.first_hits``, the reference cast itself, over every episode's shapes at once).
  Free flight integrates as pymunk does (position += velocity x step), so away from obstacles an
  episode flies the reference trajectory to rounding.
- **Not the same:** contacts. pymunk's solver is replaced by a projection: a drone that
  overlaps a wall or an obstacle is put back on its surface and loses the velocity into it
  (inelastic, frictionless, as the reference's shapes), and a contact that begins is counted as
  a collision. And the beams' noise is drawn from streams of their own (same distributions as
  ``ranger.reading``, other draws). Episodes that touch obstacles or read noisy beams therefore
  agree with the reference in distribution, not draw for draw (docs/performance.md).
- **A swarm** (``scenario.drones: N``) is N rows an episode, one a drone, drone k of episode e at row e N + k:
  each drone's start, range noise and sensor stream as the reference world's drone k has them (its range noise
  from a stream of its own, as a one-drone batch's), the field shared as the model shares it
  (``BatchField.share``), and the other drones of its episode discs its beams see and it is pushed out of (half
  the overlap each, a contact a collision for both). A swarm's episodes agree with the reference in distribution.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from bt_seek import BEAM_ANGLES, HORIZONTAL_BEAMS, RANGE_DIRECTIONS, BatchDraws, BatchWorld, stream

from . import ranger
from .dynamics import ARRIVED_M, MAX_COMMAND_SPEED, gain, substeps_array
from . import scenario as scenario_mod
from .raycast import first_hits, inside_obstacles
from .world import drone_sensor_stream

LANDED, CLIMBING, FLYING, LANDING = 0, 1, 2, 3
_FAR = 1e6  # where padding shapes sit: no beam or drone reaches them


class _Scenes:
    """Every episode's shapes, padded to the same count, as ``first_hits`` broadcasts them: discs
    (n, nd, 3) as x, y, r and boxes (n, nb, 4) as x0, y0, x1, y1, in arenas ``width`` x ``height``
    (n, 1)."""

    def __init__(self, d: np.ndarray, b: np.ndarray, width: np.ndarray, height: np.ndarray) -> None:
        self.d, self.b, self.width, self.height = d, b, width, height
        self.discs = [tuple(d[:, j, k][:, None] for k in range(3)) for j in range(d.shape[1])]
        self.boxes = [tuple(b[:, j, k][:, None] for k in range(4)) for j in range(b.shape[1])]

    @classmethod
    def of(cls, scs: list[scenario_mod.Scenario]) -> "_Scenes":
        """The shapes of these scenarios (padding shapes sit far away, where nothing reaches them)."""
        n = len(scs)
        discs = [[(o.x, o.y, o.r) for o in sc.obstacles if isinstance(o, scenario_mod.Disc)] for sc in scs]
        boxes = [[(o.x - o.w / 2, o.y - o.h / 2, o.x + o.w / 2, o.y + o.h / 2) for o in sc.obstacles
                  if not isinstance(o, scenario_mod.Disc)] for sc in scs]
        nd, nb = max(map(len, discs), default=0), max(map(len, boxes), default=0)
        d = np.tile([_FAR, _FAR, 0.0], (n, nd, 1))
        b = np.tile([_FAR, _FAR, _FAR + 1.0, _FAR + 1.0], (n, nb, 1))
        for i in range(n):
            if discs[i]:
                d[i, :len(discs[i])] = discs[i]
            if boxes[i]:
                b[i, :len(boxes[i])] = boxes[i]
        return cls(d, b, np.array([sc.width for sc in scs])[:, None], np.array([sc.height for sc in scs])[:, None])

    def subset(self, rows: np.ndarray) -> "_Scenes":
        """The scenes of the episodes ``rows`` only (indices, in order)."""
        return _Scenes(self.d[rows], self.b[rows], self.width[rows], self.height[rows])


class SimBatch(BatchWorld):
    """``SimWorld`` for one episode per seed, stepped together."""

    rows = ("x", "y", "yaw", "source", "radius_ok", "ceiling", "vx", "vy", "yaw_rate", "z", "z_target", "z_rate",
            "state", "cmd", "airborne_ns", "battery_out", "collisions", "contact", "scs", "seeds", "_value", "_ranges",
            "_near", "drone")

    def compact(self, keep: np.ndarray) -> None:
        if self.team > 1 and (len(keep) % self.team or np.any(keep.reshape(-1, self.team) % self.team
                                                               != np.arange(self.team))):
            raise ValueError(f"a swarm's batch keeps whole episodes ({self.team} rows each, in order)")
        super().compact(keep)
        self.scenes = self.scenes.subset(keep)
        for draws in (self._u, self._spur, self._noise):
            draws.compact(keep)
        self.field.compact(keep)

    def __init__(self, options: dict[str, Any], scenario: Any, sensor: Any, seeds: list[int], field: Any) -> None:
        self.options, self.sensor = options, sensor
        self.radius = r = options["drone_radius"]
        episodes = [scenario_mod.parse(scenario, s, r) for s in seeds]
        #: drones an episode: its rows, e N .. e N + N - 1 (drone k at e N + k)
        self.team = team = episodes[0].drones if episodes else 1
        self.scs = [sc for sc in episodes for _ in range(team)]
        self.seeds = [s for s in seeds for _ in range(team)]  # each row's episode's seed
        self.drone = np.tile(np.arange(team), len(seeds))
        n = self.n = len(self.scs)
        self._others = np.array([[j for j in range(team) if j != k] for k in range(team)], dtype=np.int64)
        self.scenes = _Scenes.of(self.scs)
        starts = [((sc.start[0], sc.start[1], sc.start_yaw), *sc.team)[k] for sc, k in zip(self.scs, self.drone)]
        self.x = np.array([p[0] for p in starts], dtype=float)
        self.y = np.array([p[1] for p in starts], dtype=float)
        self.yaw = np.array([p[2] for p in starts], dtype=float)
        self.source = np.array([[sc.source[0], sc.source[1], 0.0] for sc in self.scs])
        self.radius_ok = np.array([sc.success_radius for sc in self.scs])
        self.ceiling = np.array([np.nan if sc.ceiling is None else sc.ceiling for sc in self.scs])
        self.vx, self.vy, self.yaw_rate = np.zeros(n), np.zeros(n), np.zeros(n)
        self.z, self.z_target, self.z_rate = np.zeros(n), np.zeros(n), np.zeros(n)
        self.state = np.full(n, LANDED, dtype=np.int8)
        self.cmd = np.zeros((n, 3))
        self.airborne_ns = np.zeros(n, dtype=np.int64)
        self.battery_out = np.zeros(n, dtype=bool)
        self.collisions = np.zeros(n, dtype=np.int64)
        self.contact = np.zeros((n, 4 + self.scenes.d.shape[1] + self.scenes.b.shape[1] + team - 1), dtype=bool)
        self._touched = False  # whether any drone is in contact
        self._near = np.ones(n, dtype=bool)  # the drones that may touch something before the next tick
        self.ns = 0
        self._dt_ns = round(1e9 / options["physics_hz"])
        self._range_ns = round(1e9 / options["range_hz"])
        self._sensor_ns = round(1e9 / sensor.rate_hz)
        k = options["beam_rays"]
        offsets = ranger.ray_offsets(k, math.radians(options["beam_fov"]))
        self._rays = np.array([BEAM_ANGLES[d] + off for d in HORIZONTAL_BEAMS for off in offsets])
        self._per_beam = k
        ranges = [stream(s, "world", "ranges", "batch", *(("drone", str(k)) if k else ()))
                  for s, k in zip(self.seeds, self.drone.tolist())]
        self._u, self._spur, self._noise = (BatchDraws(ranges, "random"), BatchDraws(ranges, "random"),
                                            BatchDraws(ranges, "standard_normal"))
        self.field = field
        field.noise_scale = options["sensor_noise"]
        if self.scenes.d.shape[1] or self.scenes.b.shape[1]:  # as the sim world does: a plume's puffs are blocked
            field.obstacle_at = self._obstacle_at
        field.reset([drone_sensor_stream(sensor, s, k) for s, k in zip(self.seeds, self.drone.tolist())],
                    0.0, self.x, self.y, self.z,
                    self.source, self._line_of_sight)
        self._value = np.full(n, np.nan)
        self._seq = -1
        self._ranges = np.full((n, len(RANGE_DIRECTIONS)), np.nan)
        self._next_sample_ns = 0
        self._next_range_ns = 0
        self._on_schedule()

    # -- commands ------------------------------------------------------------------------------
    def take_off(self, m: np.ndarray, height: float, velocity: float) -> None:
        go = m & ~self.battery_out
        self.z_target[go], self.z_rate[go], self.state[go] = height, velocity, CLIMBING

    def land(self, m: np.ndarray, velocity: float) -> None:
        go = m & (self.state != LANDED)
        self.z_target[go], self.z_rate[go], self.state[go] = 0.0, velocity, LANDING
        self.cmd[go] = 0.0

    def set_velocity(self, m: np.ndarray, vx: Any, vy: Any, yaw_rate: Any) -> None:
        go = m & ((self.state == FLYING) | (self.state == CLIMBING))
        for j, v in enumerate((vx, vy, yaw_rate)):
            self.cmd[go, j] = v[go] if isinstance(v, np.ndarray) else v
        speed = np.hypot(self.cmd[go, 0], self.cmd[go, 1])
        fast = speed > MAX_COMMAND_SPEED  # as SimWorld clamps them
        if fast.any():
            rows = np.flatnonzero(go)[fast]
            self.cmd[rows, :2] *= (MAX_COMMAND_SPEED / speed[fast])[:, None]

    @property
    def flying(self) -> np.ndarray:
        return self.state == FLYING

    @property
    def landed(self) -> np.ndarray:
        return self.state == LANDED

    # -- readings --------------------------------------------------------------------------------
    def signal(self) -> tuple[np.ndarray, np.ndarray]:
        return self._value, np.full(self.n, self._seq, dtype=np.int64)

    def ranges(self) -> np.ndarray:
        return self._ranges

    def truth(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        d = np.hypot(self.x - self.source[:, 0], self.y - self.source[:, 1])
        return self.x, self.y, d, self.collisions

    def success_radius(self) -> np.ndarray:
        return self.radius_ok

    def landing_reason(self) -> list[str | None]:
        return ["battery" if b else None for b in self.battery_out.tolist()]

    def battery(self) -> np.ndarray | None:
        """The share of the flight-time budget left, as ``SimWorld.battery``; ``None`` with no budget."""
        budget = self.options["battery"]
        return np.maximum(0.0, 1.0 - self.airborne_ns * 1e-9 / budget) if budget > 0 else None

    def static_scene(self, i: int) -> dict[str, Any]:
        return {**self.scs[i].to_json(), "drone_radius": self.radius, "sensor_units": self.sensor.units}

    # -- time ------------------------------------------------------------------------------------
    def advance(self, until: float) -> None:
        until_ns = round(until * 1e9)
        self._near = self._may_touch((until_ns - self.ns) * 1e-9)
        while self.ns < until_ns:
            step = min(self._dt_ns, until_ns - self.ns)
            self._drain(step)
            self._step(step * 1e-9)
            self.ns += step
            self._on_schedule()

    def _drain(self, step_ns: int) -> None:
        up = self.state != LANDED
        self.airborne_ns[up] += step_ns
        budget = self.options["battery"]
        if budget <= 0:
            return
        out = up & ~self.battery_out & (self.airborne_ns >= round(budget * 1e9))
        if out.any():
            self.battery_out |= out
            self.cmd[out] = 0.0
            self.z_target[out], self.z_rate[out] = 0.0, self.options["battery_land_velocity"]
            self.state[out] = LANDING

    def _step(self, dt: float) -> None:
        o = self.options
        landed = self.state == LANDED
        vx_b = np.where(landed, 0.0, self.cmd[:, 0])
        vy_b = np.where(landed, 0.0, self.cmd[:, 1])
        wz = np.where(landed, 0.0, self.cmd[:, 2])
        self.yaw_rate += (wz - self.yaw_rate) * gain(dt, o["yaw_tau"])
        self.yaw = np.mod(self.yaw + self.yaw_rate * dt + math.pi, 2 * math.pi) - math.pi
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        tx, ty = c * vx_b - s * vy_b, s * vx_b + c * vy_b
        speed = np.maximum(np.hypot(self.vx, self.vy), np.hypot(tx, ty))
        parts = substeps_array(speed * dt / o["max_step_distance"])
        if self.team > 1:  # as the reference world: an episode's drones share its fastest drone's sub-steps
            parts = np.repeat(parts.reshape(-1, self.team).max(axis=1), self.team)
        tau = o["velocity_tau"]
        most = int(parts.max())
        if most == int(parts.min()):  # the usual case: every drone splits the step alike
            h = dt / most
            a = gain(h, tau)
        else:  # each drone's sub-step and gain, with the reference's memoised arithmetic
            h = dt / parts
            table = np.array([0.0] + [gain(dt / k, tau) for k in range(1, most + 1)])
            a = table[parts]
        every = np.ones(self.n, dtype=bool)
        for k in range(most):
            go = parts > k if k else every
            vx, vy = self.vx + (tx - self.vx) * a, self.vy + (ty - self.vy) * a
            x, y = self.x + vx * h, self.y + vy * h
            if k:
                vx, vy, x, y = (np.where(go, new, old) for new, old in ((vx, self.vx), (vy, self.vy), (x, self.x),
                                                                          (y, self.y)))
            self.vx, self.vy, self.x, self.y = vx, vy, x, y
            self._collide(go)
        moving = (self.state == CLIMBING) | (self.state == LANDING)
        if moving.any():
            dz = self.z_target - self.z
            move = np.copysign(np.minimum(np.abs(dz), self.z_rate * dt), dz)
            self.z = np.where(moving, self.z + move, self.z)
            there = moving & (np.abs(self.z_target - self.z) < ARRIVED_M)
            self.z[there] = self.z_target[there]
            self.state[there & (self.state == CLIMBING)] = FLYING
            down = there & (self.state == LANDING)
            self.state[down] = LANDED
            self.vx[down] = self.vy[down] = self.yaw_rate[down] = 0.0

    def _mates(self, a: np.ndarray) -> np.ndarray:
        """Per row, ``a`` of the other drones of its episode: (n, N - 1)."""
        return a.reshape(-1, self.team)[:, self._others].reshape(self.n, self.team - 1)

    def _may_touch(self, span: float) -> np.ndarray:
        """The drones that could touch a wall or an obstacle within ``span`` seconds: those nearer to one than
        they can fly in that time. A first-order response never outruns the larger of the speed now and
        the commanded one, and the commands hold until the next tick (the battery only zeroes them)."""
        r, sc = self.radius, self.scenes
        gap = np.minimum.reduce([self.x - r, sc.width[:, 0] - r - self.x, self.y - r, sc.height[:, 0] - r - self.y])
        x, y = self.x[:, None], self.y[:, None]
        if sc.d.shape[1]:
            gap = np.minimum(gap, (np.hypot(x - sc.d[:, :, 0], y - sc.d[:, :, 1]) - sc.d[:, :, 2]).min(axis=1) - r)
        if sc.b.shape[1]:
            qx, qy = np.clip(x, sc.b[:, :, 0], sc.b[:, :, 2]), np.clip(y, sc.b[:, :, 1], sc.b[:, :, 3])
            gap = np.minimum(gap, np.hypot(x - qx, y - qy).min(axis=1) - r)
        reach = np.maximum(np.hypot(self.vx, self.vy), np.hypot(self.cmd[:, 0], self.cmd[:, 1])) * span
        near = gap <= reach + 1e-6
        if self.team > 1:  # two drones close in on each other at both their reaches
            apart = np.hypot(x - self._mates(self.x), y - self._mates(self.y)) - 2 * r
            near |= (apart - self._mates(reach)).min(axis=1) <= reach + 1e-6
        return near

    def _collide(self, go: np.ndarray) -> None:
        """Put overlapping drones back on the surface, drop their velocity into it, count new contacts."""
        go = go & self._near
        if not (self._touched or go.any()):  # nothing near anything, and nothing touching: nothing to do
            return
        r = self.radius
        sc = self.scenes
        nd = sc.d.shape[1]
        touching = np.zeros_like(self.contact)
        # the walls: the centre stays r inside the arena; velocity into a wall is dropped
        w, h = sc.width[:, 0], sc.height[:, 0]
        lo_x, hi_x, lo_y, hi_y = self.x <= r, self.x >= w - r, self.y <= r, self.y >= h - r
        if (lo_x | hi_x | lo_y | hi_y).any():
            walls = np.stack([lo_x, hi_x, lo_y, hi_y], axis=1) & go[:, None]
            touching[:, :4] = walls
            self.x = np.where(go, np.clip(self.x, r, w - r), self.x)
            self.y = np.where(go, np.clip(self.y, r, h - r), self.y)
            self.vx = np.where((walls[:, 0] & (self.vx < 0)) | (walls[:, 1] & (self.vx > 0)), 0.0, self.vx)
            self.vy = np.where((walls[:, 2] & (self.vy < 0)) | (walls[:, 3] & (self.vy > 0)), 0.0, self.vy)
        # obstacles: discs (their centres), boxes (their nearest points, radius 0), all at once
        x, y, col = self.x[:, None], self.y[:, None], 4
        for kind in ("discs", "boxes"):
            if kind == "discs":
                if not nd:
                    continue
                cx, cy, cr = sc.d[:, :, 0], sc.d[:, :, 1], sc.d[:, :, 2]
            else:
                if not sc.b.shape[1]:
                    continue
                cx, cy, cr = np.clip(x, sc.b[:, :, 0], sc.b[:, :, 2]), np.clip(y, sc.b[:, :, 1], sc.b[:, :, 3]), 0.0
            d = np.hypot(x - cx, y - cy)
            hit = (d <= r + cr) & (d > 0.0) & go[:, None]
            if hit.any():
                rows, cols = np.nonzero(hit)
                for i, j in zip(rows.tolist(), cols.tolist()):  # rare: one contact at a time
                    self._push(i, float(cx[i, j]), float(cy[i, j]), float(cr if kind == "boxes" else cr[i, j]))
                touching[:, col:col + hit.shape[1]] = hit
            col += sc.d.shape[1]
        if self.team > 1:  # the other drones: each of two is pushed out of the other by half the overlap
            ox, oy = self._mates(self.x), self._mates(self.y)
            d = np.hypot(x - ox, y - oy)
            hit = (d <= 2 * r) & (d > 0.0) & go[:, None]
            if hit.any():
                rows, cols = np.nonzero(hit)
                for i, j in zip(rows.tolist(), cols.tolist()):
                    self._push(i, float(ox[i, j]), float(oy[i, j]), r, share=0.5)
            touching[:, 4 + nd + sc.b.shape[1]:] = hit
        if self._touched or touching.any():  # contacts begin and end (nothing to do while nothing touches)
            new = touching & ~self.contact
            self.collisions += new.sum(axis=1)
            self.contact = np.where(go[:, None], touching, self.contact)
            self._touched = bool(self.contact.any())

    def _push(self, i: int, cx: float, cy: float, cr: float, share: float = 1.0) -> None:
        """Episode ``i``'s drone out of a disc at (cx, cy) of radius cr (a box: its nearest point, cr 0), by
        ``share`` of the overlap (another drone, pushed too: half)."""
        dx, dy = self.x[i] - cx, self.y[i] - cy
        d = math.hypot(dx, dy)
        depth = (self.radius + cr - d) * share
        if depth < 0.0 or d == 0.0:
            return
        nx, ny = dx / d, dy / d
        self.x[i] += nx * depth
        self.y[i] += ny * depth
        into = min(self.vx[i] * nx + self.vy[i] * ny, 0.0)
        self.vx[i] -= into * nx
        self.vy[i] -= into * ny

    def _on_schedule(self) -> None:
        ns = self.ns
        if ns >= self._next_range_ns:
            self._next_range_ns += self._range_ns
            self._ranges = self._read_ranges()
        if ns >= self._next_sample_ns:
            self._next_sample_ns += self._sensor_ns
            self._seq += 1
            self._value = self.field.sample(ns * 1e-9, self.x, self.y, self.z, self.source, self._line_of_sight)

    def _obstacle_at(self, x: np.ndarray, y: np.ndarray, rows: Any = None) -> np.ndarray:
        """Per point: inside an obstacle; ``x`` and ``y`` (episodes, k), row e episode e's (or ``rows[e]``'s)."""
        scenes = self.scenes if rows is None else self.scenes.subset(np.asarray(rows))
        return inside_obstacles(scenes, x, y)

    def _line_of_sight(self, a: np.ndarray, b: np.ndarray, rows: Any = None) -> np.ndarray:
        """Per segment a[k] -> b[k] (one per episode, or one per episode in ``rows``): no obstacle on it."""
        scenes = self.scenes if rows is None else self.scenes.subset(np.asarray(rows))
        return np.isnan(first_hits(scenes, a[:, :1], a[:, 1:2], b[:, :1], b[:, 1:2]))[:, 0]

    def _read_ranges(self) -> np.ndarray:
        o = self.options
        rmax, scale = o["range_max"], o["range_noise"]
        a = self.yaw[:, None] + self._rays[None, :]
        x, y = self.x[:, None], self.y[:, None]
        scenes = self.scenes
        if self.team > 1:  # the beams see the other drones, as discs
            sc = scenes
            mates = np.stack([self._mates(self.x), self._mates(self.y), np.full((self.n, self.team - 1), self.radius)],
                             axis=2)
            scenes = _Scenes(np.concatenate([sc.d, mates], axis=1), sc.b, sc.width, sc.height)
        t = first_hits(scenes, x, y, x + rmax * np.cos(a), y + rmax * np.sin(a))
        t = t.reshape(self.n, 4, self._per_beam)
        alpha = np.min(np.where(np.isnan(t), 2.0, t), axis=2)
        true = np.where(alpha <= 1.0, alpha * rmax, np.nan)
        out = np.full((self.n, len(RANGE_DIRECTIONS)), np.nan)
        out[:, :4] = reading(true, self._u.take(4), self._spur.take(4), self._noise.take(4), scale, rmax)
        up = self.ceiling - self.z
        out[:, 4] = np.where((up >= 0) & (up <= rmax), up, np.nan)
        return out


def reading(true: np.ndarray, u: np.ndarray, spur: np.ndarray, noise: np.ndarray, scale: float,
            range_max: float) -> np.ndarray:
    """``ranger.reading`` for arrays of beams: ``true`` nan where nothing is in range; ``u``, ``spur``
    uniform in [0, 1) and ``noise`` standard normal, one each per beam."""
    if scale <= 0:
        return true
    lo, hi = ranger.SPURIOUS_RANGE_M
    sd = np.interp(true, [d for d, _ in ranger.NOISE_TABLE_M], [s for _, s in ranger.NOISE_TABLE_M])
    d = np.maximum(0.0, true + scale * sd * noise)
    d = np.where(d <= range_max, d, np.nan)
    d = np.where(u < (ranger.INVALID + ranger.SPURIOUS_FAR) * scale, lo + (hi - lo) * spur, d)
    return np.where(u < ranger.INVALID * scale, np.nan, d)
