"""The runner: tick the tree at a fixed rate on the world's one clock.

Each tick the runner writes what the robot perceives to the blackboard, ticks
the tree once, records a trajectory row, checks whether the run is over and
lets the world run until the next tick. In simulation the world jumps its
clock; on hardware it waits. The runner itself never sleeps and never reads
the wall clock except to report how long the run took.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import py_trees

from .behaviour import WRITE, RunContext
from .blackboard import clear_namespace, new_namespace
from .errors import BtSeekError
from .filters import MovingAverage
from .record import RunRecord
from .registry import Registry, registry as default_registry
from .sensor import Sensor
from .treefile import BuiltTree, TreeFile, build_tree
from .recording import TickView
from .world import RANGE_DIRECTIONS, World, WorldFault

Status = py_trees.common.Status


@dataclass
class Progress:
    t: float
    max_time: float
    ticks: int
    distance: float | None
    action: str


@dataclass
class RunResult:
    summary: dict[str, Any]
    record_dir: Path | None
    events: list[tuple[float, str, str]] = field(default_factory=list)


def _colour_map(values: Any) -> Any:
    """A field as an RGB image, dark blue (weak) to yellow (strong), on a log scale when it spans decades."""
    import numpy as np

    v = np.asarray(values, dtype=float)
    if np.all(v > 0) and v.max() / max(v.min(), 1e-12) > 100:
        v = np.log(v)
    lo, hi = np.nanmin(v), np.nanmax(v)
    f = (v - lo) / (hi - lo) if hi > lo else np.zeros_like(v)
    stops = np.array([[20, 30, 90], [40, 120, 160], [120, 190, 90], [250, 230, 60]], dtype=float)
    pos = f * (len(stops) - 1)
    i = np.clip(pos.astype(int), 0, len(stops) - 2)
    w = (pos - i)[..., None]
    return (stops[i] * (1 - w) + stops[i + 1] * w).astype(np.uint8)


def make_sensor(tf: TreeFile, reg: Registry | None = None) -> Sensor:
    """The tree file's sensor, with its options checked."""
    reg = reg or default_registry()
    try:
        cls = reg.load("sensor", tf.sensor.name)
    except BtSeekError as exc:
        raise exc.located(tf.path, tf.sensor.line, tf.sensor.col) from None
    return cls(tf.sensor.options.read(cls.params))


def make_world(tf: TreeFile, reg: Registry | None = None, sensor: Sensor | None = None) -> World:
    """The tree file's world, carrying ``sensor`` (default: the tree file's own)."""
    reg = reg or default_registry()
    sensor = sensor if sensor is not None else make_sensor(tf, reg)
    try:
        cls = reg.load("world", tf.world.name)
    except BtSeekError as exc:
        raise exc.located(tf.path, tf.world.line, tf.world.col) from None
    options = tf.world.options.read(cls.params)
    try:
        return cls(options=options, scenario=tf.scenario, sensor=sensor, seed=tf.run["seed"])
    except BtSeekError as exc:
        raise exc.located(tf.path, tf.scenario.line) from None


class RunFault(WorldFault):
    """A run that a :class:`WorldFault` ended; carries the result (the record is complete)."""

    def __init__(self, message: str, result: "RunResult") -> None:
        super().__init__(message)
        self.result = result


class Runner:
    """One run of a tree file in a world.

    Args:
        tf: the loaded tree file (with overrides applied).
        reg: where plugins come from (the installed entry points by default).
        record_dir: where to write the run record, or ``None`` for no record.
        progress: called about once per simulated second.
    """

    def __init__(
        self,
        tf: TreeFile,
        reg: Registry | None = None,
        record_dir: Path | None = None,
        progress: Callable[[Progress], None] | None = None,
        force: bool = False,
    ) -> None:
        self.tf = tf
        self.reg = reg or default_registry()
        self.record_dir = record_dir
        self.progress = progress
        self.force = force
        # everything that can be wrong with the input fails here, before anything is written
        self.sensor = make_sensor(tf, self.reg)
        self.built: BuiltTree = build_tree(tf, self.reg)
        self.world = make_world(tf, self.reg, self.sensor)
        self.recorder: Any = None
        self.rrd: Path | None = None
        self.spawn_viewer = False
        self.picture = False  # draw summary.png into the record

    def record_rerun(self, rrd: Path | None, spawn: bool = False) -> None:
        """Also write the run to a Rerun recording (``rrd``) and/or a live viewer (``spawn``)."""
        self.rrd, self.spawn_viewer = rrd, spawn

    def _start_recorder(self) -> Any:
        from .recording import RerunRecorder

        threshold = next((n.p.obst_threshold for n in self.built.root.iterate()
                          if hasattr(n, "p") and hasattr(n.p, "obst_threshold")), None)
        field = self.world.field_map()
        image = None
        if field is not None:
            values, extent = field
            image = (_colour_map(values), extent)
        return RerunRecorder(self.built.root, self.world.static_scene(), image, self.sensor.units, threshold,
                             self.rrd, spawn=self.spawn_viewer, name=self.tf.name,
                             recording_id=f"{self.tf.name}-seed{self.tf.run['seed']}")

    _stop_requested = False
    _old_sigint: Any = None

    def _catch_sigint(self) -> None:
        """The first Ctrl-C (or SIGTERM) asks the run to stop at the next tick; a second one interrupts at once."""
        import signal
        import threading

        if threading.current_thread() is not threading.main_thread():
            return

        def handler(signum: int, frame: Any) -> None:
            if self._stop_requested:
                raise KeyboardInterrupt
            self._stop_requested = True

        self._old_sigint = signal.signal(signal.SIGINT, handler)
        self._old_sigterm = signal.signal(signal.SIGTERM, handler)

    def _restore_sigint(self) -> None:
        import signal

        if self._old_sigint is not None:
            signal.signal(signal.SIGINT, self._old_sigint)
            signal.signal(signal.SIGTERM, self._old_sigterm)
            self._old_sigint = None

    def run(self, catch_sigint: bool = True) -> RunResult:
        """Run to the end. With ``catch_sigint``, a first Ctrl-C ends the run cleanly at the next tick."""
        tf, world = self.tf, self.world
        self._stop_requested = False
        if catch_sigint:
            self._catch_sigint()
        namespace = new_namespace()
        ctx = RunContext(world=world, clock=world.clock, namespace=namespace, seed=tf.run["seed"])
        tree = py_trees.trees.BehaviourTree(self.built.root)
        record = RunRecord(self.record_dir, force=self.force) if self.record_dir is not None else None
        wall0 = time.perf_counter()  # reporting only; the run reads world.clock
        outcome = "timeout"
        interrupted = False
        fault: str | None = None
        t_origin = 0.0  # the world clock's reading at the first tick: run times count from it
        recorder = None
        declared_at: dict[str, Any] | None = None
        t, tick, path_length, start_distance = 0.0, 0, 0.0, None
        try:
            tree.setup(context=ctx)
            bb = py_trees.blackboard.Client(name="runner", namespace=namespace)
            for key in ("t", "signal", "signal_filtered", "signal_seq", "ranges", "pose", "flying",
                        "signal_prev", "declared"):
                bb.register_key(key, access=WRITE)
            bb.signal_prev = None
            bb.declared = False
            # The perception keys are written every tick straight into the namespace's storage: the
            # keys are registered above (so py_trees' tooling sees the writer), and this skips the
            # client's per-write bookkeeping, which otherwise costs a fifth of a tick.
            storage = py_trees.blackboard.Blackboard.storage
            k_t, k_sig, k_filt, k_seq, k_rng, k_pose, k_fly = (
                f"{namespace}/{k}" for k in ("t", "signal", "signal_filtered", "signal_seq", "ranges", "pose",
                                             "flying"))
            k_prev = f"{namespace}/signal_prev"
            root = self.built.root
            if record is not None:
                record.copy_tree_file(tf.path)
                record.write_json("scene.json", world.static_scene())
                world.record_flight(self.record_dir / "flight")
            recorder = self._start_recorder() if (self.rrd is not None or self.spawn_viewer) else None
            nodes = list(self.built.root.iterate()) if recorder is not None else []
            filt = MovingAverage(self.built.core["window"])
            period_ns = round(1e9 / tf.run["tick_hz"])
            max_time = tf.run["max_time"]
            truth0 = world.ground_truth()
            start_distance = truth0.distance_to_source if truth0 else None
            pose0 = world.pose()
            last_xy = (truth0.x, truth0.y) if truth0 else (pose0.x, pose0.y)
            path_length = 0.0
            last_seq = -1
            seen_events = 0
            tick = 0
            next_progress = 0.0
            has_flown = False
            # the run's time starts now: a hardware world's clock has been running since it connected
            t_origin = world.clock.now()
            while True:
                if self._stop_requested:  # Ctrl-C, taken between ticks so the record stays whole
                    raise KeyboardInterrupt
                t = tick * period_ns * 1e-9
                sample = world.signal()
                if sample is not None and sample.seq != last_seq:
                    last_seq = sample.seq
                    filt.push(sample.value)
                pose = world.pose()
                ranges = world.ranges()
                storage[k_t] = t
                storage[k_sig] = sample.value if sample is not None else None
                storage[k_filt] = filt.value
                storage[k_seq] = last_seq
                storage[k_rng] = ranges
                storage[k_pose] = pose
                storage[k_fly] = world.flying
                root.tick_once()
                truth = world.ground_truth()
                xy = (truth.x, truth.y) if truth is not None else (pose.x, pose.y)  # no truth: the estimate
                path_length += math.hypot(xy[0] - last_xy[0], xy[1] - last_xy[1])
                last_xy = xy
                tip = root.tip()
                action = (getattr(tip, "action", None) or "") if tip is not None else ""
                world.observe(t, action)
                for ev_t, kind, _detail in ctx.events[seen_events:]:
                    if kind == "declared" and declared_at is None:
                        declared_at = {"t": ev_t - t_origin, "distance": truth.distance_to_source if truth else None,
                                       "success_radius": truth.success_radius if truth else None}
                if record is not None:
                    record.row((
                        tick, t, pose.x, pose.y, pose.z, pose.yaw, storage[k_sig], filt.value, storage.get(k_prev),
                        *(ranges.get(d) for d in RANGE_DIRECTIONS), action,
                        tip.name if tip is not None else "",
                        truth.x if truth else None, truth.y if truth else None,
                        truth.distance_to_source if truth else None, truth.collisions if truth else None,
                    ))
                if recorder is not None:
                    recorder.tick(TickView(
                        tick, t, pose.x, pose.y, pose.yaw, ranges, storage[k_sig], filt.value, storage.get(k_prev),
                        action, tip.name if tip is not None else "", tip.feedback_message if tip is not None else "",
                        (truth.x, truth.y) if truth else None, truth.distance_to_source if truth else None,
                        truth.collisions if truth else None, [n.status for n in nodes]))
                    for ev_t, kind, detail in ctx.events[seen_events:]:
                        recorder.event(ev_t - t_origin, tick, f"{kind}: {detail}",
                                       "WARN" if kind == "declared" else "INFO")
                seen_events = len(ctx.events)
                tick += 1
                if world.flying:
                    has_flown = True
                if self.progress is not None and t >= next_progress:
                    next_progress += 1.0
                    self.progress(Progress(t, max_time, tick, truth.distance_to_source if truth else None,
                                           action))
                if declared_at is not None and world.landed:
                    outcome = "declared"
                    break
                if has_flown and world.landed:
                    outcome = "landed"
                    break
                if t >= max_time:
                    outcome = "timeout"
                    break
                world.advance(t_origin + (tick * period_ns) * 1e-9)
        except KeyboardInterrupt:
            outcome, interrupted = "interrupted", True
        except WorldFault as exc:
            outcome, fault = "fault", str(exc)
        finally:
            self._restore_sigint()
            try:
                tree.shutdown()
                if recorder is not None:
                    recorder.close()
            finally:
                world.close()
                clear_namespace(namespace)
                if record is not None:
                    record.close()
        wall = time.perf_counter() - wall0
        truth = world.ground_truth()
        judged = bool(declared_at) and declared_at["distance"] is not None  # a world without truth cannot judge
        found = judged and declared_at["distance"] <= declared_at["success_radius"]
        if fault is not None:
            final = "fault"
        elif found:
            final = "found"
        elif declared_at:
            final = "false_declaration" if judged else "declared"
        else:
            final = outcome
        summary = {
            "found": found,
            "outcome": final,
            "fault": fault,
            "false_declaration": judged and not found,
            "declared_time_s": declared_at["t"] if declared_at else None,
            "declared_distance_m": declared_at["distance"] if declared_at else None,
            "sim_time_s": t,
            "wall_time_s": wall,
            "real_time_factor": t / wall if wall > 0 else None,
            "ticks": tick,
            "seed": tf.run["seed"],
            "path_length_m": path_length,
            "collisions": truth.collisions if truth else None,
            "start_distance_m": start_distance,
            "final_distance_m": truth.distance_to_source if truth else None,
            "success_radius_m": truth.success_radius if truth else None,
            "tree": tf.path,
            "tree_name": tf.name,
            "world": tf.world.name,
            "sensor": tf.sensor.name,
            "sensor_units": self.sensor.units,
            "tick_hz": tf.run["tick_hz"],
            "max_time_s": tf.run["max_time"],
            "overrides": {k: v for k, v in tf.overrides.items()},
            "events": [{"t": e[0] - t_origin, "kind": e[1], "detail": e[2]} for e in ctx.events],
        }
        if record is not None:
            record.write_json("summary.json", summary)
            if self.picture:
                from .figure import summary_figure

                field = self.world.field_map()
                summary_figure(self.record_dir, field)
        if interrupted:
            raise KeyboardInterrupt
        if fault is not None:
            raise RunFault(fault, RunResult(summary, self.record_dir, list(ctx.events)))
        return RunResult(summary, self.record_dir, list(ctx.events))
