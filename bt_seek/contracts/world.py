"""The World contract: what a robot can do and perceive.

A world mirrors cflib's MotionCommander velocity API so that a tree written
against the simulation flies unchanged on a Crazyflie: take off, land, a
body-frame velocity setpoint, stop. It reports what the robot may perceive
(pose estimate, range beams, the sensor's latest sample) and, separately, the
ground truth it has (true pose, collisions, distance to the source), which
metrics use and behaviours never see.
"""

from __future__ import annotations

import enum
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

from ..errors import WorldFault  # noqa: F401 - its home is errors; bt_seek.contracts.world.WorldFault still works
from ..clock import Clock
from ..section import Section
from ..params import Param

#: The Multi-ranger deck's beams, in the order they are recorded.
RANGE_DIRECTIONS: tuple[str, ...] = ("front", "back", "left", "right", "up")
#: The beams that look sideways, the ones obstacle avoidance reads.
HORIZONTAL_BEAMS: tuple[str, ...] = RANGE_DIRECTIONS[:4]
#: The horizontal beams, with their angle from the nose (radians, counter-clockwise).
BEAM_ANGLES: dict[str, float] = {"front": 0.0, "left": math.pi / 2, "back": math.pi, "right": -math.pi / 2}


class FlightState(enum.Enum):
    """Where a robot is in its flight, as every world reports it.

    The transitions a world must follow (``check_world`` tests them): ``LANDED`` -> ``CLIMBING``
    on :meth:`World.take_off`, ``CLIMBING`` -> ``FLYING`` at the commanded height, ``FLYING`` (or
    ``CLIMBING``) -> ``LANDING`` on :meth:`World.land`, ``LANDING`` -> ``LANDED`` on the ground.
    """

    LANDED = "landed"
    CLIMBING = "climbing"
    FLYING = "flying"
    LANDING = "landing"


@dataclass(frozen=True)
class Pose:
    """Position (m) and heading (rad, counter-clockwise from +x) in the world's frame (:attr:`World.pose_frame`)."""

    x: float
    y: float
    z: float
    yaw: float


@dataclass(frozen=True)
class SignalSample:
    """One reading of the scalar sensor.

    Attributes:
        value: the reading, in the sensor's units.
        t: the time it was taken, on the world's clock.
        seq: increments by one with every new reading, so a consumer can tell
            a fresh sample from the one it has already seen.
    """

    value: float
    t: float
    seq: int


@dataclass(frozen=True)
class GroundTruth:
    """What a world knows that the robot does not. Used only for metrics."""

    x: float
    y: float
    yaw: float
    source: tuple[float, float]
    distance_to_source: float
    collisions: int
    in_collision: bool
    success_radius: float


class World(ABC):
    """A place a robot flies in: a simulation or a real drone.

    Subclasses are registered in the ``bt_seek.worlds`` entry-point group.

    Attributes:
        sensor_binding: which sensor binding the world needs (``"sim"``, ``"crazyflie"``); a
            sensor declares each binding it has with :func:`bt_seek.binding`. Required.
        params: the world's own options (``world:`` section of a tree file).
        description: one line for ``bt-seek list``.

    What a world may and must not do:

    - commands never block; time passes only in :meth:`advance`;
    - :attr:`state` follows the :class:`FlightState` transitions;
    - perception (:meth:`pose`, :meth:`ranges`, :meth:`signal`) is what the robot could know;
      ground truth goes only through :meth:`ground_truth`;
    - the constructor checks options and the scenario but reaches no hardware that
      ``bt-seek validate`` would have to wait for, unless it is a hardware world, whose
      constructor connects (the crazyflie world does: an unreachable drone is an input error);
    - :meth:`close` may be called more than once and leaves a robot on the ground.

    Args:
        options: the checked values of ``params``.
        scenario: the tree file's ``scenario:`` section; the world checks it.
        sensor: the sensor instance the robot carries.
        seed: the run's seed; derive streams with :func:`bt_seek.rng.stream`.
    """

    sensor_binding: ClassVar[str] = ""
    params: ClassVar[tuple[Param, ...]] = ()
    #: the keys of the ``scenario:`` section the world reads, for the reference and ``bt-seek list
    #: --params`` (the world checks the section itself: a scenario has lists and nested keys)
    scenario_params: ClassVar[tuple[Param, ...]] = ()
    description: ClassVar[str] = ""

    clock: Clock

    #: Set when a registry loads the plugin: the name it is registered under.
    plugin_name: ClassVar[str | None] = None

    #: The frame :meth:`pose` is in, the same for every behaviour of a run: ``"arena"``, the scenario's (x and y
    #: in metres from its corner, yaw counter-clockwise from its +x; the source and the obstacles are in it), or
    #: ``"takeoff"``, the robot's own estimator's (origin where it took off, yaw 0 its heading then), where a
    #: real drone that was not told where it stands keeps its pose. A direction a behaviour holds (upwind, a
    #: bearing) means the same in every world only in the arena frame. summary.json records it (``pose_frame``).
    pose_frame: str = "arena"

    @classmethod
    def batch(cls, *, options: dict[str, Any], scenario: Section, sensor: Any, seeds: list[int]) -> Any:
        """This world for one episode per seed in ``seeds``, stepped together (a
        :class:`bt_seek.engines.batch.BatchWorld`), or ``None`` when it has no batch form, or none for this
        sensor; sweeps then run on the reference engine. The arguments are the constructor's."""
        return None

    def __init__(self, *, options: dict[str, Any], scenario: Section, sensor: Any, seed: int) -> None:
        from ..params import resolve_options

        self.options = resolve_options(tuple(self.params), options,
                                       f"world '{type(self).plugin_name or type(self).__name__}'")
        self.scenario = scenario
        self.sensor = sensor
        self.seed = seed

    # -- commands (MotionCommander-like, never blocking) -------------------
    @abstractmethod
    def take_off(self, height: float, velocity: float) -> None:
        """Start climbing to ``height`` metres at ``velocity`` m/s."""

    @abstractmethod
    def land(self, velocity: float) -> None:
        """Start descending to the ground at ``velocity`` m/s."""

    @abstractmethod
    def set_velocity(self, vx: float, vy: float, yaw_rate: float) -> None:
        """Body-frame velocity setpoint: forward m/s, left m/s, yaw rate rad/s (CCW)."""

    def stop(self) -> None:
        """Hover in place."""
        self.set_velocity(0.0, 0.0, 0.0)

    # -- perception --------------------------------------------------------
    @abstractmethod
    def pose(self) -> Pose:
        """The robot's own pose estimate."""

    @abstractmethod
    def ranges(self) -> dict[str, float | None]:
        """Range beam readings in metres by direction; ``None`` when out of range."""

    @abstractmethod
    def signal(self) -> SignalSample | None:
        """The sensor's latest sample, or ``None`` before the first one."""

    @property
    @abstractmethod
    def state(self) -> FlightState:
        """Where the robot is in its flight."""

    @property
    def flying(self) -> bool:
        """True once airborne at the commanded height, until landing starts."""
        return self.state is FlightState.FLYING

    @property
    def landed(self) -> bool:
        """True when on the ground (before take-off and after landing)."""
        return self.state is FlightState.LANDED

    def battery(self) -> float | None:
        """The charge left, as a fraction (1 full, 0 empty), where the world knows it; ``None`` (the
        default) where it does not. Perception puts it on the blackboard as ``battery``."""
        return None

    # -- time --------------------------------------------------------------
    @abstractmethod
    def advance(self, until: float) -> None:
        """Let the world run until ``until`` seconds on its clock."""

    # -- ground truth (None where a world has none) --------------------------
    def ground_truth(self) -> GroundTruth | None:
        """What the world knows that the robot does not, for metrics; ``None`` on hardware."""
        return None

    def static_scene(self) -> dict[str, Any]:
        """Arena, obstacles, source and start, for records and pictures (may be empty)."""
        return {}

    def field_map(self, cells: int = 120) -> tuple[Any, tuple[float, float, float, float]] | None:
        """The sensor's noiseless field over the arena: (values H x W, (x0, x1, y0, y1)), or None."""
        return None

    def overlay(self, points: bool = True) -> dict[str, Any]:
        """What the world shows over the map at this moment (its sensor model's :meth:`FieldModel.overlay`:
        ``points``, name -> (positions N x 2, radii N), and ``hit``); empty by default and on hardware."""
        return {}

    def reading_source(self) -> Any:
        """The object whose ``sample()`` makes this world's readings (a simulation's :class:`FieldModel`), so that a
        reading that is not a number is named at its line; ``None`` (the default, and on hardware): not known."""
        return None

    def record_flight(self, folder: Any) -> None:
        """Called once before the first tick when the run keeps a record; ``folder`` is a
        :class:`pathlib.Path` inside it that the world may fill (a hardware flight log)."""

    def observe(self, t: float, action: str) -> None:
        """Called after every tick with the run's time and the active behaviour's action
        (``run``, ``tumble``, ``avoid``...), for worlds that log or compare decisions."""

    def decision_points(self) -> list[float] | None:
        """For a world driven by a log: the run times (s) at which the recorded robot decided.

        The runner then halts the tree and ticks it afresh at each of them, reports what it chose
        through :meth:`on_decision`, and between them leaves the world to carry out the recorded
        decision (see ``Runner._replay_loop``). ``None`` (the default): the world is driven by the
        clock, as simulations and robots are.
        """
        return None

    def replay_end(self) -> float:
        """For a log-driven world: the run time (s) at which its recording ends."""
        return 0.0

    def tree_on_board(self) -> Any:
        """For a robot that runs the tree itself (its C, as the app of ``bt-seek export --format
        crazyflie-app``): what reports the tree's ticks, with ``start(params, seed)`` (upload the tree's
        parameters, start the run) and ``view()`` (the latest ``status``, ``action``, ``decision``,
        ``decisions``, ``phase`` and ``end`` codes, as the app logs them). The runner then watches the
        tree instead of ticking it, and sends nothing the robot would fly. ``None`` (the default): the
        runner ticks the tree."""
        return None

    def on_decision(self, index: int, t: float, kind: str) -> None:
        """For a log-driven world: the tree's decision at decision point ``index`` (time ``t``);
        ``kind`` is ``run``, ``tumble``, ``avoid``, ``declare``, or '' if it made none."""

    def report(self) -> dict[str, Any]:
        """What the world adds to the run's summary (under ``world_report``); empty by default."""
        return {}

    def landing_reason(self) -> str | None:
        """Why the world put the robot down by itself, as the run's outcome (``battery``: the
        flight-time budget ran out), or ``None`` if it did not. The runner ends a run that has
        landed with this outcome instead of ``landed``."""
        return None

    def close(self) -> None:
        """Release resources; on hardware, make sure the drone is down."""
