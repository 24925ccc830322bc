"""The ``replay`` world: a recorded flight fed through a tree, without flying.

``bt-seek run trees/paper-heat.yaml --world replay --log DIR`` plays back a flight log
(the authors' layout, a bt-seek Crazyflie record's ``flight/`` folder, or any bt-seek
run record's ``trajectory.csv``): pose, beams and sensor readings come from the
recording, and the tree's commands move nothing. Two modes (``world.mode``):

- ``decisions`` (the default) compares *decisions*. The runner drives the tree by the
  log, decision point by decision point: at each recorded decision instant the tree
  sees exactly the readings and beams the drone had up to that instant, is ticked
  afresh once, and its choice (run, tumble, avoid, declare) is set beside the recorded
  one; then the recording carries out the recorded decision until the next one, so the
  two timelines never drift. The tumble angle, say, is the log's, not a draw.
- ``free`` lets the tree run on its own clock against the played-back readings and
  compares its *activity at the recorded decision times*. Its timeline drifts from the
  log's (its own tumble angles, its own durations), so it measures how far a tree's
  behaviour departs over a whole flight, not whether its rule is the same.

The record gets ``replay.csv`` (one line per recorded decision: the recorded and the
tree's choice) and the summary a confusion table (``world_report``). Replays run on a
simulated clock, so they are deterministic and fast.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any

import numpy as np

from bt_seek import BtSeekError, FlightState, LogBinding, Param, Pose, SignalSample, SimClock, World, write_atomic

from .flightlog import ACTION_NAMES, Flight, read_flight, read_trajectory


class ReplayWorld(World):
    """Plays a recorded flight back through the tree."""

    sensor_binding = "crazyflie"  # the sensor's Crazyflie binding names its log file
    pose_frame = "takeoff"  # the logged estimate's: origin where the drone took off
    description = "a recorded flight played back through the tree (--log DIR); compares decisions"
    params = (
        Param("log", str, None, optional=True,
              description="the flight folder: authors' layout, a record's flight/, or a record with trajectory.csv"),
        Param("airborne_fraction", float, 0.8, min=0.1, max=1.0,
              description="with no recorded decisions: the drone counts as flying once this fraction of its "
                          "median height is reached (otherwise at the first recorded decision)"),
        Param("mode", str, "decisions", choices=("decisions", "free"),
              description="decisions: tick the tree afresh at each recorded decision and compare its choice; "
                          "free: let the tree run on its own clock and compare its activity at those times"),
    )

    def __init__(self, *, options: dict[str, Any], scenario: Any, sensor: Any, seed: int) -> None:
        super().__init__(options=options, scenario=scenario, sensor=sensor, seed=seed)
        if not options["log"]:
            raise BtSeekError("the replay world needs a recorded flight: --log DIR (or --set world.log=DIR)")
        path = Path(options["log"])
        binding: LogBinding = sensor.binding("crazyflie")
        if (path / "trajectory.csv").exists() and not (path / "flight" / "pos.csv").exists():
            self.flight: Flight = read_trajectory(path)
        else:
            self.flight = read_flight(path, binding.csv)
        self.clock = SimClock()
        f = self.flight
        z = f.pos[:, 3]
        airborne = z[z > 0.05]
        h = float(np.median(airborne)) if len(airborne) else 0.0
        above = np.nonzero(z >= options["airborne_fraction"] * h)[0] if h > 0 else np.array([], dtype=int)
        self.t_airborne = float(f.pos[above[0], 0]) if len(above) else 0.0
        if len(f.actions):  # line the tree's first decision up with the recorded first decision
            self.t_airborne = float(f.actions[0, 0])
        self._state = FlightState.LANDED
        self.mode = options["mode"]
        self._ticks: list[tuple[float, str]] = []
        self._decided: dict[int, str] = {}
        self._out: Path | None = None
        for note in f.notes:
            sys.stderr.write(f"bt-seek: replay: {note}\n")

    # commands move nothing: the flight was flown already
    def take_off(self, height: float, velocity: float) -> None:
        if self.mode == "free" and self._state is FlightState.LANDED and not self._over():
            self._state = FlightState.CLIMBING

    def land(self, velocity: float) -> None:
        if self.mode == "free":  # driven by the log, the recorded drone flies on to the log's end
            self._state = FlightState.LANDED

    def set_velocity(self, vx: float, vy: float, yaw_rate: float) -> None:
        pass

    def _over(self) -> bool:
        return self.clock.now() > self.flight.duration

    def _row(self, a: np.ndarray) -> int:
        return int(np.searchsorted(a[:, 0], self.clock.now() + 1e-9, side="right")) - 1

    def pose(self) -> Pose:
        f, t = self.flight, self.clock.now()
        x, y, z = (float(np.interp(t, f.pos[:, 0], f.pos[:, i])) for i in (1, 2, 3))
        yaw = 0.0
        if f.yaw is not None and len(f.yaw):
            i = self._row(f.yaw)
            yaw = float(f.yaw[max(i, 0), 1])
        return Pose(x, y, z, yaw)

    def ranges(self) -> dict[str, float | None]:
        f = self.flight
        i = self._row(f.ranges) if len(f.ranges) else -1
        if i < 0:
            return {"front": None, "back": None, "left": None, "right": None, "up": None}
        left, front, right, back = (None if not np.isfinite(v) or v >= 8.0 else float(v) for v in f.ranges[i, 1:])
        return {"front": front, "back": back, "left": left, "right": right, "up": None}

    def signal(self) -> SignalSample | None:
        i = self._row(self.flight.sensor)
        if i < 0:
            return None
        return SignalSample(float(self.flight.sensor[i, 1]), float(self.flight.sensor[i, 0]), i)

    @property
    def state(self) -> FlightState:
        return self._state

    def advance(self, until: float) -> None:
        self.clock.wait_until(until)
        now = self.clock.now()
        if self.mode == "decisions":  # the recorded drone's own flight state
            self._state = FlightState.FLYING if self.t_airborne - 1e-9 <= now <= self.replay_end() + 1e-9 \
                else FlightState.LANDED
            return
        if self._state is FlightState.CLIMBING and now >= self.t_airborne:
            self._state = FlightState.FLYING
        if self._over():
            self._state = FlightState.LANDED  # the recording ends: so does the flight

    def decision_points(self) -> list[float] | None:
        """The recorded decision instants (s from the log's start), in ``decisions`` mode."""
        if self.mode != "decisions":
            return None
        return [float(t) for t in self.flight.actions[:, 0]]

    def replay_end(self) -> float:
        """The recording's end (s): its last pose, or its last decision if that is later."""
        last = float(self.flight.actions[-1, 0]) if len(self.flight.actions) else 0.0
        return max(self.flight.duration, last)

    def on_decision(self, index: int, t: float, kind: str) -> None:
        """Note the tree's choice at recorded decision ``index``."""
        self._decided[index] = kind

    def record_flight(self, folder: Any) -> None:
        self._out = Path(folder).parent / "replay.csv"

    def observe(self, t: float, action: str) -> None:
        self._ticks.append((t, action))

    def comparison(self) -> list[tuple[float, str, str]]:
        """Per recorded decision: (time s, recorded decision, the tree's)."""
        recorded = [(float(t), ACTION_NAMES.get(int(code), str(int(code)))) for t, code in self.flight.actions]
        if self.mode == "decisions":
            return [(t, rec, self._decided.get(i, "")) for i, (t, rec) in enumerate(recorded)]
        times = np.array([t for t, _ in self._ticks])
        out = []
        for t, rec in recorded:  # free: the tree's activity at the tick at t (times are rounded)
            i = int(np.searchsorted(times, t + 1e-3, side="right")) - 1
            out.append((t, rec, self._ticks[i][1] if i >= 0 else ""))
        return out

    def report(self) -> dict[str, Any]:
        """The agreement, overall and as a confusion table (recorded -> tree -> count)."""
        rows = self.comparison()
        table: dict[str, dict[str, int]] = {}
        for _, rec, tree in rows:
            table.setdefault(rec, {}).setdefault(tree or "none", 0)
            table[rec][tree or "none"] += 1
        agree = sum(rec == tree for _, rec, tree in rows)
        return {"replay_mode": self.mode, "log": str(self.flight.folder), "decisions": len(rows), "agree": agree,
                "agreement": agree / len(rows) if rows else None, "confusion": table}

    def static_scene(self) -> dict[str, Any]:
        return {"replay_of": str(self.flight.folder)}

    def close(self) -> None:
        rows = self.comparison()
        if self._out is not None:
            lines = ["t_ms,t_s,recorded,tree,agree"] + [
                f"{int(round(t * 1000)) + self.flight.t0_ms},{t:.3f},{rec},{tree},{int(rec == tree)}"
                for t, rec, tree in rows]
            write_atomic(self._out, "\n".join(lines) + "\n")
        if rows:
            agree = sum(r == tr for _, r, tr in rows)
            what = "decisions" if self.mode == "decisions" else "decision times (free-running)"
            sys.stderr.write(f"bt-seek: replay: the tree agreed with {agree} of {len(rows)} recorded {what}"
                             f"{f' (see {self._out})' if self._out else ''}\n")
