"""Range beams and lines of sight, cast analytically against the scene's own shapes.

The arena is four axis-aligned wall boxes and the obstacles are discs and axis-aligned boxes,
so the first thing a ray meets has a closed form: the slab test for a box, the entering root of
a quadratic for a disc. That is what pymunk's segment query computes too, for the same shapes,
without a call into C, a Python wrapper object per hit and a shape filter per ray:
``tests/test_sim_world.py`` holds the two to each other (to 1e-12 m on random rays in every
shipped scenario).

A segment that starts inside a shape hits it at once (t = 0, as pymunk's segment query has it),
and a hit must lie on the segment (0 <= t <= 1).
"""

from __future__ import annotations

import math
from collections.abc import Iterable


class Scene:
    """What beams can hit: the walled arena ``width`` x ``height`` (walls outside it), obstacle boxes
    ``(x0, y0, x1, y1)`` with x0 < x1 and y0 < y1, and obstacle discs ``(x, y, r)``."""

    __slots__ = ("width", "height", "boxes", "discs")

    def __init__(self, width: float, height: float, boxes: Iterable[tuple[float, float, float, float]] = (),
                 discs: Iterable[tuple[float, float, float]] = ()) -> None:
        self.width, self.height = width, height
        self.boxes = tuple(boxes)
        self.discs = tuple(discs)

    def first_hit(self, ax: float, ay: float, bx: float, by: float) -> float | None:
        """The fraction t in [0, 1] of the segment a -> b at which it first enters a shape, or None."""
        dx, dy = bx - ax, by - ay
        w, h = self.width, self.height
        if 0.0 <= ax <= w and 0.0 <= ay <= h:
            # inside the arena: the walls are met where the segment leaves it
            best = 2.0
            if dx > 0.0:
                best = (w - ax) / dx
            elif dx < 0.0:
                best = -ax / dx
            if dy > 0.0:
                t = (h - ay) / dy
                if t < best:
                    best = t
            elif dy < 0.0:
                t = -ay / dy
                if t < best:
                    best = t
        else:  # outside the arena: the wall boxes as boxes
            best = 2.0
            for box in wall_boxes(w, h):
                t = _box(ax, ay, dx, dy, *box)
                if t < best:
                    best = t
        if self.discs:
            a = dx * dx + dy * dy
            for cx, cy, r in self.discs:
                fx, fy = ax - cx, ay - cy
                c = fx * fx + fy * fy - r * r
                if c < 0.0:  # starts inside: a hit at once
                    return 0.0
                b = fx * dx + fy * dy
                if b >= 0.0:  # heading away from the centre, from outside: no entry
                    continue
                det = b * b - a * c
                if det < 0.0:
                    continue
                t = (-b - math.sqrt(det)) / a
                if t < best:
                    best = t
        for x0, y0, x1, y1 in self.boxes:
            t = _box(ax, ay, dx, dy, x0, y0, x1, y1)
            if t < best:
                best = t
        return best if best <= 1.0 else None

    def clear(self, ax: float, ay: float, bx: float, by: float) -> bool:
        """True when the segment a -> b enters no shape (a line of sight)."""
        return self.first_hit(ax, ay, bx, by) is None


def wall_boxes(w: float, h: float, t: float = 1.0) -> tuple[tuple[float, float, float, float], ...]:
    """The four wall boxes, ``t`` thick, outside the arena (as the physics has them)."""
    return ((-t, -t, w + t, 0.0), (-t, h, w + t, h + t), (-t, 0.0, 0.0, h), (w, 0.0, w + t, h))


def _box(ax: float, ay: float, dx: float, dy: float, x0: float, y0: float, x1: float, y1: float) -> float:
    """Where the ray enters the box (the slab test; 0 from inside it), or 2.0 for a miss."""
    lo, hi = -math.inf, math.inf
    if dx != 0.0:
        t0, t1 = (x0 - ax) / dx, (x1 - ax) / dx
        if t0 > t1:
            t0, t1 = t1, t0
        lo, hi = t0, t1
    elif not x0 <= ax <= x1:
        return 2.0
    if dy != 0.0:
        t0, t1 = (y0 - ay) / dy, (y1 - ay) / dy
        if t0 > t1:
            t0, t1 = t1, t0
        lo, hi = max(lo, t0), min(hi, t1)
    elif not y0 <= ay <= y1:
        return 2.0
    if lo > hi or hi < 0.0:  # missed, or the box lies behind the start
        return 2.0
    return max(lo, 0.0)  # lo < 0: the start is inside, a hit at once


def first_hits(scene: Scene, ax, ay, bx, by):  # noqa: ANN001, ANN201 - numpy arrays in, a numpy array out
    """:meth:`Scene.first_hit` for many segments at once (numpy arrays of one shape, broadcast): the fraction
    t of each segment at which it first enters a shape, NaN where it enters none.

    The batch form of the reference cast, for stepping many drones at once (issue #15): the same
    arithmetic in the same order, so each t is the reference's to the last bit
    (``tests/test_sim_world.py`` holds them to each other)."""
    import numpy as np

    ax, ay, bx, by = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (ax, ay, bx, by)))
    dx, dy = bx - ax, by - ay
    w, h = scene.width, scene.height
    with np.errstate(divide="ignore", invalid="ignore"):
        inside = (ax >= 0.0) & (ax <= w) & (ay >= 0.0) & (ay <= h)
        tx = np.where(dx > 0.0, (w - ax) / dx, np.where(dx < 0.0, -ax / dx, 2.0))
        ty = np.where(dy > 0.0, (h - ay) / dy, np.where(dy < 0.0, -ay / dy, 2.0))
        walls_from_inside = np.where(ty < tx, ty, tx)
        if inside.all():  # the usual case: every ray starts in the arena (the walls' boxes cannot be nearer)
            best = walls_from_inside
        else:
            from_outside = np.full(ax.shape, 2.0)
            for box in wall_boxes(w, h):
                from_outside = np.minimum(from_outside, _boxes(ax, ay, dx, dy, *box))
            best = np.where(inside, walls_from_inside, from_outside)
        at_once = np.zeros(ax.shape, dtype=bool)
        a = dx * dx + dy * dy
        for cx, cy, r in scene.discs:
            fx, fy = ax - cx, ay - cy
            c = fx * fx + fy * fy - r * r
            at_once |= c < 0.0
            b = fx * dx + fy * dy
            det = b * b - a * c
            t = (-b - np.sqrt(np.where(det < 0.0, 0.0, det))) / a
            best = np.where((c >= 0.0) & (b < 0.0) & (det >= 0.0) & (t < best), t, best)
        for x0, y0, x1, y1 in scene.boxes:
            best = np.minimum(best, _boxes(ax, ay, dx, dy, x0, y0, x1, y1))
    best = np.where(at_once, 0.0, best)
    return np.where(best <= 1.0, best, np.nan)


def _boxes(ax, ay, dx, dy, x0: float, y0: float, x1: float, y1: float):  # noqa: ANN001, ANN202 - numpy arrays
    """:func:`_box` for arrays of rays: where each enters the box (0 from inside), 2.0 for a miss."""
    import numpy as np

    t0x, t1x = (x0 - ax) / dx, (x1 - ax) / dx
    lo_x, hi_x = np.minimum(t0x, t1x), np.maximum(t0x, t1x)
    flat_x = dx == 0.0
    lo = np.where(flat_x, -np.inf, lo_x)
    hi = np.where(flat_x, np.inf, hi_x)
    miss = flat_x & ~((x0 <= ax) & (ax <= x1))
    t0y, t1y = (y0 - ay) / dy, (y1 - ay) / dy
    lo_y, hi_y = np.minimum(t0y, t1y), np.maximum(t0y, t1y)
    flat_y = dy == 0.0
    lo = np.where(flat_y, lo, np.maximum(lo, lo_y))
    hi = np.where(flat_y, hi, np.minimum(hi, hi_y))
    miss |= flat_y & ~((y0 <= ay) & (ay <= y1))
    miss |= (lo > hi) | (hi < 0.0)
    return np.where(miss, 2.0, np.maximum(lo, 0.0))


def inside_obstacles(scene: Scene, x, y):  # noqa: ANN001, ANN201 - numpy arrays in, a numpy array out
    """Whether each point (x, y) lies inside an obstacle of ``scene`` (a disc or a box; not the arena's walls): a
    :class:`Scene` for one episode's points, or the batch's scenes for rows of points, one row an episode, with the
    same arithmetic (so an episode's answers are the same alone and in a batch)."""
    import numpy as np

    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    inside = np.zeros(np.broadcast_shapes(x.shape, y.shape), dtype=bool)
    for cx, cy, r in scene.discs:
        dx, dy = x - cx, y - cy
        inside |= dx * dx + dy * dy < r * r
    for x0, y0, x1, y1 in scene.boxes:
        inside |= (x > x0) & (x < x1) & (y > y0) & (y < y1)
    return inside
