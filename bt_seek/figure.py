"""The picture in every run record: the path over the field, and distance and signal against time.

In the spirit of the paper's Fig. 2: where the drone went among the obstacles, from the start
(red) to the source (black diamond), and how the distance to the source and the signal
evolved, with the behaviour that was active shaded underneath.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .run_folder import trajectory_rows

ACTION_COLOURS = {"run": "#9bd39b", "tumble": "#f4c27a", "avoid": "#f08a8a", "settle": "#c7c7ef",
                  "takeoff": "#dddddd", "declare": "#888888", "land": "#bbbbbb"}


#: The picture draws at most about this many of a run's ticks (evenly spaced), whatever its length.
MAX_POINTS = 20_000
_KEEP = ("t", "x", "y", "z", "true_x", "true_y", "distance", "signal", "signal_filtered", "action")


def _thinned(rows: Iterator[dict[str, str]], most: int) -> list[dict[str, str]]:
    """Every k-th row, k doubling whenever more than ``most`` are kept: bounded memory for any run."""
    kept: list[dict[str, str]] = []
    step = 1
    for i, r in enumerate(rows):
        if i % step == 0:
            kept.append({k: r.get(k, "") for k in _KEEP})
            if len(kept) > most:
                kept = kept[::2]
                step *= 2
    return kept


def _floats(rows: list[dict[str, str]], key: str) -> list[float]:
    return [_number(r.get(key)) for r in rows]


def _number(text: str | None) -> float:
    try:
        return float(text) if text else float("nan")
    except ValueError:  # a hand-edited record: the picture draws what it can
        return float("nan")


def summary_figure(record: Path, field: tuple[Any, tuple[float, float, float, float]] | None = None,
                   out: Path | None = None) -> Path:
    """Draw ``record``/summary.png from its trajectory.csv, scene.json and summary.json."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Rectangle

    rows = _thinned(trajectory_rows(record), MAX_POINTS)
    scene = json.loads((record / "scene.json").read_text()) if (record / "scene.json").exists() else {}
    summary = json.loads((record / "summary.json").read_text()) if (record / "summary.json").exists() else {}
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(12, 4.8), gridspec_kw={"width_ratios": [1.1, 1.4]})
    if field is not None:
        values, (x0, x1, y0, y1) = field
        ax.imshow(values, origin="lower", extent=(x0, x1, y0, y1), cmap="viridis", alpha=0.55, aspect="equal")
    if "arena" in scene:
        w, h = scene["arena"]
        ax.add_patch(Rectangle((0, 0), w, h, fill=False, lw=1.5, color="0.3"))
        ax.set_xlim(-0.05 * w, 1.05 * w)
        ax.set_ylim(-0.05 * h, 1.05 * h)
    for o in scene.get("obstacles", []):
        if "disc" in o:
            x, y, r = o["disc"]
            ax.add_patch(Circle((x, y), r, color="#3c5ac8"))
        else:
            x, y, bw, bh = o["box"]
            ax.add_patch(Rectangle((x - bw / 2, y - bh / 2), bw, bh, color="#3c5ac8"))
    xs, ys = _floats(rows, "true_x"), _floats(rows, "true_y")
    path_label = "path"
    if all(v != v for v in xs):  # no ground truth: the pose estimate
        xs, ys = _floats(rows, "x"), _floats(rows, "y")
        path_label = "path (estimate)"
    ax.plot(xs, ys, "-", color="#d21e1e", lw=1.0, label=path_label)
    if "source" in scene:
        ax.plot(*scene["source"], "kD", ms=8, label="source")
        if scene.get("success_radius"):
            ax.add_patch(Circle(scene["source"], scene["success_radius"], fill=False, ls="--", color="k"))
    if "start" in scene:
        ax.plot(*scene["start"], "o", color="#d21e1e", ms=7, label="start")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    outcome = summary.get("outcome", "")
    ax.set_title(f"{summary.get('tree_name', '')} seed {summary.get('seed', '')}: {outcome}")
    ax.legend(loc="upper left", fontsize=8)

    t = _floats(rows, "t")
    actions = [r["action"] for r in rows]
    start = 0
    for i in range(1, len(rows) + 1):
        if i == len(rows) or actions[i] != actions[start]:
            colour = ACTION_COLOURS.get(actions[start])
            if colour and i < len(rows):
                bx.axvspan(t[start], t[i], color=colour, alpha=0.5, lw=0)
            start = i
    distance = _floats(rows, "distance")
    if all(v != v for v in distance):  # a world without ground truth (a drone): its height instead
        bx.plot(t, _floats(rows, "z"), color="k", lw=1.2, label="height")
        bx.set_ylabel("height (m)")
        first = "height"
    else:
        bx.plot(t, distance, color="k", lw=1.2, label="distance to source")
        bx.set_ylabel("distance to source (m)")
        first = "distance"
    bx.set_xlabel("time (s)")
    cx = bx.twinx()
    cx.plot(t, _floats(rows, "signal"), ".", ms=1.5, color="0.6", label="signal")
    cx.plot(t, _floats(rows, "signal_filtered"), color="#1e6edc", lw=1.0, label="filtered")
    cx.set_ylabel(f"signal ({summary.get('sensor_units', '')})")
    handles = [plt.Rectangle((0, 0), 1, 1, color=c, alpha=0.5) for c in ACTION_COLOURS.values()]
    bx.legend(handles + bx.get_lines() + cx.get_lines(), list(ACTION_COLOURS) + [first, "signal", "filtered"],
              fontsize=7, ncol=4, loc="upper right")
    fig.tight_layout()
    target = out or record / "summary.png"
    tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp.png")
    try:
        fig.savefig(tmp, dpi=90)
        tmp.replace(target)
    finally:
        plt.close(fig)
        tmp.unlink(missing_ok=True)
    return target
