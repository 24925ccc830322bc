"""An intermittent gas plume: the filament model of Farrell et al. (2002), for one episode or many at once.

Farrell, Murlis, Long, Li and Cardé, "Filament-based atmospheric dispersion model to achieve short time-scale
structure of odor plumes", Environmental Fluid Mechanics 2 (2002) 143-169. The gas leaves the source as puffs
(filaments), released as a Poisson process; each is carried by the wind, with a random velocity of its own about
the plume's centre line (the mid-scale mixing), and grows as it goes (the fine-scale diffusion). The wind is a
2D field on a grid: its mean, plus coloured noise at the region's four corners interpolated along the edges, carried
into the interior by the advection-diffusion equations Farrell gives. The concentration at a point is the sum of the
puffs' Gaussian concentrations there.

The settings and their defaults are those of pompy 0.1.1 (Matt Graham's implementation of the same model, MIT
licence), so that the two can be compared on the same settings (bench/plume_pompy.py); what differs:

- the wind at a puff is interpolated bilinearly on the grid (pompy fits a cubic spline each step);
- every array is over episodes and puffs at once, each episode drawing from its own stream (``BatchDraws``), the
  same draws whatever batch it is in: one episode (the sim world's) is a batch of one, bit for bit.

:class:`FilamentPlume` keeps ``max_puffs`` slots an episode (a puff that leaves the region frees its slot).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from bt_seek import BatchDraws


@dataclass(frozen=True)
class PlumeSettings:
    """A plume's settings (pompy 0.1.1's names and defaults; lengths in m, times in s).

    Attributes:
        region: (x_min, x_max, y_min, y_max): where the wind is modelled and puffs live.
        source: (x, y, z) where the puffs are released.
        wind_u, wind_v: the mean wind (m/s).
        grid_x, grid_y: the wind grid's points in x and y.
        k_x, k_y: the wind's diffusivity (m^2/s).
        noise_gain, noise_damp, noise_bandwidth: the corners' coloured noise (gain, damping ratio, bandwidth 1/s).
        centre_rel_diff_scale: the puffs' own random velocity about the centre line (a normal times this, m/s).
        puff_init_rad: a new puff's radius (m).
        puff_spread_rate: how fast a puff's squared radius grows (m^2/s).
        puff_release_rate: puffs released a second, on average (a Poisson process).
        init_num_puffs: puffs at the source when the plume starts.
        max_puffs: the most puffs alive at once, an episode.
        model_z_disp: whether puffs also wander vertically.
        puff_amount: each puff's amount of gas (the concentration's unit).
    """

    region: tuple[float, float, float, float] = (0.0, 50.0, -12.5, 12.5)
    source: tuple[float, float, float] = (5.0, 0.0, 0.0)
    wind_u: float = 1.0
    wind_v: float = 0.0
    grid_x: int = 21
    grid_y: int = 21
    k_x: float = 20.0
    k_y: float = 20.0
    noise_gain: float = 2.0
    noise_damp: float = 0.1
    noise_bandwidth: float = 0.2
    centre_rel_diff_scale: float = 2.0
    puff_init_rad: float = 0.0316
    puff_spread_rate: float = 0.001
    puff_release_rate: float = 10.0
    init_num_puffs: int = 10
    max_puffs: int = 1000
    model_z_disp: bool = True
    puff_amount: float = 1.0

    def check(self) -> None:
        """Raise ValueError, naming the setting, for settings the model cannot run."""
        x0, x1, y0, y1 = self.region
        if not (x0 < x1 and y0 < y1):
            raise ValueError(f"plume region {self.region}: x_min < x_max and y_min < y_max")
        if not (x0 <= self.source[0] <= x1 and y0 <= self.source[1] <= y1):
            raise ValueError(f"plume source {self.source[:2]} is outside its region {self.region}")
        if self.grid_x < 3 or self.grid_y < 3:
            raise ValueError("plume grid_x and grid_y: at least 3 points each")
        if not 1 <= self.max_puffs <= 100_000 or not 0 <= self.init_num_puffs <= self.max_puffs:
            raise ValueError("plume max_puffs: 1 to 100000, init_num_puffs at most max_puffs")
        for name in ("k_x", "k_y", "puff_spread_rate", "puff_release_rate", "centre_rel_diff_scale", "puff_amount"):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"plume {name}: at least 0")
        if not self.puff_init_rad > 0.0:
            raise ValueError("plume puff_init_rad: more than 0")
        peclet = self.cell_peclet()
        if peclet > 2.0:
            raise ValueError(f"plume k_x, k_y: the wind's cell Peclet number is {peclet:.2f} (the mean wind plus the "
                             "meander's standard deviation, times the grid's spacing, over k / 2); at most 2, or its "
                             "central differences blow up: raise k_x and k_y, or make the grid finer or the meander "
                             "(noise_gain) smaller")

    def noise_sd(self) -> float:
        """The corners' coloured noise's stationary standard deviation (m/s): gain sqrt(omega / (4 zeta))."""
        w, zeta = self.noise_bandwidth, self.noise_damp
        return self.noise_gain * math.sqrt(w / (4.0 * zeta)) if zeta > 0 and w > 0 else 2.0 * self.noise_gain

    def cell_peclet(self) -> float:
        """How far advection outruns diffusion across one grid cell (the wind's update is stable at 2 or less)."""
        x0, x1, y0, y1 = self.region
        dx, dy = (x1 - x0) / (self.grid_x - 1), (y1 - y0) / (self.grid_y - 1)
        k = min(self.k_x, self.k_y)
        speed = math.hypot(self.wind_u, self.wind_v) + self.noise_sd()
        return math.inf if k <= 0 and speed > 0 else (speed * max(dx, dy) / (0.5 * k) if speed > 0 else 0.0)

    def stable_dt(self) -> float:
        """The longest step the explicit updates are stable at: the wind's diffusion (dt k / dx^2 <= 1/2 in each
        axis), its advection (a Courant number under 1 at the mean wind plus three standard deviations of the
        corners' noise) and the corners' damped oscillator (Euler's step grows it unless dt < 2 zeta / omega; half
        that is taken)."""
        x0, x1, y0, y1 = self.region
        dx, dy = (x1 - x0) / (self.grid_x - 1), (y1 - y0) / (self.grid_y - 1)
        limits = [0.5 * d * d / k for d, k in ((dx, self.k_x), (dy, self.k_y)) if k > 0]
        w, zeta = self.noise_bandwidth, self.noise_damp
        if self.noise_gain > 0 and w > 0:
            limits.append(zeta / w)
        speed = math.hypot(self.wind_u, self.wind_v) + 3.0 * self.noise_sd()  # the corners' noise adds to the mean
        k = min(self.k_x, self.k_y)
        if k > 0 and speed > 0:  # central differences, Euler in time: dt <= 2 K / speed^2 for the update's
            limits.append(0.5 * k / speed ** 2)  # diffusion K = k / 2; half that, for the noise's excursions
        limits.append(min(dx, dy) / speed if speed > 0 else math.inf)
        return min(limits)


class FilamentPlume:
    """The plume of each of ``len(rngs)`` episodes, stepped together.

    Args:
        settings: the plume (:class:`PlumeSettings`).
        rngs: one generator per episode: its plume's draws (the wind's noise, the releases, the puffs' motion).
        steady: release a puff every ``1 / puff_release_rate`` seconds instead of as a Poisson process (with no
            meander and no mixing: the noiseless plume a sensor's ``expected()`` describes).
        blocked: ``blocked(x, y)``, for arrays (episodes, puffs) of the plume's own coordinates: True inside an
            obstacle. A puff whose step would end in one stays where it was (its mixing moves it on later), so
            an obstacle holds the gas back and leaves a shadow downwind; the wind blows through it. ``None``: none.
    """

    def __init__(self, settings: PlumeSettings, rngs: list[np.random.Generator], steady: bool = False,
                 blocked: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None) -> None:
        self.blocked = blocked
        settings.check()
        s = self.s = settings
        n, p = len(rngs), settings.max_puffs
        self.n = n
        x0, x1, y0, y1 = s.region
        self.dx, self.dy = (x1 - x0) / (s.grid_x - 1), (y1 - y0) / (s.grid_y - 1)
        self.normals = BatchDraws(rngs, "standard_normal")
        self.uniforms = BatchDraws(rngs, "random")
        sx, sy, sz = s.source
        self.x = np.full((n, p), float(sx))
        self.y = np.full((n, p), float(sy))
        self.z = np.full((n, p), float(sz))
        self.r_sq = np.full((n, p), s.puff_init_rad ** 2)
        self.alive = np.zeros((n, p), dtype=bool)
        self.alive[:, :s.init_num_puffs] = True
        # the wind: the interior grid with a ring of boundary values about it, (episode, x, y)
        self.u = np.full((n, s.grid_x + 2, s.grid_y + 2), float(s.wind_u))
        self.v = np.full((n, s.grid_x + 2, s.grid_y + 2), float(s.wind_v))
        self.noise = np.zeros((n, 2, 8))  # the corners' noise: (value, its rate) for u at 4 corners, then v
        self.means = np.repeat([float(s.wind_u), float(s.wind_v)], 4)
        self.ramp_x = np.linspace(0.0, 1.0, s.grid_x + 2)
        self.ramp_y = np.linspace(0.0, 1.0, s.grid_y + 2)
        self.t = 0.0
        self.steady = steady
        self._released_so_far = 0

    # -- stepping -----------------------------------------------------------------------------------------------
    def step(self, dt: float) -> None:
        """Advance every episode's plume by ``dt`` seconds: the wind, then the puffs (as pompy's demos step them)."""
        if dt <= 0.0:
            return
        self._wind(dt)
        self._puffs(dt)
        self.t += dt

    def _wind(self, dt: float) -> None:
        s = self.s
        # the corners' coloured noise, an Euler-Maruyama step of x'' = -(a x + b x') + c n (pompy's SDE form)
        a, b, c = s.noise_bandwidth ** 2, 2.0 * s.noise_damp * s.noise_bandwidth, s.noise_gain * s.noise_bandwidth ** 2
        draw = self.normals.take(8)
        value, rate = self.noise[:, 0], self.noise[:, 1]
        new_value = value + dt * rate
        new_rate = rate - dt * (a * value + b * rate) + c * math.sqrt(dt) * draw
        self.noise[:, 0], self.noise[:, 1] = new_value, new_rate
        corners = self.noise[:, 0] + self.means  # u: top-left, top-right, bottom-left, bottom-right; then v's
        for field, k in ((self.u, 0), (self.v, 4)):
            tl, tr, bl, br = (corners[:, k + j, None] for j in range(4))
            field[:, :, 0] = tl + self.ramp_x * (tr - tl)
            field[:, :, -1] = bl + self.ramp_x * (br - bl)
            field[:, 0, :] = tl + self.ramp_y * (bl - tl)
            field[:, -1, :] = tr + self.ramp_y * (br - tr)
        # the interior: du/dt = -(u du/dx + v du/dy) + k_x/2 d2u/dx2 + k_y/2 d2u/dy2, and likewise v (explicit Euler)
        u, v = self.u, self.v
        ui, vi = u[:, 1:-1, 1:-1], v[:, 1:-1, 1:-1]
        updates = []
        for f in (u, v):
            dfx = (f[:, 2:, 1:-1] - f[:, :-2, 1:-1]) / (2.0 * self.dx)
            dfy = (f[:, 1:-1, 2:] - f[:, 1:-1, :-2]) / (2.0 * self.dy)
            d2x = (f[:, 2:, 1:-1] - 2.0 * f[:, 1:-1, 1:-1] + f[:, :-2, 1:-1]) / self.dx ** 2
            d2y = (f[:, 1:-1, 2:] - 2.0 * f[:, 1:-1, 1:-1] + f[:, 1:-1, :-2]) / self.dy ** 2
            updates.append(-ui * dfx - vi * dfy + 0.5 * s.k_x * d2x + 0.5 * s.k_y * d2y)
        ui += updates[0] * dt
        vi += updates[1] * dt

    def wind_at(self, x: np.ndarray, y: np.ndarray, episode: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The wind (u, v) at points (x, y): bilinear on the grid, held at its edge. The points are arrays of shape
        (episodes, k), or of one dimension with ``episode`` saying whose wind each point is in."""
        s = self.s
        x0, _, y0, _ = s.region
        fx = np.clip((x - x0) / self.dx, 0.0, s.grid_x - 1.0)
        fy = np.clip((y - y0) / self.dy, 0.0, s.grid_y - 1.0)
        i = np.minimum(fx.astype(np.int64), s.grid_x - 2)
        j = np.minimum(fy.astype(np.int64), s.grid_y - 2)
        tx, ty = fx - i, fy - j
        if episode is None:
            episode = np.broadcast_to(np.arange(self.n)[:, None], x.shape)
        width = s.grid_y + 2
        base = (episode * (s.grid_x + 2) + i + 1) * width + j + 1  # the interior point (i, j) in the flat grids
        w00, w10, w01, w11 = (1 - tx) * (1 - ty), tx * (1 - ty), (1 - tx) * ty, tx * ty
        out = []
        for f in (self.u, self.v):
            g = f.reshape(-1)
            out.append(w00 * g[base] + w10 * g[base + width] + w01 * g[base + 1] + w11 * g[base + width + 1])
        return out[0], out[1]

    def _released(self, dt: float) -> np.ndarray:
        """How many puffs each episode releases in ``dt`` (Poisson, by inverting its distribution on one uniform)."""
        lam = self.s.puff_release_rate * dt
        u = self.uniforms.take(1)[:, 0]
        if self.steady:
            due = int(math.floor((self.t + dt) * self.s.puff_release_rate + 1e-9))
            k_steady, self._released_so_far = due - self._released_so_far, due
            return np.full(self.n, k_steady, dtype=np.int64)
        k = np.zeros(self.n, dtype=np.int64)
        p = math.exp(-lam)
        cdf = np.full(self.n, p)
        for m in range(1, 10 * int(lam + 10)):
            more = u > cdf
            if not more.any():
                break
            k += more
            p *= lam / m
            cdf = cdf + p
        return k

    def _puffs(self, dt: float) -> None:
        s = self.s
        k = self._released(dt)
        free = ~self.alive
        new = free & (np.cumsum(free, axis=1) <= k[:, None])  # the first k free slots (fewer where there are fewer)
        sx, sy, sz = s.source
        self.x[new], self.y[new], self.z[new] = sx, sy, sz
        self.r_sq[new] = s.puff_init_rad ** 2
        self.alive |= new
        p = s.max_puffs
        draw = self.normals.take(3 * p if s.model_z_disp else 2 * p)  # one per slot, alive or not: the draws an
        e, k = np.nonzero(self.alive)  # episode makes do not depend on how many puffs it has
        u, v = self.wind_at(self.x[e, k], self.y[e, k], e)
        scale = s.centre_rel_diff_scale
        if self.blocked is None:
            self.x[e, k] += (u + scale * draw[e, k]) * dt
            self.y[e, k] += (v + scale * draw[e, p + k]) * dt
        else:  # the same step, then each puff that would end inside an obstacle kept where it was
            x, y = self.x.copy(), self.y.copy()
            x[e, k] += (u + scale * draw[e, k]) * dt
            y[e, k] += (v + scale * draw[e, p + k]) * dt
            stop = self.blocked(x, y) & self.alive
            self.x, self.y = np.where(stop, self.x, x), np.where(stop, self.y, y)
        if s.model_z_disp:
            self.z[e, k] += scale * draw[e, 2 * p + k] * dt
        self.r_sq[e, k] += s.puff_spread_rate * dt
        x0, x1, y0, y1 = s.region
        self.alive &= (self.x >= x0) & (self.x <= x1) & (self.y >= y0) & (self.y <= y1)

    # -- what a sensor reads ------------------------------------------------------------------------------------
    def concentration(self, x: np.ndarray, y: np.ndarray, z: np.ndarray | float = 0.0) -> np.ndarray:
        """Each episode's concentration at its point (x[e], y[e], z[e]): the sum of its puffs' Gaussians there."""
        x = np.asarray(x, dtype=float).reshape(self.n, 1)
        y = np.asarray(y, dtype=float).reshape(self.n, 1)
        z = np.broadcast_to(np.asarray(z, dtype=float), (self.n,)).reshape(self.n, 1)
        d_sq = (self.x - x) ** 2 + (self.y - y) ** 2 + (self.z - z) ** 2
        amplitude = self.s.puff_amount / math.sqrt(8.0 * math.pi ** 3)
        c = amplitude / self.r_sq ** 1.5 * np.exp(-d_sq / (2.0 * self.r_sq))
        return np.where(self.alive, c, 0.0).sum(axis=1)

    def points(self, x: np.ndarray, y: np.ndarray, z: float = 0.0) -> np.ndarray:
        """Episode 0's concentration at several points (x[i], y[i], z): a swarm's drones in one plume."""
        x = np.asarray(x, dtype=float).reshape(-1, 1)
        y = np.asarray(y, dtype=float).reshape(-1, 1)
        d_sq = (self.x[0] - x) ** 2 + (self.y[0] - y) ** 2 + (self.z[0] - z) ** 2
        amplitude = self.s.puff_amount / math.sqrt(8.0 * math.pi ** 3)
        c = amplitude / self.r_sq[0] ** 1.5 * np.exp(-d_sq / (2.0 * self.r_sq[0]))
        return np.where(self.alive[0], c, 0.0).sum(axis=1)

    def at_points(self, x: np.ndarray, y: np.ndarray, z: float = 0.0) -> np.ndarray:
        """Each episode's concentration at each of its points (x[e, j], y[e, j], z), shape (episodes, points): a
        batch of swarms, an episode's drones in its plume (:meth:`points`, the same arithmetic, for every
        episode)."""
        x = np.asarray(x, dtype=float).reshape(self.n, -1, 1)
        y = np.asarray(y, dtype=float).reshape(self.n, -1, 1)
        d_sq = (self.x[:, None] - x) ** 2 + (self.y[:, None] - y) ** 2 + (self.z[:, None] - z) ** 2
        amplitude = self.s.puff_amount / math.sqrt(8.0 * math.pi ** 3)
        r_sq = self.r_sq[:, None]
        c = amplitude / r_sq ** 1.5 * np.exp(-d_sq / (2.0 * r_sq))
        return np.where(self.alive[:, None], c, 0.0).sum(axis=2)

    def puff_count(self) -> np.ndarray:
        """Each episode's puffs alive."""
        return self.alive.sum(axis=1)

    def compact(self, keep: np.ndarray) -> None:
        """Keep only the episodes ``keep`` (a batch drops its finished episodes)."""
        for name in ("x", "y", "z", "r_sq", "alive", "u", "v", "noise"):
            setattr(self, name, getattr(self, name)[keep])
        self.normals.compact(keep)
        self.uniforms.compact(keep)
        self.n = len(keep)
