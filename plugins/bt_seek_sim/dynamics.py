"""The first-order response both sim worlds (``world.py`` and its batch form) step the drone with."""

from __future__ import annotations

import functools
import math

import numpy as np

#: Commanded horizontal speeds are clamped to this (m/s), in the world and its batch form alike: several
#: times a Crazyflie's top speed, so no tree flies slower for it, and no command makes the physics unbounded.
MAX_COMMAND_SPEED = 10.0


@functools.lru_cache(maxsize=1024)
def gain(dt: float, tau: float) -> float:
    """1 - exp(-dt / tau), the share of a first-order response's gap closed in dt (1 for tau 0); memoised,
    as a run asks for a handful of (dt, tau) pairs millions of times."""
    return 1.0 - math.exp(-dt / tau) if tau > 0 else 1.0


#: How far below a whole number of sub-steps a step's length may be rounded: a step that is within this share of
#: k sub-steps long takes k, not k + 1. A drone flying exactly ``max_step_distance`` a step (0.25 m/s at 50 Hz
#: and 5 mm) computes its speed as ``hypot`` of a rotated command, a last-bit rounding either side of 1; a float
#: tree's command (``--engine c``) is another rounding. Without the slack the count flips between 1 and 2 on
#: those roundings and two flights part by 1e-4 m in one tick.
SUBSTEP_SLACK = 1e-6

#: A climb or a descent has arrived within this of its height (m): a float tree's velocity (0.2 m/s is
#: 0.2000000030 in float32) leaves 7e-9 m of a 0.3 m descent, and the landing would take one tick more.
ARRIVED_M = 1e-6


def substeps(distance_ratio: float) -> int:
    """The whole number of sub-steps (at least 1) a step of ``distance_ratio`` times the largest sub-step takes,
    with :data:`SUBSTEP_SLACK`; :func:`substeps_array` is the batch world's, the same arithmetic."""
    return max(1, math.ceil(distance_ratio * (1.0 - SUBSTEP_SLACK)))


def substeps_array(distance_ratio: np.ndarray) -> np.ndarray:
    """:func:`substeps` of each element (int64)."""
    return np.maximum(1, np.ceil(distance_ratio * (1.0 - SUBSTEP_SLACK))).astype(np.int64)
