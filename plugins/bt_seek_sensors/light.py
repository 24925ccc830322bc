"""Light intensity from a point source, as a BH1750 ambient-light sensor reads it."""

from __future__ import annotations

import math

import numpy as np

from bt_seek import BatchDraws, BatchField, FieldModel, LogBinding, Param, Probe, Sensor, binding_for

# Fit to the paper's light-seeking flights (fire as the light source), I = b + K / (r^2 + h^2):
# K 56 lux m^2, h 0.19 m, R2 0.96 (seed-data README, "What fits to them").
K_LUX_M2 = 56.0
H_M = 0.19
LUX_STEP = 1 / 1.2  # BH1750 high-resolution mode: one count is 1/1.2 lux, the flight logs' step
# Multiplicative noise with heavy tails: the fire flickers. On the two light flights' readings above
# 40 lux (where a lux step is under 2 %), log(lux) moves from one 5 Hz reading to the next by a
# robust spread of 8.6 % but a standard deviation of 15.1 %, with 8 % of the steps beyond 3 robust
# spreads (a Gaussian has 0.3 %). A 6 % Gaussian core plus, on a quarter of the readings, a further
# 25 % flicker gives 9.2 % robust, 15.5 % sd and 7.9 % of steps beyond 3 (calibration/flight_stats.py).
REL_NOISE = 0.06
FLICKER_SHARE = 0.25
FLICKER = 0.25
# ... and the fire's brightness wavers: on the flights the residual around a 3 s moving average is
# 1.07-1.15 times the step spread, where independent noise alone gives 0.97. With a 10 % wavering
# correlated over 0.5 s, the light tree's simulated flights give a step spread of 0.152 (logged
# 0.147-0.158) and a residual of 0.166 (logged 0.157-0.181) on log(lux) above 40 lux.
WAVER = 0.10
WAVER_TAU_S = 0.5


class LightModel(FieldModel):
    """A light's illuminance as the BH1750 reads it: inverse square with shadows, relative noise, lux steps."""
    def __init__(self, k: float, h: float, ambient: float, rel_noise: float, shadows: bool,
                 diffuse: float, quantise: bool = True, flicker_share: float = 0.0, flicker: float = 0.0,
                 waver: float = 0.0, waver_tau: float = 1.0) -> None:
        self.k, self.h, self.ambient, self.rel_noise = k, h, ambient, rel_noise
        self.shadows, self.diffuse, self.quantise = shadows, diffuse, quantise
        self.flicker_share, self.flicker, self.waver, self.waver_tau = flicker_share, flicker, waver, waver_tau
        self._waver = 0.0
        self._last_t: float | None = None
        self.rng: np.random.Generator | None = None

    def reset(self, rng: np.random.Generator, probe: Probe) -> None:
        self.rng = rng
        self._waver = 0.0
        self._last_t = probe.t

    def expected(self, x: float, y: float, z: float, source: tuple[float, float, float]) -> float:
        r2 = (x - source[0]) ** 2 + (y - source[1]) ** 2
        return self.ambient + self.k / (r2 + self.h * self.h)

    def sample(self, probe: Probe) -> float:
        assert self.rng is not None, "reset() first"
        value = self.expected(probe.x, probe.y, probe.z, probe.source)
        if self.shadows and not probe.line_of_sight((probe.x, probe.y), probe.source[:2]):
            value = self.ambient + self.diffuse * (value - self.ambient)  # an obstacle blocks the direct light
        if self.noise_scale > 0:
            if self.waver > 0:  # log-brightness as a first-order random process with waver_tau
                dt = 0.0 if self._last_t is None else max(probe.t - self._last_t, 0.0)
                rho = math.exp(-dt / self.waver_tau)
                self._waver = rho * self._waver + math.sqrt(1 - rho * rho) * self.waver * self.rng.standard_normal()
                value *= math.exp(self.noise_scale * self._waver)
            self._last_t = probe.t
            rel = self.rel_noise * self.rng.standard_normal()
            if self.flicker > 0 and self.rng.random() < self.flicker_share:
                rel += self.flicker * self.rng.standard_normal()
            value *= max(0.0, 1.0 + self.noise_scale * rel)
        if not self.quantise:  # an ideal sensor, as in the authors' simulator
            return float(value)
        value = round(value / LUX_STEP) * LUX_STEP
        return float(min(max(value, 0.0), 65535.0))

    def batch(self, n: int) -> "LightBatch":
        """This model for ``n`` episodes at once."""
        return LightBatch(self, n)


class LightBatch(BatchField):
    """:class:`LightModel` for many episodes at once: the same field, shadows, wavering, noise, flicker
    and steps. The noise terms come from streams of their own for each episode (the reference draws
    them from one stream, some only on some readings), so they agree with the reference in
    distribution, not draw for draw."""

    rows = ("waver",)

    def __init__(self, model: LightModel, n: int) -> None:
        self.m, self.n = model, n
        self.noise_scale = model.noise_scale
        self.waver = np.zeros(n)
        self.last_t: float | None = None
        self.draws: list[BatchDraws] = []

    def compact(self, keep: np.ndarray) -> None:
        super().compact(keep)
        for d in self.draws:
            d.compact(keep)

    def reset(self, rngs, t, x, y, z, source, line_of_sight=None):  # noqa: ANN001 - arrays, as BatchField says
        # one stream of its own per kind of draw, derived from each episode's
        self.draws = [BatchDraws([np.random.default_rng(r.integers(0, 2**63, size=2)) for r in rngs], kind)
                      for kind in ("standard_normal", "standard_normal", "random", "standard_normal")]
        self.waver = np.zeros(self.n)
        self.last_t = t

    def sample(self, t, x, y, z, source, line_of_sight=None):  # noqa: ANN001, ANN201
        m = self.m
        r2 = (x - source[:, 0]) ** 2 + (y - source[:, 1]) ** 2
        value = m.ambient + m.k / (r2 + m.h * m.h)
        if m.shadows and line_of_sight is not None:
            seen = line_of_sight(np.stack([x, y], axis=1), source[:, :2])
            value = np.where(seen, value, m.ambient + m.diffuse * (value - m.ambient))
        if self.noise_scale > 0:
            wav, core, share, flick = self.draws
            if m.waver > 0:
                dt = 0.0 if self.last_t is None else max(t - self.last_t, 0.0)
                rho = math.exp(-dt / m.waver_tau)
                self.waver = rho * self.waver + math.sqrt(1 - rho * rho) * m.waver * wav.take(1)[:, 0]
                value = value * np.exp(self.noise_scale * self.waver)
            self.last_t = t
            rel = m.rel_noise * core.take(1)[:, 0]
            if m.flicker > 0:
                rel = np.where(share.take(1)[:, 0] < m.flicker_share, rel + m.flicker * flick.take(1)[:, 0], rel)
            value = value * np.maximum(0.0, 1.0 + self.noise_scale * rel)
        if not m.quantise:
            return value
        return np.clip(np.round(value / LUX_STEP) * LUX_STEP, 0.0, 65535.0)


class Light(Sensor):
    """BH1750 light intensity (lux) of a point source: inverse square with source height."""

    units = "lux"
    rate_hz = 1.0 / 0.120  # a reading every 120 ms (paper, section II)
    description = "BH1750 light (lux): ambient + K/(r^2 + h^2), quantised, multiplicative noise"
    params = (
        Param("k", float, K_LUX_M2, unit="lux m^2", min=0.0, max=1e9, description="source strength K"),
        Param("h", float, H_M, unit="m", min=0.0, max=100.0, description="source height above the sensor plane"),
        Param("ambient", float, 2.0, unit="lux", min=0.0, max=2e5, description="background light"),
        Param("rel_noise", float, REL_NOISE, min=0.0, max=2.0,
              description="standard deviation of the multiplicative noise's Gaussian core"),
        Param("flicker_share", float, FLICKER_SHARE, min=0.0, max=1.0,
              description="share of readings on which the source flickers (a fire does)"),
        Param("flicker", float, FLICKER, min=0.0, max=2.0,
              description="standard deviation of the extra relative noise on a flickering reading"),
        Param("waver", float, WAVER, min=0.0, max=2.0,
              description="standard deviation of the slow wavering of the source's log-brightness"),
        Param("waver_tau", float, WAVER_TAU_S, unit="s", min=0.01, max=600.0,
              description="correlation time of that wavering"),
        Param("shadows", bool, False, description="obstacles block the direct light (ray cast to the source)"),
        Param("diffuse", float, 0.1, min=0.0, max=1.0,
              description="share of the direct light that still reaches a shadowed sensor"),
        Param("rate_hz", float, 1.0 / 0.120, unit="Hz", min=0.1, max=1000.0,
              description="readings per second (BH1750 high resolution: one per 120 ms)"),
        Param("quantise", bool, True,
              description="round to the BH1750's 1/1.2 lux step and clamp to 0-65535 lux (false: an ideal sensor)"),
    )

    @binding_for("crazyflie")
    def crazyflie_binding(self) -> LogBinding:
        """The authors' BH1750 deck driver logs the illuminance as ``BH1750.intensity`` (float, lux)."""
        return LogBinding("BH1750.intensity", "float", "deck.bcBH1750", "intensity")

    @binding_for("sim")
    def sim_binding(self) -> LightModel:
        o = self.options
        return LightModel(o["k"], o["h"], o["ambient"], o["rel_noise"], o["shadows"], o["diffuse"], o["quantise"],
                          o["flicker_share"], o["flicker"], o["waver"], o["waver_tau"])


