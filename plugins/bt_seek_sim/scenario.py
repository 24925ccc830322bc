"""Scenarios: the arena, the obstacles, the source and the start, from a tree file.

Obstacles and the start can be given exactly or generated from the run's
seed (count, size range, placement, keep-out around the source and start),
so that a scenario with ``random_obstacles`` is a family of episodes, one
per seed, each reproducible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from bt_seek import RADIO_PARAMS, BtSeekError, Param, Section, stream


@dataclass(frozen=True)
class Disc:
    """A round obstacle, centre (x, y), radius r."""
    x: float
    y: float
    r: float

    def clearance(self, px: float, py: float) -> float:
        """Distance from a point to the obstacle's edge (negative inside it)."""
        return math.hypot(px - self.x, py - self.y) - self.r


@dataclass(frozen=True)
class Box:
    """An axis-aligned box, centre (x, y), size (w, h)."""

    x: float
    y: float
    w: float
    h: float

    def clearance(self, px: float, py: float) -> float:
        """Distance from a point to the obstacle's edge (negative inside it)."""
        dx = max(abs(px - self.x) - self.w / 2, 0.0)
        dy = max(abs(py - self.y) - self.h / 2, 0.0)
        if dx == 0.0 and dy == 0.0:
            return -min(self.w / 2 - abs(px - self.x), self.h / 2 - abs(py - self.y))
        return math.hypot(dx, dy)


Obstacle = Disc | Box


@dataclass
class Scenario:
    """A checked scenario: the walled arena, source, start, success radius, ceiling and obstacles (m, rad)."""
    width: float
    height: float
    source: tuple[float, float]
    start: tuple[float, float]
    start_yaw: float
    success_radius: float
    ceiling: float | None
    obstacles: list[Obstacle] = field(default_factory=list)
    #: the other drones' starts and headings (x, y, yaw), drones 1 .. N-1 (``drones: N``); drone 0 is ``start``
    team: tuple[tuple[float, float, float], ...] = ()

    @property
    def drones(self) -> int:
        """How many drones fly in the arena."""
        return 1 + len(self.team)

    def clearance(self, x: float, y: float) -> float:
        """Distance from a point to the nearest obstacle or wall (negative inside one)."""
        walls = min(x, y, self.width - x, self.height - y)
        return min([walls] + [o.clearance(x, y) for o in self.obstacles])

    def to_json(self) -> dict:
        """The scenario as plain JSON data, for scene.json and recordings."""
        return {
            "arena": [self.width, self.height],
            "source": list(self.source),
            "start": list(self.start),
            "start_yaw_deg": math.degrees(self.start_yaw),
            "success_radius": self.success_radius,
            "ceiling": self.ceiling,
            "obstacles": [
                {"disc": [o.x, o.y, o.r]} if isinstance(o, Disc) else {"box": [o.x, o.y, o.w, o.h]}
                for o in self.obstacles
            ],
            **({"team": [{"start": [x, y], "start_yaw_deg": math.degrees(yaw)} for x, y, yaw in self.team]}
               if self.team else {}),
        }


#: The arena is at most this long on each side (m): the paper's was 4 m, a lab hall 30 m.
MAX_ARENA_M = 100.0
#: At most this many obstacles, given and generated together.
MAX_OBSTACLES = 1000
#: Random obstacles are at least this large (their ``size``, m).
MIN_OBSTACLE_SIZE_M = 0.01
#: Laying out random obstacles stops after this much work (a unit is one placement attempt, a route
#: check costs its grid's share), summed over every layout tried: about 4 s at most on one core here,
#: and the same inputs always stop at the same point. The shipped clutter-15 scenario needs at most
#: 77 020 over seeds 0-999 and 10000-10999 (about 460 a layout; it may try 200 layouts).
MAX_LAYOUT_WORK = 100_000
#: The route check (``passage``) uses 5 cm cells, coarser in a large arena so the grid has at most this many.
MAX_ROUTE_CELLS = 40_000
#: At most this many drones in one arena (``drones``): Crazyswarm flies 49 on three radios; a bt-seek swarm ticks
#: every drone's tree each tick on one core.
MAX_DRONES = 16

SUCCESS_RADIUS = Param("success_radius", float, 0.5, unit="m", min=0.0,
                       description="a declaration within this distance of the source counts as found")
START_YAW = Param("start_yaw", float, None, unit="deg", optional=True,
                  description="initial heading; random when absent")
CEILING = Param("ceiling", float, None, unit="m", min=0.0, optional=True,
                description="ceiling height for the up beam; none when absent")
RANDOM_PARAMS = (
    Param("count", int, 0, min=0, max=1000, description="how many obstacles to generate"),
    Param("cover", float, None, min=0.0, max=0.5, optional=True,
          description="instead of count: the share of the arena's area the obstacles cover (about)"),
    Param("shape", str, "disc", choices=("disc", "box"), description="obstacle shape"),
    Param("placement", str, "uniform", choices=("uniform", "path"),
          description="anywhere in the arena, or near the straight path from start to source"),
    Param("clearance", float, 0.5, unit="m", min=0.0, description="keep-out around the source and the start"),
    Param("gap", float, 0.3, unit="m", min=0.0, description="least free space between two obstacles"),
    Param("wall_gap", float, None, unit="m", min=0.0, optional=True,
          description="least free space between an obstacle and a wall (default: gap)"),
    Param("passage", float, None, unit="m", min=0.0, optional=True,
          description="keep only layouts where a route with at least this clearance on each side joins "
                      "the start to the source (set it above obst_threshold)"),
)

#: Every key of the ``scenario:`` section, declared for the reference (docs/reference.md) and
#: ``bt-seek list --params`` (:attr:`bt_seek.World.scenario_params`); :func:`parse` checks them.
SCENARIO_PARAMS: tuple[Param, ...] = (
    Param("arena", list, [4.0, 4.0], unit="m", description="[width, height] of the walled arena; x and y run "
                                                            "from 0 to these"),
    Param("source", list, None, unit="m", optional=True, description="[x, y] of the source; default: the "
                                                                       "arena's centre"),
    Param("start", list, None, unit="m", optional=True,
          description="[x, y] where the drone starts; default: a random free point start_distance from the source"),
    Param("start_distance", float, 1.0, unit="m", min=0.0,
          description="without start: the random start's distance from the source, a number or [min, max]"),
    Param("start_bearing", list, None, unit="deg", optional=True,
          description="without start: [min, max] of the direction from the source to the random start, "
                      "counter-clockwise from +x (a plume's downwind side: [-20, 20] for a wind toward +x); "
                      "default: any direction"),
    START_YAW,
    SUCCESS_RADIUS,
    CEILING,
    Param("drones", int, 1, min=1, max=MAX_DRONES,
          description="how many drones fly in the arena, each with its own copy of the tree; drone 0 starts at "
                      "start, the others at drone_starts or, without it, at random free points start_distance from "
                      "the source (start_bearing too), each at least drone_spacing from the others"),
    Param("drone_starts", list, None, unit="m", optional=True,
          description="[[x, y], ...]: the starts of drones 1 .. drones-1 (drone 0's is start)"),
    Param("drone_spacing", float, 0.5, unit="m", min=0.0, max=MAX_ARENA_M,
          description="the least distance between two drones' starts (centre to centre, at least the drones' "
                      "width)"),
    Param("radio", dict, None, optional=True,
          description="the swarm's peer-to-peer radio (the radio.* keys below; the runner reads them): what the "
                      "drones' behaviours share (shares) reaches the others through it"),
    *(Param(f"radio.{p.name}", p.type, p.default, unit=p.unit, description=p.description, min=p.min, max=p.max)
      for p in RADIO_PARAMS),
    Param("obstacles", list, [], description="fixed obstacles, each {disc: [x, y, r]} or {box: [x, y, w, h]} "
                                             "(centre and size, m)"),
    Param("random_obstacles", dict, None, optional=True,
          description="obstacles laid out anew for each seed: the random_obstacles.* keys below"),
    *(Param(f"random_obstacles.{p.name}", p.type, p.default, unit=p.unit, description=p.description, min=p.min,
            max=p.max, choices=p.choices, optional=p.optional) for p in RANDOM_PARAMS),
    Param("random_obstacles.size", list, [0.1, 0.3], unit="m",
          description="[min, max] of each obstacle's radius (a box's half side), drawn uniformly"),
)
SCENARIO_PARAMS_BY_NAME = {p.name: p for p in SCENARIO_PARAMS}
#: the keys :func:`parse` accepts: those declared, so that the reference cannot miss one
SCENARIO_KEYS = tuple(p.name for p in SCENARIO_PARAMS if "." not in p.name)
RANDOM_KEYS = tuple(p.name.partition(".")[2] for p in SCENARIO_PARAMS if p.name.startswith("random_obstacles."))


def _point(section: Section, key: str, size: int = 2) -> tuple[float, ...]:
    value = section[key]
    if (not isinstance(value, list) or len(value) != size
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                       for v in value)):
        raise section.error(f"'{section.path(key)}' must be a list of {size} numbers (m), not {value!r}", key)
    return tuple(float(v) for v in value)


def _range(section: Section, key: str) -> tuple[float, float]:
    value = section[key]
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = [value, value]
    lo, hi = _point(Section({key: value}, file=section.file, line=section.line_of(key), where=section.where), key)
    if lo < 0 or hi < lo:
        raise section.error(f"'{section.path(key)}' must be [min, max] with 0 <= min <= max", key)
    return lo, hi


def parse(section: Section, seed: int, drone_radius: float) -> Scenario:
    """Check a tree file's ``scenario:`` section and make the episode for ``seed``."""
    section.check_keys(SCENARIO_KEYS)
    width, height = _point(section, "arena") if "arena" in section else (4.0, 4.0)
    if width > MAX_ARENA_M or height > MAX_ARENA_M:
        raise section.error(f"arena {width} x {height} m is larger than {MAX_ARENA_M:g} m on a side", "arena")
    if width <= 4 * drone_radius or height <= 4 * drone_radius:
        raise section.error(f"arena {width} x {height} m is too small for the drone", "arena")

    def inside(p: tuple[float, ...], key: str) -> tuple[float, float]:
        if not (0 < p[0] < width and 0 < p[1] < height):
            raise section.error(f"'{key}' {list(p)} is outside the {width} x {height} m arena", key)
        return p[0], p[1]

    source = inside(_point(section, "source"), "source") if "source" in section else (width / 2, height / 2)
    success_radius = section.value(SUCCESS_RADIUS)
    ceiling = section.value(CEILING)
    yaw_deg = section.value(START_YAW)
    rng = stream(seed, "scenario")

    obstacles: list[Obstacle] = []
    given = section.get("obstacles") or []
    if not isinstance(given, list):
        raise section.error("'obstacles' must be a list of {disc: [x, y, r]} or {box: [x, y, w, h]}", "obstacles")
    if len(given) > MAX_OBSTACLES:
        raise section.error(f"{len(given)} obstacles; at most {MAX_OBSTACLES}", "obstacles")
    for i, item in enumerate(given):
        line = given.item_lines[i] if hasattr(given, "item_lines") else section.line_of("obstacles")
        if not isinstance(item, Section) or len(item) != 1 or next(iter(item)) not in ("disc", "box"):
            raise BtSeekError("an obstacle is {disc: [x, y, r]} or {box: [x, y, w, h]}", file=section.file,
                              line=line, choices=["disc", "box"],
                              wrong=str(next(iter(item))) if isinstance(item, Section) and item else None)
        kind = next(iter(item))
        if kind == "disc":
            x, y, r = _point(item, "disc", 3)
            if r <= 0:
                raise item.error("a disc's radius must be positive", "disc")
            obstacles.append(Disc(x, y, r))
        else:
            x, y, w, h = _point(item, "box", 4)
            if w <= 0 or h <= 0:
                raise item.error("a box's width and height must be positive", "box")
            obstacles.append(Box(x, y, w, h))

    margin = drone_radius * 2
    if "start" in section:
        start = inside(_point(section, "start"), "start")
    else:
        lo, hi, bearing = _start_rule(section)
        start = _random_start(rng, width, height, source, lo, hi, margin, obstacles, drone_radius, bearing)
        if start is None:
            raise section.error(f"no free start {lo}-{hi} m from the source"
                                f"{' in start_bearing' if 'start_bearing' in section else ''} fits in the arena",
                                "start_distance")
    start_yaw = math.radians(yaw_deg) if yaw_deg is not None else float(rng.uniform(-math.pi, math.pi))

    scenario = Scenario(width, height, source, start, start_yaw, success_radius, ceiling, obstacles)
    spec = section.sub("random_obstacles")
    if spec:
        opts = spec.read((*RANDOM_PARAMS,), strict=False)
        spec.check_keys(RANDOM_KEYS)
        size = _range(spec, "size") if "size" in spec else (0.1, 0.3)
        if size[0] < MIN_OBSTACLE_SIZE_M:
            raise spec.error(f"'random_obstacles.size' must be at least {MIN_OBSTACLE_SIZE_M} m", "size")
        if opts["cover"] is not None:  # mean disc area pi E[r^2] for r uniform in size
            lo, hi = size
            mean_area = math.pi * (lo * lo + lo * hi + hi * hi) / 3 * (1 if opts["shape"] == "disc" else 4 / math.pi)
            opts["count"] = max(0, round(opts["cover"] * width * height / mean_area))
        if opts["count"] + len(obstacles) > MAX_OBSTACLES:
            raise spec.error(f"{opts['count']} random obstacles{' (from cover)' if opts['cover'] is not None else ''}"
                             f" and {len(obstacles)} given; at most {MAX_OBSTACLES} in all: use fewer or larger ones",
                             "cover" if opts["cover"] is not None else "count")
        budget = [MAX_LAYOUT_WORK]
        laid_out = False
        for _layout in range(200):
            extra = _generate(rng, opts, size, width, height, source, start, obstacles, budget)
            if extra is not None:
                scenario.obstacles = obstacles + extra
                if opts["passage"] is None or has_route(scenario, opts["passage"], budget=budget):
                    laid_out = True
                    break
            if budget[0] <= 0:
                break
        if not laid_out:
            raise section.error("could not lay out the random obstacles with these keep-outs, gaps and passage; "
                                "use fewer or smaller ones", "random_obstacles")

    if scenario.clearance(*start) < drone_radius:
        raise section.error(f"the start {list(start)} is inside an obstacle or a wall", "start")
    scenario.team = _team(section, seed, scenario, drone_radius, yaw_deg)
    return scenario


def _start_rule(section: Section) -> tuple[float, float, tuple[float, float]]:
    """A random start's rule: its distance from the source (min, max) and its direction's range (radians)."""
    lo, hi = _range(section, "start_distance") if "start_distance" in section else (1.0, 1.0)
    bearing = (-math.pi, math.pi)
    if "start_bearing" in section:
        b0, b1 = _point(section, "start_bearing")
        if not (-360.0 <= b0 <= b1 <= 360.0):
            raise section.error("'start_bearing' must be [min, max] in degrees with -360 <= min <= max <= 360",
                                "start_bearing")
        bearing = (math.radians(b0), math.radians(b1))
    return lo, hi, bearing


def _team(section: Section, seed: int, sc: Scenario, drone_radius: float,
          yaw_deg: float | None) -> tuple[tuple[float, float, float], ...]:
    """The starts of drones 1 .. N-1 (``drones``): given (``drone_starts``) or drawn, each from a stream of its own
    (``stream(seed, "scenario", "drone", str(k))``), after everything drone 0's episode draws, so that one drone's
    episode is today's, whatever ``drones`` says."""
    n = section.value(SCENARIO_PARAMS_BY_NAME["drones"])
    if n == 1:  # one drone: nothing to place (nor a spacing to hold to its width)
        if section.get("drone_starts"):
            raise section.error("'drone_starts' lists other drones' starts; drones is 1", "drone_starts")
        return ()
    spacing = section.value(SCENARIO_PARAMS_BY_NAME["drone_spacing"])
    if spacing < 2 * drone_radius:
        raise section.error(f"'drone_spacing' {spacing:g} m is less than a drone's width ({2 * drone_radius:g} m): two "
                            "drones would start inside each other", "drone_spacing")
    placed = [sc.start]
    given = section.get("drone_starts")
    if given is not None:
        if not isinstance(given, list) or len(given) != n - 1:
            raise section.error(f"'drone_starts' must list the starts of drones 1 .. {n - 1} ({n - 1} [x, y] points) "
                                f"for drones: {n}", "drone_starts")
        for k, point in enumerate(given, 1):
            xy = _point(Section({"drone_starts": point}, file=section.file, line=section.line_of("drone_starts"),
                                where=section.where), "drone_starts")
            x, y = xy
            if not (0 < x < sc.width and 0 < y < sc.height) or sc.clearance(x, y) < drone_radius:
                raise section.error(f"drone {k}'s start {[x, y]} is outside the arena or inside an obstacle or a wall",
                                    "drone_starts")
            near = min(math.hypot(x - px, y - py) for px, py in placed)
            if near < spacing:
                raise section.error(f"drone {k}'s start {[x, y]} is {near:.2f} m from another drone's, under "
                                    f"drone_spacing {spacing:g} m", "drone_starts")
            placed.append((x, y))
    lo, hi, bearing = _start_rule(section)
    team = []
    for k in range(1, n):
        rng = stream(seed, "scenario", "drone", str(k))
        if given is None:
            spot = _free_start(rng, sc, lo, hi, drone_radius, bearing, placed, spacing)
            if spot is None:
                raise section.error(f"{n} drones do not fit in the {sc.width:g} x {sc.height:g} m arena "
                                    f"{lo:g}-{hi:g} m from the source and drone_spacing {spacing:g} m apart: drone "
                                    f"{k} found no free start (fewer drones, a smaller drone_spacing or a wider "
                                    "start_distance)", "drones")
            placed.append(spot)
        x, y = placed[k]
        yaw = math.radians(yaw_deg) if yaw_deg is not None else float(rng.uniform(-math.pi, math.pi))
        team.append((x, y, yaw))
    return tuple(team)


def _free_start(rng: np.random.Generator, sc: Scenario, lo: float, hi: float, drone_radius: float,
                bearing: tuple[float, float], placed: list[tuple[float, float]],
                spacing: float) -> tuple[float, float] | None:
    """A random start for another drone: as drone 0's rule, and ``spacing`` from every drone placed."""
    for _ in range(50):
        spot = _random_start(rng, sc.width, sc.height, sc.source, lo, hi, drone_radius * 2, sc.obstacles,
                             drone_radius, bearing)
        if spot is None:
            return None
        if all(math.hypot(spot[0] - px, spot[1] - py) >= spacing for px, py in placed):
            return spot
    return None


def _random_start(rng: np.random.Generator, width: float, height: float, source: tuple[float, float],
                  lo: float, hi: float, margin: float, obstacles: list[Obstacle],
                  drone_radius: float, bearing: tuple[float, float] = (-math.pi, math.pi)) -> tuple[float, float] | None:
    for _ in range(1000):
        d = rng.uniform(lo, hi)
        a = rng.uniform(*bearing)
        x, y = source[0] + d * math.cos(a), source[1] + d * math.sin(a)
        if margin <= x <= width - margin and margin <= y <= height - margin and all(
                o.clearance(x, y) > 2 * drone_radius for o in obstacles):
            return x, y
    return None


def _generate(rng: np.random.Generator, opts: dict, size: tuple[float, float], width: float, height: float,
              source: tuple[float, float], start: tuple[float, float],
              existing: list[Obstacle], budget: list[int]) -> list[Obstacle] | None:
    """One greedy layout of the random obstacles, or None when one could not be placed (or the work
    ``budget[0]`` ran out: it is decreased by the checks made)."""
    out: list[Obstacle] = []
    keep_out, gap, discs, path = opts["clearance"], opts["gap"], opts["shape"] == "disc", opts["placement"] == "path"
    wall_gap = gap if opts["wall_gap"] is None else opts["wall_gap"]
    lo, hi = size
    placed = _Placed(existing, hi, gap)
    for _ in range(opts["count"]):
        for attempt in range(400):
            budget[0] -= 1  # a unit: one placement attempt
            if budget[0] <= 0:
                return None
            r = rng.uniform(lo, hi)
            # "path": near the start-source segment; after 200 misses, anywhere
            if path and attempt < 200:
                f = rng.uniform(0.2, 0.8)
                ox = start[0] + f * (source[0] - start[0])
                oy = start[1] + f * (source[1] - start[1])
                spread = 0.3 * math.hypot(source[0] - start[0], source[1] - start[1])
                x, y = ox + rng.normal(0, spread), oy + rng.normal(0, spread)
            else:
                x, y = rng.uniform(0, width), rng.uniform(0, height)
            # keep the obstacle clear of walls by a passage, of the source and start, and of others
            if min(x - r, y - r, width - x - r, height - y - r) < wall_gap:
                continue
            cand: Obstacle = Disc(x, y, r) if discs else Box(x, y, 2 * r, 2 * r)
            if cand.clearance(*source) < keep_out or cand.clearance(*start) < keep_out:
                continue
            if placed.too_close(cand, gap):
                continue
            out.append(cand)
            placed.add(cand)
            break
        else:
            return None
    return out


def has_route(sc: Scenario, clearance: float, cell: float = 0.05, budget: list[int] | None = None) -> bool:
    """Whether the start and the source are joined by free space at least ``clearance`` from everything.

    A flood fill over a grid of ``cell``-sized squares (coarser where the arena would need more
    than :data:`MAX_ROUTE_CELLS`). Within ``clearance`` of the start and of the source the route
    only needs room for the drone (a start near a wall must not count as enclosed). The grid's
    cost is taken from ``budget[0]`` when given.
    """
    cell = max(cell, math.sqrt(sc.width * sc.height / MAX_ROUTE_CELLS))
    nx, ny = max(2, int(sc.width / cell)), max(2, int(sc.height / cell))
    if budget is not None:
        budget[0] -= nx * ny // 400 + len(sc.obstacles) // 4
    xs = (np.arange(nx) + 0.5) * sc.width / nx
    ys = (np.arange(ny) + 0.5) * sc.height / ny
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    clear = np.minimum.reduce([gx, gy, sc.width - gx, sc.height - gy])
    # an obstacle changes which cells are free only within reach (its size plus the larger threshold)
    reach = max(clearance, 2 * cell) + 2 * max(sc.width / nx, sc.height / ny)
    for o in sc.obstacles:
        half_x, half_y = (o.r, o.r) if isinstance(o, Disc) else (o.w / 2, o.h / 2)
        i0 = max(0, int((o.x - half_x - reach) / sc.width * nx))
        i1 = min(nx, int((o.x + half_x + reach) / sc.width * nx) + 2)
        j0 = max(0, int((o.y - half_y - reach) / sc.height * ny))
        j1 = min(ny, int((o.y + half_y + reach) / sc.height * ny) + 2)
        if i0 >= i1 or j0 >= j1:
            continue
        wx, wy = gx[i0:i1, j0:j1], gy[i0:i1, j0:j1]
        if isinstance(o, Disc):
            c = np.hypot(wx - o.x, wy - o.y) - o.r
        else:
            dx = np.maximum(np.abs(wx - o.x) - o.w / 2, 0.0)
            dy = np.maximum(np.abs(wy - o.y) - o.h / 2, 0.0)
            c = np.hypot(dx, dy)
        np.minimum(clear[i0:i1, j0:j1], c, out=clear[i0:i1, j0:j1])
    near = np.minimum(np.hypot(gx - sc.start[0], gy - sc.start[1]), np.hypot(gx - sc.source[0], gy - sc.source[1]))
    free = (clear >= clearance) | ((near <= clearance) & (clear >= 2 * cell))

    def cell_of(p: tuple[float, float]) -> tuple[int, int]:
        return min(nx - 1, int(p[0] / sc.width * nx)), min(ny - 1, int(p[1] / sc.height * ny))

    start, goal = cell_of(sc.start), cell_of(sc.source)
    free[start] = free[goal] = True
    # grow the region reachable from the start one cell at a time (4-neighbours), whole grid at once
    seen = np.zeros_like(free)
    seen[start] = True
    while not seen[goal]:
        grown = seen.copy()
        grown[1:, :] |= seen[:-1, :]
        grown[:-1, :] |= seen[1:, :]
        grown[:, 1:] |= seen[:, :-1]
        grown[:, :-1] |= seen[:, 1:]
        grown &= free
        if np.array_equal(grown, seen):
            return False
        seen = grown
    return True


class _Placed:
    """The obstacles placed so far, binned on a grid so that a candidate is checked only against its
    neighbours: the same decisions as checking :func:`_gap` against every one (a pair closer than
    ``gap`` always lies in neighbouring bins), in time that does not grow with the count."""

    def __init__(self, existing: list[Obstacle], size_hi: float, gap: float) -> None:
        self.r_max = size_hi * math.sqrt(2)  # the largest a random disc or box can be (its circumradius)
        # two obstacles of at most r_max clash only when their centres are closer than this: neighbouring bins
        self.bin = (2 * self.r_max + gap) * (1 + 1e-9) + 1e-9
        self.bins: dict[tuple[int, int], list[Obstacle]] = {}
        self.large: list[Obstacle] = []  # given obstacles bigger than any random one: always checked
        for o in existing:
            self.add(o)

    def _key(self, x: float, y: float) -> tuple[int, int]:
        return int(math.floor(x / self.bin)), int(math.floor(y / self.bin))

    def add(self, o: Obstacle) -> None:
        if _radius(o) > self.r_max:
            self.large.append(o)
            return
        self.bins.setdefault(self._key(o.x, o.y), []).append(o)

    def too_close(self, cand: Obstacle, gap: float) -> bool:
        if any(_gap(cand, o) < gap for o in self.large):
            return True
        i, j = self._key(cand.x, cand.y)
        for a in (i - 1, i, i + 1):
            for b in (j - 1, j, j + 1):
                for o in self.bins.get((a, b), ()):
                    if _gap(cand, o) < gap:
                        return True
        return False


def _radius(o: Obstacle) -> float:
    return o.r if isinstance(o, Disc) else math.hypot(o.w, o.h) / 2


def _gap(a: Obstacle, b: Obstacle) -> float:
    ra = a.r if isinstance(a, Disc) else math.hypot(a.w, a.h) / 2
    rb = b.r if isinstance(b, Disc) else math.hypot(b.w, b.h) / 2
    return math.hypot(a.x - b.x, a.y - b.y) - ra - rb
