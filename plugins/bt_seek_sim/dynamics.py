"""The first-order response both sim worlds (``world.py`` and its batch form) step the drone with."""

from __future__ import annotations

import functools
import math

#: Commanded horizontal speeds are clamped to this (m/s), in the world and its batch form alike: several
#: times a Crazyflie's top speed, so no tree flies slower for it, and no command makes the physics unbounded.
MAX_COMMAND_SPEED = 10.0


@functools.lru_cache(maxsize=1024)
def gain(dt: float, tau: float) -> float:
    """1 - exp(-dt / tau), the share of a first-order response's gap closed in dt (1 for tau 0); memoised,
    as a run asks for a handful of (dt, tau) pairs millions of times."""
    return 1.0 - math.exp(-dt / tau) if tau > 0 else 1.0
