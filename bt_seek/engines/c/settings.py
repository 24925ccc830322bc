"""The on-board app's own settings and the rule it takes every parameter by (shared by the app's C and the
host's copy of it)."""

from __future__ import annotations

#: The app's own settings (btseek.*, beside the tree's parameters): their ranges (the crazyflie world's, for the
#: fail-safes). A value out of range, or not a number, is replaced by the default when a run starts.
APP_SETTINGS: dict[str, tuple[float, float]] = {"max_time": (1.0, 86400.0), "sensor_timeout": (0.1, 60.0),
                                                "min_vbat": (0.0, 4.2), "land_velocity": (0.05, 2.0)}


def in_range(value: float, lo: float, hi: float, default: float) -> float:
    """``value`` if it lies in [lo, hi], else ``default`` (NaN included): what the app takes from a parameter."""
    return value if lo <= value <= hi else default


def sensor_period_ms(rate_hz: float) -> int:
    """How often the app counts a new reading of a sensor that reads ``rate_hz`` times a second: the period
    of the crazyflie world's sensor log block (whole 10 ms, 10 ms to 2.5 s)."""
    return max(10, min(2500, int(round(1000.0 / rate_hz / 10.0)) * 10))
