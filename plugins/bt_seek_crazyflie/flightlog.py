"""Flight logs in the layout of the paper's authors' recordings.

A flight folder holds, without header lines and timed by the drone's clock in
milliseconds:

- ``pos.csv``: ``t_ms,x,y,z`` (metres, the state estimate);
- ``range.csv``: ``t_ms,left,front,right,back`` (millimetres);
- ``<sensor>.csv``: ``t_ms,value`` (``temp.csv`` in degC, ``intensity.csv`` in lux, ``rssi.csv`` in dBm);
- ``action.csv``: ``t_ms, a`` with 1 = run, 2 = tumble, 3 = avoid-obstacle, one line per decision
  (bt-seek adds 4 = declare the source; the authors' scripts ended a flight there without a line).

bt-seek's Crazyflie world writes ``yaw.csv`` (``t_ms,deg``) beside them, which the
authors' logs lack. :func:`read_flight` reads either.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bt_seek import BtSeekError, trajectory_rows

ACTION_CODES = {"run": 1, "tumble": 2, "avoid": 3, "declare": 4}
ACTION_NAMES = {v: k for k, v in ACTION_CODES.items()}
SENSOR_FILES = ("temp", "intensity", "rssi", "rate")


class FlightLogWriter:
    """Appends the authors' CSV files as data arrives (line-buffered: a crash keeps what was flown)."""

    def __init__(self, folder: Path, sensor_csv: str) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        self.folder = folder
        self._files = {name: open(folder / f"{name}.csv", "w", buffering=1, newline="")
                       for name in ("pos", "range", sensor_csv, "action", "yaw")}
        self._sensor = sensor_csv
        self._last_action = ""

    def pos(self, t_ms: int, pose: Any) -> None:
        """Log a pose estimate at the drone's time ``t_ms`` (pos.csv, and yaw.csv in degrees)."""
        self._files["pos"].write(f"{t_ms},{pose.x!r},{pose.y!r},{pose.z!r}\n")
        self._files["yaw"].write(f"{t_ms},{np.degrees(pose.yaw):.3f}\n")

    def ranges(self, t_ms: int, mm: dict[str, float]) -> None:
        """Log the four horizontal beams (mm) in the authors' column order: left, front, right, back."""
        self._files["range"].write(f"{t_ms},{float(mm['left'])},{float(mm['front'])},{float(mm['right'])},"
                                   f"{float(mm['back'])}\n")

    def sensor(self, t_ms: int, value: float) -> None:
        """Log one sensor reading."""
        self._files[self._sensor].write(f"{t_ms},{value!r}\n")

    def action(self, t_ms: int, action: str) -> None:
        """Log the active action when it changes, as the authors' code (1 run, 2 tumble, 3 avoid)."""
        if action != self._last_action:
            self._last_action = action
            code = ACTION_CODES.get(action)
            if code is not None:
                self._files["action"].write(f"{t_ms}, {code}\n")

    def close(self) -> None:
        """Close every file of the flight log."""
        for f in self._files.values():
            f.close()


@dataclass
class Flight:
    """A recorded flight, times in seconds from its first line."""

    folder: Path
    t0_ms: int
    pos: np.ndarray  # t, x, y, z
    ranges: np.ndarray  # t, left, front, right, back (m)
    sensor: np.ndarray  # t, value
    sensor_name: str
    actions: np.ndarray  # t, code
    yaw: np.ndarray | None = None  # t, rad
    notes: list[str] = field(default_factory=list)

    @property
    def duration(self) -> float:
        """The flight's length (s), from its first to its last pose."""
        return float(self.pos[-1, 0]) if len(self.pos) else 0.0


def _read(path: Path, cols: int) -> np.ndarray:
    rows = []
    with open(path, newline="") as f:
        for lineno, row in enumerate(csv.reader(f), 1):
            if not row or not row[0].strip():
                continue
            try:
                vals = [float(v) for v in row[:cols]]
            except ValueError:
                if lineno == 1:  # a header line
                    continue
                raise BtSeekError(f"{path}:{lineno}: expected {cols} numbers, got {','.join(row)!r}") from None
            if len(vals) != cols:
                raise BtSeekError(f"{path}:{lineno}: expected {cols} columns, got {len(vals)}")
            rows.append(vals)
    return np.array(rows, dtype=float).reshape(-1, cols)


def find_flight_folder(path: Path) -> Path:
    """``path`` itself, or the ``flight/`` folder of a bt-seek run record."""
    if (path / "pos.csv").exists():
        return path
    if (path / "flight" / "pos.csv").exists():
        return path / "flight"
    raise BtSeekError(f"{path}: no flight log here (expected pos.csv, or a run record with flight/pos.csv)")


def read_flight(path: Path, sensor_csv: str | None = None) -> Flight:
    """Read a flight folder (the authors' layout, or a bt-seek record's ``flight/``)."""
    if not path.exists():
        raise BtSeekError(f"{path}: no such folder")
    folder = find_flight_folder(path)
    names = [sensor_csv] if sensor_csv else list(SENSOR_FILES)
    sensor_file = next((folder / f"{n}.csv" for n in names if (folder / f"{n}.csv").exists()), None)
    if sensor_file is None:
        raise BtSeekError(f"{folder}: no sensor log", choices=[f"{n}.csv" for n in names])
    pos = _read(folder / "pos.csv", 4)
    if not len(pos):
        raise BtSeekError(f"{folder / 'pos.csv'}: empty")
    ranges = _read(folder / "range.csv", 5) if (folder / "range.csv").exists() else np.zeros((0, 5))
    sensor = _read(sensor_file, 2)
    actions = _read(folder / "action.csv", 2) if (folder / "action.csv").exists() else np.zeros((0, 2))
    yaw = _read(folder / "yaw.csv", 2) if (folder / "yaw.csv").exists() else None
    notes = []
    if not len(ranges):
        notes.append("no range log: beams read out of range")
    t0 = min(a[0, 0] for a in (pos, ranges, sensor, actions) if len(a))
    for a in (pos, ranges, sensor, actions) + ((yaw,) if yaw is not None else ()):
        if len(a):
            a[:, 0] = (a[:, 0] - t0) / 1000.0
    if len(ranges):
        ranges[:, 1:] /= 1000.0
    if yaw is not None:
        yaw[:, 1] = np.radians(yaw[:, 1])
    return Flight(folder, int(t0), pos, ranges, sensor, sensor_file.stem, actions, yaw, notes)


def read_trajectory(record: Path) -> Flight:
    """A bt-seek run record's ``trajectory.csv`` as a flight (any world: a simulated run replays too)."""
    path = record / "trajectory.csv"
    notes: list[str] = []
    rows = list(trajectory_rows(record, notes))
    if not rows:
        raise BtSeekError(f"{path}: no whole rows")
    missing = [c for c in ("t", "x", "y", "z", "yaw", "signal", "left", "front", "right", "back", "action")
               if c not in rows[0]]
    if missing:
        raise BtSeekError(f"{path}: not a bt-seek trajectory (no column {', '.join(missing)})")

    def num(v: str) -> float:
        try:
            return float(v) if v not in ("", "None") else np.nan
        except ValueError:
            raise BtSeekError(f"{path}: {v!r} is not a number") from None

    t = np.array([num(r["t"]) for r in rows])
    pos = np.column_stack([t, [num(r["x"]) for r in rows], [num(r["y"]) for r in rows], [num(r["z"]) for r in rows]])
    yaw = np.column_stack([t, [num(r["yaw"]) for r in rows]])
    ranges = np.column_stack([t] + [[num(r[d]) for r in rows] for d in ("left", "front", "right", "back")])
    sig, last = [], None
    has_seq = "signal_seq" in rows[0]
    for ti, r in zip(t, rows):
        v = num(r["signal"])
        key = r["signal_seq"] if has_seq else v  # a new reading: a new seq (equal values are readings too)
        if not np.isnan(v) and key != last:
            sig.append((ti, v))
            last = key
    if not has_seq:
        notes.append(f"{path}: no signal_seq column (an older record): a reading equal to the one before is "
                     "taken for the same reading")
    acts = []
    if "decision" in rows[0]:  # the tree's decisions, as the runner recorded them
        acts = [(ti, ACTION_CODES[r["decision"]]) for ti, r in zip(t, rows) if r["decision"] in ACTION_CODES]
    else:
        prev = ""
        for ti, r in zip(t, rows):
            if r["action"] != prev:
                prev = r["action"]
                if prev in ACTION_CODES:
                    acts.append((ti, ACTION_CODES[prev]))
        notes.append(f"{path}: no decision column (an older record): decisions are taken from changes of action")
    return Flight(record, 0, pos, ranges, np.array(sig).reshape(-1, 2), "signal", np.array(acts).reshape(-1, 2), yaw,
                  notes)
