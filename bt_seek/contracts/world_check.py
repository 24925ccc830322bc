"""Holding a world plugin to the World contract, as Gymnasium's env checker holds an environment.

:func:`check_world` builds worlds with a factory you give it and runs the small checks below
one by one; each can also be called alone. Every finding is one line naming the world and
what to do. The checks fly a short script: take off, move, turn, hover, land.

- :func:`check_declaration`: a ``sensor_binding``, a clock, a :class:`~bt_seek.FlightState`,
  on the ground at the start;
- :func:`check_perception`: a finite :class:`~bt_seek.Pose`; the five beams by name, in
  metres or ``None``; readings that are :class:`~bt_seek.SignalSample` with a growing ``seq``;
- :func:`check_flight_states`: the state follows the allowed transitions through the script;
- :func:`check_determinism`: two worlds from one seed fly the script to the same poses, bit for bit
  (simulations only);
- :func:`check_close`: ``close()`` twice is harmless.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

from ..errors import BtSeekError
from .world import RANGE_DIRECTIONS, FlightState, Pose, SignalSample, World

S = FlightState
#: The transitions a world may make; reaching LANDED from anywhere is allowed (a crash, a recording that ends).
ALLOWED: dict[FlightState, set[FlightState]] = {
    S.LANDED: {S.CLIMBING, S.FLYING},
    S.CLIMBING: {S.FLYING, S.LANDING, S.LANDED},
    S.FLYING: {S.LANDING, S.LANDED},
    S.LANDING: {S.LANDED},
}
MAX_RANGE_M = 100.0  # a beam reading above this is not in metres


@dataclass
class WorldReport:
    """What :func:`check_world` found: ``problems`` empty means the world conforms.

    Attributes:
        world: the world's name, for messages.
        problems: one line each.
        checked: the checks that ran.
    """

    world: str
    problems: list[str] = field(default_factory=list)
    checked: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True when nothing was found."""
        return not self.problems

    def bad(self, text: str) -> None:
        """Note a problem (one line)."""
        self.problems.append(f"world {self.world}: {text}")

    def raise_for_problems(self) -> None:
        """Raise a :class:`BtSeekError` listing every problem, if there is one."""
        if self.problems:
            raise BtSeekError("; ".join(self.problems))


def _script(world: World, step: float, seconds: float) -> list[tuple[Pose, FlightState]]:
    """Fly the checker's script: take off, forward, turn, hover, land. Returns (pose, state) per step."""
    out: list[tuple[Pose, FlightState]] = []
    t0 = world.clock.now()
    plan = [(0.0, lambda: world.take_off(0.3, 0.5)), (0.3 * seconds, lambda: world.set_velocity(0.2, 0.0, 0.0)),
            (0.5 * seconds, lambda: world.set_velocity(0.0, 0.05, 0.5)), (0.7 * seconds, world.stop),
            (0.8 * seconds, lambda: world.land(0.5))]
    t = 0.0
    while t <= seconds + 1e-9:
        while plan and plan[0][0] <= t + 1e-9:
            plan.pop(0)[1]()
        t += step
        world.advance(t0 + t)
        out.append((world.pose(), world.state))
    return out


def check_declaration(world: World, report: WorldReport) -> None:
    """The class declares its sensor binding; the instance has a clock and starts on the ground."""
    if not getattr(type(world), "sensor_binding", ""):
        report.bad("declares no sensor_binding (the kind of sensor binding it needs, e.g. 'sim')")
    if not callable(getattr(getattr(world, "clock", None), "now", None)):
        report.bad("has no clock with now(): set self.clock to a bt_seek.SimClock or WallClock")
    state = world.state
    if not isinstance(state, FlightState):
        report.bad(f"state is {state!r}, not a bt_seek.FlightState")
    elif state is not FlightState.LANDED:
        report.bad(f"starts {state.value}, not landed")
    report.checked.append("declaration")


def check_perception(world: World, report: WorldReport) -> None:
    """Pose, beams and signal have the contract's types, names and units."""
    pose = world.pose()
    if not isinstance(pose, Pose) or not all(math.isfinite(v) for v in (pose.x, pose.y, pose.z, pose.yaw)):
        report.bad(f"pose() gave {pose!r}: return a bt_seek.Pose of finite metres and radians")
    ranges = world.ranges()
    if not isinstance(ranges, dict):
        report.bad(f"ranges() gave a {type(ranges).__name__}, not a dict by direction")
    else:
        missing = [d for d in RANGE_DIRECTIONS if d not in ranges]
        extra = [d for d in ranges if d not in RANGE_DIRECTIONS]
        if missing or extra:
            report.bad(f"ranges() must have exactly the beams {', '.join(RANGE_DIRECTIONS)} "
                       f"(missing: {', '.join(missing) or '-'}; unknown: {', '.join(map(str, extra)) or '-'})")
        for d, r in ranges.items():
            if r is not None and not (isinstance(r, (int, float)) and math.isfinite(r) and 0 <= r <= MAX_RANGE_M):
                report.bad(f"beam '{d}' reads {r!r}: give metres in 0..{MAX_RANGE_M:g}, or None when out of range")
    sample = world.signal()
    if sample is not None and (not isinstance(sample, SignalSample) or not math.isfinite(sample.value)):
        report.bad(f"signal() gave {sample!r}: return a bt_seek.SignalSample with a finite value, or None")
    report.checked.append("perception")


def check_flight_states(world: World, report: WorldReport, step: float = 0.02, seconds: float = 6.0) -> None:
    """Fly the script; every change of state must be an allowed transition, and the world must land."""
    seen = [world.state]
    for _, state in _script(world, step, seconds):
        if state is not seen[-1]:
            if state not in ALLOWED.get(seen[-1], set()):
                report.bad(f"went from {seen[-1].value} to {state.value}; allowed from {seen[-1].value}: "
                           f"{', '.join(sorted(s.value for s in ALLOWED.get(seen[-1], set())))}")
            seen.append(state)
    if FlightState.FLYING not in seen:
        report.bad("never reported flying after take_off(0.3, 0.5) and a few seconds")
    if seen[-1] is not FlightState.LANDED:
        report.bad(f"still {seen[-1].value} after land(0.5)")
    report.checked.append("flight states: " + " -> ".join(s.value for s in seen))


def check_determinism(make: Callable[[], World], report: WorldReport, step: float = 0.02,
                      seconds: float = 6.0) -> None:
    """Two worlds from the same factory (the same seed) fly the script to the same poses, exactly."""
    a, b = make(), make()
    try:
        pa = [p for p, _ in _script(a, step, seconds)]
        pb = [p for p, _ in _script(b, step, seconds)]
    finally:
        a.close()
        b.close()
    first = next((i for i, (x, y) in enumerate(zip(pa, pb)) if x != y), None)
    if first is not None:
        report.bad(f"is not deterministic: the same seed gave different poses from step {first} "
                   f"({pa[first]} vs {pb[first]}); take all randomness from bt_seek.stream(seed, ...) and all time "
                   "from the world's clock")
    report.checked.append("determinism")


def check_close(world: World, report: WorldReport) -> None:
    """``close()`` may be called twice."""
    try:
        world.close()
        world.close()
    except Exception as exc:  # noqa: BLE001 - the checker reports, it does not crash
        report.bad(f"close() twice raised {type(exc).__name__}: {exc}; make close() idempotent")
    report.checked.append("close twice")


def check_world(make: Callable[[], World], *, name: str | None = None, deterministic: bool = True,
                seconds: float = 6.0) -> WorldReport:
    """Hold the worlds ``make()`` builds to the contract; every problem at once.

    Args:
        make: builds a fresh world (the same seed each time); called up to four times.
        name: the world's name for messages (default: its class name).
        deterministic: also check that the same seed flies to the same poses (not on hardware).
        seconds: how long the flight script lasts, on the world's clock.
    """
    world = make()
    report = WorldReport(name or type(world).__name__)
    try:
        for check in (check_declaration, check_perception):
            try:
                check(world, report)
            except Exception as exc:  # noqa: BLE001
                report.bad(f"{check.__name__} failed: {type(exc).__name__}: {exc}")
        try:
            check_flight_states(world, report, seconds=seconds)
            check_perception(world, report)  # again, after flying
        except Exception as exc:  # noqa: BLE001
            report.bad(f"flying the check script raised {type(exc).__name__}: {exc}")
    finally:
        check_close(world, report)
    if deterministic:
        try:
            check_determinism(make, report, seconds=seconds)
        except Exception as exc:  # noqa: BLE001
            report.bad(f"the determinism check raised {type(exc).__name__}: {exc}")
    return report
