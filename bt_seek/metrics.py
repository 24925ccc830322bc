"""Episode metrics that need the scene: the shortest collision-free path from start to source.

The scene is the plain data a world reports (``static_scene()``: arena, disc and box obstacles,
start, source, success radius, drone radius), so this needs no physics engine. The path is found
by A* on an 8-connected occupancy grid whose cells are blocked within the drone's radius of an
obstacle or a wall; it ends on reaching the success radius, since that is where a seek may stop.
"""

from __future__ import annotations

import heapq
import math
from typing import Any

import numpy as np

MAX_CELLS = 200  # per side: the grid is coarsened for large arenas


def occupancy(scene: dict[str, Any], radius: float) -> tuple[np.ndarray, float]:
    """Blocked cells (True) of a grid over the arena, and the cell size (m)."""
    w, h = scene["arena"]
    cell = max(0.05, max(w, h) / MAX_CELLS)
    nx, ny = max(2, int(math.ceil(w / cell))), max(2, int(math.ceil(h / cell)))
    xs = (np.arange(nx) + 0.5) * cell
    ys = (np.arange(ny) + 0.5) * cell
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    clear = np.minimum.reduce([gx, gy, w - gx, h - gy])
    for o in scene.get("obstacles", []):
        if "disc" in o:
            x, y, r = o["disc"]
            clear = np.minimum(clear, np.hypot(gx - x, gy - y) - r)
        else:
            x, y, bw, bh = o["box"]
            dx = np.maximum(np.abs(gx - x) - bw / 2, 0.0)
            dy = np.maximum(np.abs(gy - y) - bh / 2, 0.0)
            clear = np.minimum(clear, np.hypot(dx, dy))
    return clear < radius, cell


def shortest_path_length(scene: dict[str, Any], radius: float | None = None) -> float | None:
    """Length (m) of the shortest collision-free path from the start into the success radius, or None."""
    if not all(k in scene for k in ("arena", "start", "source")):
        return None
    r = radius if radius is not None else scene.get("drone_radius", 0.056)
    blocked, cell = occupancy(scene, r)
    nx, ny = blocked.shape

    def to_cell(p: list[float]) -> tuple[int, int]:
        return min(nx - 1, max(0, int(p[0] / cell))), min(ny - 1, max(0, int(p[1] / cell)))

    start, goal = to_cell(scene["start"]), scene["source"]
    reach = float(scene.get("success_radius", 0.0))
    sx, sy = start
    blocked[sx, sy] = False
    moves = [(1, 0, 1.0), (-1, 0, 1.0), (0, 1, 1.0), (0, -1, 1.0),
             (1, 1, math.sqrt(2)), (1, -1, math.sqrt(2)), (-1, 1, math.sqrt(2)), (-1, -1, math.sqrt(2))]

    def centre(i: int, j: int) -> tuple[float, float]:
        return (i + 0.5) * cell, (j + 0.5) * cell

    def h(i: int, j: int) -> float:
        x, y = centre(i, j)
        return max(0.0, math.hypot(x - goal[0], y - goal[1]) - reach)

    best = {start: 0.0}
    heap = [(h(sx, sy) / cell, 0.0, sx, sy)]
    while heap:
        _, g, i, j = heapq.heappop(heap)
        if g > best.get((i, j), math.inf):
            continue
        if h(i, j) <= 0.0:
            return g * cell  # an 8-connected grid path: at most about 8 % longer than the true one
        for di, dj, step in moves:
            a, b = i + di, j + dj
            if not (0 <= a < nx and 0 <= b < ny) or blocked[a, b]:
                continue
            if di and dj and (blocked[i + di, j] or blocked[i, j + dj]):
                continue  # no cutting corners between two blocked cells
            ng = g + step
            if ng < best.get((a, b), math.inf):
                best[(a, b)] = ng
                heapq.heappush(heap, (ng + h(a, b) / cell, ng, a, b))
    return None
