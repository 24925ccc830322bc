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


#: The longest flight a log may hold, in seconds: ten times what a Crazyflie 2.1's battery allows (about 7 min).
MAX_FLIGHT_S = 4200.0
#: The largest log file read, in bytes: a flight of MAX_FLIGHT_S logged at 100 Hz is about 20 MB.
MAX_LOG_BYTES = 64 * 1024 * 1024
#: The longest field read (characters): numbers are short.
MAX_FIELD = 64


def _open_log(path: Path) -> Any:
    """A log file opened for reading, refused clearly unless it is a regular file within :data:`MAX_LOG_BYTES`
    (a FIFO would hang the replay, /dev/zero fill the memory)."""
    import stat

    try:
        st = path.stat()
    except OSError as exc:
        raise BtSeekError(f"{path}: cannot read it ({exc.strerror or exc})") from None
    if not stat.S_ISREG(st.st_mode):
        raise BtSeekError(f"{path}: not a regular file (a flight log is a CSV file)")
    if st.st_size > MAX_LOG_BYTES:
        raise BtSeekError(f"{path}: {st.st_size} bytes; a flight log file is at most {MAX_LOG_BYTES} bytes "
                          f"({MAX_FLIGHT_S:.0f} s of flight, ten batteries)")
    try:
        return open(path, newline="", encoding="utf-8")
    except OSError as exc:
        raise BtSeekError(f"{path}: cannot read it ({exc.strerror or exc})") from None


def _read(path: Path, cols: int) -> np.ndarray:
    """A log's rows of ``cols`` finite numbers, the first column times that never go back; each problem is one
    line with the file and the line."""
    import math

    rows: list[list[float]] = []
    lineno = 0
    with _open_log(path) as f:
        reader = csv.reader(f)
        try:
            for lineno, row in enumerate(reader, 1):
                if not row or not row[0].strip():
                    continue
                if any(len(v) > MAX_FIELD for v in row[:cols]):
                    raise BtSeekError(f"{path}:{lineno}: a field of over {MAX_FIELD} characters; expected {cols} numbers")
                try:
                    vals = [float(v) for v in row[:cols]]
                except ValueError:
                    if lineno == 1:  # a header line
                        continue
                    shown = ",".join(row)[:60]
                    raise BtSeekError(f"{path}:{lineno}: expected {cols} numbers, got {shown!r}") from None
                if len(vals) != cols:
                    raise BtSeekError(f"{path}:{lineno}: expected {cols} columns, got {len(vals)}")
                if not math.isfinite(vals[0]):
                    raise BtSeekError(f"{path}:{lineno}: the time {row[0].strip()!r} is not a finite number")
                if rows and vals[0] < rows[-1][0]:
                    raise BtSeekError(f"{path}:{lineno}: the time {vals[0]:g} ms goes back (the line before: "
                                      f"{rows[-1][0]:g} ms); a log's times never decrease")
                rows.append(vals)
        except UnicodeDecodeError:
            data = path.read_bytes()  # within MAX_LOG_BYTES: find the line of the first byte that is not UTF-8
            try:
                data.decode("utf-8")
                at = len(data)
            except UnicodeDecodeError as exc:
                at = exc.start
            line = data.count(b"\n", 0, at) + 1
            raise BtSeekError(f"{path}:{line}: not UTF-8 text") from None
        except csv.Error as exc:
            raise BtSeekError(f"{path}:{lineno + 1}: not CSV ({exc})") from None
    out = np.array(rows, dtype=float).reshape(-1, cols)
    if len(out) > 1 and out[-1, 0] - out[0, 0] > MAX_FLIGHT_S * 1000.0:
        raise BtSeekError(f"{path}: its times span {(out[-1, 0] - out[0, 0]) / 1000.0:.4g} s; a flight log holds at "
                          f"most {MAX_FLIGHT_S:.0f} s (ten batteries)")
    return out


def _finite(path: Path, a: np.ndarray, what: str) -> None:
    """Every value of ``a`` (after its time column) finite, else one line naming the first bad line."""
    bad = np.flatnonzero(~np.isfinite(a[:, 1:]).all(axis=1)) if len(a) else []
    if len(bad):
        raise BtSeekError(f"{path}: {what} on data line {bad[0] + 1} is not a finite number ({a[bad[0], 1:].tolist()})")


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
    _finite(folder / "pos.csv", pos, "a position")
    if len(pos) > 1 and pos[-1, 0] == pos[0, 0]:
        raise BtSeekError(f"{folder / 'pos.csv'}: every line has the same time ({pos[0, 0]:g} ms): nothing to replay")
    ranges = _read(folder / "range.csv", 5) if (folder / "range.csv").exists() else np.zeros((0, 5))
    sensor = _read(sensor_file, 2)
    if len(sensor) > 1 and sensor[-1, 0] == sensor[0, 0]:
        raise BtSeekError(f"{sensor_file}: every line has the same time ({sensor[0, 0]:g} ms): its readings cannot be "
                          "replayed in time")
    actions = _read(folder / "action.csv", 2) if (folder / "action.csv").exists() else np.zeros((0, 2))
    yaw = _read(folder / "yaw.csv", 2) if (folder / "yaw.csv").exists() else None
    if len(actions):
        _finite(folder / "action.csv", actions, "an action code")
        odd = np.flatnonzero(~np.isin(actions[:, 1], list(ACTION_NAMES)))
        if len(odd):
            raise BtSeekError(f"{folder / 'action.csv'}: action code {actions[odd[0], 1]:g} on data line {odd[0] + 1} is "
                              "not one of " + ", ".join(f"{c} ({n})" for c, n in ACTION_NAMES.items()))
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
    _open_log(path).close()  # a regular file within MAX_LOG_BYTES, before a line is read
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
    bad = np.flatnonzero(~np.isfinite(pos).all(axis=1))
    if len(bad):
        raise BtSeekError(f"{path}:{bad[0] + 2}: t, x, y and z must be finite numbers ({pos[bad[0]].tolist()})")
    back = np.flatnonzero(np.diff(t) < 0)
    if len(back):
        raise BtSeekError(f"{path}:{back[0] + 3}: the time {t[back[0] + 1]:g} s goes back (the row before: "
                          f"{t[back[0]]:g} s); a trajectory's times never decrease")
    if len(t) > 1 and t[-1] == t[0]:
        raise BtSeekError(f"{path}: every row has the same time ({t[0]:g} s): nothing to replay")
    if len(t) and t[-1] - t[0] > MAX_FLIGHT_S:
        raise BtSeekError(f"{path}: its times span {t[-1] - t[0]:.4g} s; a replay holds at most {MAX_FLIGHT_S:.0f} s")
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
