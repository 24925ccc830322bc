"""Small angle helpers shared by the turning behaviours."""

from __future__ import annotations

import math


def wrap(a: float) -> float:
    """Wrap an angle to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi
