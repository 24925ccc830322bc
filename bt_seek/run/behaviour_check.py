"""Holding a behaviour's fast forms to its reference: :func:`bt_seek.check_behaviour`, ``bt-seek check-behaviour``.

A behaviour runs two ways: its py_trees class (the reference) and C (derived from its Python, or a plugin's
``c_form``: for ``--engine c``, the drone, and the batch engine, which ticks the tree's C for every episode). The
checker drives every form it has on the same perception, tick by tick, and reports the first tick where a
node's status, the tree's tip, the commands to the world, a take-off or landing, or a declaration differ from
the reference's, with the inputs that got it there. What it feeds them:

- ``random``: a filtered signal that random-walks (one reading in 20 is NaN), beams in range or not at random
  (with ties between beams), a heading disturbance;
- ``missing``: no reading at all for the first 40 ticks, then as ``random``;
- ``nan``: as ``random``, with 40 ticks of NaN readings in the middle;
- ``flat``: a signal that does not move (every comparison a tie);
- ``long``: ``random`` for 3,000 ticks (timers, counters and windows that wrap or fill).

The behaviour runs in a tree: the one given, or one made for it, where an obstacle check pre-empts it about one
tick in eight, so its ``initialise()``, ``update()`` and ``terminate()`` meet pre-emption and halts. The flight
underneath is a toy one (a climb and a landing take three ticks; the pose integrates the commands), the same in
every form, so that what is compared is the behaviour and not a world. The tests hold every built-in behaviour
to it, and hold it to the planted faults of ``tests/test_behaviour_check.py``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..clock import SimClock
from ..contracts.world import RANGE_DIRECTIONS, FlightState, Pose, World
from ..errors import BtSeekError

DT = 0.1
_CODE = {"INVALID": 0, "RUNNING": 1, "SUCCESS": 2, "FAILURE": 3}
_STATUS = {v: k for k, v in _CODE.items()}
#: The input streams the checker feeds every form, and their lengths in ticks.
SCRIPTS = {"random": 400, "missing": 200, "nan": 200, "flat": 200, "long": 3000}


class Inputs:
    """One episode's input streams: per tick a raw reading, the filtered signal, its lowest and first values,
    the beams (nan: nothing in range) and a heading disturbance. ``kind`` is one of :data:`SCRIPTS`."""

    def __init__(self, seed: int, ticks: int, kind: str = "random") -> None:
        rng = np.random.default_rng(seed)
        self.filtered = np.cumsum(rng.normal(0.0, 0.4, ticks)) + 20.0
        self.filtered[rng.random(ticks) < 0.05] = np.nan
        if kind == "flat":
            self.filtered[:] = 20.0
        elif kind == "missing":
            self.filtered[:min(40, ticks)] = np.nan
        elif kind == "nan":
            self.filtered[ticks // 3:ticks // 3 + 40] = np.nan
        self.raw = self.filtered + (0.0 if kind == "flat" else rng.normal(0.0, 0.5, ticks))
        self.fmin = np.fmin.accumulate(np.where(np.isnan(self.filtered), np.inf, self.filtered))
        self.fmin[np.isinf(self.fmin)] = np.nan
        finite = ~np.isnan(self.filtered)
        first = self.filtered[finite][0] if finite.any() else np.nan
        self.ffirst = np.where(np.arange(ticks) >= np.argmax(finite), first, np.nan) if finite.any() \
            else np.full(ticks, np.nan)
        self.ranges = rng.uniform(0.1, 1.2, (ticks, len(RANGE_DIRECTIONS)))
        self.ranges[rng.random(self.ranges.shape) < 0.3] = np.nan
        self.ranges[rng.random(ticks) < 0.1, :2] = 0.3  # ties between beams
        self.drift = rng.normal(0.0, 0.05, ticks)


class TeamScript:
    """The packets a drone of a swarm hears, tick by tick, when its tree shares something (else none): from drones 1
    to 4, now and then, each sent up to 6 s before (``sent_ns`` on the tick grid), carrying each shared key or not,
    values float32 as the radio carries them: a key named ``*_x`` or ``*_y`` about a metre from where the drone is
    (so that places near and far come), any other about 0 (a rise). The reference and the C hear the same packets as
    long as they fly the same path, and the first tick at which they part is reported before the packets do."""

    def __init__(self, seed: int, shares: tuple[str, ...] | list[str]) -> None:
        self.shares = tuple(shares)
        self.rng = np.random.default_rng([seed, 39])
        self.dt_ns = round(DT * 1e9)

    def at(self, k: int, pose: Pose) -> list[tuple[int, int, dict[str, float]]]:
        """The packets heard before tick ``k``, the drone at ``pose``: (sender, sent_ns, values) each."""
        if not self.shares:
            return []
        rng, heard = self.rng, []
        for j in range(1, 5):
            if rng.random() < 0.25:
                sent_ns = max(0, k - int(rng.integers(0, 60))) * self.dt_ns
                values = {}
                for key in self.shares:
                    centre = pose.x if key.endswith("_x") else pose.y if key.endswith("_y") else 0.0
                    v = float(np.float32(centre + rng.normal(0.0, 1.0 if centre else 2.0)))
                    if rng.random() < 0.85:
                        values[key] = v
                heard.append((j, sent_ns, values))
        return heard


def _moved(x: float, y: float, yaw: float, cmd: Any) -> tuple[float, float]:
    """The toy worlds' position after one tick of the body-frame velocity ``cmd`` at heading ``yaw``."""
    c, s = math.cos(yaw), math.sin(yaw)
    return x + (cmd[0] * c - cmd[1] * s) * DT, y + (cmd[0] * s + cmd[1] * c) * DT


class ToyWorld(World):
    """A world whose flight follows commands by simple rules (climb and landing take 3 ticks, the heading
    integrates the yaw rate plus a disturbance, the position the body-frame velocity); :class:`ToyBatch` is the
    same rules for many episodes."""

    sensor_binding = "sim"

    def __init__(self, inputs: Inputs) -> None:  # noqa: D107 - no options, scenario or sensor: a toy
        self.clock = SimClock()
        self.inputs, self.k = inputs, 0
        self._state, self.left, self.yaw, self.cmd = FlightState.LANDED, 0, 0.0, (0.0, 0.0, 0.0)
        self.x = self.y = 0.0
        self.commands: list[tuple] = []

    def take_off(self, height: float, velocity: float) -> None:
        self._state, self.left = FlightState.CLIMBING, 3
        self.commands.append(("take_off", height, velocity))

    def land(self, velocity: float) -> None:
        if self._state is not FlightState.LANDED:
            self._state, self.left, self.cmd = FlightState.LANDING, 3, (0.0, 0.0, 0.0)
            self.commands.append(("land", velocity))

    def set_velocity(self, vx: float, vy: float, yaw_rate: float) -> None:
        if self._state in (FlightState.FLYING, FlightState.CLIMBING):
            self.cmd = (vx, vy, yaw_rate)

    def pose(self) -> Pose:
        return Pose(self.x, self.y, 0.3, self.yaw)

    def ranges(self) -> dict[str, float | None]:
        return {d: (None if math.isnan(v) else float(v)) for d, v in zip(RANGE_DIRECTIONS, self.inputs.ranges[self.k])}

    def signal(self) -> None:
        return None

    @property
    def state(self) -> FlightState:
        return self._state

    def advance(self, until: float) -> None:
        self.x, self.y = _moved(self.x, self.y, self.yaw, self.cmd)
        self.yaw = (self.yaw + self.cmd[2] * DT + self.inputs.drift[self.k] + math.pi) % (2 * math.pi) - math.pi
        if self.left:
            self.left -= 1
            if not self.left:
                self._state = FlightState.FLYING if self._state is FlightState.CLIMBING else FlightState.LANDED
        self.k += 1
        self.clock.advance_ns(round(DT * 1e9))


@dataclass
class Trace:
    """What one form did, tick by tick: every node's status and the tip (``statuses``, preorder, the tip's
    index last), the velocity command (``commands``), the take-offs and landings (``flight``) and whether the
    source had been declared (``declared``)."""

    statuses: np.ndarray
    commands: np.ndarray
    flight: list[tuple]
    declared: np.ndarray


def _preorder(node: Any) -> list[Any]:
    return [node] + [n for c in node.children for n in _preorder(c)]


def _none(v: float) -> float | None:
    return None if math.isnan(v) else float(v)


def drive_reference(tf: Any, inputs: Inputs, seed: int, ticks: int, reg: Any = None) -> Trace:
    """The reference (py_trees) form of ``tf``'s tree on ``inputs`` and :class:`ToyWorld`."""
    import py_trees

    from ..blackboard import clear_namespace, new_namespace
    from ..contracts.behaviour import RunContext
    from ..contracts.registry import registry
    from .perception import Board, Perception
    from ..tree.builder import build_tree

    built = build_tree(tf, reg or registry())
    world = ToyWorld(inputs)
    ns = new_namespace()
    try:
        ctx = RunContext(world=world, clock=world.clock, namespace=ns, seed=seed)
        py_trees.trees.BehaviourTree(built.root).setup(context=ctx)  # as the runner sets a tree up
        board = Board(ns)
        nodes = _preorder(built.root)
        statuses, cmds, declared = [], [], []
        from ..radio import tree_shares

        script = TeamScript(seed, tree_shares(built.root.iterate()))
        heard: dict[int, tuple[int, dict[str, float]]] = {}
        for k in range(ticks):
            t = k * DT
            raw, f, lo, first = (_none(v) for v in (inputs.raw[k], inputs.filtered[k], inputs.fmin[k], inputs.ffirst[k]))
            board.write(Perception(t, raw, f, k, world.ranges(), world.pose(), world.flying, lo, first, world.landed,
                                   world.battery()))
            events = script.at(k, world.pose())
            if events or heard:
                heard.update({j: (sent, values) for j, sent, values in events})
                now_s = round(t * 1e9) * 1e-9  # the age as the C computes it, from the same nanoseconds
                board.write_team({j: {**v, "age_s": now_s - sent * 1e-9} for j, (sent, v) in sorted(heard.items())})
            built.root.tick_once()
            tip = built.root.tip()
            statuses.append([_CODE[n.status.name] for n in nodes] + [nodes.index(tip) if tip is not None else -1])
            cmds.append(world.cmd)
            declared.append(ctx.declaration is not None)
            world.advance(t + DT)
        return Trace(np.array(statuses), np.array(cmds), world.commands, np.array(declared))
    finally:
        clear_namespace(ns)


class _Declarations:
    declaration = None

    def declare_source(self, by: str) -> None:
        self.declaration = by


def c_library(tf: Any, real: str = "double", reg: Any = None) -> Any:
    """``tf``'s tree compiled to C and loaded (:func:`bt_seek.engines.c.host.load`)."""
    from ..contracts.registry import registry
    from ..tree.builder import build_tree
    from ..engines.c.host import load
    from ..engines.compiled import compile_tree

    built = build_tree(tf, reg or registry())
    return load(compile_tree(built.root, "c"), tf.name, built.core["window"], built.followers, real, tf.run["tick_hz"])


def drive_c(tf: Any, inputs: Inputs, seed: int, ticks: int, real: str = "double", reg: Any = None,
            lib: Any = None) -> Trace:
    """The tree's C, driven as :func:`drive_reference` drives the reference: the same perception at every tick
    (set in the C's perception directly), the same toy world."""
    from ..contracts.behaviour import Command
    from ..engines.c.host import apply_ops

    lib = lib if lib is not None else c_library(tf, real, reg)
    state = lib.new_state(seed)
    world = ToyWorld(inputs)
    ctx = _Declarations()
    command, names = Command(world), [n["name"] for n in lib.manifest["nodes"]]
    statuses, cmds, declared = [], [], []
    from ..radio import encode

    shares = tuple(lib.manifest.get("shares", ()))
    script = TeamScript(seed, shares)
    for k in range(ticks):
        for j, sent, values in script.at(k, world.pose()):
            state.hear(sent * 1e-9, encode(j, shares, values))
        pc = state.pc
        pc.signal, pc.filtered, pc.filtered_min, pc.filtered_first = (
            inputs.raw[k], inputs.filtered[k], inputs.fmin[k], inputs.ffirst[k])
        pc.readings = int(np.count_nonzero(~np.isnan(inputs.raw[:k + 1])))  # a new finite reading: one more
        state.set_inputs(k * DT, None, False, world.ranges(), world.pose(), world.flying, world.landed, None)
        state.decide()
        apply_ops(state.ops(), command, ctx, names)
        statuses.append(state.statuses() + [state.command.tip])
        cmds.append(world.cmd)
        declared.append(ctx.declaration is not None)
        world.advance((k + 1) * DT)
    return Trace(np.array(statuses), np.array(cmds), world.commands, np.array(declared))


def first_difference(ref: Trace, other: Trace, names: list[str]) -> str | None:
    """Where ``other`` first parts from ``ref``, in words; None when they agree throughout."""
    for k in range(len(ref.statuses)):
        a, b = list(ref.statuses[k]), list(other.statuses[k])
        if a[:-1] != b[:-1]:  # the last differing node in preorder: a leaf, not the parents it carried with it
            i = max(j for j, (x, y) in enumerate(zip(a[:-1], b[:-1])) if x != y)
            return (f"tick {k}: node '{names[i]}' is {_STATUS.get(int(b[i]), b[i])}, the reference's "
                    f"{_STATUS.get(int(a[i]), a[i])}")
        if a[-1] != b[-1]:
            return f"tick {k}: the tip is {_name(names, b[-1])}, the reference's {_name(names, a[-1])}"
        if not np.array_equal(np.asarray(ref.commands[k], float), np.asarray(other.commands[k], float)):
            return f"tick {k}: the velocity command is {tuple(other.commands[k])}, the reference's {tuple(ref.commands[k])}"
        if bool(ref.declared[k]) != bool(other.declared[k]):
            return f"tick {k}: {'declared' if other.declared[k] else 'no declaration'}, the reference " \
                   f"{'declared' if ref.declared[k] else 'did not'}"
    if ref.flight != other.flight:
        return f"take-offs and landings {other.flight}, the reference's {ref.flight}"
    return None


def _name(names: list[str], i: int) -> str:
    return f"'{names[i]}'" if 0 <= i < len(names) else "none"


@dataclass
class BehaviourReport:
    """The outcome of :func:`check_behaviour`: ``problems`` empty means every form agrees with the reference."""

    behaviour: str
    problems: list[str] = field(default_factory=list)
    checked: list[str] = field(default_factory=list)
    forms: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True when nothing was found."""
        return not self.problems

    def raise_for_problems(self) -> None:
        """Raise a :class:`BtSeekError` listing every problem, if there is one."""
        if self.problems:
            raise BtSeekError(f"behaviour {self.behaviour}: " + "; ".join(self.problems))


_HARNESS = """version: 1
sensor: heat
world: sim
tree:
  Sequence:
    memory: true
    children:
      - TakeOff: {{height: 0.3}}
      - Repeat:
          child:
            Selector:
              memory: false
              children:
                - Sequence: {{memory: true, children: [ObstacleNear: {{obst_threshold: 0.15}}, Settle: {{settle_time: 0.3}}]}}
                                                                    # pre-empts it, about one tick in eight
                - {body}
"""


def _required(cls: Any) -> str:
    """Values for the parameters ``cls`` needs and has no default for: the middle of a declared range, else 21
    (the scripted signal starts at 20 and walks, so a threshold there is met and missed)."""
    values = []
    for p in cls.params:
        if p.default is None and not p.optional:
            lo, hi = p.min, p.max
            mid = (lo + hi) / 2 if lo is not None and hi is not None and math.isfinite(lo) and math.isfinite(hi) else 21.0
            values.append(f"{p.name}: {int(mid) if p.type is int else float(mid)!r}")
    return "{" + ", ".join(values) + "}" if values else ""


def harness_tree(name: str, reg: Any = None) -> str:
    """The tree :func:`check_behaviour` puts a behaviour in when it is given none: after a take-off, an obstacle
    check pre-empts it about one tick in eight; a condition chooses between a run and a tumble. The behaviours
    that write what it reads tick before it (their failures ignored), and a parameter it needs gets a value."""
    from ..blackboard import PROVIDED_KEYS
    from ..contracts.registry import registry

    reg = reg or registry()
    cls = reg.load("behaviour", name)
    params = _required(cls)
    leaf = f"{name}: {params}" if params else name
    body = leaf if cls.node_kind == "action" else \
        f"Selector: {{memory: true, children: [Sequence: {{memory: true, children: [{leaf}, Run: {{run_time: 0.3}}]}}, Tumble]}}"
    writers = []
    for key in cls.reads:
        if key not in PROVIDED_KEYS and key not in cls.writes:
            found = [w for w in reg.writers(key, skip=cls) if w not in writers]
            writers += found[:1]
    # a behaviour that reads the team hears from drones whose trees share what it reads (self.heard's keys, as its
    # derived C lists them): a behaviour that shares each goes in, so that the scripted packets carry them
    if "team" in cls.reads:
        try:
            from ..engines.c.derive import derived_form
            from ..errors import NotCompilable

            heard = derived_form(cls).team_keys
        except NotCompilable:  # no C: the reference's check has no keys to script
            heard = ()
        for key in heard:
            shared = {k for name in writers for k in getattr(reg.load("behaviour", name), "shares", ())}
            if key not in shared and key not in getattr(cls, "shares", ()):
                found = [w for w in reg.writers(key, skip=cls)
                         if w not in writers and key in getattr(reg.load("behaviour", w), "shares", ())]
                writers += found[:1]
    # a writer that reads what none of these writes gets its own writer, ticked before it (JoinTeamBest reads what
    # TeamBetter writes, which reads what ShareBest writes)
    k = 0
    while k < len(writers) and len(writers) < 8:
        w = reg.load("behaviour", writers[k])
        have = {*PROVIDED_KEYS, *cls.writes, *(key for name in writers for key in reg.load("behaviour", name).writes)}
        before = []
        for key in w.reads:
            if key not in have:
                found = [x for x in reg.writers(key, skip=cls) if x not in writers and x not in before]
                before += found[:1]
                have.update(reg.load("behaviour", found[0]).writes if found else ())
        if before:
            writers[k:k] = before
        else:
            k += 1
    if writers:
        feeds = ", ".join(f"FailureIsSuccess: {{child: {{RunningIsSuccess: {{child: {w}}}}}}}" for w in writers)
        body = f"Sequence: {{memory: false, children: [{feeds}, {body}]}}"
    return _HARNESS.format(body=body)


def _load(name: str, tree: str | Path | None, reg: Any, folder: Path) -> Any:
    from ..tree.treefile import load_tree_file

    if tree is None:
        path = folder / f"check-{name}.yaml"
        path.write_text(harness_tree(name, reg))
    else:
        path = Path(tree)
    return load_tree_file(path)


def _compare_forms(tf: Any, report: BehaviourReport, seeds: list[int], reg: Any, c_lib: Any,
                   scripts: dict[str, int]) -> None:
    from ..contracts.registry import registry
    from ..tree.builder import build_tree

    names = [n.name for n in _preorder(build_tree(tf, reg or registry()).root)]
    for kind, ticks in scripts.items():
        inputs = [Inputs(1000 * (i + 1) + s, ticks, kind) for i, s in enumerate(seeds)]
        refs = [drive_reference(tf, inp, s, ticks, reg) for inp, s in zip(inputs, seeds)]
        others: dict[str, list[Trace]] = {}
        if c_lib is not None:
            others["C"] = [drive_c(tf, inp, s, ticks, lib=c_lib) for inp, s in zip(inputs, seeds)]
        for form, traces in others.items():
            for s, ref, other in zip(seeds, refs, traces):
                where = first_difference(ref, other, names)
                if where is not None:
                    report.problems.append(f"its {form} form parts from the reference on the '{kind}' inputs, seed {s}, "
                                           f"at {where}")
                    break
        report.checked.append(f"'{kind}' inputs ({ticks} ticks, {len(seeds)} seeds)")


def _forms(tf: Any, name: str, reg: Any, report: BehaviourReport) -> Any:
    """Which forms the tree runs in (recorded in ``report.forms``); the C library, when it has one."""
    from ..contracts.registry import registry
    from ..tree.builder import build_tree
    from ..engines.c.build import find_compiler
    from ..errors import NotCompilable
    from ..engines.compiled import compile_tree

    report.forms.append("reference")
    built = build_tree(tf, reg or registry())
    try:
        compile_tree(built.root, "c")
        no_c = None if find_compiler() is not None else \
            "a C form, not checked: no C compiler here (bt-seek run --engine c says how to get one)"
    except (NotCompilable, BtSeekError) as exc:
        no_c = f"no C form ({exc})"
    named = sorted({type(nd).__name__ for nd in _preorder(built.root) if getattr(type(nd), "batch_form", None)})
    if named:
        report.checked.append(f"batch_form, deprecated and not used (the batch engine ticks the tree's C): "
                              f"{', '.join(named)}")
    report.checked.append("batch: the batch engine ticks the tree's C (checked as the C form)" if no_c is None else
                          "batch: none (the batch engine ticks a tree's C); a sweep runs this tree on the reference "
                          "engine")
    if no_c is not None:
        report.checked.append(no_c)
        return None
    report.forms.append("C")
    wide = sorted({f"{type(nd).__name__}.{f}" for nd in _preorder(built.root) for f in getattr(type(nd), "doubles", ())})
    report.checked.append(f"C: kept in double in the float build: {', '.join(wide) or 'no state field'} (doubles), "
                          f"beside the clock, the random draws and the signal's mean")
    return c_library(tf, "double", reg)


def check_behaviour(behaviour: str | type, tree: str | Path | None = None, *, seeds: tuple[int, ...] = (3, 17, 101),
                    reg: Any = None, scripts: dict[str, int] | None = None) -> BehaviourReport:
    """Hold ``behaviour`` (a registered name, or a class) to the contract and its batch and C forms to its
    reference, on scripted and random perception (``scripts``: input kinds and their lengths in ticks, by default
    all of :data:`SCRIPTS`), in ``tree`` or a tree made for it (:func:`harness_tree`). Every problem is reported at
    once; ``report.forms`` names the forms compared."""
    scripts = dict(SCRIPTS if scripts is None else scripts)
    unknown = sorted(set(scripts) - set(SCRIPTS))
    if unknown:
        raise BtSeekError(f"check_behaviour: no such inputs {unknown}", choices=list(SCRIPTS), wrong=unknown[0])
    import tempfile

    from ..contracts.registry import Registry, registry

    name = behaviour if isinstance(behaviour, str) else getattr(behaviour, "__name__", repr(behaviour))
    report = BehaviourReport(name)
    if not isinstance(behaviour, str):
        reg = reg or Registry()
        try:
            reg.add("behaviour", name, behaviour)
        except BtSeekError as exc:
            report.problems.append(str(exc))
            return report
    reg_ = reg or registry()
    if name not in reg_.names("behaviour"):
        raise BtSeekError(f"check-behaviour {name}: no behaviour of that name is installed", choices=reg_.names("behaviour"),
                          wrong=name)
    reg_.load("behaviour", name)  # checked as it registers
    report.checked.append("registration")
    with tempfile.TemporaryDirectory(prefix="bt-seek-check-") as folder:
        try:
            tf = _load(name, tree, reg, Path(folder))
        except BtSeekError as exc:
            report.problems.append(f"its tree does not load: {exc}" + ("" if tree else ": give a TREE that holds it "
                                   "with the behaviours it reads from and the parameters it needs"))
            return report
        try:
            c_lib = _forms(tf, name, reg, report)
            _compare_forms(tf, report, list(seeds), reg, c_lib, scripts)
        except Exception as exc:  # noqa: BLE001 - a form that raises is the finding
            report.problems.append(f"driving it raised {type(exc).__name__}: {exc}")
    return report
