"""Signal filters the runner applies before behaviours see a reading."""

from __future__ import annotations

from collections import deque


class MovingAverage:
    """Mean of the last ``window`` readings (fewer until the window fills).

    The paper smooths light over 10 readings and temperature over 30. The sum
    is recomputed from the window at each reading rather than kept running, so
    that the value does not depend on rounding history (and stays exact for
    replay comparisons); readings arrive at a few hertz, so this is cheap.
    """

    def __init__(self, window: int) -> None:
        if window < 1:
            raise ValueError("window must be at least 1")
        self.window = window
        self._values: deque[float] = deque(maxlen=window)
        self.value: float | None = None

    def push(self, x: float) -> float:
        """Add a reading; returns the new mean."""
        self._values.append(x)
        self.value = sum(self._values) / len(self._values)
        return self.value

    def reset(self) -> None:
        self._values.clear()
        self.value = None
