"""The picture in every run record: the path over the field, and distance and signal against time.

In the spirit of the paper's Fig. 2: where the drone went among the obstacles, from the start
(red) to the source (black diamond), and how the distance to the source and the signal
evolved, with the behaviour that was active shaded underneath.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .observers import Observer, RunStart, TickView
from .record import trajectory_rows

ACTION_COLOURS = {"run": "#9bd39b", "tumble": "#f4c27a", "avoid": "#f08a8a", "settle": "#c7c7ef",
                  "takeoff": "#dddddd", "declare": "#888888", "land": "#bbbbbb"}
#: Colours for an action that declares none (a plugin's): picked by a hash of its name, so the same action has
#: the same colour in every picture, whatever else the run did.
PALETTE = ("#66c2a5", "#e78ac3", "#a6d854", "#ffd92f", "#1f78b4", "#b15928", "#6a3d9a", "#33a02c", "#ff7f00",
           "#17becf", "#bcbd22", "#7f7f7f")  # strong hues, none close to a built-in action's


def action_colour(action: str, declared: dict[str, str] | None = None) -> str:
    """The colour ``action`` is shaded with: the behaviour's declared ``action_colour``, the built-in table's, or a
    stable pick from :data:`PALETTE`."""
    import zlib

    from matplotlib.colors import is_color_like

    if declared and action in declared and is_color_like(declared[action]):
        return declared[action]
    if action in ACTION_COLOURS:
        return ACTION_COLOURS[action]
    return PALETTE[zlib.crc32(action.encode()) % len(PALETTE)]


def declared_colours(root: Any) -> dict[str, str]:
    """The actions (and phases) of a tree's behaviours that declare an ``action_colour``, and the colours."""
    out = {}
    for node in root.iterate():
        action, colour = getattr(type(node), "action", None), getattr(node, "action_colour", None)
        if isinstance(colour, dict):
            out.update({k: v for k, v in colour.items() if isinstance(k, str) and isinstance(v, str)})
        elif isinstance(action, str) and isinstance(colour, str):
            out[action] = colour
    return out


def _title(summary: dict[str, Any]) -> str:
    """The map's title: tree, seed and outcome; for a plugin's error, the plugin it names."""
    import re

    outcome = summary.get("outcome", "")
    title = f"{summary.get('tree_name', '')} seed {summary.get('seed', '')}: {outcome}"
    if outcome == "plugin_error":
        who = re.match(r"(sensor|behaviour|world) '[^']*'( \([^)]*\))?", str(summary.get("error") or ""))
        if who:
            title += f" in {who.group(0)}"
    return title


#: The picture draws at most about this many of a run's ticks (evenly spaced), whatever its length.
MAX_POINTS = 20_000
#: ... and at most about this many of its hits (a plume's: where a filament reached the drone).
MAX_HITS = 5_000
#: The record's file of hits (t, x, y), written where a run had any.
HITS_CSV = "hits.csv"
_KEEP = ("t", "x", "y", "z", "true_x", "true_y", "distance", "signal", "signal_filtered", "action")


def write_hits(path: Path, rows: list[dict[str, Any]]) -> None:
    """``hits.csv``: where the field reached the drone (a plume's filament), one row a hit, thinned as the picture."""
    import csv

    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with tmp.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["t", "x", "y"])
            w.writerows([[f"{r['t']:.3f}", f"{r['x']:.4f}", f"{r['y']:.4f}"] for r in rows])
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)


def read_hits(path: Path) -> list[tuple[float, float]]:
    """The hits of a record's ``hits.csv`` (none where it has none); rows that do not parse are skipped."""
    import csv

    if not path.exists():
        return []
    out = []
    with path.open(newline="") as f:
        for row in csv.DictReader(f):
            x, y = _number(row.get("x")), _number(row.get("y"))
            if x == x and y == y:
                out.append((x, y))
    return out


class Thinned:
    """Every k-th row, k doubling whenever more than ``most`` are kept: bounded memory for any run.

    Rows are mappings of column -> value (text from a CSV, or numbers from a run in progress)."""

    def __init__(self, most: int = MAX_POINTS, keep: tuple[str, ...] | None = None) -> None:
        self.most, self.step, self.seen, self.keep = most, 1, 0, keep
        self.rows: list[dict[str, Any]] = []

    def add(self, row: Any) -> None:
        """Offer the next row; it is kept if it falls on the current stride."""
        if self.seen % self.step == 0:
            self.rows.append({k: row.get(k, "") for k in (self.keep or _KEEP)})
            if len(self.rows) > self.most:
                self.rows = self.rows[::2]
                self.step *= 2
        self.seen += 1


def _thinned(rows: Iterator[dict[str, Any]], most: int) -> list[dict[str, Any]]:
    kept = Thinned(most)
    for r in rows:
        kept.add(r)
    return kept.rows


def _floats(rows: list[dict[str, Any]], key: str) -> list[float]:
    return [_number(r.get(key)) for r in rows]


#: The largest size the picture draws a value at: beyond it matplotlib cannot lay out an axis (a span of
#: -1e308..1e308 overflows), so larger values are drawn at the bound and infinite ones not at all.
PLOT_BOUND = 1e100


def _number(value: Any) -> float:
    if value is None or value == "":
        return float("nan")
    try:
        x = float(value)
    except (TypeError, ValueError, OverflowError):  # a hand-edited record: the picture draws what it can
        return float("nan")
    if not math.isfinite(x):
        return float("nan")
    return max(-PLOT_BOUND, min(PLOT_BOUND, x))


#: A field whose values span more than this ratio is shaded on a log scale, from its largest / LOG_SPAN up.
LOG_SPAN = 1000.0


def _scaled(values: Any) -> tuple[Any, Any]:
    """A field and the colour scale to shade it on: linear, or logarithmic where its positive values span more than
    two decades (a plume's mean: tens of ppm at the leak, hundredths a few metres off), its zeros at the scale's
    floor."""
    import numpy as np
    from matplotlib.colors import LogNorm

    v = np.asarray(values, dtype=float)
    finite = v[np.isfinite(v)]
    if finite.size == 0 or finite.min() < 0 or finite.max() <= 0:
        return v, None
    top = float(finite.max())
    low = float(finite[finite > 0].min())
    if top / low <= 100:
        return v, None
    floor = max(low, top / LOG_SPAN)
    return np.maximum(v, floor), LogNorm(vmin=floor, vmax=top)


def _draw_map(ax: Any, rows: list[dict[str, Any]], scene: dict[str, Any], summary: dict[str, Any],
              field: tuple[Any, tuple[float, float, float, float]] | None,
              hits: list[tuple[float, float]] | None = None) -> None:
    """The left panel: the field, the arena, the obstacles, the path, the hits, the source and the start."""
    from matplotlib.patches import Circle, Rectangle

    if field is not None:
        values, (x0, x1, y0, y1) = field
        values, norm = _scaled(values)
        image = ax.imshow(values, origin="lower", extent=(x0, x1, y0, y1), cmap="viridis", alpha=0.55,
                          aspect="equal", norm=norm)
        bar = ax.figure.colorbar(image, ax=ax, fraction=0.046, pad=0.02)
        bar.set_label(f"expected signal ({summary.get('sensor_units', '')})", fontsize=8)
        bar.ax.tick_params(labelsize=7)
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
    if hits:
        ax.plot([h[0] for h in hits], [h[1] for h in hits], ".", color="#14aa3c", ms=3,
                label="hit (gas at the drone)")
    if "source" in scene:
        ax.plot(*scene["source"], "kD", ms=8, label="source")
        if scene.get("success_radius"):
            ax.add_patch(Circle(scene["source"], scene["success_radius"], fill=False, ls="--", color="k"))
    if "start" in scene:
        ax.plot(*scene["start"], "o", color="#d21e1e", ms=7, label="start")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(_title(summary), fontsize=10)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), fontsize=8, ncol=3, frameon=False)  # under the map


def _shade_actions(bx: Any, rows: list[dict[str, Any]], t: list[float],
                   declared: dict[str, str] | None = None) -> list[tuple[str, str]]:
    """The right panel's background: the action of each stretch of time, one collection per action. Returns the
    (action, colour) pairs it shaded, in order of first appearance, for the legend."""
    from matplotlib.collections import PolyCollection

    actions = [r["action"] for r in rows]
    spans: dict[str, list[list[tuple[float, float]]]] = {}  # one collection per action, not a patch per span
    start = 0
    for i in range(1, len(rows) + 1):
        if i == len(rows) or actions[i] != actions[start]:
            if isinstance(actions[start], str) and actions[start]:
                # a span runs to the next one's start; the last runs to the run's last row
                t0, t1 = t[start], t[i] if i < len(rows) else t[-1]
                spans.setdefault(actions[start], []).append([(t0, 0.0), (t1, 0.0), (t1, 1.0), (t0, 1.0)])
            start = i
    shaded = []
    for action, boxes in spans.items():  # x in data, y across the whole axes (as axvspan)
        colour = action_colour(action, declared)
        bx.add_collection(PolyCollection(boxes, facecolors=colour, alpha=0.5, linewidths=0,
                                         transform=bx.get_xaxis_transform()), autolim=False)
        shaded.append((action, colour))
    return shaded


#: The other drones' path colours (drone 0's path is red, as a one-drone run's).
TEAM_COLOURS = ("#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2", "#7f7f7f")


def read_team(path: Path) -> dict[int, list[tuple[float, float]]]:
    """A swarm record's other drones' paths (team.csv's true positions, every drone past the first), thinned to
    :data:`MAX_POINTS` each; empty for a one-drone record."""
    import csv

    if not path.exists():
        return {}
    kept: dict[int, Thinned] = {}
    with path.open(encoding="utf-8", newline="") as f:
        for row in csv.DictReader(f):
            k = int(row["drone"])
            if k and row.get("true_x") and row.get("true_y"):
                kept.setdefault(k, Thinned()).add({"x": float(row["true_x"]), "y": float(row["true_y"])})
    return team_paths(kept)


def team_paths(kept: dict[int, Thinned]) -> dict[int, list[tuple[float, float]]]:
    """Each other drone's kept points as a path."""
    return {k: [(float(r["x"]), float(r["y"])) for r in t.rows] for k, t in kept.items()}


def summary_figure(record: Path, field: tuple[Any, tuple[float, float, float, float]] | None = None,
                   out: Path | None = None, rows: list[dict[str, Any]] | None = None,
                   scene: dict[str, Any] | None = None, summary: dict[str, Any] | None = None,
                   colours: dict[str, str] | None = None, hits: list[tuple[float, float]] | None = None,
                   team: dict[int, list[tuple[float, float]]] | None = None) -> Path:
    """Draw ``record``/summary.png (or ``out``). ``team``: a swarm's other drones' paths, drone -> points (read from
    the record's team.csv when not given).

    ``rows``, ``scene`` and ``summary`` are what a run has in memory (the record observer passes them);
    each one not given is read from the record's trajectory.csv, scene.json and summary.json. ``colours`` are
    the actions' declared colours (:func:`declared_colours`); an action without one gets a stable colour of its
    own (:func:`action_colour`)."""
    if rows is None:
        rows = _thinned(trajectory_rows(record), MAX_POINTS)
    if scene is None:
        scene = json.loads((record / "scene.json").read_text()) if (record / "scene.json").exists() else {}
    if summary is None:
        summary = json.loads((record / "summary.json").read_text()) if (record / "summary.json").exists() else {}
    if hits is None:
        hits = read_hits(record / HITS_CSV)
    if team is None:
        team = read_team(record / "team.csv")
    fig = draw_summary(rows, scene, summary, field, colours, hits, team)
    target = out or record / "summary.png"
    tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp.png")
    try:
        fig.savefig(tmp, dpi=90)
        tmp.replace(target)
    finally:
        tmp.unlink(missing_ok=True)
    return target


def draw_summary(rows: list[dict[str, Any]], scene: dict[str, Any], summary: dict[str, Any],
                 field: tuple[Any, tuple[float, float, float, float]] | None = None,
                 colours: dict[str, str] | None = None, hits: list[tuple[float, float]] | None = None,
                 team: dict[int, list[tuple[float, float]]] | None = None) -> Any:
    """The summary picture as a matplotlib Figure (what :func:`summary_figure` saves)."""
    from matplotlib.figure import Figure  # not pyplot: no backend machinery, no global figure state
    from matplotlib.patches import Rectangle

    fig = Figure(figsize=(12, 5.6))
    # fixed margins, not tight_layout (which draws the whole figure once more to measure it); the legends go
    # under the panels, where they cover no data
    fig.subplots_adjust(left=0.055, right=0.935, bottom=0.25, top=0.93, wspace=0.3)
    ax, bx = fig.subplots(1, 2, gridspec_kw={"width_ratios": [1.1, 1.4]})
    _draw_map(ax, rows, scene, summary, field, hits)
    for k, points in sorted((team or {}).items()):  # a swarm: each other drone's path in a colour of its own
        colour = TEAM_COLOURS[(k - 1) % len(TEAM_COLOURS)]
        ax.plot([p[0] for p in points], [p[1] for p in points], "-", color=colour, lw=0.9, label=f"drone {k}")
        if points:
            ax.plot(*points[0], "o", color=colour, ms=5)
    if team:
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), fontsize=8, ncol=4, frameon=False)
    t = _floats(rows, "t")
    shaded = _shade_actions(bx, rows, t, colours)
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
    handles = [Rectangle((0, 0), 1, 1, color=c, alpha=0.5) for _, c in shaded]
    bx.legend(handles + bx.get_lines() + cx.get_lines(), [a for a, _ in shaded] + [first, "signal", "filtered"],
              fontsize=7, ncol=5, loc="upper center", bbox_to_anchor=(0.5, -0.16), frameon=False)
    return fig


class SummaryPicture(Observer):
    """``summary.png`` of a run, as an observer: keeps what the picture draws (thinned, so memory is
    bounded) while the run goes, and draws it when the run ends. The record observer runs it as one of
    its extras, so the picture is part of the record."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self._kept = Thinned()
        self._hits = Thinned(MAX_HITS, keep=("t", "x", "y"))
        self._world: Any = None
        self._scene: dict[str, Any] = {}
        self._colours: dict[str, str] = {}
        self._team: dict[int, Thinned] = {}

    def on_start(self, start: RunStart) -> None:
        """Keep the world (its field) and the scene the picture is drawn over."""
        self._world, self._scene = start.world, start.world.static_scene()
        self._colours = declared_colours(start.root)

    def on_tick(self, v: TickView) -> None:
        """Keep this tick's point, if it falls on the current stride, and where the field reached the drone (a
        plume's hit, :meth:`bt_seek.World.overlay`); a swarm's other drones' paths apart."""
        p, truth = v.perception, v.truth
        if v.drone:
            kept = self._team.setdefault(v.drone, Thinned())
            kept.add({"t": v.t, "x": truth.x if truth else p.pose.x, "y": truth.y if truth else p.pose.y})
            return
        if self._world.overlay(points=False).get("hit"):
            self._hits.add({"t": v.t, "x": truth.x if truth else p.pose.x, "y": truth.y if truth else p.pose.y})
        self._kept.add({"t": v.t, "x": p.pose.x, "y": p.pose.y, "z": p.pose.z,
                        "true_x": truth.x if truth else None, "true_y": truth.y if truth else None,
                        "distance": truth.distance_to_source if truth else None, "signal": p.signal,
                        "signal_filtered": p.filtered, "action": v.action})

    def on_end(self, summary: dict[str, Any]) -> None:
        """Draw the picture into the folder."""
        hits = [(float(h["x"]), float(h["y"])) for h in self._hits.rows]
        if hits:  # kept beside the picture, so that a picture drawn again from the record shows them
            write_hits(self.folder / HITS_CSV, self._hits.rows)
        team = team_paths(self._team)
        summary_figure(self.folder, self._world.field_map(), rows=self._kept.rows, scene=self._scene, summary=summary,
                       colours=self._colours, hits=hits, team=team)
