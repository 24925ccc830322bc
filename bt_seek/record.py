"""The run record: a folder a person (or a script) can look at after a run.

``trajectory.csv`` is written line by line as the run goes, so a crash leaves
a readable prefix of whole lines; ``summary.json`` and the other files are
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
from .world import RANGE_DIRECTIONS

TRAJECTORY_COLUMNS: tuple[str, ...] = (
    "tick", "t", "x", "y", "z", "yaw", "signal", "signal_filtered", "signal_prev",
    *RANGE_DIRECTIONS, "action", "node", "true_x", "true_y", "distance", "collisions",
)


def choose_record_dir(out: str | Path | None, base_name: str, seed: int, force: bool) -> Path:
    """The folder for a new record: ``out`` if given, else a fresh one under ``runs/``."""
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
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def _fmt(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.6f}"
    return str(v)


class RunRecord:
    """Writes one run's folder."""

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
        self._traj.write(",".join(map(_fmt, values)) + "\n")

    def copy_tree_file(self, src: str | Path) -> None:
        tmp = self.path / ".tree.yaml.tmp"
        shutil.copyfile(src, tmp)
        os.replace(tmp, self.path / "tree.yaml")

    def write_json(self, name: str, data: dict[str, Any]) -> None:
        write_atomic(self.path / name, json.dumps(data, indent=2, sort_keys=False) + "\n")

    def close(self) -> None:
        if not self._traj.closed:
            self._traj.close()
