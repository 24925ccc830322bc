"""The run record: a folder a person (or a script) can look at after a run.

``trajectory.csv`` is written line by line as the run goes, so a crash leaves
a readable prefix of whole lines; the signal and beam columns are written exactly
(Python's shortest round-trip form), so a replay of the record decides on the very
values the run decided on; ``summary.json`` and the other files are
written to a temporary name and renamed into place, so none is ever
half-written. A record folder is never overwritten unless asked.
"""

from __future__ import annotations

import json
import math
import os
import shutil
from pathlib import Path
from typing import Any

from .errors import BtSeekError
from .observers import Observer, RunStart, TickView
from .world import RANGE_DIRECTIONS

TRAJECTORY_COLUMNS: tuple[str, ...] = (
    "tick", "t", "x", "y", "z", "yaw", "signal", "signal_filtered", "signal_prev",
    *RANGE_DIRECTIONS, "action", "node", "true_x", "true_y", "distance", "collisions", "signal_seq", "decision",
)


def choose_record_dir(out: str | Path | None, base_name: str, seed: int, force: bool) -> Path:
    """The folder for a new record: ``out`` if given (refused if it holds something, unless
    ``force``), else a fresh ``runs/<base_name>-seed<seed>[-k]``."""
    if out is not None:
        path = Path(out)
        if path.exists() and not path.is_dir():
            raise BtSeekError(f"--out {out}: exists and is not a folder")
        if path.is_dir() and any(path.iterdir()) and not force:
            raise BtSeekError(f"--out {out}: folder exists and is not empty; choose another or pass --force")
        return path
    root = Path("runs")
    stem = f"{base_name}-seed{seed}"
    path = root / stem
    n = 1
    while path.exists():
        n += 1
        path = root / f"{stem}-{n}"
    return path


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` whole or not at all (a temporary file renamed into place)."""
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def exact(v: float | None) -> str:
    """A value written so that it reads back bit for bit (readings and beams: a replay decides on them)."""
    if v is None:
        return ""
    return repr(float(v))


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.6f}"
    return str(v)


class RunRecord:
    """Writes one run's folder: the trajectory row by row, the other files whole."""

    def __init__(self, path: Path, force: bool = False) -> None:
        self.path = path
        if force and path.is_dir():
            for name in ("trajectory.csv", "summary.json", "scene.json", "tree.yaml", "recording.rrd", "summary.png"):
                (path / name).unlink(missing_ok=True)
        path.mkdir(parents=True, exist_ok=True)
        # line buffering: each row reaches the OS as one whole line
        self._traj = open(path / "trajectory.csv", "w", encoding="utf-8", buffering=1, newline="\n")
        self._traj.write(",".join(TRAJECTORY_COLUMNS) + "\n")

    def row(self, values: tuple[Any, ...]) -> None:
        """Append one trajectory row (values in :data:`TRAJECTORY_COLUMNS` order)."""
        self._traj.write(",".join(map(_fmt, values)) + "\n")

    def copy_tree_file(self, src: str | Path) -> None:
        """Keep a copy of the tree file the run was made from, as ``tree.yaml``."""
        tmp = self.path / ".tree.yaml.tmp"
        shutil.copyfile(src, tmp)
        os.replace(tmp, self.path / "tree.yaml")

    def write_json(self, name: str, data: dict[str, Any]) -> None:
        """Write ``name`` in the folder as indented JSON, whole or not at all."""
        write_atomic(self.path / name, json.dumps(data, indent=2, sort_keys=False) + "\n")

    def close(self) -> None:
        """Close the trajectory file (safe to call twice)."""
        if not self._traj.closed:
            self._traj.close()


class RecordObserver(Observer):
    """The run record as an observer: a folder a person can look at after the run.

    ``on_start`` creates the folder (refusing a non-empty one unless ``force``) and writes the tree
    file's copy and ``scene.json``, and gives hardware worlds a ``flight/`` folder to log into;
    ``on_tick`` appends a trajectory row; ``on_end`` writes ``summary.json`` and, with ``picture``,
    ``summary.png``.
    """

    def __init__(self, path: Path, force: bool = False, picture: bool = False) -> None:
        self.path = path
        self.force = force
        self.picture = picture
        self.record: RunRecord | None = None
        self._world: Any = None

    def on_start(self, start: RunStart) -> None:
        self.record = RunRecord(self.path, force=self.force)
        self.record.copy_tree_file(start.tree_file.path)
        self.record.write_json("scene.json", start.world.static_scene())
        self._world = start.world
        start.world.record_flight(self.path / "flight")

    def on_tick(self, v: TickView) -> None:
        p, truth = v.perception, v.truth
        assert self.record is not None
        self.record.row((
            v.tick, v.t, p.pose.x, p.pose.y, p.pose.z, p.pose.yaw, exact(p.signal), exact(p.filtered), exact(v.prev),
            *(exact(p.ranges.get(d)) for d in RANGE_DIRECTIONS), v.action, v.node,
            *((truth.x, truth.y, truth.distance_to_source, truth.collisions) if truth is not None
              else (None, None, None, None)),
            p.seq, v.decision or "",
        ))

    def on_end(self, summary: dict[str, Any]) -> None:
        if self.record is None:  # the run ended before it started
            return
        self.record.close()
        self.record.write_json("summary.json", summary)
        if self.picture:
            from .figure import summary_figure

            summary_figure(self.path, self._world.field_map())
