"""The one clock every timed thing in bt-seek reads.

py_trees' own ``Timer`` and ``Timeout`` read the wall clock, which would make a
simulated run depend on how fast the CPU is. bt-seek injects a clock instead:
a :class:`SimClock` that only moves when the simulation steps it (never
sleeping), or a :class:`WallClock` for hardware, which reads the monotonic
clock and really waits.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod


class Clock(ABC):
    """Seconds since the start of the run."""

    @abstractmethod
    def now(self) -> float:
        """Current time in seconds since the run started."""

    @abstractmethod
    def wait_until(self, t: float) -> None:
        """Let time pass until ``t``; simulated clocks jump, wall clocks wait."""


class SimClock(Clock):
    """Simulated time that advances only when told to.

    Time is kept as an integer count of nanoseconds so that a million small
    steps add up exactly, which keeps runs bit-for-bit reproducible.
    """

    def __init__(self) -> None:
        self._ns = 0

    def now(self) -> float:
        """The time on this clock, in seconds."""
        return self._ns * 1e-9

    @property
    def ns(self) -> int:
        """The simulated time in integer nanoseconds (exact; no rounding drift)."""
        return self._ns

    def advance_ns(self, dt_ns: int) -> None:
        """Move the clock forward by ``dt_ns`` nanoseconds."""
        if dt_ns < 0:
            raise ValueError("a clock never runs backwards")
        self._ns += dt_ns

    def wait_until(self, t: float) -> None:
        """Bring the clock to ``t`` seconds (a simulated clock jumps; a wall clock waits)."""
        target = round(t * 1e9)
        if target > self._ns:
            self._ns = target


class WallClock(Clock):
    """Monotonic wall time, for worlds that run in real time (hardware).

    ``rate`` makes it run faster (or slower) than real time: ``WallClock(rate=4)`` counts four seconds in
    each real one. Only a simulated drone served to a real client uses it (``cfsim --speed``), where the
    client's own timeouts are real seconds; a world on hardware keeps the default, 1."""

    def __init__(self, rate: float = 1.0) -> None:
        if not (isinstance(rate, (int, float)) and 0.01 <= rate <= 100.0):
            raise ValueError(f"WallClock rate must be a number from 0.01 to 100, not {rate!r}")
        self._t0 = time.monotonic()
        self.rate = float(rate)

    @property
    def epoch(self) -> float:
        """The system-wide monotonic time of ``now() == 0``: two processes on one machine compare
        their clocks through it (latency benchmarks)."""
        return self._t0

    def now(self) -> float:
        """The time on this clock, in seconds."""
        return (time.monotonic() - self._t0) * self.rate

    def real_seconds(self, dt: float) -> float:
        """How many real seconds ``dt`` seconds on this clock take."""
        return dt / self.rate

    def wait_until(self, t: float) -> None:
        """Bring the clock to ``t`` seconds (a simulated clock jumps; a wall clock waits)."""
        delay = t - self.now()
        if delay > 0:
            time.sleep(delay / self.rate)  # wall clock: hardware only, never in simulation
