"""Shared fixtures: a scripted fake world on a simulated clock, and tree-file helpers."""

from __future__ import annotations

import math
import os
import socket
import sys
from pathlib import Path
from typing import Any

import py_trees
import pytest

from bt_seek import FlightState, Pose, RunContext, SignalSample, SimClock, World
from bt_seek.blackboard import clear_namespace, new_namespace
from bt_seek.run.perception import Board, Perceiver
from bt_seek.section import Section

ROOT = Path(__file__).resolve().parent.parent
TREES = ROOT / "trees"
SHIPPED_TREES = sorted(TREES.glob("*.yaml"))


def pytest_xdist_auto_num_workers(config: pytest.Config) -> int:
    """``-n auto``: one worker more than the cores. About a fifth of the suite's wall time is waits on real time
    (cflib flights, the browser, Ray's start), when a worker holds a core idle; the spare worker fills it. On the 2
    cores of CI, with no C library cached: 6 min 15 s with three workers, 8 min 26 s with two."""
    return (os.cpu_count() or 1) + 1


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """The tests marked ``slow`` first (in their own order), then the rest: handed out one or two at a time
    (``--dist load --maxschedchunk``), the longest start while the short ones fill the other workers, and no
    worker is left with a 40 s test when the others are done."""
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)


class FakeWorld(World):
    """A world whose perception the test sets by hand and whose commands it records.

    Kinematics are ideal: the pose integrates the last velocity setpoint exactly
    at each ``advance`` step, so turning and timing can be checked by hand.
    """

    sensor_binding = "fake"

    def __init__(self, step: float = 0.01) -> None:
        super().__init__(options={}, scenario=Section(), sensor=None, seed=0)
        self.clock = SimClock()
        self.step = step
        self.x = self.y = self.z = self.yaw = 0.0
        self.cmd = (0.0, 0.0, 0.0)
        self.commands: list[tuple[float, str, Any]] = []
        self.range_values: dict[str, float | None] = {d: None for d in ("front", "back", "left", "right", "up")}
        self.value: float | None = None
        self.seq = -1
        self.mode = FlightState.FLYING

    def take_off(self, height: float, velocity: float) -> None:
        self.commands.append((self.clock.now(), "take_off", height))
        self.mode = FlightState.FLYING
        self.z = height

    def land(self, velocity: float) -> None:
        self.commands.append((self.clock.now(), "land", velocity))
        self.mode = FlightState.LANDING

    def set_velocity(self, vx: float, vy: float, yaw_rate: float) -> None:
        self.cmd = (vx, vy, yaw_rate)
        self.commands.append((self.clock.now(), "velocity", self.cmd))

    def pose(self) -> Pose:
        return Pose(self.x, self.y, self.z, self.yaw)

    def ranges(self) -> dict[str, float | None]:
        return dict(self.range_values)

    def signal(self) -> SignalSample | None:
        return None if self.value is None else SignalSample(self.value, self.clock.now(), self.seq)

    @property
    def state(self) -> FlightState:
        return self.mode

    def advance(self, until: float) -> None:
        while self.clock.now() < until - 1e-12:
            dt = min(self.step, until - self.clock.now())
            vx, vy, wz = self.cmd
            c, s = math.cos(self.yaw), math.sin(self.yaw)
            self.x += (c * vx - s * vy) * dt
            self.y += (s * vx + c * vy) * dt
            self.yaw = (self.yaw + wz * dt + math.pi) % (2 * math.pi) - math.pi
            if self.mode is FlightState.LANDING:
                self.mode = FlightState.LANDED
            self.clock.wait_until(self.clock.now() + dt)


class Harness:
    """Ticks a behaviour (sub)tree against a FakeWorld at a fixed rate, with the runner's own perception step.

    ``tick(filtered=v)`` makes the fake sensor read ``v`` (a new reading); with a window of one,
    the filtered signal the tree sees is that reading.
    """

    def __init__(self, root: py_trees.behaviour.Behaviour, world: FakeWorld | None = None, seed: int = 0,
                 tick_hz: float = 10.0) -> None:
        self.world = world or FakeWorld()
        self.root = root
        self.namespace = new_namespace()
        self.context = RunContext(world=self.world, clock=self.world.clock, namespace=self.namespace, seed=seed)
        self.period = 1.0 / tick_hz
        self.ticks = 0
        for node in root.iterate():
            node.setup(context=self.context)
        self.board = Board(self.namespace)
        self.perceiver = Perceiver(1)

    def set(self, key: str, value: Any) -> None:
        py_trees.blackboard.Blackboard.storage[f"{self.namespace}/{key}"] = value

    def get(self, key: str) -> Any:
        return py_trees.blackboard.Blackboard.storage.get(f"{self.namespace}/{key}")

    def tick(self, filtered: float | None = None) -> py_trees.common.Status:
        w = self.world
        if filtered is not None:
            w.value, w.seq = filtered, w.seq + 1
        perception = self.perceiver.sense(w, w.clock.now())
        if filtered is None and w.value is None:
            self.perceiver.filter.reset()  # no reading at all: the tree sees none
            perception = self.perceiver.sense(w, w.clock.now())
        self.board.write(perception)
        self.root.tick_once()
        self.ticks += 1
        w.advance(self.ticks * self.period)
        return self.root.status

    def close(self) -> None:
        clear_namespace(self.namespace)


@pytest.fixture
def harness_factory():
    made: list[Harness] = []

    def make(root: py_trees.behaviour.Behaviour, **kwargs: Any) -> Harness:
        h = Harness(root, **kwargs)
        made.append(h)
        return h

    yield make
    for h in made:
        h.close()


def bt_seek_cmd() -> list[str]:
    """The CLI as a subprocess command, using this interpreter's environment."""
    return [sys.executable, "-m", "bt_seek.cli"]


@pytest.fixture
def cli_env() -> dict[str, str]:
    env = dict(os.environ)
    env.pop("PYTHONWARNINGS", None)
    return env


def load_mutated(tmp_path: Path, source: Path, cut: int, junk: str) -> None:
    """Overwrite part of ``source`` with ``junk`` and load it as a run: only BtSeekError may escape."""
    from bt_seek import BtSeekError
    from bt_seek.run.runner import Runner
    from bt_seek.tree.treefile import load_tree_file

    text = source.read_text()
    cut %= len(text)
    p = tmp_path / f"mut{source.suffix}"
    p.write_text(text[:cut] + junk + text[cut + len(junk):])
    try:
        Runner(load_tree_file(p), record_dir=None)
    except BtSeekError:
        pass


# -- processes (for the tests that stop a command and check nothing of it lives on) ---------------

def descendants(pid: int) -> list[int]:
    """Every process below ``pid`` (children, theirs, ...), as /proc lists them now."""
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        try:
            kids = [int(c) for t in os.listdir(f"/proc/{p}/task")
                    for c in open(f"/proc/{p}/task/{t}/children").read().split()]
        except OSError:
            continue
        out += kids
        todo += kids
    return out


def alive(pid: int) -> bool:
    """A process that exists and is not a zombie (one waiting for its parent is gone for our purposes)."""
    try:
        return open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def free_udp_port(run: int = 1) -> int:
    """A UDP port on 127.0.0.1 that nothing is bound to now (for a cfsim peer); with ``run``, the first of that
    many consecutive free ones (for a swarm's, cfsim --drones)."""
    for _ in range(100):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind(("127.0.0.1", 0))
            base = s.getsockname()[1]
        if base + run > 65536:
            continue
        socks = []
        try:
            for k in range(run):
                socks.append(socket.socket(socket.AF_INET, socket.SOCK_DGRAM))
                socks[-1].bind(("127.0.0.1", base + k))
            return base
        except OSError:
            continue
        finally:
            for x in socks:
                x.close()
    raise RuntimeError(f"no {run} consecutive free UDP ports")
