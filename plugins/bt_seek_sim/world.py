"""The pymunk simulation world: a walled arena, obstacles, a drone, its beams and its sensor.

Units are SI throughout (metres, seconds, radians). The drone is a 112 mm
disc, a dynamic pymunk body whose velocity tracks the commanded body-frame
setpoint through a first-order response (the Crazyflie's velocity loop), so
it cannot teleport and cannot pass through an obstacle: pymunk's solver keeps
it out, and every contact that begins is counted as a collision. pymunk's
default collision slop (0.1) is sized for pixels; here it is a tenth of a
millimetre. Time advances only in fixed physics steps on a SimClock.
"""

from __future__ import annotations

import math
from typing import Any

import pymunk

from bt_seek import (
    FlightState,
    BEAM_ANGLES,
    FieldModel,
    GroundTruth,
    Param,
    Pose,
    Probe,
    Section,
    Sensor,
    SignalSample,
    SimClock,
    World,
    stream,
)

from . import ranger
from .dynamics import ARRIVED_M, MAX_COMMAND_SPEED, gain, substeps
from . import scenario as scenario_mod
from .raycast import Scene, inside_obstacles, wall_boxes

# Flight-time budget. Bitcraze gives the Crazyflie 2.1 "7 minutes" of flight on its stock 250 mAh
# battery with no deck and a 15 g payload limit. The paper's drone carried a Flow deck v2 (1.6 g),
# a Multi-ranger (2.3 g) and a sensor deck, and with three decks a Crazyflie flies about 6-7
# minutes. We take the low end, 6 minutes airborne, so no run counts on flight the drone lacks.
BATTERY_S = 360.0

#: A physics step is split into at most this many sub-steps, however fast the drone is commanded to go (a
#: bounded cost per step: a speed of 1e30 m/s must not mean 1e30 sub-steps).
MAX_SUBSTEPS = 64

DRONE, OBSTACLE = 1, 2
_CAT_DRONE, _CAT_OBSTACLE = 0b01, 0b10
_BEAMS = tuple(BEAM_ANGLES.items())


class _OneDrone:
    """A world's commands and perception as one drone's (``self._d``, a :class:`_Drone`): the sim world's are drone
    0's, a :class:`_DroneView`'s its drone's."""

    _d: "_Drone"

    def take_off(self, height: float, velocity: float) -> None:
        self._d.take_off(height, velocity)

    def land(self, velocity: float) -> None:
        self._d.land(velocity)

    def set_velocity(self, vx: float, vy: float, yaw_rate: float) -> None:
        self._d.set_velocity(vx, vy, yaw_rate)

    def pose(self) -> Pose:
        return self._d.pose()

    def ranges(self) -> dict[str, float | None]:
        return self._d.ranges

    def signal(self) -> SignalSample | None:
        return self._d.sample

    @property
    def state(self) -> FlightState:
        return self._d.state

    def ground_truth(self) -> GroundTruth:
        return self._d.ground_truth()

    def battery(self) -> float | None:
        """The share of the flight-time budget (``battery``) still left; ``None`` with no budget."""
        return self._d.battery()

    def landing_reason(self) -> str | None:
        """``battery`` once the flight-time budget has run out and the drone was put down."""
        return self._d.landing_reason()

    def report(self) -> dict[str, Any]:
        """The battery budget, the flight time spent, and whether it ran out."""
        return self._d.report()


class SimWorld(_OneDrone, World):
    """A 2-D pymunk arena with a simulated Crazyflie flying at a fixed height."""

    sensor_binding = "sim"
    description = "pymunk simulation: walled arena, disc/box obstacles, multiranger, simulated sensor"
    scenario_params = scenario_mod.SCENARIO_PARAMS
    params = (
        Param("physics_hz", float, 50.0, unit="Hz", min=10.0, max=10_000.0, description="physics step rate"),
        Param("max_step_distance", float, 0.005, unit="m", min=0.0001, max=0.05,
              description="physics steps are split so that the drone moves at most this far in one; it bounds "
                          "how deep a contact can get before the solver pushes the drone out"),
        Param("drone_radius", float, 0.056, unit="m", min=0.005, max=1.0,
              description="the drone's radius (Crazyflie 2.1: 112 mm across)"),
        Param("velocity_tau", float, 0.3, unit="s", min=0.0, max=10.0,
              description="time constant of the velocity response to a setpoint"),
        Param("yaw_tau", float, 0.05, unit="s", min=0.0, max=10.0,
              description="time constant of the yaw-rate response"),
        Param("range_max", float, 4.0, unit="m", min=0.1, max=100.0,
              description="range beyond which a beam reads nothing (VL53L1X: about 4 m)"),
        Param("beam_fov", float, 27.0, unit="deg", min=0.0, max=90.0,
              description="field of view of each range beam (VL53L1X: 27 deg); the nearest hit in it is read"),
        Param("beam_rays", int, 3, min=1, max=64, description="rays cast across each beam's field of view"),
        Param("range_hz", float, 10.0, unit="Hz", min=0.1, max=1000.0, description="range beam refresh rate"),
        Param("range_noise", float, 1.0, min=0.0, max=10.0,
              description="scale of the range noise, dropouts and spurious far readings (0: exact readings)"),
        Param("sensor_noise", float, 1.0, min=0.0, max=100.0,
              description="scale passed to the sensor model's noise (0: noiseless)"),
        Param("battery", float, BATTERY_S, unit="s", min=0.0, max=1e6,
              description="flight-time budget from the start of the take-off; when it runs out the drone lands "
                          "by itself and the run ends with outcome 'battery' (0: no limit)"),
        Param("battery_land_velocity", float, 0.2, unit="m/s", min=0.01, max=5.0,
              description="descent rate of the landing when the battery runs out"),
    )

    @classmethod
    def batch(cls, *, options: dict[str, Any], scenario: Section, sensor: Sensor, seeds: list[int]) -> Any:
        """One episode per seed, stepped together (``batch.py``). A sensor model without a batch form of its
        own runs as one reference model per episode (``PerEpisodeField``). A swarm (``scenario.drones: N``) is
        N rows an episode, one a drone, sensing one field: shared by the batch form (``BatchField.share``), or,
        where that cannot share (the gas plume's), by the reference models as they share (``FieldModel.share``)."""
        import numpy as np

        from bt_seek import FieldModel, PerEpisodeField

        drones = scenario.value(scenario_mod.SCENARIO_PARAMS_BY_NAME["drones"])
        rows = len(seeds) * drones
        model = sensor.binding("sim")
        field = model.batch(rows)
        if field is None:
            field = PerEpisodeField([sensor.binding("sim") for _ in range(rows)])
        shared = drones > 1 and type(model).share is not FieldModel.share
        if shared:  # the drones sense one field: the batch form must share it as the model does
            leaders = np.repeat(np.arange(0, rows, drones), drones)
            try:
                field.share(leaders)
            except NotImplementedError:  # a batch form that cannot share: the reference models, shared as they share
                field = PerEpisodeField([sensor.binding("sim") for _ in range(rows)])
                field.share(leaders)
        from .batch import SimBatch

        return SimBatch(options, scenario, sensor, seeds, field)

    def __init__(self, *, options: dict[str, Any], scenario: Section, sensor: Sensor, seed: int) -> None:
        super().__init__(options=options, scenario=scenario, sensor=sensor, seed=seed)
        self.clock = SimClock()
        self.radius = options["drone_radius"]
        self.sc = scenario_mod.parse(scenario, seed, self.radius)
        self._dt_ns = round(1e9 / options["physics_hz"])
        self._range_ns = round(1e9 / options["range_hz"])
        self._sensor_ns = round(1e9 / sensor.rate_hz)
        self._ray_offsets = ranger.ray_offsets(options["beam_rays"], math.radians(options["beam_fov"]))
        self._yaw_tau, self._velocity_tau = options["yaw_tau"], options["velocity_tau"]
        self._max_step = options["max_step_distance"]
        self._source3 = (self.sc.source[0], self.sc.source[1], 0.0)
        self._build_space()
        # drone 0 draws from the streams a one-drone world always has; drone k from streams of its own
        starts = [(self.sc.start[0], self.sc.start[1], self.sc.start_yaw), *self.sc.team]
        self._drones: list[_Drone] = []
        for k, (x, y, yaw) in enumerate(starts):
            self._drones.append(_Drone(self, k, (x, y), yaw, sensor, seed))
        self._d = self._drones[0]
        self.space.on_collision(DRONE, OBSTACLE, begin=self._begin_contact, separate=self._end_contact)
        self.space.on_collision(DRONE, DRONE, begin=self._begin_contact, separate=self._end_contact)
        self.body = self._d.body
        self.model: FieldModel = self._d.model
        self._views: list[World] = [self, *(_DroneView(self, d) for d in self._drones[1:])]
        for d in self._drones:
            d.on_schedule(self.clock.ns)

    def drones(self) -> list[World]:
        """Every drone in the arena, as a world of its own (drone 0 is this world): each one's commands, perception
        and ground truth. The arena is stepped once for all of them (:meth:`advance`, on this world only)."""
        return list(self._views)

    # -- construction ---------------------------------------------------------
    def _build_space(self) -> None:
        sc = self.sc
        space = pymunk.Space()
        space.gravity = (0.0, 0.0)
        space.collision_slop = 1e-4
        space.collision_bias = 0.5**50  # push out half of any overlap per 20 ms (pymunk's default: 10 %/frame)
        space.iterations = 20
        static = space.static_body
        # walls are 1 m thick boxes outside the arena, so nothing can tunnel through them in one step
        w, h = sc.width, sc.height
        walls = list(wall_boxes(w, h))
        boxes = []
        discs = []
        for o in sc.obstacles:
            if isinstance(o, scenario_mod.Disc):
                discs.append((o.x, o.y, o.r))
            else:
                hw, hh = o.w / 2, o.h / 2
                boxes.append((o.x - hw, o.y - hh, o.x + hw, o.y + hh))
        shapes: list[pymunk.Shape] = [pymunk.Poly(static, [(x0, y0), (x1, y0), (x1, y1), (x0, y1)])
                                      for x0, y0, x1, y1 in walls + boxes]
        shapes += [pymunk.Circle(static, r, (x, y)) for x, y, r in discs]
        for s in shapes:
            s.collision_type = OBSTACLE
            s.filter = pymunk.ShapeFilter(categories=_CAT_OBSTACLE)
            s.elasticity = 0.0
            s.friction = 0.0
        self._static_shapes = shapes  # added with drone 0's body, in the order a one-drone world always had
        self.space = space
        self._by_shape: dict[pymunk.Shape, _Drone] = {}
        self.scene = Scene(w, h, boxes, discs)  # the same shapes, for beams and lines of sight (raycast.py)

    def _begin_contact(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        for shape in arbiter.shapes:  # a contact with an obstacle counts for the drone; between drones, for both
            d = self._by_shape.get(shape)
            if d is not None:
                d.collisions += 1
                d.contacts += 1

    def _end_contact(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: Any) -> None:
        for shape in arbiter.shapes:
            d = self._by_shape.get(shape)
            if d is not None:
                d.contacts = max(0, d.contacts - 1)

    def field_map(self, cells: int = 120) -> tuple[Any, tuple[float, float, float, float]]:
        import numpy as np

        w, h = self.sc.width, self.sc.height
        step = max(w, h) / cells
        nx, ny = max(2, round(w / step)), max(2, round(h / step))
        z = 0.3
        key = (nx, ny)
        if getattr(self, "_field_map", (None,))[0] != key:  # a plume's time-mean takes a while: once a run
            xs, ys = (np.arange(nx) + 0.5) * w / nx, (np.arange(ny) + 0.5) * h / ny
            mean_map = getattr(self.model, "mean_map", None)  # a model written before it was part of the contract
            values = mean_map(xs, ys, z, self._source3) if mean_map is not None else None
            if values is None:
                values = np.array([[self.model.expected(x, y, z, self._source3) for x in xs] for y in ys], dtype=float)
            self._field_map = (key, np.asarray(values, dtype=float))
        return self._field_map[1], (0.0, w, 0.0, h)

    def reading_source(self) -> FieldModel:
        """The sensor model: its ``sample()`` makes the readings."""
        return self.model

    def overlay(self, points: bool = True) -> dict[str, Any]:
        """The sensor model's overlay (a plume's puffs and hit), for pictures; nothing for a model without one."""
        overlay = getattr(self.model, "overlay", None)
        return overlay(points) if overlay is not None else {}

    def static_scene(self) -> dict[str, Any]:
        return {**self.sc.to_json(), "drone_radius": self.radius, "sensor_units": self.sensor.units}

    # -- time -----------------------------------------------------------------------
    def advance(self, until: float) -> None:
        until_ns = round(until * 1e9)
        clock = self.clock
        drones = self._drones
        while clock.ns < until_ns:
            step = min(self._dt_ns, until_ns - clock.ns)
            for d in drones:
                d.drain(step)
            self._step(step * 1e-9)
            clock.advance_ns(step)
            for d in drones:
                d.on_schedule(clock.ns)

    def _step(self, dt: float) -> None:
        """One physics step of every drone: yaw, then the horizontal motion in shared sub-steps (as many as the
        fastest drone needs), then the height."""
        moves = [d.start_step(dt) for d in self._drones]
        speed = max(m[0] for m in moves)
        # split the step where a drone is fast, so a contact starts shallow and nothing tunnels
        n = min(MAX_SUBSTEPS, substeps(speed * dt / self._max_step))  # bounded, whatever the speed
        h = dt / n
        a = gain(h, self._velocity_tau)
        step = self.space.step
        drones = self._drones
        for i in range(n):
            for d, (_, tx, ty, vx, vy) in zip(drones, moves):
                if i:
                    vx, vy = d.body.velocity
                d.body.velocity = (vx + (tx - vx) * a, vy + (ty - vy) * a)
            step(h)
        for d in self._drones:
            d.end_step(dt)

    def line_of_sight(self, a: tuple[float, float], b: tuple[float, float]) -> bool:
        """True when no obstacle lies on the straight segment from ``a`` to ``b`` (sensor shadows)."""
        return self.scene.clear(a[0], a[1], b[0], b[1])

    def beam_scene(self, d: "_Drone") -> Scene:
        """What drone ``d``'s beams can hit: the walls and obstacles, and the other drones, as discs."""
        others = tuple((*o.body.position, self.radius) for o in self._drones if o is not d)
        if not others:
            return self.scene
        s = self.scene
        return Scene(s.width, s.height, s.boxes, s.discs + others)


def drone_sensor_stream(sensor: Sensor, seed: int, k: int) -> Any:
    """Drone ``k``'s sensor stream: drone 0's is the one-drone world's, another's a stream of its own."""
    return sensor.stream(seed) if k == 0 else stream(seed, "sensor", type(sensor).__name__, "drone", str(k))


class _Drone:
    """One drone in the arena: its body, its flight state, its sensor model and readings, its beams."""

    def __init__(self, world: SimWorld, k: int, start: tuple[float, float], yaw: float, sensor: Sensor,
                 seed: int) -> None:
        self.world, self.k = world, k
        opts = world.options
        body = pymunk.Body(0.027, math.inf)
        body.position = start
        shape = pymunk.Circle(body, world.radius)
        shape.collision_type = DRONE
        shape.filter = pymunk.ShapeFilter(categories=_CAT_DRONE)
        shape.elasticity = 0.0
        shape.friction = 0.0
        world.space.add(body, shape, *(world._static_shapes if k == 0 else ()))
        world._by_shape[shape] = self
        self.body = body
        self.z = 0.0
        self.z_target = 0.0
        self.z_rate = 0.0
        self.state = FlightState.LANDED
        self.cmd = (0.0, 0.0, 0.0)
        self.yaw = yaw
        self.yaw_rate = 0.0
        self.collisions = 0
        self.contacts = 0
        self.airborne_ns = 0  # time since the take-off began, for the battery
        self.battery_out = False
        self._range_rng = stream(seed, "world", "ranges") if k == 0 else stream(seed, "world", "ranges", str(k))
        # the sensor: drone 0's is the one-drone world's; another's senses the same field where the model says how
        self.model: FieldModel = sensor.binding("sim")
        if k:  # the same episode's field: what drone 0's model drew of it (a heat model's day's air), where it says
            world._drones[0].model.share(self.model)
        self.model.noise_scale = opts["sensor_noise"]
        scene = world.scene
        if scene.discs or scene.boxes:  # for a field whose flow they block (a plume's puffs)
            self.model.obstacle_at = lambda x, y: inside_obstacles(scene, x, y)
        rng = drone_sensor_stream(sensor, seed, k)
        self.model.reset(rng, self.probe())
        self.sample: SignalSample | None = None
        self.seq = -1
        self.next_sample_ns = 0
        self.next_range_ns = 0
        self.ranges: dict[str, float | None] = {}

    # -- commands ---------------------------------------------------------------
    def take_off(self, height: float, velocity: float) -> None:
        if self.battery_out:
            return
        self.z_target, self.z_rate, self.state = height, velocity, FlightState.CLIMBING

    def land(self, velocity: float) -> None:
        if self.state is not FlightState.LANDED:
            self.z_target, self.z_rate, self.state = 0.0, velocity, FlightState.LANDING
            self.cmd = (0.0, 0.0, 0.0)

    def set_velocity(self, vx: float, vy: float, yaw_rate: float) -> None:
        if self.state in (FlightState.FLYING, FlightState.CLIMBING):
            speed = math.hypot(vx, vy)
            if speed > MAX_COMMAND_SPEED:
                vx, vy = vx * MAX_COMMAND_SPEED / speed, vy * MAX_COMMAND_SPEED / speed
            self.cmd = (vx, vy, yaw_rate)

    # -- perception ---------------------------------------------------------------
    def pose(self) -> Pose:
        x, y = self.body.position
        return Pose(x, y, self.z, self.yaw)

    def ground_truth(self) -> GroundTruth:
        x, y = self.body.position
        sc = self.world.sc
        sx, sy = sc.source
        return GroundTruth(x, y, self.yaw, sc.source, math.hypot(x - sx, y - sy), self.collisions,
                           self.contacts > 0, sc.success_radius)

    def probe(self) -> Probe:
        x, y = self.body.position
        w = self.world
        return Probe(w.clock.now(), x, y, self.z, w._source3, w.line_of_sight)

    # -- the battery ------------------------------------------------------------------
    def battery(self) -> float | None:
        budget = self.world.options["battery"]
        return max(0.0, 1.0 - self.airborne_ns * 1e-9 / budget) if budget > 0 else None

    def landing_reason(self) -> str | None:
        return "battery" if self.battery_out else None

    def report(self) -> dict[str, Any]:
        budget = self.world.options["battery"]
        return {"battery_s": budget, "flight_time_s": round(self.airborne_ns * 1e-9, 3),
                "battery_out": self.battery_out}

    def drain(self, step_ns: int) -> None:
        """Count flight time; when the budget is spent, land at once (commands are ignored from here)."""
        if self.state is FlightState.LANDED:
            return
        self.airborne_ns += step_ns
        opts = self.world.options
        budget = opts["battery"]
        if budget > 0 and not self.battery_out and self.airborne_ns >= round(budget * 1e9):
            self.battery_out = True
            self.cmd = (0.0, 0.0, 0.0)
            self.z_target, self.z_rate = 0.0, opts["battery_land_velocity"]
            self.state = FlightState.LANDING

    # -- a physics step, in three parts (the world shares the sub-steps) ------------------------
    def start_step(self, dt: float) -> tuple[float, float, float, float, float]:
        """The yaw's response; the horizontal target velocity in the world frame: (speed, tx, ty, vx, vy)."""
        vx_b, vy_b, wz = self.cmd
        if self.state is FlightState.LANDED:
            vx_b = vy_b = wz = 0.0
        # yaw: first-order response of the rate, integrated
        self.yaw_rate += (wz - self.yaw_rate) * gain(dt, self.world._yaw_tau)
        self.yaw = (self.yaw + self.yaw_rate * dt + math.pi) % (2 * math.pi) - math.pi
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        tx, ty = c * vx_b - s * vy_b, s * vx_b + c * vy_b
        vx, vy = self.body.velocity
        return max(math.hypot(vx, vy), math.hypot(tx, ty)), tx, ty, vx, vy

    def end_step(self, dt: float) -> None:
        """The height: climbs and descents at the commanded rate."""
        if self.state in (FlightState.CLIMBING, FlightState.LANDING):
            dz = self.z_target - self.z
            move = math.copysign(min(abs(dz), self.z_rate * dt), dz)
            self.z += move
            if abs(self.z_target - self.z) < ARRIVED_M:
                self.z = self.z_target
                if self.state is FlightState.CLIMBING:
                    self.state = FlightState.FLYING
                else:
                    self.state = FlightState.LANDED
                    self.body.velocity = (0.0, 0.0)
                    self.yaw_rate = 0.0

    def on_schedule(self, ns: int) -> None:
        w = self.world
        if ns >= self.next_range_ns:
            self.next_range_ns += w._range_ns
            self.ranges = self._read_ranges()
        if ns >= self.next_sample_ns:
            self.next_sample_ns += w._sensor_ns
            self.seq += 1
            value = self.model.read(self.probe())
            self.sample = SignalSample(value, ns * 1e-9, self.seq)

    def _read_ranges(self) -> dict[str, float | None]:
        x, y = self.body.position
        w = self.world
        rmax = w.options["range_max"]
        noise = w.options["range_noise"]
        out: dict[str, float | None] = {}
        first_hit = w.beam_scene(self).first_hit
        for name, rel in _BEAMS:
            alpha = 2.0
            for off in w._ray_offsets:
                a = self.yaw + rel + off
                hit = first_hit(x, y, x + rmax * math.cos(a), y + rmax * math.sin(a))
                if hit is not None and hit < alpha:
                    alpha = hit
            out[name] = ranger.reading(alpha * rmax if alpha <= 1.0 else None, self._range_rng, noise, rmax)
        if w.sc.ceiling is None:
            out["up"] = None
        else:
            up = w.sc.ceiling - self.z
            out["up"] = up if 0 <= up <= rmax else None
        return out


class _DroneView(_OneDrone, World):
    """Drone k (>= 1) of a :class:`SimWorld`, as a world of its own: its commands, perception and ground truth.
    The arena steps once for every drone: :meth:`advance` is the world's."""

    sensor_binding = "sim"

    def __init__(self, world: SimWorld, drone: _Drone) -> None:  # noqa: D107 - not a world a tree file makes
        self.options, self.sensor, self.seed = world.options, world.sensor, world.seed
        self.clock = world.clock
        self._w, self._d = world, drone

    def reading_source(self) -> FieldModel:
        return self._d.model

    def static_scene(self) -> dict[str, Any]:
        return self._w.static_scene()

    def advance(self, until: float) -> None:
        raise RuntimeError("a drone's view does not step the arena: advance the world (drones()[0])")
