"""``bt-seek new``: a working plugin package to start from (a sensor, a behaviour or a world).

The package it writes is complete as written: a ``pyproject.toml`` with the entry point, the plugin
with one declared option, its tests (the contract checker included), a tree file that uses it and a
README. ``pip install -e DIR && pytest DIR && bt-seek run DIR/trees/NAME.yaml`` works as generated.
The folder is written in a temporary place beside the target and renamed into place, so a failure
leaves nothing half-written.
"""

from __future__ import annotations

import keyword
import re
from pathlib import Path

from ..errors import BtSeekError

KINDS = ("sensor", "behaviour", "world")
GROUPS = {"sensor": "bt_seek.sensors", "behaviour": "bt_seek.behaviours", "world": "bt_seek.worlds"}

_PYPROJECT = '''[build-system]
requires = ["setuptools>=61"]
build-backend = "setuptools.build_meta"

[project]
name = "bt-seek-{dist}"
version = "0.1.0"
description = "A {kind} plugin for bt-seek: {title}"
requires-python = ">=3.11"
dependencies = ["bt-seek>={requires}", "numpy>=1.24"]  # the bt-seek it was written against

[project.optional-dependencies]
test = ["pytest>=7.4"]

# This one table is how bt-seek finds the {kind}: nothing in bt-seek changes.
[project.entry-points."{group}"]
{name} = "{package}:{cls}"

[tool.setuptools]
packages = ["{package}"]
'''

_SENSOR = '''"""{title}: a sensor plugin for bt-seek.

The source raises the {name} reading above its background; the excess falls off as
peak / (1 + (d / length)^2), and the sensor adds white noise and reads in steps of 0.1.
Change the field, the noise and the options to your sensor's; keep the contract
(``bt-seek check-sensor {name}`` says what it is).
"""

from __future__ import annotations

import math

import numpy as np

from bt_seek import FieldModel, Param, Probe, Sensor, binding_for


class {cls}Model(FieldModel):
    """The simulation binding: the field, the sensor's noise and resolution."""

    def __init__(self, background: float, peak: float, length: float, noise: float) -> None:
        self.background, self.peak, self.length, self.noise = background, peak, length, noise
        self.rng: np.random.Generator | None = None

    def reset(self, rng: np.random.Generator, probe: Probe) -> None:
        self.rng = rng  # all randomness comes from here, so runs are reproducible

    def expected(self, x: float, y: float, z: float, source: tuple[float, float, float]) -> float:
        """The steady noiseless reading at a point: what sample() settles to with noise_scale 0."""
        d = math.hypot(x - source[0], y - source[1])
        return self.background + self.peak / (1.0 + (d / self.length) ** 2)

    def sample(self, probe: Probe) -> float:
        """One reading; time comes from probe.t, never from the wall clock."""
        assert self.rng is not None, "reset() first"
        value = self.expected(probe.x, probe.y, probe.z, probe.source)
        value += self.noise_scale * self.noise * self.rng.standard_normal()
        return round(value, 1)


class {cls}(Sensor):
    """{title} near a source, read once a second."""

    units = "{units}"
    rate_hz = 1.0
    description = "{title}: background + peak / (1 + (d/length)^2), white noise"
    params = (
        Param("peak", float, 40.0, unit="{units}", min=0.0, max=1000.0, description="excess at the source"),
    )

    @binding_for("sim")
    def sim_binding(self) -> {cls}Model:
        """In the simulation: the field model, with this sensor's options."""
        return {cls}Model(background=40.0, peak=self.options["peak"], length=0.8, noise=0.3)
'''

_SENSOR_TEST = '''"""The plugin's own tests: the contract checker, the field, and a short run of its tree."""

from pathlib import Path

from bt_seek import Runner, check_sensor, load_tree_file
from {package} import {cls}

TREE = Path(__file__).resolve().parents[1] / "trees" / "{name}.yaml"


def test_the_sensor_conforms_to_the_contract():
    report = check_sensor({cls}, name="{name}")
    assert report.ok, report.problems


def test_the_excess_halves_at_the_length():
    model = {cls}({{}}).sim_binding()
    at_source = model.expected(0.0, 0.0, 0.3, (0.0, 0.0, 0.0))
    assert at_source == 80.0 and model.expected(0.8, 0.0, 0.3, (0.0, 0.0, 0.0)) == 60.0


def test_its_tree_runs():
    summary = Runner(load_tree_file(TREE, seed=1, overrides=["run.max_time=60"])).run().summary
    assert summary["sensor"] == "{name}" and summary["ticks"] > 100
'''

_TREE = '''# Seek the {name} source by run-and-tumble: bt-seek run trees/{name}.yaml
version: 1
name: {name}
description: Run-and-tumble towards the {name} source, avoiding obstacles.

sensor: {sensor}
world: {world}

scenario:
  arena: [3.6, 2.2]
  source: [2.9, 1.1]
  start_distance: [1.2, 1.8]
  success_radius: 0.5
  random_obstacles: {{count: 2, size: [0.1, 0.2], placement: path, clearance: 0.5, gap: 0.7, wall_gap: 0.3,
                     passage: 0.4}}

run:
  max_time: 300

parameters:
  stop_threshold: {stop}
  fwd_velocity: 0.2
  run_time: 1.0
  settle_time: 1.0
  obst_threshold: 0.35
  window: 5

tree:
  Sequence:
    name: mission
    memory: true
    children:
      - TakeOff
      - Repeat:
          name: keep seeking
          num_success: -1
          child:
            Selector:
              name: seek loop
              children:
                - Sequence: {{name: 'at source?', children: [SignalAbove, SourceDeclared]}}
                - Sequence: {{name: avoid, memory: true, children: [ObstacleNear, AvoidObstacle]}}
                - Selector:
                    name: run or tumble
                    memory: true
                    children:
                      - Sequence: {{name: improving, memory: true, children: [{improving}, Run, Settle]}}
                      - Sequence:
                          name: tumbling
                          memory: true
                          children:
                            - {turn}
                            - Run: {{name: run after tumble}}
                            - Settle: {{name: settle after tumble}}
'''

_BEHAVIOUR = '''"""{title}: a behaviour plugin for bt-seek.

A condition that succeeds when the filtered signal has risen by at least ``margin`` since the
previous decision: a stricter SignalImproved. Behaviours never block: they read the blackboard
keys they declare and return at once.
"""

from __future__ import annotations

from bt_seek import Param, SeekBehaviour, Status


class {cls}(SeekBehaviour):
    """Succeed when the filtered signal beats its value at the previous decision by ``margin``."""

    params = (Param("margin", float, 0.05, unit="signal units", min=0.0, max=1e6,
                    description="how much the signal must rise by"),)
    node_kind = "condition"
    reads = ("signal_filtered",)
    writes = ("signal_prev",)
    description = "filtered signal > previous decision's + margin"

    def update(self) -> Status:
        value, prev = self.bb.signal_filtered, self.bb.signal_prev
        self.bb.signal_prev = value
        if value is None:
            return Status.FAILURE
        return Status.SUCCESS if prev is None or value > prev + self.p.margin else Status.FAILURE
'''

_ACTION = '''"""{title}: a behaviour plugin for bt-seek.

An action that flies sideways for ``cast_time``, to the left and to the right by turns: a casting motion, as a
moth casts across the wind when it has lost a plume. The side it flies next is kept across pre-emption and halts
(a higher branch can stop it mid-cast). Behaviours never block: a motion returns RUNNING until the clock says it
is over, so the conditions above it are checked every tick. It is written in the Python bt-seek derives C from
(its state in ``self._fields``, numbers, ``if``; docs/onboard.md, "A behaviour's C"), so the same class runs with
``--engine c`` and on the drone.
"""

from __future__ import annotations

from bt_seek import Param, SeekBehaviour, Status


class {cls}(SeekBehaviour):
    """Fly sideways for ``cast_time`` at ``cast_velocity``, left and right by turns."""

    params = (Param("cast_time", float, 2.0, unit="s", min=0.1, max=60.0, description="how long one cast lasts"),
              Param("cast_velocity", float, 0.2, unit="m/s", min=0.0, max=2.0, description="the sideways speed"))
    node_kind = "action"
    action = "{action}"
    decision = "{action}"
    description = "fly sideways for cast_time, left and right by turns"

    def on_setup(self) -> None:
        self._side = 1.0  # -1 left... +1 right: the next cast goes the other way, whatever stopped the last one

    def initialise(self) -> None:
        self._side = -self._side
        self._until = self.now() + self.p.cast_time

    def update(self) -> Status:
        self.command.set_velocity(0.0, self._side * self.p.cast_velocity, 0.0)
        return Status.SUCCESS if self.now() >= self._until - 1e-9 else Status.RUNNING
'''

_BEHAVIOUR_TEST = '''"""The plugin's own tests: it registers, and its tree runs in the simulation."""

from pathlib import Path

from bt_seek import Runner, check_behaviour, load_tree_file
from {package} import {cls}

TREE = Path(__file__).resolve().parents[1] / "trees" / "{name}.yaml"


def test_the_behaviour_passes_check_behaviour():
    """The registration rules, and every form the engines run it in (one reference node per episode on the batch
    engine, and the C derived from its Python where a C compiler is found) tick for tick against the reference, on
    scripted and random perception."""
    report = check_behaviour({cls})
    assert report.ok, report.problems


def test_its_tree_runs():
    summary = Runner(load_tree_file(TREE, seed=1, overrides=["run.max_time=60"])).run().summary
    assert summary["ticks"] > 100 and "{cls}" in summary["plugins"]["behaviours"]
'''

_WORLD = '''"""{title}: a world plugin for bt-seek.

A kinematic world: an open arena with no obstacles and no physics, where the drone's pose
integrates the commanded body-frame velocity exactly. A starting point for a world of your own
(another simulator, another robot): keep the contract (``bt_seek.check_world`` says what it is).
"""

from __future__ import annotations

import math
from typing import Any

from bt_seek import (FlightState, GroundTruth, Param, Pose, Probe, SignalSample, SimClock, World)


class {cls}(World):
    """An open arena flown with ideal kinematics, on a simulated clock."""

    sensor_binding = "sim"  # the sensor's simulation binding gives the field
    description = "{title}: ideal kinematics, no obstacles"
    params = (Param("step", float, 0.02, unit="s", min=0.001, max=1.0, description="integration step"),)

    def __init__(self, *, options: dict[str, Any], scenario: Any, sensor: Any, seed: int) -> None:
        super().__init__(options=options, scenario=scenario, sensor=sensor, seed=seed)
        self.clock = SimClock()
        self.source = tuple(scenario.get("source", (2.0, 2.0)))
        self.x, self.y, self.z, self.yaw = 0.5, 0.5, 0.0, 0.0
        self._state, self._cmd, self._z_to, self._z_rate = FlightState.LANDED, (0.0, 0.0, 0.0), 0.0, 0.0
        self.model = sensor.binding("sim")
        self.model.reset(sensor.stream(seed), self._probe())
        self._sample: SignalSample | None = None
        self._next, self._seq = 0.0, -1

    def _probe(self) -> Probe:
        return Probe(self.clock.now(), self.x, self.y, self.z, (*self.source, 0.0), lambda a, b: True)

    def take_off(self, height: float, velocity: float) -> None:
        self._state, self._z_to, self._z_rate = FlightState.CLIMBING, height, velocity

    def land(self, velocity: float) -> None:
        if self._state is not FlightState.LANDED:
            self._state, self._z_to, self._z_rate, self._cmd = FlightState.LANDING, 0.0, velocity, (0.0, 0.0, 0.0)

    def set_velocity(self, vx: float, vy: float, yaw_rate: float) -> None:
        if self._state in (FlightState.CLIMBING, FlightState.FLYING):
            self._cmd = (vx, vy, yaw_rate)

    def pose(self) -> Pose:
        return Pose(self.x, self.y, self.z, self.yaw)

    def ranges(self) -> dict[str, float | None]:
        return {{"front": None, "back": None, "left": None, "right": None, "up": None}}

    def signal(self) -> SignalSample | None:
        return self._sample

    @property
    def state(self) -> FlightState:
        return self._state

    def ground_truth(self) -> GroundTruth:
        d = math.hypot(self.x - self.source[0], self.y - self.source[1])
        return GroundTruth(self.x, self.y, self.yaw, self.source, d, 0, False, 0.5)

    def advance(self, until: float) -> None:
        while self.clock.now() < until - 1e-12:
            dt = min(self.options["step"], until - self.clock.now())
            vx, vy, wz = self._cmd if self._state is not FlightState.LANDED else (0.0, 0.0, 0.0)
            c, s = math.cos(self.yaw), math.sin(self.yaw)
            self.x, self.y = self.x + (c * vx - s * vy) * dt, self.y + (s * vx + c * vy) * dt
            self.yaw = (self.yaw + wz * dt + math.pi) % (2 * math.pi) - math.pi
            if self._state in (FlightState.CLIMBING, FlightState.LANDING):
                self.z += math.copysign(min(abs(self._z_to - self.z), self._z_rate * dt), self._z_to - self.z)
                if abs(self.z - self._z_to) < 1e-9:
                    self._state = FlightState.FLYING if self._state is FlightState.CLIMBING else FlightState.LANDED
            self.clock.wait_until(self.clock.now() + dt)
            if self.clock.now() >= self._next - 1e-12:
                self._next += self.sensor.period
                self._seq += 1
                self._sample = SignalSample(self.model.read(self._probe()), self.clock.now(), self._seq)
'''

_WORLD_TEST = '''"""The plugin's own tests: the world contract checker, and a short run of its tree."""

from pathlib import Path

from bt_seek import Runner, check_world, load_tree_file, world_factory

TREE = Path(__file__).resolve().parents[1] / "trees" / "{name}.yaml"


def test_the_world_conforms_to_the_contract():
    report = check_world(world_factory(str(TREE)), name="{name}")
    assert report.ok, report.problems


def test_its_tree_runs():
    summary = Runner(load_tree_file(TREE, seed=1, overrides=["run.max_time=60"])).run().summary
    assert summary["world"] == "{name}" and summary["path_length_m"] > 1.0
'''

_README = '''# bt-seek-{dist}

{title}: a {kind} plugin for [bt-seek](https://pypi.org/project/bt-seek/), written by
`bt-seek new {kind} {name}`.

```
python3 -m pip install -e .            # registers the {kind} '{name}' through its entry point
python3 -m pytest                       # its tests{checker}
bt-seek run trees/{name}.yaml           # a run-and-tumble tree that uses it
```

- `{package}/__init__.py` holds the {kind}; `pyproject.toml` declares the entry point
  (`[project.entry-points."{group}"]`), which is all bt-seek needs to find it.
- `trees/{name}.yaml` is a tree file that uses it; `bt-seek validate trees/{name}.yaml` checks it.
'''


def _check_name(kind: str, name: str) -> str:
    """The class name for ``name``; a clear error for a name that cannot be a plugin's."""
    pattern = r"[A-Z][A-Za-z0-9]*" if kind == "behaviour" else r"[a-z][a-z0-9_]*"
    if not re.fullmatch(pattern, name) or keyword.iskeyword(name):
        example = "Hover" if kind == "behaviour" else "humidity"
        shape = "CamelCase, like the node types" if kind == "behaviour" else "lower case, digits and _"
        raise BtSeekError(f"new {kind} {name!r}: a {kind} name is {shape} (for example {example})")
    return name if kind == "behaviour" else "".join(part.capitalize() for part in name.split("_"))


#: What a behaviour scaffold is: a condition (a check that takes one tick) or an action (a motion that lasts).
BEHAVIOUR_KINDS = ("condition", "action")


def files(kind: str, name: str, units: str = "a.u.", behaviour_kind: str = "condition",
          sensor: str | None = None) -> dict[str, str]:
    """The package ``bt-seek new KIND NAME`` writes: relative path -> text. ``units`` are a sensor's (``ppm``,
    ``degC``); by default arbitrary units, ``a.u.``, until the author says what the sensor reads. A behaviour is a
    ``condition`` (the default) or an ``action`` (``behaviour_kind``); its tree seeks heat, or ``sensor`` (a sensor
    this command wrote, whose field it knows) when given."""
    if kind not in KINDS:
        raise BtSeekError(f"new {kind!r}: unknown kind", choices=KINDS, wrong=kind)
    if behaviour_kind not in BEHAVIOUR_KINDS:
        raise BtSeekError(f"new --kind {behaviour_kind!r}: a behaviour is a condition or an action",
                          choices=BEHAVIOUR_KINDS, wrong=behaviour_kind)
    cls = _check_name(kind, name)
    dist = name.lower().replace("_", "-")
    package = f"bt_seek_{name.lower()}"
    title = f"{cls} {kind}"
    from .. import __version__

    fields = dict(requires=".".join(__version__.split(".")[:2]), kind=kind, name=name, cls=cls, dist=dist,
                  package=package, title=title, group=GROUPS[kind], units=_check_units(units))
    fields["action"] = name.lower()
    tree = dict(name=name, sensor="heat", world="sim", stop=20.5, improving="SignalImproved", turn="Tumble")
    behaviour = _ACTION if behaviour_kind == "action" else _BEHAVIOUR
    body = {"sensor": (_SENSOR, _SENSOR_TEST), "behaviour": (behaviour, _BEHAVIOUR_TEST),
            "world": (_WORLD, _WORLD_TEST)}[kind]
    if kind == "sensor":
        tree.update(sensor=name, stop=70.0)
    elif kind == "world":
        tree.update(world=name)
    elif behaviour_kind == "action":
        tree.update(turn=cls)  # it searches where the tree tumbled
    else:
        tree.update(improving=cls)
    if kind == "behaviour" and sensor is not None:
        tree.update(sensor=sensor, stop=70.0)  # the scaffold sensor's field: 70 is met near its source
    checker = {"sensor": f", bt_seek.check_sensor among them (or: bt-seek check-sensor {name})",
               "world": ", bt_seek.check_world among them", "behaviour": ""}[kind]
    return {
        "pyproject.toml": _PYPROJECT.format(**fields),
        f"{package}/__init__.py": body[0].format(**fields),
        f"tests/test_{name.lower()}.py": body[1].format(**fields),
        f"trees/{name}.yaml": _TREE.format(**tree),
        "README.md": _README.format(**fields, checker=checker),
    }


def _check_units(units: str) -> str:
    """``units`` as the generated code can hold them: short printable text, no quotes or braces."""
    if not (0 < len(units) <= 20) or not units.isprintable() or set(units) & set("\"'{}\\"):
        raise BtSeekError(f"--units {units!r}: give the sensor's units as short text, like ppm or degC "
                          "(no quotes, braces or backslashes)")
    return units


def write_package(kind: str, name: str, folder: Path, units: str = "a.u.", behaviour_kind: str = "condition"
                  ) -> list[Path]:
    """Write the package into ``folder`` (which must not exist, or be empty); returns the files written."""
    content = files(kind, name, units, behaviour_kind)
    if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
        raise BtSeekError(f"{folder}: exists and is not an empty folder; choose another")
    from ..files import write_folder

    write_folder(folder, content)
    return [folder / rel for rel in content]


def add_to_package(kind: str, name: str, folder: Path, units: str = "a.u.", behaviour_kind: str = "condition"
                   ) -> list[Path]:
    """Add a plugin to a package ``bt-seek new`` wrote (``--into``): its module beside the package's first one, its
    test and its tree, and its entry point in ``pyproject.toml``; one package then holds a sensor and several
    behaviours. Nothing is written when a file or the entry point is there already, or the package is not one
    this command wrote. Returns the files written."""
    import tomllib

    from ..files import write_atomic

    project = folder / "pyproject.toml"
    try:
        data = tomllib.loads(project.read_text(encoding="utf-8"))
        package = data["tool"]["setuptools"]["packages"][0]
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError, KeyError, IndexError, TypeError) as exc:
        raise BtSeekError(f"new --into {folder}: not a package bt-seek new wrote (its pyproject.toml names no "
                          f"[tool.setuptools] packages: {exc})") from None
    if not isinstance(package, str) or not re.fullmatch(r"[a-z_][a-z0-9_]*", package):
        raise BtSeekError(f"new --into {folder}: its package {package!r} is not a plain package name")
    sensors = list(data.get("project", {}).get("entry-points", {}).get(GROUPS["sensor"], {}))
    fresh = files(kind, name, units, behaviour_kind, sensor=sensors[0] if sensors else None)
    module = name.lower()
    group = GROUPS[kind]
    if name in data.get("project", {}).get("entry-points", {}).get(group, {}):
        raise BtSeekError(f"new --into {folder}: it has a {kind} named {name} already (pyproject.toml, {group})")
    if (folder / package / f"{module}.py").exists() or module == "__init__":
        raise BtSeekError(f"new --into {folder}: {package}/{module}.py exists; choose another name")
    plugin = fresh[f"bt_seek_{module}/__init__.py"]
    test = fresh[f"tests/test_{module}.py"].replace(f"bt_seek_{module}", f"{package}.{module}")
    writes = {folder / package / f"{module}.py": plugin, folder / "tests" / f"test_{module}.py": test,
              folder / "trees" / f"{name}.yaml": fresh[f"trees/{name}.yaml"]}
    taken = [str(p.relative_to(folder)) for p in writes if p.exists()]
    if taken:
        raise BtSeekError(f"new --into {folder}: {', '.join(taken)} exist already; choose another name")
    text = project.read_text(encoding="utf-8")
    entry = f'{name} = "{package}.{module}:{_check_name(kind, name)}"'
    header = f'[project.entry-points."{group}"]'
    text = text.replace(header, f"{header}\n{entry}", 1) if header in text else \
        text.rstrip("\n") + f"\n\n{header}\n{entry}\n"
    if tomllib.loads(text)["project"]["entry-points"][group].get(name) != f"{package}.{module}:{_check_name(kind, name)}":
        raise BtSeekError(f"new --into {folder}: cannot add the entry point to its pyproject.toml")  # pragma: no cover
    for path, body in writes.items():
        path.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(path, body)
    write_atomic(project, text)
    return [*writes, project]
