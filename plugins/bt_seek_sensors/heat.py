"""Temperature near a fire, as an HDC2010 sensor reads it: a steady field seen through a lag."""

from __future__ import annotations

import math

import numpy as np

from bt_seek import BatchDraws, BatchField, FieldModel, LogBinding, Param, Probe, Sensor, binding_for

# Steady field T = Ta + A exp(-d / L). The hand-held trial 3 fit gives A 30.4 C, L 0.89 m; in flight,
# seen through the sensor's lag, A 4-13 C and L 0.34-0.68 m (seed-data README). Defaults sit inside
# the in-flight range, since that is what the drone experiences.
# The flight paths cannot pin A and L apart. Fitted along the five logged paths with L fixed
# (python -m calibration.flight_stats --fit), the pooled RMSE is flat in L (0.325, 0.321, 0.331 C
# at L = 0.3, 0.5, 0.68 m) and A runs to the top of the in-flight range (13 C) at every L: the
# fits trade a strong, narrow field against a far fire. We take that A and the middle L; docs/results.md
# sweeps L to show what rides on it.
AMPLITUDE_C = 13.0
LENGTH_M = 0.5
# Fitted to the five logged heat flights (temp/controller) flown along their own paths
# (python -m calibration.flight_stats --fit, pooled, stable for any L from 0.3 to 0.68 m): the
# sensor lag in the propellers' airflow is 3.7-3.8 s (hand-held, in still air: 14-21 s); the
# in-flight air is 9.1-11.5 C. The sensor leaves the ground warmer than the air and the downwash
# cools it through that lag: the logged drop after take-off is 1.5-5.9 C (median 4.2), 63 % of it
# in 3.6-4.4 s (trial 1: 17 s). The fits' own take-off excess (1.8-6.8 C) leans on the field they
# cannot pin, so the excess is set on the logged drop itself: simulated flights, which also fall
# further as they wander from the fire and dip with the plume, then drop by a median 4.4 C.
AMBIENT_C = 11.0
AMBIENT_SPREAD_C = 3.0  # another day's air: ambient drawn per episode in ambient +- this
TAU_S = 3.8
START_EXCESS_C = 3.0  # the sensor's warmth at take-off above the field, drawn per episode in
START_EXCESS_SPREAD_C = 1.8  # ... START_EXCESS_C +- this
# Noise, matched on the flights' own statistics (5 Hz samples): first differences / sqrt 2 logged
# 0.053-0.087 C, model 0.077; residual around a 3 s moving average logged 0.072-0.156 C, model 0.11.
# The plume (seed-data README: 0.1-0.4 C, correlated over 3-6 s) is in the air around the sensor
# whatever the distance, so it is additive, not scaled by the fire's excess.
WHITE_C = 0.04
PLUME_C = 0.3
PLUME_TAU_S = 4.0
RESOLUTION_C = 165.0 / 2**16  # HDC2010: a 16-bit register over -40..125 C (the logs step by 0.0025 C)
# The hand-held records (manual trial 3: the sensor held still at 0.2-4 m from the fire, no
# propeller wash) fit jointly as Ta 13.4 C, A 32.7 C, L 0.90 m, tau 14.3 s, RMSE 0.22 C
# (calibration/fit.py). In flight the drone sees a weaker, narrower field and a faster sensor.
HANDHELD = {"ambient": 13.4, "amplitude": 32.7, "length": 0.90, "tau": 14.3}


class HeatModel(FieldModel):
    """A fire's temperature field as the HDC2010 reads it: ambient plus a decaying excess, first-order lag, plume noise, quantisation."""
    def __init__(self, ambient: float, amplitude: float, length: float, tau: float, white: float,
                 plume: float, plume_tau: float, period: float, ambient_spread: float = 0.0,
                 start_excess: float = 0.0, start_excess_spread: float = 0.0) -> None:
        self.base_ambient, self.amplitude, self.length = ambient, amplitude, length
        self.ambient = ambient  # this episode's air (drawn at reset)
        self.tau, self.white, self.plume, self.plume_tau, self.period = tau, white, plume, plume_tau, period
        self.ambient_spread, self.start_excess, self.start_excess_spread = (ambient_spread, start_excess,
                                                                             start_excess_spread)
        self.rng: np.random.Generator | None = None
        self.reading = ambient
        self.fluct = 0.0
        self.last_t: float | None = None

    def expected(self, x: float, y: float, z: float, source: tuple[float, float, float]) -> float:
        d = math.hypot(x - source[0], y - source[1])
        return self.ambient + self.amplitude * math.exp(-d / self.length)

    def share(self, other: FieldModel) -> None:
        """Another drone of the episode breathes the same air (its sensor's warmth, lag and noise are its own)."""
        other._team_ambient = self.ambient  # type: ignore[attr-defined]

    def reset(self, rng: np.random.Generator, probe: Probe) -> None:
        self.rng = rng
        # the episode's day: its air, and how warm the sensor leaves the ground (both seeded)
        self.ambient = self.base_ambient + self.ambient_spread * float(rng.uniform(-1.0, 1.0))
        team = getattr(self, "_team_ambient", None)
        if team is not None:  # another drone of a swarm: the air drone 0 drew (its own draw is spent, not used)
            self.ambient = team
        excess = max(0.0, self.start_excess + self.start_excess_spread * float(rng.uniform(-1.0, 1.0)))
        self.reading = self.expected(probe.x, probe.y, probe.z, probe.source) + excess
        self.fluct = 0.0
        self.last_t = probe.t

    def sample(self, probe: Probe) -> float:
        assert self.rng is not None, "reset() first"
        dt = self.period if self.last_t is None else max(probe.t - self.last_t, 0.0)
        self.last_t = probe.t
        target = self.expected(probe.x, probe.y, probe.z, probe.source)
        alpha = 1.0 - math.exp(-dt / self.tau) if self.tau > 0 else 1.0
        self.reading += (target - self.reading) * alpha
        value = self.reading
        if self.noise_scale > 0:
            if self.plume > 0:  # correlated fluctuation of the air at the sensor, plus white noise
                rho = math.exp(-dt / self.plume_tau)
                self.fluct = rho * self.fluct + math.sqrt(1 - rho * rho) * self.plume * self.rng.standard_normal()
                value += self.noise_scale * self.fluct
            value += self.noise_scale * self.white * self.rng.standard_normal()
        return round(value / RESOLUTION_C) * RESOLUTION_C

    def batch(self, n: int) -> "HeatBatch":
        """This model for ``n`` episodes at once."""
        return HeatBatch(self, n)


class HeatBatch(BatchField):
    """:class:`HeatModel` for many episodes at once: the same arithmetic on arrays, and each episode's
    draws (its day's air and take-off warmth, then the plume's and the white noise's normals, in
    that order) from its own stream, as the reference model draws them."""

    rows = ("ambient", "reading", "fluct")

    def __init__(self, model: HeatModel, n: int) -> None:
        self.m, self.n = model, n
        self.noise_scale = model.noise_scale
        self.ambient = np.full(n, model.base_ambient)
        self.reading = np.zeros(n)
        self.fluct = np.zeros(n)
        self.last_t: float | None = None
        self.normals = BatchDraws([], "standard_normal")
        self._leaders: np.ndarray | None = None

    def share(self, leaders):  # noqa: ANN001, ANN201 - as BatchField says
        """A swarm's drones breathe their episode's drone 0's air (HeatModel.share)."""
        self._leaders = np.asarray(leaders)

    def expected(self, x: np.ndarray, y: np.ndarray, source: np.ndarray) -> np.ndarray:
        d = np.hypot(x - source[:, 0], y - source[:, 1])
        return self.ambient + self.m.amplitude * np.exp(-d / self.m.length)

    def reset(self, rngs, t, x, y, z, source, line_of_sight=None):  # noqa: ANN001 - arrays, as BatchField says
        m = self.m
        self.normals = BatchDraws(rngs, "standard_normal")  # after the two uniforms, as the reference draws
        amb, exc = np.empty(self.n), np.empty(self.n)
        for i, rng in enumerate(rngs):
            amb[i] = m.base_ambient + m.ambient_spread * float(rng.uniform(-1.0, 1.0))
            exc[i] = max(0.0, m.start_excess + m.start_excess_spread * float(rng.uniform(-1.0, 1.0)))
        self.ambient = amb if self._leaders is None else amb[self._leaders]  # a teammate's own draw is spent
        self.reading = self.expected(x, y, source) + exc
        self.fluct = np.zeros(self.n)
        self.last_t = t

    def compact(self, keep: np.ndarray) -> None:
        super().compact(keep)
        self.normals.compact(keep)

    def sample(self, t, x, y, z, source, line_of_sight=None):  # noqa: ANN001, ANN201
        m = self.m
        dt = m.period if self.last_t is None else max(t - self.last_t, 0.0)
        self.last_t = t
        target = self.expected(x, y, source)
        alpha = 1.0 - math.exp(-dt / m.tau) if m.tau > 0 else 1.0
        self.reading = self.reading + (target - self.reading) * alpha
        value = self.reading
        if self.noise_scale > 0:
            draw = self.normals.take(2 if m.plume > 0 else 1)
            if m.plume > 0:
                rho = math.exp(-dt / m.plume_tau)
                self.fluct = rho * self.fluct + math.sqrt(1 - rho * rho) * m.plume * draw[:, 0]
                value = value + self.noise_scale * self.fluct
            value = value + self.noise_scale * m.white * draw[:, -1]
        return np.round(value / RESOLUTION_C) * RESOLUTION_C


class Heat(Sensor):
    """HDC2010 temperature (deg C) near a fire: exponential field, first-order lag, take-off warmth, plume noise."""

    units = "degC"
    rate_hz = 5.0  # a reading every 200 ms (paper, section II)
    description = "HDC2010 temperature (degC): Ta + A exp(-d/L) through a first-order lag, plume noise"
    params = (
        Param("ambient", float, AMBIENT_C, unit="degC", min=-40.0, max=125.0, description="air temperature Ta"),
        Param("ambient_spread", float, AMBIENT_SPREAD_C, unit="degC", min=0.0, max=50.0,
              description="another day's air: each episode draws Ta uniformly in ambient +- this"),
        Param("start_excess", float, START_EXCESS_C, unit="degC", min=0.0, max=50.0,
              description="how much warmer than the air the sensor leaves the ground (the downwash cools it)"),
        Param("start_excess_spread", float, START_EXCESS_SPREAD_C, unit="degC", min=0.0, max=50.0,
              description="each episode draws the take-off excess uniformly in start_excess +- this"),
        Param("amplitude", float, AMPLITUDE_C, unit="degC", min=0.0, max=2000.0, description="excess temperature A at the fire"),
        Param("length", float, LENGTH_M, unit="m", min=0.01, max=100.0, description="decay length L of the field"),
        Param("tau", float, TAU_S, unit="s", min=0.0, max=3600.0, description="sensor time constant"),
        Param("white", float, WHITE_C, unit="degC", min=0.0, max=1000.0, description="white noise standard deviation"),
        Param("plume", float, PLUME_C, unit="degC", min=0.0, max=1000.0,
              description="standard deviation of the air's correlated fluctuation at the sensor"),
        Param("plume_tau", float, PLUME_TAU_S, unit="s", min=0.01, max=3600.0, description="correlation time of the plume"),
    )

    @binding_for("crazyflie")
    def crazyflie_binding(self) -> LogBinding:
        """The authors' HDC2010 deck driver logs the temperature as ``HDC2010.temp`` (float, degC)."""
        return LogBinding("HDC2010.temp", "float", "deck.bcHDC2010", "temp")

    @binding_for("sim")
    def sim_binding(self) -> HeatModel:
        o = self.options
        return HeatModel(o["ambient"], o["amplitude"], o["length"], o["tau"], o["white"], o["plume"],
                         o["plume_tau"], self.period, o["ambient_spread"], o["start_excess"],
                         o["start_excess_spread"])
