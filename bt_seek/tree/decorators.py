"""Decorators that need time, rebuilt on the injected clock.

py_trees' ``Timeout`` reads the monotonic wall clock, which would make a simulated
run depend on CPU speed; this one reads the run's clock.
"""

from __future__ import annotations

from typing import Any

import py_trees

from ..contracts.behaviour import RunContext

Status = py_trees.common.Status


class ClockTimeout(py_trees.decorators.Decorator):
    """Fail the child if it is still RUNNING after ``duration`` seconds on the run's clock.

    Same semantics as ``py_trees.decorators.Timeout``: the child's own result
    passes through if it finishes in time; otherwise the child is stopped and
    the decorator returns FAILURE.
    """

    def __init__(self, name: str, child: py_trees.behaviour.Behaviour, duration: float) -> None:
        super().__init__(name=name, child=child)
        self.duration = duration
        self._clock = None
        self._deadline = 0.0

    def setup(self, **kwargs: Any) -> None:
        """Take the run's clock from the run context."""
        context: RunContext = kwargs["context"]
        self._clock = context.clock

    def initialise(self) -> None:
        assert self._clock is not None, "ClockTimeout used before setup()"
        self._deadline = self._clock.now() + self.duration

    def update(self) -> Status:
        assert self._clock is not None
        if self.decorated.status == Status.RUNNING and self._clock.now() >= self._deadline - 1e-9:
            self.feedback_message = f"timed out after {self.duration} s"
            return Status.FAILURE
        return self.decorated.status

    def terminate(self, new_status: Status) -> None:
        """Forget the deadline when the decorator stops."""
        if new_status == Status.FAILURE and self.decorated.status == Status.RUNNING:
            self.decorated.stop(Status.INVALID)
