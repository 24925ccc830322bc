"""A metal-oxide gas sensor in an intermittent plume: the ``gas`` sensor plugin.

The field is a filament plume (:mod:`bt_seek_gas.plume`, Farrell et al. 2002) released at the source and carried
by a meandering wind; the sensor is a metal-oxide (MOX) element of the kind flown on Crazyflies (Burgués et al.
2019, the "Smelling Nano Aerial Vehicle": a Crazyflie 2.0 with a deck of two Figaro TGS 8100 MEMS sensors). A MOX
element answers gas as two first-order lags of different speed, a fast response and a slow recovery (Monroy et
al. 2012, "Overcoming the slow recovery of MOX gas sensors through a system modeling approach", Sensors 12:
recovery tens of seconds for bulk MOX sensors), so a sensor that crossed a burst still reads it seconds later,
and a short burst never reaches its full height. On top: a baseline that differs from flight to flight and
drifts (a random walk), white noise, and the read-out's step.

Obstacles (the world's ``obstacle_at``) hold the puffs back: a puff whose step would end in one stays where it was,
so a shadow falls downwind of it; the wind itself blows through them (no wake, no flow round them). What is not
modelled (docs/plumes.md): that wake, the drone's own downwash stirring the plume, and a third dimension (the plume
is the flight's plane: the leak at the drone's height; the puffs wander vertically about it).
No gas flight is in ../shared/seed-data, so the sensor's settings are the sources' orders of magnitude, not a fit.

The wind blows toward ``wind_dir`` (degrees, counter-clockwise from +x). The Crazyflie carries no wind sensor; a
tree is given the wind's direction as a parameter it shares with this sensor (``wind_dir: "{wind_dir}"``), the
"known wind direction" of the literature's indoor trials.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from bt_seek import BatchDraws, BatchField, BtSeekError, FieldModel, LogBinding, Param, Probe, Sensor, binding_for

from .plume import FilamentPlume, PlumeSettings

#: The plume's settings in a room-sized region: pompy's (Farrell's) model with its lengths scaled from its
#: 50 m default region to a 12 m one and its wind from 1 to 0.5 m/s (docs/plumes.md gives the scaling).
WIND_SPEED = 0.5
DIFFUSIVITY = 2.0  # the wind field's k_x = k_y (m^2/s): pompy's 20 scaled by (length 0.2) x (speed 0.5)
NOISE_GAIN = 0.5  # the corners' meander: its standard deviation 0.35 m/s, the plume swinging some 35 degrees
MIXING = 0.3  # the puffs' own random velocity (m/s): a diffusion of 0.0045 m^2/s at the 0.1 s step
SPREAD_RATE = 0.005  # m^2/s: a puff 0.16 m across 5 s from the source
RELEASE_RATE = 10.0  # puffs a second (pompy's default)
PUFF_AMOUNT = 0.03  # ppm m^3 a puff: a mean of 2 ppm 1 m downwind, 0.1-0.3 ppm at 3-5 m (docs/plumes.md)
TAU_RISE = 1.0  # s: the MEMS element's response (a few tenths of the bulk sensors' seconds to tens)
TAU_DECAY = 6.0  # s: its recovery, slower than the response
BASELINE_SPREAD = 0.2  # ppm: each flight's baseline drawn in +- this
DRIFT = 0.002  # ppm / sqrt(s): the baseline's random walk
WHITE = 0.03  # ppm
RESOLUTION = 0.001  # ppm: the read-out's step
#: A hit in pictures: a filament at the drone, the plume's own concentration (before the sensor's lag) over this,
#: three times the sensor's white noise.
HIT_PPM = 0.1
#: The time-mean pictures shade: the plume sampled this long (s), every MEAN_EVERY s, on a stream of its own.
MEAN_SECONDS = 300.0
MEAN_EVERY = 0.5


def settings_of(o: dict) -> PlumeSettings:
    """The plume's settings (in its own frame: the source at the origin, the wind along +x) from the options."""
    up, down, half = o["upwind_m"], o["downwind_m"], o["half_width_m"]
    return PlumeSettings(
        region=(-up, down, -half, half), source=(0.0, 0.0, 0.0), wind_u=o["wind_speed"], wind_v=0.0,
        grid_x=max(3, int(round((up + down) / o["grid_m"])) + 1), grid_y=max(3, int(round(2 * half / o["grid_m"])) + 1),
        k_x=o["diffusivity"], k_y=o["diffusivity"], noise_gain=o["noise_gain"], noise_damp=o["noise_damp"],
        noise_bandwidth=o["noise_bandwidth"], centre_rel_diff_scale=o["mixing"], puff_init_rad=o["puff_init_rad"],
        puff_spread_rate=o["puff_spread_rate"], puff_release_rate=o["release_rate"],
        init_num_puffs=o["init_num_puffs"], max_puffs=o["max_puffs"], model_z_disp=True, puff_amount=o["puff_amount"])


def to_plume_frame(dx, dy, wind_dir: float):  # noqa: ANN001, ANN201 - numbers or arrays alike
    """An offset from the source in the plume's frame: along the wind (toward ``wind_dir``, degrees), and across it."""
    c, s = math.cos(math.radians(wind_dir)), math.sin(math.radians(wind_dir))
    return dx * c + dy * s, -dx * s + dy * c


def from_plume_frame(along, across, wind_dir: float):  # noqa: ANN001, ANN201 - numbers or arrays alike
    """The inverse of :func:`to_plume_frame`: an offset from the source in the world."""
    c, s = math.cos(math.radians(wind_dir)), math.sin(math.radians(wind_dir))
    return along * c - across * s, along * s + across * c


def plume_step(settings: PlumeSettings, period: float) -> tuple[float, int]:
    """The plume's step and its steps a reading: the sensor's period split into steps no longer than 0.1 s and
    the model's stable step."""
    k = max(1, math.ceil(period / min(0.1, settings.stable_dt()) - 1e-9))
    return period / k, k


def draw_seeds(rngs: list[np.random.Generator]) -> np.ndarray:
    """Each episode's two seeds, (episodes, 2): its plume's stream, then its sensor's, drawn from its own stream."""
    return np.array([rng.integers(0, 2**63, size=2) for rng in rngs], dtype=np.int64).reshape(len(rngs), 2)


class _Mox:
    """The sensor's arithmetic on arrays (one episode or many): the same code for the sim model and the batch."""

    def __init__(self, o: dict, period: float, n: int) -> None:
        self.o, self.period, self.n = o, period, n
        self.settings = settings_of(o)
        self.dt, self.k = plume_step(self.settings, period)
        self.up = 1.0 - math.exp(-self.dt / o["tau_rise"])  # the sensor's lag over one plume step, rising
        self.down = 1.0 - math.exp(-self.dt / o["tau_decay"])  # ... and falling
        self.noise_scale = 1.0
        self.obstacle_at = None  # the world's obstacles (FieldModel.obstacle_at), blocking the puffs
        self.plume: FilamentPlume | None = None

    def frame(self, x: np.ndarray, y: np.ndarray, source: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points in the plume's frame: from the source, the wind along +x."""
        return to_plume_frame(x - source[:, 0], y - source[:, 1], self.o["wind_dir"])

    def reset(self, rngs: list[np.random.Generator], x: np.ndarray, y: np.ndarray, source: np.ndarray) -> None:
        seeds = draw_seeds(rngs)
        self.start(seeds[:, 0], seeds[:, 1], x, y, source)

    def start(self, plume_seeds: np.ndarray, noise_seeds: np.ndarray, x: np.ndarray, y: np.ndarray,
              source: np.ndarray) -> None:
        """:meth:`reset` from each episode's two seeds (:func:`draw_seeds`): the plume's, then the sensor's."""
        o = self.o
        self.plume_rngs = [np.random.default_rng(int(s)) for s in plume_seeds]
        noise_rngs = [np.random.default_rng(int(s)) for s in noise_seeds]
        settings = self.settings
        if self.noise_scale == 0:  # the noiseless plume: no meander, no mixing, a steady release
            settings = _noiseless(settings)
        self.plume = FilamentPlume(settings, self.plume_rngs, steady=self.noise_scale == 0,
                                   blocked=self._blocked(source) if self.obstacle_at is not None else None)
        self._noise(noise_rngs)
        # the plume has flowed a while before the flight: as long as the wind takes to cross the region
        settle = (o["upwind_m"] + o["downwind_m"]) / max(o["wind_speed"], 0.05)
        for _ in range(int(math.ceil(settle / self.dt))):
            self.plume.step(self.dt)
        px, py = self.frame(x, y, source)
        self.response = self.plume.concentration(px, py, 0.0)
        self.last_c = np.zeros(self.n)  # the plume at the drone at the last reading (none yet), for pictures

    def _noise(self, noise_rngs: list[np.random.Generator]) -> None:
        """The sensor's own draws: each flight's baseline, and the stream of its drift and white noise."""
        self.baseline = np.array([self.o["baseline_spread"] * float(r.uniform(-1.0, 1.0)) for r in noise_rngs])
        self.normals = BatchDraws(noise_rngs, "standard_normal")
        self.baseline *= self.noise_scale

    def join(self, rng: np.random.Generator) -> None:
        """A swarm's drone in another drone's plume (:class:`_TeamPlume`): only its sensor's draws, from its own
        stream, drawn as :meth:`reset` draws them."""
        self._noise([np.random.default_rng(int(draw_seeds([rng])[0, 1]))])

    def _blocked(self, source: np.ndarray):  # noqa: ANN202 - the plume's callback
        """The world's obstacles in the plume's frame: each row of puffs moved back to its episode's world."""
        at = self.obstacle_at
        wind_dir = self.o["wind_dir"]
        self._src = np.array(source, dtype=float)[:, :2]  # kept in step with the episodes (compact)

        def blocked(px: np.ndarray, py: np.ndarray) -> np.ndarray:
            dx, dy = from_plume_frame(px, py, wind_dir)
            return at(dx + self._src[:, 0:1], dy + self._src[:, 1:2])

        return blocked

    def sample(self, x: np.ndarray, y: np.ndarray, source: np.ndarray) -> np.ndarray:
        assert self.plume is not None, "reset() first"
        px, py = self.frame(x, y, source)
        self.response = self.lag(self.response, px, py, self.k)
        return self.read_out(self.response)

    def lag(self, r: np.ndarray, px: np.ndarray, py: np.ndarray, steps: int, points: bool = False) -> np.ndarray:
        """Step the plume ``steps`` times; the sensor's response ``r`` at (px, py) after each: each episode's at its
        point, or (``points``) episode 0's at each of several (a swarm's drones)."""
        assert self.plume is not None
        for _ in range(steps):
            self.plume.step(self.dt)
            c = self.plume.points(px, py) if points else self.plume.concentration(px, py, 0.0)
            r = r + (c - r) * np.where(c > r, self.up, self.down)
        self.last_c = c  # the plume at the drone, for pictures' hits
        return r

    def read_out(self, r: np.ndarray) -> np.ndarray:
        """The reading of a response ``r``: the baseline's drift and white noise added, then the read-out's step."""
        o = self.o
        value = r
        if self.noise_scale > 0:
            draws = self.normals.take(2)
            self.baseline = self.baseline + self.noise_scale * o["drift"] * math.sqrt(self.period) * draws[:, 0]
            value = value + self.baseline + self.noise_scale * o["white"] * draws[:, 1]
        step = o["resolution"]
        return np.round(value / step) * step if step > 0 else value

    def compact(self, keep: np.ndarray) -> None:
        assert self.plume is not None
        self.plume.compact(keep)
        self.baseline, self.response = self.baseline[keep], self.response[keep]
        if hasattr(self, "_src"):
            self._src = self._src[keep]
        self.normals.compact(keep)
        self.n = len(keep)


def _noiseless(s: PlumeSettings) -> PlumeSettings:
    return replace(s, noise_gain=0.0, centre_rel_diff_scale=0.0, model_z_disp=False)


def steady_concentration(o: dict, along: float, across: float) -> float:
    """The noiseless plume's concentration at a point of its frame (``along`` the wind from the source, ``across``
    it): the steady chain of puffs a steady release in a steady wind makes, as a line of Gaussians; upwind, none."""
    if along <= 0.0:
        return 0.0
    age = along / o["wind_speed"]
    r_sq = o["puff_init_rad"] ** 2 + o["puff_spread_rate"] * age
    # puffs every wind_speed / release_rate metres, each a 3D Gaussian: their sum along the line is a 2D one
    per_m = o["release_rate"] / o["wind_speed"]
    return per_m * o["puff_amount"] / (2.0 * math.pi * r_sq) * math.exp(-across * across / (2.0 * r_sq))


def _edges(centres: np.ndarray) -> np.ndarray:
    """The cell edges of a grid of cell centres (at least two)."""
    c = centres
    return np.concatenate([[c[0] - (c[1] - c[0]) / 2], (c[1:] + c[:-1]) / 2, [c[-1] + (c[-1] - c[-2]) / 2]])


class _TeamPlume:
    """A swarm's one plume: the first drone's (its ``_Mox`` steps it), each drone's sensor response integrated
    at that drone's position at every plume step, each drone's noise its own.

    The drones read on one schedule (the sim world's), in drone order. The first reading of an instant steps the
    plume through the sensor's period, with every drone's response at its latest position: the reading drone's
    now, the others' at their last reading, one period before (a drone moves 3 cm in a 0.1 s period at 0.3 m/s).
    A later reading of the same instant finds the plume there already and reads its own response.
    """

    def __init__(self, lead: "GasModel") -> None:
        assert lead._m is not None, "reset() first"
        self.mox = lead._m  # the lead drone's: the plume, its step, the lag's gains
        self.members: list[GasModel] = [lead]
        self.xy = [lead._xy]
        self.r = np.array([float(lead._m.response[0])])
        self.readings = [0]
        self.steps = 0

    def join(self, model: "GasModel", rng: np.random.Generator, probe: Probe) -> None:
        m = self.mox
        model._m = _Mox(model.o, model.period, 1)
        model._m.noise_scale = model.noise_scale
        model._m.join(rng)
        px, py = m.frame(np.array([probe.x]), np.array([probe.y]), np.array([probe.source]))
        assert m.plume is not None
        self.members.append(model)
        self.xy.append((probe.x, probe.y))
        self.r = np.append(self.r, m.plume.points(px, py)[0])
        self.readings.append(0)

    def response(self, model: "GasModel", probe: Probe) -> float:
        """Drone ``model``'s sensor response at its reading now (before its noise)."""
        j = self.members.index(model)
        self.xy[j] = (probe.x, probe.y)
        self.readings[j] += 1
        m = self.mox
        due = self.readings[j] * m.k
        if self.steps < due:
            xy = np.array(self.xy)
            source = np.repeat(np.array([probe.source], dtype=float)[:, :2], len(xy), axis=0)
            px, py = m.frame(xy[:, 0], xy[:, 1], source)
            self.r = m.lag(self.r, px, py, due - self.steps, points=True)
            self.steps = due
            m.last_c = m.last_c[:1]  # the lead drone's, for its pictures
        return float(self.r[j])


class GasModel(FieldModel):
    """One episode's plume and MOX sensor (the sim world's binding)."""

    def __init__(self, options: dict, period: float) -> None:
        self.o, self.period = dict(options), period
        self._m: _Mox | None = None
        self._team: _TeamPlume | None = None  # a swarm's one plume (share), or None

    @property
    def plume(self) -> FilamentPlume | None:
        """This episode's plume (for pictures: its puffs), once reset."""
        return None if self._m is None else self._m.plume

    def expected(self, x: float, y: float, z: float, source: tuple[float, float, float]) -> float:
        along, across = to_plume_frame(x - source[0], y - source[1], self.o["wind_dir"])
        return steady_concentration(self.o, along, across)

    def mean_map(self, xs, ys, z, source):  # noqa: ANN001, ANN201 - as FieldModel says
        """The plume's time-mean concentration on the grid: puffs of a plume of the same settings on a stream of its
        own (seed 0, never the episode's), every ``MEAN_EVERY`` s over ``MEAN_SECONDS``, each puff's amount at the
        flight's height binned into the cell its centre is in (the cell's mean, for puffs smaller than a cell)."""
        xs, ys = np.asarray(xs, float), np.asarray(ys, float)
        m = _Mox(self.o, self.period, 1)
        m.noise_scale = self.noise_scale
        m.obstacle_at = self.obstacle_at
        m.reset([np.random.default_rng(0)], np.array([source[0]]), np.array([source[1]]), np.array([source[:2]]))
        plume = m.plume
        assert plume is not None
        edges_x, edges_y = _edges(xs), _edges(ys)
        total = np.zeros((len(xs), len(ys)))
        snapshots = int(round(MEAN_SECONDS / MEAN_EVERY))
        steps = max(1, int(round(MEAN_EVERY / m.dt)))
        for _ in range(snapshots):
            for _ in range(steps):
                plume.step(m.dt)
            alive = plume.alive[0]
            r = np.sqrt(plume.r_sq[0, alive])
            # a puff's amount a square metre at z = 0: its Gaussian integrated over x and y
            weight = plume.s.puff_amount * np.exp(-plume.z[0, alive] ** 2 / (2 * r * r)) / (math.sqrt(2 * math.pi) * r)
            dx, dy = from_plume_frame(plume.x[0, alive], plume.y[0, alive], self.o["wind_dir"])
            h, _, _ = np.histogram2d(dx + source[0], dy + source[1], bins=(edges_x, edges_y), weights=weight)
            total += h
        area = np.outer(np.diff(edges_x), np.diff(edges_y))
        return (total / (snapshots * area)).T

    def overlay(self, points: bool = True) -> dict:
        """The puffs now (their centres in the world, sized by their spread) and whether a filament is at the drone
        (the plume over ``HIT_PPM`` there, before the sensor's lag)."""
        m = self._m
        if m is None or m.plume is None:
            return {}
        out: dict = {"hit": bool(m.last_c[0] > HIT_PPM)}
        if points:
            plume = m.plume
            alive = plume.alive[0]
            dx, dy = from_plume_frame(plume.x[0, alive], plume.y[0, alive], self.o["wind_dir"])
            sx, sy = self._source[0], self._source[1]
            out["points"] = {"puffs": (np.stack([dx + sx, dy + sy], axis=1), np.sqrt(plume.r_sq[0, alive]))}
        return out

    def share(self, other: FieldModel) -> None:
        """A swarm in one plume: ``other`` (a teammate's model, not reset yet) reads this drone's plume, each drone's
        sensor its own (:class:`_TeamPlume`)."""
        if not isinstance(other, GasModel):
            raise BtSeekError("sensor 'gas': a swarm flies one sensor: every drone's model is the gas sensor's")
        if self._team is None:
            self._team = _TeamPlume(self)
        other._team = self._team

    def reset(self, rng: np.random.Generator, probe: Probe) -> None:
        self._source = probe.source
        self._xy = (probe.x, probe.y)
        if self._team is not None and self._team.members[0] is not self:  # a teammate: in the first drone's plume
            self._team.join(self, rng, probe)
            return
        self._team = None
        self._m = _Mox(self.o, self.period, 1)
        self._m.noise_scale = self.noise_scale
        self._m.obstacle_at = self.obstacle_at
        self._m.reset([rng], np.array([probe.x]), np.array([probe.y]), np.array([probe.source]))

    def sample(self, probe: Probe) -> float:
        assert self._m is not None, "reset() first"
        if self._team is not None:
            return float(self._m.read_out(np.array([self._team.response(self, probe)]))[0])
        return float(self._m.sample(np.array([probe.x]), np.array([probe.y]), np.array([probe.source]))[0])

    def batch(self, n: int) -> "GasBatch":
        """This model for ``n`` episodes at once."""
        return GasBatch(self, n)


class GasBatch(BatchField):
    """:class:`GasModel` for many episodes: one plume array over episodes and puffs, each episode's draws its own
    (an episode reads the same in a batch of one as in any other)."""

    def __init__(self, model: GasModel, n: int) -> None:
        self.model, self.n = model, n
        self._m: _Mox | None = None
        self._team: _BatchTeams | None = None
        self._drones = 0  # a batch of swarms (share): drones an episode; 0: a row an episode

    def share(self, leaders):  # noqa: ANN001, ANN201 - as BatchField says
        """A batch of swarms: an episode's drones (rows ``e N`` to ``e N + N - 1``, ``leaders`` their first) fly
        in one plume, each drone's MOX its own, as :meth:`GasModel.share` (:class:`_BatchTeams`). Other layouts
        cannot share (NotImplementedError: the world runs the reference models)."""
        leaders = np.asarray(leaders)
        n = len(leaders)
        drones = int(np.count_nonzero(leaders == leaders[0])) if n else 0
        if not drones or n % drones or not np.array_equal(leaders, np.repeat(np.arange(0, n, drones), drones)):
            raise NotImplementedError("GasBatch shares a plume only between an episode's consecutive rows")
        self._drones = drones

    def reset(self, rngs, t, x, y, z, source, line_of_sight=None):  # noqa: ANN001 - arrays, as BatchField says
        x, y, source = np.asarray(x, float), np.asarray(y, float), np.asarray(source, float)
        if self._drones:
            self._team = _BatchTeams(self.model, self.n, self._drones, self.noise_scale, self.obstacle_at)
            self._team.reset(list(rngs), x, y, source)
            return
        self._m = _Mox(self.model.o, self.model.period, self.n)
        self._m.noise_scale = self.noise_scale
        self._m.obstacle_at = self.obstacle_at
        self._m.reset(list(rngs), x, y, source)

    def sample(self, t, x, y, z, source, line_of_sight=None):  # noqa: ANN001, ANN201
        x, y, source = np.asarray(x, float), np.asarray(y, float), np.asarray(source, float)
        if self._team is not None:
            return self._team.sample(x, y, source)
        assert self._m is not None, "reset() first"
        return self._m.sample(x, y, source)

    def compact(self, keep: np.ndarray) -> None:
        keep = np.asarray(keep)
        if self._team is not None:
            self._team.compact(keep)
        else:
            assert self._m is not None
            self._m.compact(keep)
        self.n = len(keep)


class _BatchTeams:
    """:class:`_TeamPlume` for a batch of swarms: one plume an episode (its first drone's draws step it), every
    drone's sensor response integrated in it at every plume step, each drone's noise its own.

    As the reference's drones read in drone order, the first drone's reading steps the plume with its position now
    and its teammates' at their last reading (a tick before; at the start, where they were placed); a teammate's
    reading is its response there. Whole episodes are dropped at once (the batch compacts a swarm's rows together).
    """

    def __init__(self, model: GasModel, n: int, drones: int, noise_scale: float, obstacle_at) -> None:  # noqa: ANN001
        self.o, self.period, self.n, self.drones = model.o, model.period, n, drones
        self.noise_scale, self.obstacle_at = noise_scale, obstacle_at
        self.plume = _Mox(self.o, self.period, n // drones)  # an episode a row: the plume and the lag's gains
        self.noise = _Mox(self.o, self.period, n)  # a drone a row: its baseline, drift and white noise
        self.first = np.arange(n) % drones == 0
        self.leads = np.flatnonzero(self.first)  # each episode's first drone's row, kept in step with compaction

    def reset(self, rngs: list[np.random.Generator], x: np.ndarray, y: np.ndarray, source: np.ndarray) -> None:
        seeds = draw_seeds(rngs)  # every drone draws its two, as GasModel.reset (the first) and join (the others)
        lead, m = self.leads, self.plume
        m.noise_scale = self.noise_scale
        if self.obstacle_at is not None:
            at = self.obstacle_at
            m.obstacle_at = lambda px, py: at(px, py, rows=self.leads)
        m.start(seeds[lead, 0], seeds[lead, 1], x[lead], y[lead], source[lead])
        self.noise.noise_scale = self.noise_scale
        self.noise._noise([np.random.default_rng(int(s)) for s in seeds[:, 1]])
        self.last_x, self.last_y = x.copy(), y.copy()
        self.r = self._at(x, y, source)

    def _at(self, x: np.ndarray, y: np.ndarray, source: np.ndarray) -> np.ndarray:
        assert self.plume.plume is not None
        px, py = self.plume.frame(x, y, source)
        return self.plume.plume.at_points(px.reshape(-1, self.drones), py.reshape(-1, self.drones)).ravel()

    def sample(self, x: np.ndarray, y: np.ndarray, source: np.ndarray) -> np.ndarray:
        m = self.plume
        assert m.plume is not None, "reset() first"
        px, py = m.frame(np.where(self.first, x, self.last_x), np.where(self.first, y, self.last_y), source)
        px, py = px.reshape(-1, self.drones), py.reshape(-1, self.drones)
        r = self.r
        for _ in range(m.k):
            m.plume.step(m.dt)
            c = m.plume.at_points(px, py).ravel()
            r = r + (c - r) * np.where(c > r, m.up, m.down)
        self.r, self.last_x, self.last_y = r, x.copy(), y.copy()
        return self.noise.read_out(r)

    def compact(self, keep: np.ndarray) -> None:
        episodes = keep[keep % self.drones == 0] // self.drones
        self.plume.compact(episodes)
        noise = self.noise  # the sensors' draws only: no plume of their own
        noise.baseline, noise.n = noise.baseline[keep], len(keep)
        noise.normals.compact(keep)
        self.r, self.last_x, self.last_y = self.r[keep], self.last_x[keep], self.last_y[keep]
        self.n = len(keep)
        self.first = np.arange(self.n) % self.drones == 0
        self.leads = np.flatnonzero(self.first)


class Gas(Sensor):
    """A metal-oxide gas sensor (ppm) in a filament plume: a fast response, a slow recovery, a drifting baseline."""

    units = "ppm"
    rate_hz = 10.0
    description = "MOX gas sensor (ppm) in an intermittent filament plume: fast response, slow recovery, drift"
    params = (
        Param("wind_speed", float, WIND_SPEED, unit="m/s", min=0.1, max=5.0, description="the mean wind"),
        Param("wind_dir", float, 0.0, unit="deg", min=-360.0, max=360.0,
              description="where the wind blows toward, counter-clockwise from +x"),
        Param("upwind_m", float, 2.0, unit="m", min=0.5, max=50.0, description="the plume's region upwind of the source"),
        Param("downwind_m", float, 12.0, unit="m", min=1.0, max=100.0, description="... and downwind of it"),
        Param("half_width_m", float, 5.0, unit="m", min=0.5, max=50.0, description="... and to each side of the wind"),
        Param("grid_m", float, 1.0, unit="m", min=0.5, max=10.0, description="the wind grid's spacing"),
        Param("diffusivity", float, DIFFUSIVITY, unit="m^2/s", min=0.05, max=10.0, description="the wind field's k_x = k_y"),
        Param("noise_gain", float, NOISE_GAIN, min=0.0, max=5.0, description="the wind's meander (corner noise gain)"),
        Param("noise_damp", float, 0.1, min=0.05, max=5.0, description="the meander's damping ratio"),
        Param("noise_bandwidth", float, 0.2, unit="1/s", min=0.01, max=1.0, description="the meander's bandwidth"),
        Param("mixing", float, MIXING, unit="m/s", min=0.0, max=5.0, description="each puff's own random velocity"),
        Param("puff_init_rad", float, 0.0316, unit="m", min=0.005, max=1.0, description="a new puff's radius"),
        Param("puff_spread_rate", float, SPREAD_RATE, unit="m^2/s", min=0.0, max=1.0,
              description="how fast a puff's squared radius grows"),
        Param("release_rate", float, RELEASE_RATE, unit="1/s", min=0.1, max=100.0, description="puffs released a second"),
        Param("init_num_puffs", int, 10, min=0, max=100, description="puffs at the source when the plume starts"),
        Param("max_puffs", int, 400, min=10, max=5000, description="the most puffs alive at once"),
        Param("puff_amount", float, PUFF_AMOUNT, unit="ppm m^3", min=1e-6, max=100.0, description="gas in one puff"),
        Param("tau_rise", float, TAU_RISE, unit="s", min=0.01, max=120.0, description="the sensor's response time constant"),
        Param("tau_decay", float, TAU_DECAY, unit="s", min=0.01, max=600.0, description="its recovery time constant"),
        Param("baseline_spread", float, BASELINE_SPREAD, unit="ppm", min=0.0, max=100.0,
              description="each flight's baseline drawn in +- this"),
        Param("drift", float, DRIFT, unit="ppm/sqrt(s)", min=0.0, max=10.0, description="the baseline's random walk"),
        Param("white", float, WHITE, unit="ppm", min=0.0, max=100.0, description="white noise standard deviation"),
        Param("resolution", float, RESOLUTION, unit="ppm", min=0.0, max=1.0, description="the read-out's step (0: none)"),
    )

    @binding_for("crazyflie")
    def crazyflie_binding(self) -> LogBinding:
        """The gas deck's driver logs the calibrated reading as ``gas.ppm`` (float): a deck such as the SNAV's
        MOX deck (two TGS 8100 on the Crazyflie's expansion port) with a driver that converts its resistance."""
        return LogBinding("gas.ppm", "float", "deck.bcGas", "gas")

    @binding_for("sim")
    def sim_binding(self) -> GasModel:
        o = dict(self.options)
        try:
            settings_of(o).check()
        except ValueError as exc:
            raise BtSeekError(f"sensor gas: {exc} (k_x = k_y is the option diffusivity)") from None
        return GasModel(o, self.period)
