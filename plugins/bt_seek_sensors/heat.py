"""Temperature near a fire, as an HDC2010 sensor reads it: a steady field seen through a lag."""

from __future__ import annotations

import math

import numpy as np

from bt_seek import FieldModel, LogBinding, Param, Probe, Sensor, binding_for

# Steady field T = Ta + A exp(-d / L). The hand-held trial 3 fit gives A 30.4 C, L 0.89 m; in flight,
# seen through the sensor's lag, A 4-13 C and L 0.34-0.68 m (seed-data README). Defaults sit inside
# the in-flight range, since that is what the drone experiences.
AMPLITUDE_C = 10.0
LENGTH_M = 0.68
TAU_S = 3.0  # in-flight lag 2-11 s (hand-held 16-21 s, with no airflow from the propellers)
WHITE_C = 0.04  # white noise: the flight logs' reading-to-reading spread is 0.03-0.06 C (0.09 on two)
PLUME_C = 0.15  # 0.1-0.4 C plume fluctuation ...
PLUME_TAU_S = 4.0  # ... correlated over 3-6 s
RESOLUTION_C = 165.0 / 2**16  # HDC2010: a 16-bit register over -40..125 C (the logs step by 0.0025 C)
# The hand-held records (manual trial 3: the sensor held still at 0.2-4 m from the fire, no
# propeller wash) fit jointly as Ta 13.4 C, A 32.7 C, L 0.90 m, tau 14.3 s, RMSE 0.22 C
# (calibration/fit.py). In flight the drone sees a weaker, narrower field and a faster sensor.
HANDHELD = {"ambient": 13.4, "amplitude": 32.7, "length": 0.90, "tau": 14.3}


class HeatModel(FieldModel):
    """A fire's temperature field as the HDC2010 reads it: ambient plus a decaying excess, first-order lag, plume noise, quantisation."""
    def __init__(self, ambient: float, amplitude: float, length: float, tau: float, white: float,
                 plume: float, plume_tau: float, period: float) -> None:
        self.ambient, self.amplitude, self.length = ambient, amplitude, length
        self.tau, self.white, self.plume, self.plume_tau, self.period = tau, white, plume, plume_tau, period
        self.rng: np.random.Generator | None = None
        self.reading = ambient
        self.fluct = 0.0
        self.last_t: float | None = None

    def expected(self, x: float, y: float, z: float, source: tuple[float, float, float]) -> float:
        d = math.hypot(x - source[0], y - source[1])
        return self.ambient + self.amplitude * math.exp(-d / self.length)

    def reset(self, rng: np.random.Generator, probe: Probe) -> None:
        self.rng = rng
        self.reading = self.expected(probe.x, probe.y, probe.z, probe.source)  # settled at the start
        self.fluct = 0.0
        self.last_t = probe.t

    def sample(self, probe: Probe) -> float:
        assert self.rng is not None, "reset() first"
        dt = self.period if self.last_t is None else max(probe.t - self.last_t, 0.0)
        self.last_t = probe.t
        target = self.expected(probe.x, probe.y, probe.z, probe.source)
        if self.noise_scale > 0 and self.plume > 0 and self.amplitude > 0:  # no fire, no plume
            rho = math.exp(-dt / self.plume_tau)
            self.fluct = rho * self.fluct + math.sqrt(1 - rho * rho) * self.plume * self.rng.standard_normal()
            # the plume scales with the fire's excess temperature here
            target += self.noise_scale * self.fluct * (target - self.ambient) / self.amplitude
        alpha = 1.0 - math.exp(-dt / self.tau) if self.tau > 0 else 1.0
        self.reading += (target - self.reading) * alpha
        value = self.reading
        if self.noise_scale > 0:
            value += self.noise_scale * self.white * self.rng.standard_normal()
        return round(value / RESOLUTION_C) * RESOLUTION_C


class Heat(Sensor):
    """HDC2010 temperature (deg C) near a fire: exponential field, first-order lag, plume noise."""

    units = "degC"
    rate_hz = 5.0  # a reading every 200 ms (paper, section II)
    description = "HDC2010 temperature (degC): Ta + A exp(-d/L) through a first-order lag, plume noise"
    params = (
        Param("ambient", float, 15.0, unit="degC", min=-40.0, max=125.0, description="air temperature Ta"),
        Param("amplitude", float, AMPLITUDE_C, unit="degC", min=0.0, description="excess temperature A at the fire"),
        Param("length", float, LENGTH_M, unit="m", min=0.01, description="decay length L of the field"),
        Param("tau", float, TAU_S, unit="s", min=0.0, description="sensor time constant"),
        Param("white", float, WHITE_C, unit="degC", min=0.0, description="white noise standard deviation"),
        Param("plume", float, PLUME_C, unit="degC", min=0.0,
              description="plume fluctuation standard deviation, relative to a fire excess of A"),
        Param("plume_tau", float, PLUME_TAU_S, unit="s", min=0.01, description="correlation time of the plume"),
    )

    @binding_for("crazyflie")
    def crazyflie_binding(self) -> LogBinding:
        """The authors' HDC2010 deck driver logs the temperature as ``HDC2010.temp`` (float, degC)."""
        return LogBinding("HDC2010.temp", "float", "deck.bcHDC2010", "temp")

    @binding_for("sim")
    def sim_binding(self) -> HeatModel:
        o = self.options
        return HeatModel(o["ambient"], o["amplitude"], o["length"], o["tau"], o["white"], o["plume"],
                         o["plume_tau"], self.period)
