"""The run record: a folder a person (or a script) can look at after a run.

``trajectory.csv`` is written line by line as the run goes, so a crash leaves
a readable prefix of whole lines; the signal and beam columns are written exactly
(Python's shortest round-trip form), so a replay of the record decides on the very
values the run decided on; ``summary.json`` and the other files are
written to a temporary name and renamed into place, so none is ever
half-written. A record folder is never overwritten unless asked.
"""

from __future__ import annotations

import functools
import json
import math
import os
from pathlib import Path
from collections.abc import Callable, Iterator
from typing import Any

from ..errors import BtSeekError
from ..files import write_atomic, write_folder  # noqa: F401  (kept importable from here, as before)
from .observers import Observer, RunStart, TickView
from ..contracts.world import RANGE_DIRECTIONS

def _truth(attr: str) -> Callable[[TickView], Any]:
    return lambda v: getattr(v.truth, attr) if v.truth is not None else None


def _beam(direction: str) -> Callable[[TickView], Any]:
    return lambda v: v.perception.ranges.get(direction)


#: Every trajectory column, in order, with how a tick's view gives its value: one entry per column,
#: so a new column of ``trajectory.csv`` (and of ``RunResult.trajectory``) is one edit here.
COLUMNS: dict[str, Callable[[TickView], Any]] = {
    "tick": lambda v: v.tick,
    "t": lambda v: v.t,
    "x": lambda v: v.perception.pose.x,
    "y": lambda v: v.perception.pose.y,
    "z": lambda v: v.perception.pose.z,
    "yaw": lambda v: v.perception.pose.yaw,
    "signal": lambda v: v.perception.signal,
    "signal_filtered": lambda v: v.perception.filtered,
    "signal_prev": lambda v: v.prev,
    **{d: _beam(d) for d in RANGE_DIRECTIONS},
    "action": lambda v: v.action,
    "node": lambda v: v.node,
    "true_x": _truth("x"),
    "true_y": _truth("y"),
    "distance": _truth("distance_to_source"),
    "collisions": _truth("collisions"),
    "signal_seq": lambda v: v.perception.seq,
    "decision": lambda v: v.decision or "",
}
TRAJECTORY_COLUMNS: tuple[str, ...] = tuple(COLUMNS)
#: Columns written so that they read back bit for bit (readings and beams: a replay decides on them).
EXACT_COLUMNS = frozenset(("signal", "signal_filtered", "signal_prev", *RANGE_DIRECTIONS))
_GETTERS = tuple(COLUMNS.values())
_EXACT = tuple(c in EXACT_COLUMNS for c in TRAJECTORY_COLUMNS)


def row_of(v: TickView) -> dict[str, Any]:
    """One tick's trajectory row: each of :data:`TRAJECTORY_COLUMNS` as a number or text (``None`` for a
    reading or a ground truth that is absent)."""
    return dict(zip(TRAJECTORY_COLUMNS, (get(v) for get in _GETTERS)))


def _why(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


def _check_utf8(p: Path, what: str) -> None:
    """Refuse a path that is not UTF-8 text (bytes a file system allows, which a recording cannot hold)."""
    try:
        str(p.absolute()).encode("utf-8")
    except UnicodeEncodeError:
        shown = os.fsencode(str(p)).decode("utf-8", "backslashreplace")
        raise BtSeekError(f"{what + ' ' if what else ''}{shown}: the path is not UTF-8 text, which the recording "
                          "and the record cannot hold; choose a UTF-8 name") from None


def check_writable(path: str | Path, what: str, folder: bool = False) -> None:
    """Refuse, before any work starts, an output that cannot be written: a :class:`BtSeekError` naming
    ``what`` (the option, ``--out``) and the path, or nothing.

    ``folder``: the path is a folder to create or fill (else a file to create or replace). Checked: a
    symlink that points nowhere or loops, a file where a folder is needed (or the reverse), a missing
    parent folder of a file, and write permission (a read-only filesystem included) where it would be
    created."""
    p = Path(path)
    _check_utf8(p, what)
    label = f"{what} {p}" if what else str(p)
    if p.is_symlink():
        try:
            p.resolve(strict=True)
        except (OSError, RuntimeError):
            raise BtSeekError(f"{label}: a symbolic link that points nowhere or loops; remove it or choose "
                              "another path") from None
    if p.exists():
        if folder and not p.is_dir():
            raise BtSeekError(f"{label}: exists and is not a folder")
        if not folder and p.is_dir():
            raise BtSeekError(f"{label}: is a folder; give a file name")
        where = p if folder else p.parent
        if not os.access(where, os.W_OK | os.X_OK):
            raise BtSeekError(f"{label}: {'cannot write into it' if folder else 'cannot replace it'} "
                              f"({_access_why(where)}); choose another path")
        return
    if not folder and not p.parent.is_dir():
        if p.parent.exists():
            raise BtSeekError(f"{label}: {p.parent} is not a folder")
        raise BtSeekError(f"{label}: folder {p.parent} does not exist; create it first or choose another path")
    ancestor = p.parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        if ancestor.is_symlink():
            raise BtSeekError(f"{label}: {ancestor} is a symbolic link that points nowhere")
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise BtSeekError(f"{label}: {ancestor} is a file, not a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise BtSeekError(f"{label}: cannot create it in {ancestor} ({_access_why(ancestor)}); choose another path")


def _access_why(folder: Path) -> str:
    """Why a folder cannot be written: a read-only filesystem or the permissions."""
    try:
        st = os.statvfs(folder)
        if st.f_flag & os.ST_RDONLY:
            return "read-only filesystem"
    except (OSError, AttributeError):
        pass
    return "permission denied"


def choose_record_dir(out: str | Path | None, base_name: str, seed: int, force: bool) -> Path:
    """The folder for a new record: ``out`` if given (refused if it holds something, unless
    ``force``), else a fresh ``runs/<base_name>-seed<seed>[-k]``, created here so that no other run
    can choose it too (remove it with :func:`release_record_dir` if the run never starts)."""
    if out is not None:
        path = Path(out)
        check_writable(path, "--out", folder=True)
        if path.is_dir() and any(path.iterdir()) and not force:
            raise BtSeekError(f"--out {out}: folder exists and is not empty; choose another or pass --force")
        return path
    root = Path("runs")
    check_writable(root, "the record folder", folder=True)
    # a tree file whose name is not UTF-8 still gets a folder a recording can be written into
    base_name = os.fsencode(base_name).decode("utf-8", "replace").replace("\ufffd", "_")
    stem = f"{base_name}-seed{seed}"
    n = 1
    vanished = 0
    while True:
        path = root / (stem if n == 1 else f"{stem}-{n}")
        try:
            if not root.exists():
                root.mkdir(exist_ok=True)
                _CREATED.add(root)
            path.mkdir()  # exclusive: a run started at the same moment gets the next name
            return path
        except FileExistsError:
            n += 1
        except FileNotFoundError as exc:
            # another run that made runs/ released it (empty) between our look and our mkdir: make it again
            vanished += 1
            if vanished > 50:
                raise BtSeekError(f"cannot create the record folder {path}: {_why(exc)}; "
                                  "pass --out or --no-record") from None
        except OSError as exc:
            raise BtSeekError(f"cannot create the record folder {path}: {_why(exc)}; pass --out or --no-record") from None


_CREATED: set[Path] = set()  # runs/ folders that choose_record_dir made


def release_record_dir(path: Path | None) -> None:
    """Remove a record folder that a run claimed but never wrote into (and ``runs/``, if it made it)."""
    if path is None:
        return
    try:
        path.rmdir()  # only if empty
        if path.parent in _CREATED:
            path.parent.rmdir()
    except OSError:
        pass


def _finite(data: Any) -> Any:
    """``data`` with every NaN or infinite float as ``None`` (JSON's null): a record's JSON stays JSON, whatever a
    world or a log gave (JSON has no NaN)."""
    if isinstance(data, float):
        return data if math.isfinite(data) else None
    if isinstance(data, dict):
        return {k: _finite(v) for k, v in data.items()}
    if isinstance(data, (list, tuple)):
        return [_finite(v) for v in data]
    return data


def exact(v: float | None) -> str:
    """A value written so that it reads back bit for bit (readings and beams: a replay decides on them)."""
    if v is None:
        return ""
    return repr(float(v))


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if type(v) is float:  # the common case first (numpy's floats take the isinstance path below)
        return "nan" if v != v else f"{v:.6f}"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.6f}"
    return _field(v if type(v) is str else str(v))


@functools.lru_cache(maxsize=4096)  # node names and actions repeat every tick
def _field(text: str) -> str:
    if "," in text or '"' in text or "\r" in text or "\n" in text:  # a node name is the user's text
        return '"' + " ".join(text.splitlines()).replace('"', '""') + '"'  # one CSV field on one line
    return text


def trajectory_rows(record: Path, notes: list[str] | None = None) -> Iterator[dict[str, str]]:
    """The rows of a record's ``trajectory.csv``, each a dict of column -> text.

    A row that a crash or a full disk cut short (no end of line, or too few fields) is skipped and
    named in ``notes``; a file that cannot be read, or is not UTF-8, is a :class:`BtSeekError`."""
    import csv

    path = Path(record) / "trajectory.csv"
    try:
        f = open(path, encoding="utf-8", newline="")
    except OSError as exc:
        raise BtSeekError(f"{path}: cannot read ({_why(exc)})") from None
    with f:
        n = 1
        try:
            header = f.readline()
            if not header.endswith("\n"):
                raise BtSeekError(f"{path}: no header line (an empty or cut record)")
            columns = header.rstrip("\r\n").split(",")
            for n, line in enumerate(f, 2):
                fields = next(csv.reader([line.rstrip("\r\n")]), [])
                if not line.endswith("\n") or len(fields) != len(columns):
                    if notes is not None:
                        notes.append(f"{path}:{n}: a cut row ({len(fields)} of {len(columns)} fields); skipped")
                    continue
                yield dict(zip(columns, fields))
        except UnicodeDecodeError:
            raise BtSeekError(f"{path}:{n}: not UTF-8 text") from None


#: A swarm's record: every drone's trajectory (trajectory.csv's columns, after the drone's number), and every radio
#: packet's fate at each receiver.
TEAM_CSV = "team.csv"
RADIO_CSV = "radio.csv"
RECORD_FILES = ("trajectory.csv", "summary.json", "scene.json", "tree.yaml", "recording.rrd", "summary.png", "hits.csv",
                TEAM_CSV, RADIO_CSV)


class RunRecord:
    """Writes one run's folder: the trajectory row by row, the other files whole.

    The folder is locked for the run (``flock`` on the folder itself, released when the process ends,
    however it ends): a second run into the same folder is refused. Each trajectory row reaches the
    file whole or not at all: a failed or short write (a full disk) is cut back to the last whole
    row and raises a :class:`BtSeekError`."""

    def __init__(self, path: Path, force: bool = False) -> None:
        self.path = path
        self._lock_fd: int | None = None
        try:
            path.mkdir(parents=True, exist_ok=True)
            self._lock()
            if not force and any(n.name in RECORD_FILES for n in path.iterdir()):
                raise BtSeekError(f"{path}: another run has written into this folder; choose another or pass --force")
            if force:
                for name in RECORD_FILES:
                    (path / name).unlink(missing_ok=True)
                for leftover in path.iterdir():  # a killed run's temporary files (.summary.png.<pid>.tmp.png, ...)
                    if leftover.name.startswith(tuple(f".{n}." for n in RECORD_FILES)) and ".tmp" in leftover.name:
                        leftover.unlink(missing_ok=True)
            self._fd = os.open(path / "trajectory.csv", os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        except OSError as exc:
            self._unlock()
            raise BtSeekError(f"cannot write the record in {path}: {_why(exc)}") from None
        except BaseException:
            self._unlock()
            raise
        self._size = 0
        self.rows = 0
        self._write_line(",".join(TRAJECTORY_COLUMNS) + "\n")

    def _lock(self) -> None:
        try:
            import fcntl
        except ImportError:  # not POSIX: no lock
            return
        self._lock_fd = os.open(self.path, os.O_RDONLY)
        try:
            fcntl.flock(self._lock_fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(self._lock_fd)
            self._lock_fd = None
            raise BtSeekError(f"{self.path}: another bt-seek run is writing this folder; choose another") from None

    def _unlock(self) -> None:
        if self._lock_fd is not None:
            os.close(self._lock_fd)  # releases the flock
            self._lock_fd = None

    def _write_line(self, line: str) -> None:
        data = line.encode("utf-8")
        try:
            written = os.write(self._fd, data)
            while written < len(data):  # a short write: more, until the disk refuses
                more = os.write(self._fd, data[written:])
                if more == 0:
                    raise OSError(28, "No space left on device")
                written += more
        except OSError as exc:
            os.ftruncate(self._fd, self._size)  # back to the last whole row
            raise BtSeekError(f"cannot write {self.path / 'trajectory.csv'}: {_why(exc)}; the record keeps "
                              f"{self.rows} whole rows") from None
        self._size += len(data)

    def row(self, values: tuple[Any, ...]) -> None:
        """Append one trajectory row (values in :data:`TRAJECTORY_COLUMNS` order), whole or not at all."""
        self._write_line(",".join(map(_fmt, values)) + "\n")
        self.rows += 1

    def copy_tree_file(self, src: str | Path) -> None:
        """Keep a copy of the tree file the run was made from, as ``tree.yaml``."""
        write_atomic(self.path / "tree.yaml", Path(src).read_text(encoding="utf-8"))

    def write_json(self, name: str, data: dict[str, Any]) -> None:
        """Write ``name`` in the folder as indented JSON, whole or not at all."""
        write_atomic(self.path / name, json.dumps(_finite(data), indent=2, sort_keys=False, allow_nan=False) + "\n")

    def close(self) -> None:
        """Close the trajectory file (safe to call twice); the folder stays locked until :meth:`unlock`."""
        if self._fd is not None:
            try:
                os.close(self._fd)
            finally:
                self._fd = None  # type: ignore[assignment]

    def unlock(self) -> None:
        """Let another run write this folder (after the last file is written)."""
        self._unlock()


class TrajectoryKeeper(Observer):
    """Keeps the run's trajectory in memory: one dict per tick, with :data:`TRAJECTORY_COLUMNS` as keys
    and the values as numbers (``None`` for a reading or a ground truth that is absent), as
    ``trajectory.csv`` holds them in text. ``Runner(..., keep_trajectory=True)`` uses it."""

    def __init__(self) -> None:
        self.rows: list[dict[str, Any]] = []

    def on_tick(self, v: TickView) -> None:
        if v.drone == 0:  # a swarm's drone 0 (the others' are in the record's team.csv)
            self.rows.append(row_of(v))


class RecordObserver(Observer):
    """The run record as an observer: a folder a person can look at after the run.

    ``on_start`` creates the folder (refusing a non-empty one unless ``force``) and writes the tree
    file's copy and ``scene.json``, and gives hardware worlds a ``flight/`` folder to log into;
    ``on_tick`` appends a trajectory row; ``on_end`` writes ``summary.json``. The ``extras`` are
    observers that write more files into the folder (``summary.png``: :class:`bt_seek.run.picture.SummaryPicture`):
    they see the run after the record does, while the folder is still locked, and a file they cannot
    write is the record's error.
    """

    def __init__(self, path: Path, force: bool = False, extras: list[Observer] | None = None) -> None:
        self.path = path
        self.force = force
        self.extras = list(extras or [])
        self.record: RunRecord | None = None
        self._team: Any = None
        self._radio: Any = None

    def on_start(self, start: RunStart) -> None:
        self.record = RunRecord(self.path, force=self.force)
        try:
            self.record.copy_tree_file(start.tree_file.path)
            self.record.write_json("scene.json", start.world.static_scene())
        except OSError as exc:
            raise BtSeekError(f"cannot write the record in {self.path}: {_why(exc)}") from None
        drones = len(getattr(start.world, "drones", lambda: [start.world])())
        self._team: Any = None
        self._radio: Any = None
        if drones > 1:  # a swarm: every drone's rows too, streamed as trajectory.csv is
            try:
                self._team = open(self.path / TEAM_CSV, "w", encoding="utf-8")  # noqa: SIM115 - closed at on_end
                self._team.write(",".join(["drone", *TRAJECTORY_COLUMNS]) + "\n")
                self._radio = open(self.path / RADIO_CSV, "w", encoding="utf-8")  # noqa: SIM115 - closed at on_end
                self._radio.write("sent_t,sender,receiver,outcome,bytes\n")
            except OSError as exc:
                raise BtSeekError(f"cannot write the record in {self.path}: {_why(exc)}") from None
        for extra in self.extras:
            extra.on_start(start)
        start.world.record_flight(self.path / "flight")

    def on_tick(self, v: TickView) -> None:
        assert self.record is not None
        values = tuple(exact(get(v)) if ex else get(v) for get, ex in zip(_GETTERS, _EXACT))
        if v.drone == 0:
            self.record.row(values)
        if self._team is not None:  # a swarm: the same row, after the drone's number; and the packets' fates
            self._team.write(",".join([str(v.drone), *map(_fmt, values)]) + "\n")
            if v.packets:
                self._radio.write("".join(f"{exact(t0)},{a},{b},{what},{size}\n" for t0, a, b, what, size in v.packets))
        for extra in self.extras:
            extra.on_tick(v)

    def on_end(self, summary: dict[str, Any]) -> None:
        if self.record is None:  # the run ended before it started
            return
        try:
            self.record.close()
            if self._team is not None:  # a swarm: every drone's trajectory, drone by drone, tick by tick
                self._team.close()
                self._radio.close()
            self.record.write_json("summary.json", summary)
            for extra in self.extras:
                extra.on_end(summary)
        except OSError as exc:
            raise BtSeekError(f"cannot finish the record in {self.path}: {_why(exc)}; its trajectory.csv holds "
                              f"{self.record.rows} whole rows") from None
        finally:
            self.record.unlock()
