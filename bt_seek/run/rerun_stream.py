"""Rerun recordings of runs: the map, the beams, the signal and the tree's status at every tick.

The recorder buffers what each tick showed and sends it to Rerun in columns (``send_columns``)
every ``batch`` ticks, so that recording costs a fraction of a tick instead of a dozen log calls
per tick. Timelines are the tick number and simulated time; the wall-clock ``log_time`` timeline
is disabled, since a simulated run has no wall time worth showing.

Entities:

- ``world/arena``, ``world/obstacles``, ``world/source`` (ground truth), ``world/start``,
  ``world/field`` (the sensor's noiseless field as an image behind the map): static;
- ``world/drone`` (position), ``world/heading`` (arrow), ``world/beams`` (the four horizontal
  range beams, red under ``obst_threshold``), ``world/trajectory`` (the path: one stretch
  every 10 ticks, shown over all time up to the cursor, so the recording grows linearly), ``world/collisions``;
- a swarm's other drones, each under ``world/team/K`` (``drone``, ``heading``, ``beams``, ``trajectory``, in the
  drone's colour, summary.png's), and ``world/radio``: each packet the radio delivered, a line from its sender to
  its receiver at the tick it went;
- ``world/overlay/NAME`` (what the world shows over the map, :meth:`bt_seek.World.overlay`: a plume's puffs, every
  5 ticks, sized by their spread), ``world/hits`` (where a filament reached the drone), ``world/pictures/NODE``
  (a node's picture under the drone, every 10 ticks: Infotaxis' posterior over the source's place);
- ``signal/raw``, ``signal/filtered``, ``signal/prev`` (the value the last decision compared
  against), ``signal/distance`` (ground truth);
- ``tree/graph`` (GraphNodes and GraphEdges; node colours are the status at each tick),
  ``tree/snapshot`` (the tree as text, when it changes), ``log`` (the active behaviour and
  why, collisions, declarations, blackboard values).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from dataclasses import field as dc_field
from pathlib import Path
from typing import Any

import numpy as np
import py_trees

from ..contracts.behaviour import DECLARED, SeekBehaviour
from .observers import Observer, RunStart, TickView
from ..contracts.world import BEAM_ANGLES, HORIZONTAL_BEAMS

Status = py_trees.common.Status

STATUS_COLOURS = {
    Status.SUCCESS: (40, 170, 60),
    Status.FAILURE: (210, 50, 40),
    Status.RUNNING: (240, 170, 0),
    Status.INVALID: (150, 150, 150),
}

_BEAM_ANGLE = BEAM_ANGLES
#: The world's overlay points (a plume's puffs) are logged every this many ticks (its hits at every tick).
OVERLAY_EVERY = 5
#: A node's picture (a belief over the room) is logged every this many ticks.
PICTURE_EVERY = 10


def packed(rgb: tuple[int, int, int]) -> int:
    """A colour as Rerun stores it: 0xRRGGBBAA."""
    r, g, b = rgb
    return (r << 24) | (g << 16) | (b << 8) | 0xFF


_RED, _GREEN, _GREY = packed((230, 40, 40)), packed((120, 200, 120)), packed((210, 210, 210))
_STATUS_PACKED = {s: packed(c) for s, c in STATUS_COLOURS.items()}
_PATH = packed((220, 30, 30))
_RADIO = packed((120, 120, 120))  # a delivered packet's line


def _entity(name: str) -> str:
    """A name as one part of an entity path (no slashes, spaces or odd characters)."""
    import re

    return re.sub(r"[^A-Za-z0-9_-]+", "_", name) or "_"


def _num(v: float | None) -> str:
    return "-" if v is None else f"{v:.4g}"


def _nearest(ranges: dict[str, float | None]) -> str:
    seen = [(r, d) for d, r in ranges.items() if r is not None and d in HORIZONTAL_BEAMS]
    return f"{min(seen)[1]} {min(seen)[0]:.2f} m" if seen else "none"


@dataclass
class _Row:
    """What the recorder keeps of one tick until it sends a batch."""

    tick: int
    t: float
    x: float
    y: float
    z: float
    yaw: float
    ranges: dict[str, float | None]
    signal: float | None
    filtered: float | None
    prev: float | None
    action: str
    node: str
    feedback: str
    true_xy: tuple[float, float] | None
    distance: float | None
    collisions: int | None
    statuses: list[Status]


@dataclass
class _Mate:
    """What the recorder keeps of a swarm's other drone at one tick."""

    tick: int
    t: float
    x: float
    y: float
    yaw: float
    ranges: dict[str, float | None]
    true_xy: tuple[float, float] | None


@dataclass
class _Track:
    """A swarm's other drone's buffered ticks, and the last point of its path sent."""

    rows: list[_Mate] = dc_field(default_factory=list)
    piece: list[tuple[float, float]] = dc_field(default_factory=list)


def _rgb(hex_colour: str) -> tuple[int, int, int]:
    """``#rrggbb`` as (r, g, b)."""
    return int(hex_colour[1:3], 16), int(hex_colour[3:5], 16), int(hex_colour[5:7], 16)


def _colour_map(values: Any) -> Any:
    """A field as an RGB image, dark blue (weak) to yellow (strong), on a log scale when it spans decades."""
    v = np.asarray(values, dtype=float)
    if np.all(v > 0) and v.max() / max(v.min(), 1e-12) > 100:
        v = np.log(v)
    elif np.all(v >= 0) and v.max() > 0 and v.max() / v[v > 0].min() > 100:  # zeros too (a plume, a belief)
        v = np.log(np.maximum(v, v.max() / 1000.0))
    lo, hi = np.nanmin(v), np.nanmax(v)
    f = (v - lo) / (hi - lo) if hi > lo else np.zeros_like(v)
    stops = np.array([[20, 30, 90], [40, 120, 160], [120, 190, 90], [250, 230, 60]], dtype=float)
    pos = f * (len(stops) - 1)
    i = np.clip(pos.astype(int), 0, len(stops) - 2)
    w = (pos - i)[..., None]
    return (stops[i] * (1 - w) + stops[i + 1] * w).astype(np.uint8)


def recording_id(tf: Any) -> str:
    """The Rerun recording id of a run: ``NAME-seedN-HASH``, where HASH is a digest of everything else
    the run is a function of (the tree, the plugins' options, the scenario, run settings and every
    override). Runs that differ only in a ``--set`` get different ids, so they do not merge in the
    viewer; the same run made twice gets the same id, as it is the same run."""
    import hashlib
    import json

    from ..section import plain

    config = {"sensor": [tf.sensor.name, plain(tf.sensor.options)], "world": [tf.world.name, plain(tf.world.options)],
              "scenario": plain(tf.scenario), "run": {k: v for k, v in tf.run.items() if k != "seed"},
              "parameters": plain(tf.parameters), "tree": plain(tf.tree), "overrides": tf.overrides}
    digest = hashlib.sha256(json.dumps(config, sort_keys=True, default=repr).encode()).hexdigest()[:10]
    return f"{tf.name}-seed{tf.run['seed']}-{digest}"


def tree_layout(root: py_trees.behaviour.Behaviour, nodes: list[py_trees.behaviour.Behaviour],
                slot: float = 160.0, level: float = 90.0) -> np.ndarray:
    """Graph positions that draw the tree as a tree: leaves side by side in order, each parent above
    the middle of its children, one row per depth (so the viewer need not lay it out by force)."""
    where: dict[int, tuple[float, float]] = {}
    leaves = 0

    def place(node: py_trees.behaviour.Behaviour, depth: int) -> float:
        nonlocal leaves
        if node.children:
            xs = [place(c, depth + 1) for c in node.children]
            x = (xs[0] + xs[-1]) / 2
        else:
            x = leaves * slot
            leaves += 1
        where[id(node)] = (x, depth * level)
        return x

    place(root, 0)
    return np.array([where[id(n)] for n in nodes], dtype=np.float32)


class RerunRecorder(Observer):
    """Writes a run to a Rerun recording (an .rrd file, a live viewer, or both); an observer.

    Args:
        rrd: file to save to; ``spawn`` opens a viewer too (only where there is a display).
        batch: ticks buffered before they are sent (default: 10 for a live viewer, 500 for a file).
    """

    def __init__(self, rrd: Path | None, spawn: bool = False, batch: int | None = None) -> None:
        self.rrd, self.spawn, self.batch = rrd, spawn, batch or (10 if spawn else 500)

    def on_start(self, start: RunStart) -> None:
        field = start.world.field_map()
        image = None
        if field is not None:
            values, extent = field
            image = (_colour_map(values), extent)
        tf = start.tree_file
        self._world = start.world
        self._drones = len(list(getattr(start.world, "drones", lambda: [start.world])()))
        self._pictured = [n for n in start.root.iterate()
                          if getattr(type(n), "picture", SeekBehaviour.picture) is not SeekBehaviour.picture]
        self._open(start.root, start.world.static_scene(), image, start.sensor.units, start.beam_threshold(),
                   self.rrd, self.spawn, tf.name, recording_id(tf))

    def on_tick(self, view: TickView) -> None:
        p, truth = view.perception, view.truth
        xy = (truth.x, truth.y) if truth else (p.pose.x, p.pose.y)
        self._where[view.drone] = xy
        if view.drone:  # a swarm's other drone: where it is, its beams and its path, in its colour
            self._team.setdefault(view.drone, _Track()).rows.append(
                _Mate(view.tick, view.t, p.pose.x, p.pose.y, p.pose.yaw, p.ranges, xy))
            return
        self._radio_lines(view)
        self.tick(_Row(view.tick, view.t, p.pose.x, p.pose.y, p.pose.z, p.pose.yaw, p.ranges, p.signal, p.filtered, view.prev,
                       view.action, view.node, view.feedback, (truth.x, truth.y) if truth else None,
                       truth.distance_to_source if truth else None, truth.collisions if truth else None,
                       [n.status for n in self.nodes]))
        for t, kind, detail in view.events:
            self.event(t, view.tick, f"{kind}: {detail}", "WARN" if kind == DECLARED else "INFO")
        self.overlay(view.tick, view.t, self._world.overlay(points=view.tick % OVERLAY_EVERY == 0),
                     truth=(truth.x, truth.y) if truth else (p.pose.x, p.pose.y))
        if view.tick % PICTURE_EVERY == 0:
            for node in self._pictured:
                self.picture(view.tick, view.t, node.name, node.picture())

    def _radio_lines(self, view: TickView) -> None:
        """The packets delivered since the last tick, as lines from sender to receiver (where each was last seen)."""
        lines = [(self._where[s], self._where[r]) for _, s, r, outcome, _ in view.packets
                 if outcome == "delivered" and s in self._where and r in self._where]
        if lines:
            self._radio.append((view.tick, view.t, lines))

    def on_end(self, summary: dict[str, Any]) -> None:
        if getattr(self, "_open_done", False):
            self.close()

    def overlay(self, tick: int, t: float, shown: dict[str, Any], truth: tuple[float, float]) -> None:
        """Buffer what the world shows over the map at this tick (:meth:`bt_seek.World.overlay`): its points (a
        plume's puffs, sized by their spread) and a hit (a filament at the drone), marked where the drone is."""
        if shown.get("hit"):
            self._plume_hits.append((tick, t, truth[0], truth[1]))
        for name, (xy, radii) in (shown.get("points") or {}).items():
            self._points.setdefault(str(name), []).append((tick, t, np.asarray(xy, np.float32).reshape(-1, 2),
                                                           np.asarray(radii, np.float32).reshape(-1)))

    def picture(self, tick: int, t: float, name: str, shown: Any) -> None:
        """Log a node's picture (:meth:`bt_seek.SeekBehaviour.picture`: a belief over the room) under the drone."""
        if shown is None:
            return
        rr, rec = self.rr, self.rec
        values, (x0, x1, y0, y1) = shown
        values = np.asarray(values, dtype=float)
        if values.ndim != 2 or values.size == 0:
            return
        h, w = values.shape
        path = f"world/pictures/{_entity(name)}"
        rec.set_time("tick", sequence=tick)
        rec.set_time("sim_time", duration=t)
        rec.log(path, rr.Transform3D(translation=[x0, y0, 0.0], scale=[(x1 - x0) / w, (y1 - y0) / h, 1.0]))
        rec.log(path, rr.Image(_colour_map(values), opacity=0.6,
                               draw_order=-5.0))

    def _open(self, root: py_trees.behaviour.Behaviour, scene: dict[str, Any],
              field: tuple[np.ndarray, tuple[float, float, float, float]] | None, units: str,
              obst_threshold: float | None, rrd: Path | None, spawn: bool, name: str, recording_id: str) -> None:
        import rerun as rr
        import rerun.blueprint as rrb

        self.rr = rr
        self.rec = rr.RecordingStream(f"bt_seek_{name}", recording_id=recording_id)
        self.rec.set_log_time_enabled(False)
        if rrd is not None and Path(rrd).is_symlink():  # replaced (the caller has --force), never written through
            Path(rrd).unlink()
        if spawn:  # a live viewer, and the file too when one is asked for
            import os
            import sys

            # the viewer ships in rerun-sdk beside this interpreter, which need not be on PATH
            os.environ["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")])
            self.rec.spawn(connect=False, hide_welcome_screen=True)
            sinks = [rr.GrpcSink()] + ([rr.FileSink(str(rrd))] if rrd is not None else [])
            self.rec.set_sinks(*sinks)
        elif rrd is not None:
            self.rec.save(str(rrd))
        self.threshold = obst_threshold
        self.nodes = list(root.iterate())
        self.node_ids = [n.name for n in self.nodes]
        self.root = root
        self.units = units
        self._rows: list[_Row] = []
        self._piece: list[tuple[float, float]] = []
        self._last_node = None
        self._last_collisions = 0
        self._logs: list[tuple[int, float, str, str]] = []
        self._snapshots: list[tuple[int, float, str]] = []
        self._hits: list[tuple[int, float, float, float]] = []
        self._plume_hits: list[tuple[int, float, float, float]] = []
        self._points: dict[str, list[tuple[int, float, np.ndarray, np.ndarray]]] = {}
        self._next_snapshot = 0
        self._team: dict[int, _Track] = {}  # a swarm's other drones, by number
        self._where: dict[int, tuple[float, float]] = {}  # where each drone was last seen (the radio's lines)
        self._radio: list[tuple[int, float, list[tuple[tuple[float, float], tuple[float, float]]]]] = []
        self._static(scene, field)
        self._open_done = True
        self.rec.send_blueprint(rrb.Blueprint(
            rrb.Horizontal(
                rrb.Spatial2DView(origin="/", contents="/world/**", name="map", overrides={
                    path: rrb.VisibleTimeRanges(rrb.VisibleTimeRange(
                        "tick", start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.cursor_relative()))
                    for path in ["world/trajectory",
                                 *(f"world/team/{k}/trajectory" for k in range(1, getattr(self, "_drones", 1)))]}),
                rrb.Vertical(
                    rrb.TimeSeriesView(origin="/signal", name=f"signal ({units})"),
                    rrb.GraphView(origin="/tree/graph", name="tree"),
                    rrb.Tabs(rrb.TextLogView(origin="/log", name="log"),
                             rrb.TimeSeriesView(origin="/flight", name="height (m)"),
                             rrb.TextDocumentView(origin="/tree/snapshot", name="tree snapshot")),
                ),
                column_shares=[3, 2],
            ),
            collapse_panels=True,
        ))

    # -- static content -----------------------------------------------------------------------------
    def _static(self, scene: dict[str, Any], field: Any) -> None:
        rr, rec = self.rr, self.rec
        # Rerun's 2-D views put y downwards; flip the world so the map reads like a plot (y up)
        rec.log("world", rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)
        if field is not None:
            image, (x0, x1, y0, y1) = field
            h, w = image.shape[:2]
            rec.log("world/field", rr.Transform3D(translation=[x0, y0, 0.0], scale=[(x1 - x0) / w, (y1 - y0) / h, 1.0]),
                    static=True)
            rec.log("world/field", rr.Image(image), static=True)
        if "arena" in scene:
            w, h = scene["arena"]
            rec.log("world/arena", rr.LineStrips2D([[[0, 0], [w, 0], [w, h], [0, h], [0, 0]]], colors=[[90, 90, 90]]),
                    static=True)
        discs = [o["disc"] for o in scene.get("obstacles", []) if "disc" in o]
        boxes = [o["box"] for o in scene.get("obstacles", []) if "box" in o]
        if discs:
            rec.log("world/obstacles/discs", rr.Ellipses2D(centers=[d[:2] for d in discs],
                                                            half_sizes=[[d[2], d[2]] for d in discs],
                                                            colors=[[60, 90, 200]]), static=True)
        if boxes:
            rec.log("world/obstacles/boxes", rr.Boxes2D(centers=[b[:2] for b in boxes], sizes=[b[2:] for b in boxes],
                                                         colors=[[60, 90, 200]]), static=True)
        if "source" in scene:
            rec.log("world/source", rr.Points2D([scene["source"]], radii=[0.05], colors=[[0, 0, 0]],
                                                labels=["source (ground truth)"]), static=True)
            if scene.get("success_radius"):
                r = scene["success_radius"]
                rec.log("world/source/success_radius", rr.Ellipses2D(centers=[scene["source"]], half_sizes=[[r, r]],
                                                                      colors=[[0, 0, 0]]), static=True)
        if "start" in scene:
            rec.log("world/start", rr.Points2D([scene["start"]], radii=[0.04], colors=[[220, 30, 30]],
                                               labels=["start"]), static=True)
        edges = [(n.name, c.name) for n in self.nodes for c in n.children]
        rec.log("tree/graph", rr.GraphNodes(node_ids=self.node_ids, positions=tree_layout(self.root, self.nodes),
                                           labels=[f"{n.name}\n{type(n).__name__}" for n in self.nodes]), static=True)
        rec.log("tree/graph", rr.GraphEdges(edges=edges, graph_type="directed"), static=True)
        for series, colour in (("raw", (150, 150, 150)), ("filtered", (30, 110, 220)), ("prev", (240, 150, 0)),
                               ("distance", (0, 0, 0))):
            rec.log(f"signal/{series}", rr.SeriesLines(colors=[colour], names=[series]), static=True)

    # -- per tick ------------------------------------------------------------------------------------
    def tick(self, v: _Row) -> None:
        """Buffer one tick's row; send a batch when it is full."""
        self._rows.append(v)
        if v.node != self._last_node:  # a new behaviour took over: say which, why, and what the tree looks like
            why = f": {v.feedback}" if v.feedback else ""
            self._log(v.tick, v.t, f"{v.action or '-'} ({v.node}){why}; signal {_num(v.filtered)} "
                                   f"(prev {_num(v.prev)}), nearest beam {_nearest(v.ranges)}", "INFO")
            if v.tick >= self._next_snapshot:  # at most one text snapshot per 10 ticks: it is costly to draw
                self._snapshots.append((v.tick, v.t, py_trees.display.unicode_tree(self.root, show_status=True)))
                self._next_snapshot = v.tick + 10
            self._last_node = v.node
        if (v.collisions or 0) > self._last_collisions:
            self._log(v.tick, v.t, f"collision #{v.collisions} at ({v.x:.2f}, {v.y:.2f})", "WARN")
            self._hits.append((v.tick, v.t, v.x, v.y))
            self._last_collisions = v.collisions or 0
        if len(self._rows) >= self.batch:
            self.flush()

    def _log(self, tick: int, t: float, text: str, level: str) -> None:
        self._logs.append((tick, t, text, level))

    def event(self, t: float, tick: int, text: str, level: str = "INFO") -> None:
        """Log a text event (a declaration, a collision) at tick ``tick``."""
        self._log(tick, t, text, level)

    def _flush_text(self) -> None:
        rr, rec = self.rr, self.rec

        def idx(items: list[Any]) -> list[Any]:
            return [rr.TimeColumn("tick", sequence=[i[0] for i in items]),
                    rr.TimeColumn("sim_time", duration=[i[1] for i in items])]

        if self._logs:
            rec.send_columns("log", indexes=idx(self._logs), columns=rr.TextLog.columns(
                text=[i[2] for i in self._logs], level=[i[3] for i in self._logs]))
            self._logs = []
        if self._snapshots:
            rec.send_columns("tree/snapshot", indexes=idx(self._snapshots),
                             columns=rr.TextDocument.columns(text=[i[2] for i in self._snapshots]))
            self._snapshots = []
        if self._plume_hits:
            rec.send_columns("world/hits", indexes=idx(self._plume_hits), columns=rr.Points2D.columns(
                positions=[[i[2], i[3]] for i in self._plume_hits], radii=[0.03] * len(self._plume_hits),
                colors=[packed((20, 170, 60))] * len(self._plume_hits)))
            self._plume_hits = []
        for name, shots in self._points.items():
            if shots:
                rec.send_columns(f"world/overlay/{_entity(name)}", indexes=idx(shots), columns=rr.Points2D.columns(
                    positions=np.concatenate([i[2] for i in shots]), radii=np.concatenate([i[3] for i in shots]),
                    colors=np.full(sum(len(i[3]) for i in shots), packed((255, 140, 0)), dtype=np.uint32),
                ).partition([len(i[3]) for i in shots]))
        self._points = {}
        if self._hits:
            rec.send_columns("world/collisions", indexes=idx(self._hits), columns=rr.Points2D.columns(
                positions=[[i[2], i[3]] for i in self._hits], radii=[0.04] * len(self._hits),
                colors=[packed((255, 0, 255))] * len(self._hits)))
            self._hits = []

    def flush(self) -> None:
        """Send the buffered ticks to Rerun in columns."""
        self._flush_text()
        rows = self._rows
        if not rows:
            return
        rr, rec = self.rr, self.rec
        ticks = np.array([r.tick for r in rows])
        times = np.array([r.t for r in rows])
        idx = [rr.TimeColumn("tick", sequence=ticks), rr.TimeColumn("sim_time", duration=times)]
        self._motion("world", rows, idx, None)
        for series, values in (("raw", [r.signal for r in rows]), ("filtered", [r.filtered for r in rows]),
                               ("prev", [r.prev for r in rows]), ("distance", [r.distance for r in rows])):
            keep = [i for i, v in enumerate(values) if v is not None]
            if keep:
                sub = [rr.TimeColumn("tick", sequence=ticks[keep]), rr.TimeColumn("sim_time", duration=times[keep])]
                rec.send_columns(f"signal/{series}", indexes=sub,
                                 columns=rr.Scalars.columns(scalars=np.array([values[i] for i in keep], dtype=float)))
        # the height: take-off, flight and landing (the map is a plan view and cannot show them)
        rec.send_columns("flight/height", indexes=idx,
                         columns=rr.Scalars.columns(scalars=np.array([r.z for r in rows], dtype=float)))
        colours = [_STATUS_PACKED[s] for r in rows for s in r.statuses]
        rec.send_columns("tree/graph", indexes=idx, columns=rr.GraphNodes.columns(
            colors=np.array(colours, dtype=np.uint32)).partition([len(self.nodes)] * len(rows)))
        self._piece = self._path("world/trajectory", rows, self._piece, _PATH)
        self._rows = []
        self._flush_team()

    def _motion(self, prefix: str, rows: list[Any], idx: list[Any], colour: int | None) -> None:
        """A drone's position, heading and four horizontal beams at each of ``rows``' ticks, under ``prefix``."""
        rr, rec = self.rr, self.rec
        pos = np.array([[r.x, r.y] for r in rows])
        points = rr.Points2D.columns(positions=pos) if colour is None else rr.Points2D.columns(
            positions=pos, colors=np.full(len(rows), colour, dtype=np.uint32), radii=np.full(len(rows), 0.05))
        rec.send_columns(f"{prefix}/drone", indexes=idx, columns=points)
        heading = np.array([[0.15 * math.cos(r.yaw), 0.15 * math.sin(r.yaw)] for r in rows])
        rec.send_columns(f"{prefix}/heading", indexes=idx,
                         columns=rr.Arrows2D.columns(origins=pos, vectors=heading))
        # the four horizontal beams of every tick, as one (ticks * 4, 2, 2) array
        read = np.array([[r.ranges.get(d) if r.ranges.get(d) is not None else np.nan for d in HORIZONTAL_BEAMS]
                         for r in rows], dtype=float)
        angles = np.array([r.yaw for r in rows])[:, None] + np.array([_BEAM_ANGLE[d] for d in HORIZONTAL_BEAMS])[None, :]
        length = np.where(np.isnan(read), 4.0, read)
        ends = pos[:, None, :] + length[..., None] * np.stack([np.cos(angles), np.sin(angles)], axis=-1)
        strips = np.stack([np.broadcast_to(pos[:, None, :], ends.shape), ends], axis=2).reshape(-1, 2, 2)
        near = (read < self.threshold) if self.threshold is not None else np.zeros_like(read, dtype=bool)
        colours = np.where(np.isnan(read), _GREY, np.where(near, _RED, _GREEN)).astype(np.uint32).reshape(-1)
        rec.send_columns(f"{prefix}/beams", indexes=idx, columns=rr.LineStrips2D.columns(
            strips=strips.astype(np.float32), colors=colours).partition([len(HORIZONTAL_BEAMS)] * len(rows)))

    def _path(self, entity: str, rows: list[Any], piece: list[tuple[float, float]], colour: int) -> list[tuple[float, float]]:
        """The path: one entity; each row is the stretch since the last (every 10 ticks), joined to it. The map
        shows the entity over all time up to the cursor (the blueprint's visible time range), so the whole path so
        far is drawn, and the recording grows linearly. Returns the last point, the next stretch's start."""
        rr = self.rr
        ticks = np.array([r.tick for r in rows])
        times = np.array([r.t for r in rows])
        points = piece + [(r.true_xy or (r.x, r.y)) for r in rows]
        lead = len(piece)  # the last point of the previous stretch, if any
        every = [i for i in range(len(rows)) if (i + 1) % 10 == 0 or i == len(rows) - 1]
        strips, begin = [], 0
        for i in every:
            strips.append(np.array(points[begin: lead + i + 1], dtype=np.float32))
            begin = lead + i
        sub = [rr.TimeColumn("tick", sequence=ticks[every]), rr.TimeColumn("sim_time", duration=times[every])]
        self.rec.send_columns(entity, indexes=sub, columns=rr.LineStrips2D.columns(
            strips=strips, colors=np.full(len(strips), colour, dtype=np.uint32)).partition([1] * len(strips)))
        return [points[-1]]

    def _flush_team(self) -> None:
        """A swarm's other drones' buffered ticks, and the radio's lines."""
        from .picture import TEAM_COLOURS

        rr = self.rr
        for k, track in sorted(self._team.items()):
            if not track.rows:
                continue
            rows = track.rows
            idx = [rr.TimeColumn("tick", sequence=[r.tick for r in rows]),
                   rr.TimeColumn("sim_time", duration=[r.t for r in rows])]
            colour = packed(_rgb(TEAM_COLOURS[(k - 1) % len(TEAM_COLOURS)]))
            self._motion(f"world/team/{k}", rows, idx, colour)
            track.piece = self._path(f"world/team/{k}/trajectory", rows, track.piece, colour)
            track.rows = []
        if self._radio:
            radio = self._radio
            idx = [rr.TimeColumn("tick", sequence=[i[0] for i in radio]),
                   rr.TimeColumn("sim_time", duration=[i[1] for i in radio])]
            strips = [np.array(line, dtype=np.float32) for _, _, lines in radio for line in lines]
            self.rec.send_columns("world/radio", indexes=idx, columns=rr.LineStrips2D.columns(
                strips=strips, colors=np.full(len(strips), _RADIO, dtype=np.uint32),
                radii=np.full(len(strips), 0.01, dtype=np.float32)).partition([len(i[2]) for i in radio]))
            self._radio = []

    def close(self) -> None:
        self.flush()
        self.rec.flush(timeout_sec=10.0)  # a viewer that went away must not hold the run
        self.rec.disconnect()
