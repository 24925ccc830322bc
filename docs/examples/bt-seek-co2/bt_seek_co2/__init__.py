"""A CO2 sensor for bt-seek (Sensirion SCD30-like), as an example of an outside sensor plugin.

The source (a leak, a person, an animal) raises the concentration above the ambient level;
the excess falls off as peak / (1 + (d / length)^2). The SCD30 reads every 2 s with an
accuracy of about 30 ppm + 3 %, in whole ppm.
"""

from __future__ import annotations

import math

import numpy as np

from bt_seek import FieldModel, LogBinding, Param, Probe, Sensor, binding_for


class Co2Model(FieldModel):
    """The simulation binding: the field plus the sensor's noise and resolution."""

    def __init__(self, ambient: float, peak: float, length: float, noise: float, rel_noise: float) -> None:
        self.ambient, self.peak, self.length = ambient, peak, length
        self.noise, self.rel_noise = noise, rel_noise
        self.rng: np.random.Generator | None = None

    def reset(self, rng: np.random.Generator, probe: Probe) -> None:
        self.rng = rng  # all randomness comes from here: runs stay reproducible

    def expected(self, x: float, y: float, z: float, source: tuple[float, float, float]) -> float:
        d = math.hypot(x - source[0], y - source[1])
        return self.ambient + self.peak / (1.0 + (d / self.length) ** 2)

    def sample(self, probe: Probe) -> float:
        assert self.rng is not None, "reset() first"
        c = self.expected(probe.x, probe.y, probe.z, probe.source)
        sd = self.noise + self.rel_noise * c
        return float(round(max(0.0, c + self.noise_scale * sd * self.rng.standard_normal())))


class Co2(Sensor):
    """CO2 concentration (ppm) near a source, as an SCD30 reads it every 2 s."""

    units = "ppm"
    rate_hz = 0.5
    description = "SCD30-like CO2 (ppm): ambient + peak / (1 + (d/length)^2), noise 10 ppm + 1 %"
    params = (
        Param("ambient", float, 420.0, unit="ppm", min=0.0, max=40_000.0, description="background CO2"),
        Param("peak", float, 2000.0, unit="ppm", min=0.0, max=40_000.0, description="excess at the source"),
        Param("length", float, 0.5, unit="m", min=0.01, max=100.0, description="distance where the excess halves"),
        Param("noise", float, 10.0, unit="ppm", min=0.0, description="constant part of the noise (sd)"),
        Param("rel_noise", float, 0.01, min=0.0, max=1.0, description="proportional part of the noise (sd)"),
    )

    @binding_for("crazyflie")
    def crazyflie_binding(self) -> LogBinding:
        """On the drone: an SCD41 deck whose driver logs ``SCD41.co2`` (uint16, ppm)."""
        return LogBinding("SCD41.co2", "uint16_t", "deck.bcSCD41", "co2")

    @binding_for("sim")
    def sim_binding(self) -> Co2Model:
        o = self.options
        return Co2Model(o["ambient"], o["peak"], o["length"], o["noise"], o["rel_noise"])
