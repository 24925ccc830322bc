"""The runner: tick the tree at a fixed rate on the world's one clock.

Each tick is a pipeline: the world's readings become a perception (one function,
:class:`~bt_seek.run.perception.Perceiver`), the perception goes on the blackboard, the
tree ticks once, and the observers see what happened (:mod:`bt_seek.run.observers`: the
record, the Rerun recording, progress, the declaration, the path). Then the world runs
until the next tick: a simulation jumps its clock, hardware waits. The runner never
sleeps and reads the wall clock only to report how long the run took.

The run ends when the source has been declared and the robot has landed, when the
tree's root returns SUCCESS or FAILURE (the runner then stops the robot at once and
lands it: the root's end is the mission's end), when the robot lands by itself, at
``max_time``, on a :class:`~bt_seek.WorldFault`, on Ctrl-C or SIGTERM, or on an
exception in a behaviour. Whatever ends it, the world is closed (on hardware: landed),
and every observer gets the summary, so the record is complete.
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import py_trees

from .. import __version__
from ..contracts.behaviour import RunContext
from ..blackboard import clear_namespace, new_namespace
from ..outcomes import LANDING_LIMIT_S
from ..errors import BtSeekError, PluginError, RunFault, WorldFault
from .observers import (ActivityMeter, DeclarationTracker, Observer, PathMeter, Progress, ProgressObserver, RunStart, TickView,
                        judge)
from .perception import Board, Perceiver
from ..tree.factory import make_sensor, make_world
from ..contracts.registry import Registry, registry as default_registry
from ..tree.builder import BuiltTree, build_tree
from ..engines.compiled import decision_nodes
from ..tree.treefile import TreeFile
from ..contracts.world import World

__all__ = ["Progress", "RunFault", "RunResult", "Runner", "make_sensor", "make_world"]

_ENDED = (py_trees.common.Status.SUCCESS, py_trees.common.Status.FAILURE)


class _Decisions:
    """Tells which decision the tree made at a tick: the first decision leaf that started during it."""

    def __init__(self, root: py_trees.behaviour.Behaviour) -> None:
        self.nodes = decision_nodes(root)
        self._starts = [n.starts for n in self.nodes]

    def made(self) -> str | None:
        """The decision kind started since the last call, if any (the first in tree order)."""
        kind = None
        for i, node in enumerate(self.nodes):
            if node.starts != self._starts[i]:
                self._starts[i] = node.starts
                kind = kind or node.decision
        return kind
#: The engines a run can tick its tree on: py_trees (the reference), or the tree's C (float, as the drone
#: runs it; double, the reference's precision).
ENGINES = ("reference", "c", "c-double")
_BY_CODE = (py_trees.common.Status.INVALID, py_trees.common.Status.RUNNING, py_trees.common.Status.SUCCESS,
            py_trees.common.Status.FAILURE)


class _ReferenceTree:
    """The tree as py_trees ticks it: what the loops ask of a tree, on the reference engine."""

    def __init__(self, root: py_trees.behaviour.Behaviour, board: Board) -> None:
        self.root, self.board = root, board
        self.decisions = _Decisions(root)
        self._tip: Any = None

    def sense(self, perception: Any) -> None:
        """Put a tick's perception where the tree reads it."""
        self.board.write(perception)

    def tick(self) -> py_trees.common.Status:
        self.root.tick_once()
        self._tip = self.root.tip()
        return self.root.status

    def restart(self) -> None:
        """A fresh decision: every node back to INVALID (the replay's)."""
        self.root.stop(py_trees.common.Status.INVALID)

    def tip(self) -> tuple[str, str, str] | None:
        """The last tick's tip: its name, action and feedback."""
        tip = self._tip
        if tip is None:
            return None
        return tip.name, getattr(tip, "action", None) or "", tip.feedback_message

    def made(self) -> str | None:
        return self.decisions.made()

    @property
    def signal_prev(self) -> float | None:
        return self.board.signal_prev


class _OnboardTree:
    """The tree on the robot (:meth:`World.tree_on_board`): the runner watches its ticks instead of making them.

    The first tick uploads the tree's parameters and starts it; each tick then reads what the app logged (its
    action, its decisions, how its run ended) and reports it as a tick of the tree, with the tree's own names
    (the codes are the export's, from the same tree file). Nothing it does moves the robot."""

    #: the app's btseek.end codes (bt_seek_flight.h) that are the robot's fail-safes, not the tree's end
    FAULTS = {4: "btseek.run was set to 0", 5: "the sensor went silent", 6: "the battery is low", 7: "max_time"}

    def __init__(self, board: Any, manifest: dict[str, Any], params: dict[str, float], seed: int,
                 ctx: RunContext) -> None:
        self.board, self.params, self.seed, self.ctx = board, params, seed, ctx
        self.actions, self.kinds = manifest["actions"], manifest["decisions"]
        self.started = False
        self._seen = 0
        self._made: str | None = None
        self._tip: tuple[str, str, str] | None = None

    def sense(self, perception: Any) -> None:
        """The robot perceives for itself."""

    def tick(self) -> py_trees.common.Status:
        if not self.started:
            self.board.start(self.params, self.seed)
            self.started = True
        v = self.board.view()
        action = v.get("action", -1)
        self._tip = ("on board", self.actions[action], "") if 0 <= action < len(self.actions) else None
        count = v.get("decisions", 0)
        if count > self._seen:
            self._seen = count
            decision = v.get("decision", -1)
            self._made = self.kinds[decision] if 0 <= decision < len(self.kinds) else None
        end = v.get("end", 0)
        if (self._made == "declare" or end == 1) and self.ctx.declaration is None:  # declared (end 1: landed since)
            self.ctx.declare_source("on board")
        if end in self.FAULTS and v.get("phase") in (2, 3):
            raise WorldFault(f"on board: the app ended the run: {self.FAULTS[end]}")
        if end in (2, 3):  # the root's SUCCESS or FAILURE
            return _BY_CODE[end]
        return py_trees.common.Status.RUNNING

    def restart(self) -> None:
        raise BtSeekError("a tree on board cannot be replayed decision by decision")

    def tip(self) -> tuple[str, str, str] | None:
        return self._tip

    def made(self) -> str | None:
        made, self._made = self._made, None
        return made

    @property
    def signal_prev(self) -> float | None:
        return None


class _CTree:
    """The tree's C (``--engine c``), ticked through ctypes; its commands are replayed on the world in
    the order the tree gave them, as the reference's behaviours call the world. After each tick the C's
    node statuses are copied onto the py_trees nodes (pre-order, the compiled program's order), so what
    watches the tree (Groot2, btview's log, Rerun) sees the C's tree."""

    def __init__(self, lib: Any, seed: int, world: World, ctx: RunContext,
                 root: py_trees.behaviour.Behaviour | None = None, drone: int = 0) -> None:
        from ..contracts.behaviour import Command

        def preorder(node: py_trees.behaviour.Behaviour) -> list[py_trees.behaviour.Behaviour]:
            return [node] + [n for c in node.children for n in preorder(c)]

        self.nodes = preorder(root) if root is not None else []
        self.state = lib.new_state(seed, drone)
        self.manifest = lib.manifest
        self.names = [n["name"] for n in self.manifest["nodes"]]
        self.command, self.ctx = Command(world), ctx
        self._seq = -1
        self._tip: tuple[str, str, str] | None = None
        self._decision: str | None = None

    def sense(self, p: Any) -> None:
        new = p.seq != self._seq
        self._seq = p.seq
        self.state.set_inputs(p.t, p.signal, new, p.ranges, p.pose, p.flying, p.landed, p.battery)
        self.state.sense()

    def tick(self) -> py_trees.common.Status:
        from ..engines.c.host import apply_ops

        code = self.state.decide()
        apply_ops(self.state.ops(), self.command, self.ctx, self.names)
        cmd = self.state.command
        for node, status in zip(self.nodes, self.state.statuses()):
            node.status = _BY_CODE[status]
        actions, decisions = self.manifest["actions"], self.manifest["decisions"]
        self._tip = None if cmd.tip < 0 else (self.names[cmd.tip], actions[cmd.action] if cmd.action >= 0 else "", "")
        self._decision = decisions[cmd.decision] if cmd.decision >= 0 else None
        return _BY_CODE[code]

    def restart(self) -> None:
        self.state.halt()

    def tip(self) -> tuple[str, str, str] | None:
        return self._tip

    def made(self) -> str | None:
        made, self._decision = self._decision, None
        return made

    @property
    def signal_prev(self) -> float | None:
        v = self.state.pc.signal_prev
        return None if v != v else float(v)


@dataclass
class RunResult:
    """What a finished run gives back.

    Attributes:
        summary: the run's summary (the content of ``summary.json``).
        record_dir: its record folder, ``None`` when it kept none.
        events: what behaviours reported, (clock time, kind, detail).
        trajectory: with ``Runner(..., keep_trajectory=True)``, one dict per tick with the columns of
            ``trajectory.csv`` (:data:`bt_seek.run.record.TRAJECTORY_COLUMNS`) as numbers; else ``None``.
    """

    summary: dict[str, Any]
    record_dir: Path | None
    events: list[tuple[float, str, str]] = field(default_factory=list)
    trajectory: list[dict[str, Any]] | None = None


class _StopSignals:
    """The first Ctrl-C (or SIGTERM) asks the run to stop at the next tick; a second one interrupts at once.

    Only the main thread can take signals, and only when ``catch`` is set (a sweep handles them itself);
    otherwise this does nothing."""

    def __init__(self, catch: bool = True) -> None:
        self.catch = catch
        self.requested = False
        self.patient = False  # set once the loop is over: every signal then waits for the record to be whole
        self._old: dict[int, Any] = {}

    def __enter__(self) -> _StopSignals:
        if self.catch and threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handler)
        return self

    def _handler(self, signum: int, frame: Any) -> None:
        if self.requested and not self.patient:
            raise KeyboardInterrupt
        self.requested = True

    def __exit__(self, *exc: Any) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)
        self._old = {}


@dataclass
class _Member:
    """One drone's part of the loop: its world (for a swarm's drones past the first, the arena's view of it), its
    context, blackboard and tree, its perception, and how its flight is ending. A one-drone run has one."""

    k: int
    world: World
    ctx: RunContext
    board: Board | None = None
    tree: Any = None  # what the loops tick: _ReferenceTree, _CTree or _OnboardTree
    bt: Any = None  # the py_trees BehaviourTree around the root (set up and shut down with the run)
    perceiver: Perceiver | None = None
    perception: Any = None
    tip: tuple[str, str, str] | None = None
    status: py_trees.common.Status = py_trees.common.Status.INVALID
    events_shown: int = 0  # how many of ctx.events the observers have seen
    root_status: str | None = None  # the root's status when it ended the mission
    landing_since: float | None = None
    root_ended_in_air: bool = False  # the root ended with the drone airborne and nothing declared
    has_flown: bool = False
    end: str | None = None  # why this drone's flight ended
    team_landing: bool = False  # a swarm's drone landing because another declared the source


class _Team:
    """A swarm's radio in the loop: after every tick each drone broadcasts what its behaviours share (one packet,
    :func:`bt_seek.radio.encode`), and before the next each drone's ``team`` is what reached it (the latest packet
    from each other drone, and how old it is)."""

    def __init__(self, radio: Any, members: list[_Member], shares: tuple[str, ...]) -> None:
        self.radio, self.members, self.shares = radio, members, shares
        self.heard: list[dict[int, tuple[float, dict[str, float]]]] = [{} for _ in members]

    def broadcast(self, t: float) -> None:
        """Every drone still flying sends its shares (nothing when the tree shares nothing)."""
        if not self.shares:
            return
        from ..radio import encode

        storage = py_trees.blackboard.Blackboard.storage
        positions = [(p.pose.x, p.pose.y) for p in (m.perception for m in self.members)]
        for m in self.members:
            if m.end is not None:
                continue
            if isinstance(m.tree, _CTree):  # the tree's C packs its own shares (bt_seek_share), as the drone's app
                self.radio.send(t, m.k, m.tree.state.share(), positions)
                continue
            ns = m.ctx.namespace
            values = {k: _number(storage.get(f"{ns}/{k}")) for k in self.shares}
            self.radio.send(t, m.k, encode(m.k, self.shares, values), positions)

    def deliver(self, t: float) -> None:
        """Each drone's ``team``: the latest packet that reached it from each other drone, with its age."""
        from ..radio import decode

        for packet in self.radio.receive(t):
            got = decode(packet.payload, self.shares)
            if got is not None:  # a packet that is not one of these shares' is dropped, as a drone would
                self.heard[packet.receiver][got[0]] = (packet.sent_t, got[1])
            tree = self.members[packet.receiver].tree
            if isinstance(tree, _CTree):  # the tree's C hears the packet itself (bt_seek_hear), as the drone's app
                tree.state.hear(packet.sent_t, packet.payload)
        for m, heard in zip(self.members, self.heard):
            m.board.write_team({k: {**values, "age_s": t - sent} for k, (sent, values) in sorted(heard.items())})

    def take_log(self) -> tuple[tuple[float, int, int, str, int], ...]:
        """The packets' fates since the last call: (sent_t, sender, receiver, outcome, bytes)."""
        return tuple(self.radio.take_log())


def _number(value: Any) -> float | None:
    """A blackboard value as a number to send, or None (not a number: not sent)."""
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def _drone0(name: str) -> property:
    """A field of the loop that is drone 0's (the one drone of a one-drone run)."""

    def get(loop: "_Loop") -> Any:
        return getattr(loop.members[0], name)

    def put(loop: "_Loop", value: Any) -> None:
        setattr(loop.members[0], name, value)

    return property(get, put)


@dataclass
class _Loop:
    """The state of one run's loop, in one place: what the loop shares with the observers and the
    summary (the observers, the clock's origin, the stop signals), every drone's part of it
    (:class:`_Member`; ``ctx``, ``board``, ``tree`` and the landing fields are drone 0's), and what it has
    found so far."""

    observers: list[Observer]
    signals: _StopSignals
    members: list[_Member] = field(default_factory=list)
    t_origin: float = 0.0
    tick: int = 0
    t: float = 0.0
    end: str | None = None  # why the loop stopped
    detail: str | None = None  # the fault's or the error's message
    error: BaseException | None = None
    radio: Any = None  # a swarm's _Team (the radio and what each drone last heard); None for one drone

    ctx = _drone0("ctx")
    board = _drone0("board")
    tree = _drone0("tree")
    events_shown = _drone0("events_shown")
    root_status = _drone0("root_status")
    landing_since = _drone0("landing_since")
    root_ended_in_air = _drone0("root_ended_in_air")
    has_flown = _drone0("has_flown")


def _last_frame_in(exc: BaseException, owner: Any) -> str:
    """`` at FILE:LINE``: the innermost frame of ``exc``'s traceback in the package that defines ``owner`` (the
    plugin's own code, however deep it called), or ``""`` when there is none."""
    import sys

    from ..contracts.sensor import shown_path

    module = sys.modules.get(getattr(owner, "__module__", ""), None)
    file = getattr(module, "__file__", None)
    if not file:
        return ""
    top = Path(file).resolve().parent  # the plugin's package (or the folder of a one-module plugin)
    found = ""
    tb = exc.__traceback__
    while tb is not None:
        name = tb.tb_frame.f_code.co_filename
        try:
            inside = Path(name).resolve().is_relative_to(top) if not name.startswith("<") else False
        except OSError:
            inside = False
        if inside:
            found = f" at {shown_path(name)}:{tb.tb_lineno}"
        tb = tb.tb_next
    return found


class Runner:
    """One run of a tree file in a world.

    Everything that can be wrong with the input fails in the constructor, before
    anything is written.

    Args:
        tf: the loaded tree file (with overrides applied).
        reg: where plugins come from (the installed entry points by default).
        record_dir: where to write the run record, or ``None`` for no record.
        progress: called about once per simulated second.
        force: replace a record already in ``record_dir``.
        observers: more observers of the run (see :mod:`bt_seek.run.observers`).
        keep_trajectory: keep every tick's row in memory, as :attr:`RunResult.trajectory` (a record
            folder is not needed for it).
    """

    def __init__(
        self,
        tf: TreeFile,
        reg: Registry | None = None,
        record_dir: Path | None = None,
        progress: Callable[[Progress], None] | None = None,
        force: bool = False,
        observers: list[Observer] | None = None,
        keep_trajectory: bool = False,
        engine: str = "reference",
    ) -> None:
        self.tf = tf
        self.reg = reg or default_registry()
        self.record_dir = record_dir
        self.progress = progress
        self.force = force
        self.observers: list[Observer] = list(observers or [])
        self.keep_trajectory = keep_trajectory
        self.sensor = make_sensor(tf, self.reg)
        self.built: BuiltTree = build_tree(tf, self.reg)
        self.world = make_world(tf, self.reg, self.sensor)
        self.rrd: Path | None = None
        self.spawn_viewer = False
        self.picture = False  # draw summary.png into the record
        self._behaviour_names = {type(n): self.reg.name_of("behaviour", type(n)) or type(n).__name__
                                 for n in self.built.root.iterate()}
        if engine not in ENGINES:
            raise BtSeekError(f"unknown engine '{engine}'", choices=list(ENGINES), wrong=engine)
        self.engine = engine
        self._clib = self._load_c() if engine != "reference" else None

    def _load_c(self) -> Any:
        """The tree's C, built and loaded (``--engine c``); refused, naming the node, where a node has no C form."""
        from ..engines.c.host import load
        from ..engines.compiled import compile_tree
        from ..errors import NotCompilable

        try:
            program = compile_tree(self.built.root, "c")
            return load(program, self.tf.name, self.built.core["window"], self.built.followers,
                        "double" if self.engine == "c-double" else "float", self.tf.run["tick_hz"])
        except NotCompilable as exc:
            raise BtSeekError(f"{self.tf.path}: --engine {self.engine}: {exc}") from None

    def _onboard_tree(self, board: Any, ctx: RunContext) -> _OnboardTree:
        """The watcher of a tree the robot runs itself, with the export's codes and the tree's parameters."""
        from ..engines.c.export import param_defaults, tree_sources

        sources, _, program = tree_sources(self.tf, self.reg)
        import json

        self.engine = "onboard"
        return _OnboardTree(board, json.loads(sources["bt_seek_tree.json"]), param_defaults(sources, program),
                            self.tf.run["seed"], ctx)

    def record_rerun(self, rrd: Path | None, spawn: bool = False) -> None:
        """Also write the run to a Rerun recording (``rrd``) and/or a live viewer (``spawn``)."""
        self.rrd, self.spawn_viewer = rrd, spawn

    def _pipeline(self) -> tuple[DeclarationTracker, ActivityMeter, list[Observer]]:
        """The observers of this run: the trackers the summary needs, then the optional ones."""
        declared, path = DeclarationTracker(), PathMeter()
        activity = ActivityMeter(path)
        observers: list[Observer] = [declared, path, activity]
        if self.progress is not None:
            observers.append(ProgressObserver(self.progress))
        if self.record_dir is not None:  # first: it makes the folder the others may write into
            from .record import RecordObserver

            extras: list[Observer] = []
            if self.picture:
                from .picture import SummaryPicture

                extras.append(SummaryPicture(self.record_dir))
            observers.append(RecordObserver(self.record_dir, force=self.force, extras=extras))
        if self.rrd is not None or self.spawn_viewer:
            from .rerun_stream import RerunRecorder

            observers.append(RerunRecorder(self.rrd, spawn=self.spawn_viewer))
        self._kept = None
        if self.keep_trajectory:
            from .record import TrajectoryKeeper

            self._kept = TrajectoryKeeper()
            observers.append(self._kept)
        return declared, activity, observers + self.observers

    def run(self, catch_sigint: bool = True) -> RunResult:
        """Run to the end. With ``catch_sigint``, a first Ctrl-C ends the run cleanly at the next tick.

        Raises:
            KeyboardInterrupt: after an interrupted run (its record is complete).
            RunFault: after a world fault (likewise; it carries the result).
            Exception: whatever a behaviour raised, once the record is complete.
        """
        tf, world = self.tf, self.world
        declared, activity, observers = self._pipeline()
        views = self._drones()
        namespaces = [new_namespace() for _ in views]
        members = [_Member(k, view, RunContext(world=view, clock=world.clock, namespace=ns, seed=tf.run["seed"],
                                               drone=k))
                   for k, (view, ns) in enumerate(zip(views, namespaces))]
        ctx = members[0].ctx
        loop = _Loop(observers, _StopSignals(catch_sigint), members)
        wall0 = time.perf_counter()  # reporting only (the run reads world.clock); reset when the loop starts
        start = RunStart(tf, self.built.root, world, self.sensor, self.record_dir, world.ground_truth())
        with loop.signals:  # until the record is whole: a signal after the loop still lets it finish
            try:
                for m in members:
                    root = self.built.root if m.k == 0 else build_tree(tf, self.reg).root
                    m.bt = py_trees.trees.BehaviourTree(root)
                    m.bt.setup(context=m.ctx)
                    m.board = Board(m.ctx.namespace)
                    board = m.world.tree_on_board()
                    if board is not None:
                        m.tree = self._onboard_tree(board, m.ctx)
                    elif self._clib is not None:
                        m.tree = _CTree(self._clib, tf.run["seed"], m.world, m.ctx, root, m.k)
                    else:
                        m.tree = _ReferenceTree(root, m.board)
                # on board, the drones' apps talk over their own radio (bt_seek_flight.c): the runner carries nothing
                loop.radio = self._radio(members) if members[0].world.tree_on_board() is None else None
                for obs in observers:
                    obs.on_start(start)
                # the run's time starts now: a hardware world's clock has been running since it connected
                loop.t_origin = world.clock.now()
                declared.origin(loop.t_origin)
                wall0 = time.perf_counter()  # wall_time_s is the loop's: not the recorder's set-up or imports
                points = world.decision_points()
                if points is None:  # driven by the clock: simulations and robots
                    self._clock_loop(loop)
                else:  # driven by a log, decision point by decision point
                    self._replay_loop(loop, points)
            except KeyboardInterrupt:
                loop.end = "interrupted"
            except WorldFault as exc:
                loop.end, loop.detail = "fault", str(exc)
            except Exception as exc:  # noqa: BLE001 - a plugin's bug still ends the run safely, landed and recorded
                self._ended_by(loop, exc)
                self._land_after_fault(loop)
            finally:
                loop.signals.patient = True  # from here a signal waits for the record (summary, picture) to be whole
                try:
                    for m in members:
                        if m.bt is not None:
                            m.bt.shutdown()
                finally:
                    world.close()
                    for ns in namespaces:
                        clear_namespace(ns)
            summary = self._summary(loop, declared, activity, start, time.perf_counter() - wall0)
            for obs in observers:
                obs.on_end(summary)
        events = sorted((e for m in members for e in m.ctx.events), key=lambda e: e[0]) if len(members) > 1 \
            else list(ctx.events)  # a swarm's: every drone's, in time order
        result = RunResult(summary, self.record_dir, events, self._kept.rows if self._kept is not None else None)
        if loop.end == "interrupted" or loop.signals.requested:  # a signal while the record was finished: it is whole
            raise KeyboardInterrupt
        if loop.end == "fault":
            raise RunFault(loop.detail or "fault", result)
        if loop.error is not None:
            raise loop.error
        return result

    def _drones(self) -> list[World]:
        """The run's drones: the world's ``drones()`` (a swarm's views, drone 0 the world itself), or the world."""
        views = list(getattr(self.world, "drones", lambda: [self.world])())
        if not views or views[0] is not self.world:
            raise PluginError(f"world '{self.tf.world.name}': drones() must give the world itself first, then the "
                              "other drones' views")
        if len(views) > 1 and self.world.decision_points() is not None:
            raise BtSeekError(f"{self.tf.path}: a swarm (scenario.drones: {len(views)}) is not replayed from a log: "
                              "a log is one drone's flight")
        aboard = [v.tree_on_board() is not None for v in views]
        if len(views) > 1 and any(aboard) and not all(aboard):
            raise PluginError(f"world '{self.tf.world.name}': a swarm's trees are all on board or none")
        return views

    def _clock_loop(self, loop: _Loop) -> None:
        """Tick every drone's tree at the tree file's rate on the world's clock until the run ends: each drone
        perceives, then each ticks (on what it perceived before any moved), then the observers see each, then
        each drone's flight is judged, then the world runs on to the next tick."""
        world, members = self.world, loop.members
        for m in members:
            m.perceiver = self._perceiver(m)
        period_ns = round(1e9 / self.tf.run["tick_hz"])
        while True:
            if loop.signals.requested:  # Ctrl-C, taken between ticks so the record stays whole
                raise KeyboardInterrupt
            loop.t = t = loop.tick * period_ns * 1e-9
            for m in members:
                m.perception = m.perceiver.sense(m.world, t)
                m.tree.sense(m.perception)
            if loop.radio is not None:
                loop.radio.deliver(t)
            for m in members:
                m.tip = None
                if m.landing_since is None and m.end is None:
                    m.status = m.tree.tick()
                    m.tip = m.tree.tip()
            if loop.radio is not None:
                loop.radio.broadcast(t)
            for m in members:
                landing = m.landing_since is not None
                action = "land" if landing else (m.tip[1] if m.tip is not None else "")
                m.world.observe(t, action)
                self._show(loop, m.perception, m.tip, action, m.tree.made(), landing, m)
            loop.tick += 1
            for m in members:
                m.has_flown = m.has_flown or m.world.flying
                if m.end is None:
                    m.end = self._end_of_tick(m, t)
            loop.end = self._team_end(loop, t)
            if loop.end is not None:
                return
            world.advance(loop.t_origin + (loop.tick * period_ns) * 1e-9)

    def _radio(self, members: list[_Member]) -> "_Team | None":
        """A swarm's radio (``scenario.radio``), carrying what the tree's behaviours share; None for one drone."""
        if len(members) == 1:
            return None
        from ..radio import Radio, RadioSettings, check_shares, tree_shares
        from ..rng import stream

        shares = tree_shares(self.built.root.iterate())
        try:
            check_shares(shares, "the tree's shares")
        except BtSeekError as exc:
            raise BtSeekError(f"{self.tf.path}: {exc}") from None
        section = self.tf.scenario.sub("radio") if "radio" in self.tf.scenario else None
        settings = RadioSettings.parse(section)
        return _Team(Radio(settings, len(members), stream(self.tf.run["seed"], "radio")), members, tuple(shares))

    def _team_end(self, loop: _Loop, t: float) -> str | None:
        """Why the run ends after this tick, or ``None``. One drone: its own end. A swarm: once one drone has
        declared and landed, the others land (a team declaration); the run ends when every drone's flight has,
        ``declared`` if one declared, else as drone 0's ended."""
        members = loop.members
        declared = any(m.end == "declared" for m in members)
        if declared:
            for m in members:
                if m.end is None and m.landing_since is None:
                    m.world.stop()
                    m.world.land(self.tf.run["land_velocity"])
                    m.landing_since, m.team_landing = t, True
        if any(m.end is None for m in members):
            return None
        return "declared" if declared else members[0].end

    def _perceiver(self, m: _Member | None = None) -> Perceiver:
        """A drone's perception step, with the guard against readings that are not numbers."""
        world = m.world if m is not None else self.world

        def bad(value: float, t: float) -> None:
            from ..contracts.sensor import code_location

            source = getattr(world, "reading_source", lambda: None)()  # a world written before the hook: none
            where = code_location(type(source).sample) if hasattr(source, "sample") else None
            raise PluginError(f"{self._who('sensor', self.tf.sensor.name)} gave a reading that is not a number "
                              f"({value!r}) at t = {t:.2f} s" + (f", from sample() at {where}" if where else "")
                              + "; a sensor that may drop samples declares may_drop_readings = True")

        return Perceiver(self.built.core["window"], self.sensor.may_drop_readings, bad)

    def _ended_by(self, loop: _Loop, exc: BaseException) -> None:
        """Set why the loop ended from the exception that ended it: a world's fault, a plugin's error (named,
        with the plugin's own file:line), or a bug of bt-seek's."""
        from ..errors import ReadingError

        if isinstance(exc, ReadingError):  # the reading judged by the contract: the sensor's, wherever it was read
            detail = f"{self._who('sensor', self.tf.sensor.name)} {exc}" + (
                f", from sample() at {exc.where}" if exc.where else "")
        elif isinstance(exc, PluginError):
            detail = str(exc)
        else:
            detail = self._blame(exc)
        if detail is None:
            loop.end, loop.detail, loop.error = "error", f"{type(exc).__name__}: {exc}", exc
            return
        loop.end, loop.detail = "plugin_error", detail
        loop.error = exc if type(exc) is PluginError else PluginError(detail)
        if loop.error is not exc:
            loop.error.__cause__ = exc

    def _land_after_fault(self, loop: _Loop) -> None:
        """After a plugin's error or a bug, bring the drone down at ``run.land_velocity`` with the tree no longer
        ticked, showing each tick to the observers, so the record ends on the ground. A hardware world's
        own fail-safe still lands it if this cannot (a world fault is left to it, as is a second error)."""
        if loop.end == "fault" or loop.board is None or loop.tree is None:
            return
        world = self.world
        try:
            if world.landed:
                return
            world.stop()
            world.land(self.tf.run["land_velocity"])
            period_ns = round(1e9 / self.tf.run["tick_hz"])
            perceiver = Perceiver(self.built.core["window"], True)  # whatever the sensor gives now is ignored
            since = loop.t
            while not world.landed and loop.t - since < LANDING_LIMIT_S and not loop.signals.requested:
                world.advance(loop.t_origin + (loop.tick * period_ns) * 1e-9)
                loop.t = loop.tick * period_ns * 1e-9
                perception = perceiver.sense(world, loop.t)
                self._show(loop, perception, None, "land", None, True)
        except (Exception, KeyboardInterrupt):  # noqa: BLE001 - the first error is the one reported; close() is the last resort
            return

    def _who(self, kind: str, name: str) -> str:
        """A plugin as messages name it: ``sensor 'voc' (bt-seek-voc 0.1.0)``."""
        prov = self.reg.provenance(kind, name)
        known = prov.get("distribution", "?") != "?"  # a plugin registered by hand has no distribution
        where = f" ({prov['distribution']} {prov['version']})" if known else ""
        return f"{kind} '{name}'{where}"

    def _blame(self, exc: BaseException) -> str | None:
        """The plugin an exception came from, as one line: the innermost frame of a plugin's object."""
        from ..contracts.behaviour import SeekBehaviour
        from ..contracts.sensor import FieldModel, Sensor

        culprit, owner = None, None
        tb = exc.__traceback__
        while tb is not None:
            me = tb.tb_frame.f_locals.get("self")
            if isinstance(me, SeekBehaviour):
                culprit = (self._who("behaviour", self._behaviour_names.get(type(me), type(me).__name__))
                           + f" at node '{me.name}'", tb.tb_frame.f_code.co_name)
            elif isinstance(me, (Sensor, FieldModel)):
                culprit = (self._who("sensor", self.tf.sensor.name), tb.tb_frame.f_code.co_name)
            elif isinstance(me, World):
                culprit = (self._who("world", self.tf.world.name), tb.tb_frame.f_code.co_name)
            else:
                tb = tb.tb_next
                continue
            owner = type(me)
            tb = tb.tb_next
        if culprit is None:
            return None
        where = _last_frame_in(exc, owner)
        return f"{culprit[0]} raised {type(exc).__name__} in {culprit[1]}(){where}: {exc}"

    def _plugins(self) -> dict[str, Any]:
        """Each plugin the run used, with its distribution and version (for summary.json)."""
        from ..contracts.behaviour import SeekBehaviour

        behaviours = sorted({self._behaviour_names[type(n)] for n in self.built.root.iterate()
                             if isinstance(n, SeekBehaviour)})
        return {"sensor": self.reg.provenance("sensor", self.tf.sensor.name),
                "world": self.reg.provenance("world", self.tf.world.name),
                "behaviours": {b: self.reg.provenance("behaviour", b) for b in behaviours}}

    def _show(self, loop: _Loop, perception: Any, tip: tuple[str, str, str] | None, action: str, decision: str | None,
              landing: bool, m: _Member | None = None) -> None:
        """Hand one drone's tick to the observers; ``tip`` is the tip's (name, action, feedback). Without ``m``
        (drone 0 of a loop that ticks one drone: the replay, a landing after a fault), it also counts the tick."""
        member = m if m is not None else loop.members[0]
        ctx = member.ctx
        events = tuple((e[0] - loop.t_origin, e[1], e[2]) for e in ctx.events[member.events_shown:])
        member.events_shown = len(ctx.events)
        packets = loop.radio.take_log() if loop.radio is not None and member.k == 0 else ()
        view = TickView(tick=loop.tick, t=perception.t, perception=perception, prev=member.tree.signal_prev,
                        action=action, node=tip[0] if tip is not None else "",
                        feedback=tip[2] if tip is not None else "", truth=member.world.ground_truth(),
                        events=events, declaration=ctx.declaration, landing=landing, decision=decision,
                        drone=member.k, packets=packets)
        for obs in loop.observers:
            obs.on_tick(view)
        if m is None:
            loop.tick += 1

    def _replay_loop(self, loop: _Loop, points: list[float]) -> None:
        """Drive the tree by a log, decision point by decision point.

        The world plays its recording back; perception is made at every tick of the usual grid
        and at every decision instant, so the filter sees every reading. At a decision instant the
        tree is halted and ticked afresh once: what it chooses is its decision, which the world
        compares with the recorded one. Between decisions the tree is not ticked: the world carries
        out the recorded decision, so the two timelines never drift apart.
        """
        world, tree = self.world, loop.tree
        perceiver = self._perceiver()
        period = 1.0 / self.tf.run["tick_hz"]
        end = min(world.replay_end(), self.tf.run["max_time"])
        grid = [k * period for k in range(int(end / period) + 1)]
        due: dict[float, list[int]] = {}
        for i, t in enumerate(points):  # several decisions may share an instant (a log whose clock froze)
            due.setdefault(t, []).append(i)
        for t in sorted(set(grid) | set(points)):
            if loop.signals.requested:
                raise KeyboardInterrupt
            world.advance(loop.t_origin + t)
            loop.t = t
            perception = perceiver.sense(world, t)
            tree.sense(perception)
            for index in due.get(t, [None]):
                tip, decision = None, None
                if index is not None:
                    tree.restart()  # a fresh decision, as the recorded robot made it
                    tree.tick()
                    tip = tree.tip()
                    decision = tree.made()
                    world.on_decision(index, t, decision or "")
                action = tip[1] if tip is not None else ""
                self._show(loop, perception, tip, action, decision, False)
            loop.has_flown = loop.has_flown or world.flying
        loop.end = "replayed"

    def _end_of_tick(self, m: _Member, t: float) -> str | None:
        """Why drone ``m``'s flight (a one-drone run's: the run) ends after this tick, or ``None`` to go on. Starts
        the landing when the root ends (its last status, ``m.status``)."""
        world, status = m.world, m.status
        if m.ctx.declaration is not None and world.landed:
            return "declared"
        if m.landing_since is None and status in _ENDED:
            m.root_status = status.name
            world.stop()  # the root's end is the mission's end: zero velocity at once, then down
            if world.landed:
                return f"tree_{status.name.lower()}"
            m.root_ended_in_air = m.ctx.declaration is None
            world.land(self.tf.run["land_velocity"])
            m.landing_since = t
            return None
        if m.landing_since is not None:
            if world.landed or t - m.landing_since >= LANDING_LIMIT_S:
                return "team_declared" if m.team_landing else f"tree_{(m.root_status or '').lower()}"
            return None
        if m.has_flown and world.landed:
            return world.landing_reason() or "landed"
        if t >= self.tf.run["max_time"]:
            return "timeout"
        return None

    def _team_summary(self, loop: _Loop, activity: ActivityMeter) -> dict[str, Any]:
        """A swarm's part of the summary: ``drones``, and ``team``, each drone's end, path, collisions, distance
        and declaration; the run's ``collisions`` are every drone's, ``final_distance_m`` the nearest drone's
        (``path_length_m`` is every drone's path already). Nothing for one drone."""
        members = loop.members
        if len(members) == 1:
            return {}
        team = []
        for m in members:
            truth = m.world.ground_truth()
            decl = m.ctx.declaration
            team.append({"drone": m.k, "end": m.end, "path_length_m": activity.path.lengths.get(m.k, 0.0),
                         "collisions": truth.collisions if truth else None,
                         "final_distance_m": truth.distance_to_source if truth else None,
                         "declared_time_s": decl.t - loop.t_origin if decl else None})
        distances = [d["final_distance_m"] for d in team if d["final_distance_m"] is not None]
        return {"drones": len(members), "team": team,
                "collisions": sum(d["collisions"] or 0 for d in team),
                "final_distance_m": min(distances) if distances else None}

    def _summary(self, loop: _Loop, declared: DeclarationTracker, activity: ActivityMeter, start: RunStart,
                 wall: float) -> dict[str, Any]:
        tf, truth, ctx, t_origin = self.tf, self.world.ground_truth(), loop.ctx, loop.t_origin
        verdict = judge(loop.end or "error", declared.at)
        at = declared.at
        return {
            "found": verdict.found,
            "outcome": verdict.outcome,
            "fault": loop.detail if loop.end == "fault" else None,
            "error": loop.detail if loop.end in ("error", "plugin_error") else None,
            "root_status": loop.root_status,
            "root_ended_in_air": loop.root_ended_in_air,
            "false_declaration": verdict.false_declaration,
            "declared_time_s": at.t if at else None,
            "declared_distance_m": at.distance if at else None,
            "sim_time_s": loop.t,
            "wall_time_s": wall,
            "real_time_factor": loop.t / wall if wall > 0 else None,
            "ticks": loop.tick,
            "seed": tf.run["seed"],
            "path_length_m": activity.path.length,
            "collisions": truth.collisions if truth else None,
            "start_distance_m": start.truth.distance_to_source if start.truth else None,
            "final_distance_m": truth.distance_to_source if truth else None,
            "success_radius_m": truth.success_radius if truth else None,
            "landed": self.world.landed,
            "tree": tf.path,
            "tree_name": tf.name,
            "world": tf.world.name,
            "sensor": tf.sensor.name,
            "sensor_units": self.sensor.units,
            "tick_hz": tf.run["tick_hz"],
            "max_time_s": tf.run["max_time"],
            "overrides": dict(tf.overrides),
            "events": [{"t": e[0] - t_origin, "kind": e[1], "detail": e[2]} for e in ctx.events],
            "world_report": self.world.report(),
            "decisions": dict(sorted(activity.decisions.items())),
            "action_time_s": {k: round(v, 6) for k, v in sorted(activity.action_time.items())},
            "first_within_time_s": activity.first_within[0] if activity.first_within else None,
            "first_within_path_m": activity.first_within[1] if activity.first_within else None,
            "plugins": self._plugins(),
            "bt_seek_version": __version__,
            "pose_frame": getattr(self.world, "pose_frame", "arena"),
            **self._team_summary(loop, activity),
            "engine": self.engine,
            "recording": str(Path(self.rrd).resolve()) if self.rrd is not None else None,
        }

