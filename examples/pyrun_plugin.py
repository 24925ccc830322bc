"""A plugin behaviour written only in Python: bt-seek derives its C (``--engine c``, ``bt-seek sweep``, the
drone's app) from this class alone (docs/onboard.md, "A behaviour's C").

Register it with an entry point in your package's pyproject.toml::

    [project.entry-points."bt_seek.behaviours"]
    PyRun = "pyrun_plugin:PyRun"
"""

from __future__ import annotations

from bt_seek import Param, SeekBehaviour, Status


class PyRun(SeekBehaviour):
    """Run forward at ``fwd_velocity`` for ``run_time``, each run 10 % longer than the last (``_runs``, kept across
    pre-emption), at most 1.5 x ``run_time``."""

    params = (Param("fwd_velocity", float, 0.1, unit="m/s", min=0.0, max=5.0, description="forward speed"),
              Param("run_time", float, 1.0, unit="s", min=0.0, max=600.0, description="the first run's length"))
    action = "run"
    decision = "run"
    description = "run forward, each run 10 % longer than the last, at most 1.5 x run_time"
    _runs = 0

    def initialise(self) -> None:
        self._end = self.now() + self.p.run_time * min(1.5, 1.0 + 0.1 * self._runs)
        self._runs += 1

    def update(self) -> Status:
        self.command.set_velocity(self.p.fwd_velocity, 0.0, 0.0)
        return Status.SUCCESS if self.now() >= self._end - 1e-9 else Status.RUNNING
