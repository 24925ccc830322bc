"""Bluetooth Low Energy advertisements received by an nRF52840: windowed RSSI and packet rate.

The transmitter advertises ``adv_rate`` times a second. Each advertisement arrives with
RSSI = P0 - 10 n log10(d / 1 m) + S(x, y) + e, where S is shadowing, a Gaussian random
field of standard deviation ``shadow_sd`` correlated over ``shadow_length`` (the same place
reads the same within an episode), and e per-packet fading of standard deviation
``packet_sd``. It is received with probability 1 / (1 + exp(-(RSSI - r50) / w)). The radio
reports whole dBm. Two observables: the mean RSSI of the packets received in the last
``window`` seconds (``ble_rssi``) and their count per second (``ble_rate``).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from bt_seek import FieldModel, LogBinding, Param, Probe, Sensor, binding_for

# Fitted jointly to the paper's open-field recordings (seed-data rssi/, 29 and 21 files) by
# matching, per file, the expected packet rate and mean received RSSI of this generative model
# (selection of strong packets included) and the within-file spread (calibration/fit.py).
# The plain regression of received RSSI on log distance (P0 -62.9 / -63.2 dBm, n 0.98 / 1.19)
# is flatter because far away only the strongest packets get through.
PRESETS: dict[str, dict[str, float]] = {
    "dev_board": {"p0": -58.6, "n": 1.33, "packet_sd": 1.66, "shadow_sd": 2.06, "adv_rate": 67.9,
                  "r50": -80.2, "w": 1.52},
    "small_board": {"p0": -61.5, "n": 1.48, "packet_sd": 1.82, "shadow_sd": 2.08, "adv_rate": 70.9,
                    "r50": -78.8, "w": 1.13},
}
#: Correlation length of the shadowing. Not measurable from fixed-position recordings; a few
#: metres is typical of outdoor multipath at 2.4 GHz. An assumption, stated as one.
SHADOW_LENGTH_M = 3.0
FLOOR_DBM = -100.0  # reported as the RSSI when no packet arrived in the window
_FEATURES = 64  # random Fourier features of the shadowing field


class BleModel(FieldModel):
    """BLE RSSI or packet rate: log-distance path loss, spatially correlated shadowing, fading and per-packet detection."""
    def __init__(self, p: dict[str, float], window: float, observable: str, shadow_length: float) -> None:
        self.p = p
        self.window, self.observable, self.shadow_length = window, observable, shadow_length
        self.rng: np.random.Generator | None = None
        self.packets: deque[tuple[float, float]] = deque()
        self.last_t = 0.0
        self._k = np.zeros((0, 2))
        self._phase = np.zeros(0)

    # -- the field ------------------------------------------------------------------------
    def mean_rssi(self, d: float) -> float:
        """The mean RSSI (dBm) at ``d`` metres: log-distance path loss from ``p0`` at 1 m."""
        return self.p["p0"] - 10.0 * self.p["n"] * math.log10(max(d, 0.1))

    def detect_probability(self, rssi: float | np.ndarray) -> float | np.ndarray:
        """The chance a packet at this RSSI is received (logistic in RSSI around ``r50``)."""
        return 1.0 / (1.0 + np.exp(-(np.asarray(rssi) - self.p["r50"]) / self.p["w"]))

    def shadow(self, x: float, y: float) -> float:
        """Shadowing (dB) at a place: a stationary Gaussian field with a Gaussian correlation."""
        if not len(self._phase):
            return 0.0
        arg = self._k[:, 0] * x + self._k[:, 1] * y + self._phase
        return float(self.p["shadow_sd"] * self.noise_scale * math.sqrt(2.0 / _FEATURES) * np.cos(arg).sum())

    def expected(self, x: float, y: float, z: float, source: tuple[float, float, float]) -> float:
        """The noiseless field: no shadowing, no fading, the expectation over packets."""
        mu = self.mean_rssi(math.dist((x, y, z), source))
        if self.observable == "rssi":
            return mu
        g = np.linspace(-4, 4, 33)
        wts = np.exp(-0.5 * g * g)
        p = self.detect_probability(mu + self.p["packet_sd"] * g)
        return float(self.p["adv_rate"] * np.sum(wts * p) / np.sum(wts))

    # -- sampling -------------------------------------------------------------------------
    def share(self, other: FieldModel) -> None:
        """Another drone of the episode flies in the same room: the same shadowing (its packets are its own)."""
        other._team_room = (self._k, self._phase)  # type: ignore[attr-defined]

    def reset(self, rng: np.random.Generator, probe: Probe) -> None:
        self.rng = rng
        # Gaussian correlation exp(-r^2 / (2 l^2)): wave vectors drawn N(0, 1/l^2) per axis
        self._k = rng.standard_normal((_FEATURES, 2)) / self.shadow_length
        self._phase = rng.uniform(0.0, 2.0 * math.pi, _FEATURES)
        room = getattr(self, "_team_room", None)
        if room is not None:  # another drone of a swarm: drone 0's room (its own draws are spent, not used)
            self._k, self._phase = room
        self.packets.clear()
        self.last_t = probe.t - self.window
        self._receive(probe, self.window)

    def _receive(self, probe: Probe, span: float) -> None:
        assert self.rng is not None, "reset() first"
        n = int(self.rng.poisson(self.p["adv_rate"] * span)) if span > 0 else 0
        if n == 0:
            return
        mu = self.mean_rssi(math.dist((probe.x, probe.y, probe.z), probe.source)) + self.shadow(probe.x, probe.y)
        rssi = mu + self.p["packet_sd"] * self.noise_scale * self.rng.standard_normal(n)
        got = self.rng.random(n) < self.detect_probability(rssi)
        times = np.sort(probe.t - span * self.rng.random(n))
        for t, r in zip(times[got], rssi[got]):
            self.packets.append((float(t), float(round(r))))

    def sample(self, probe: Probe) -> float:
        span = max(probe.t - self.last_t, 0.0)
        self.last_t = probe.t
        self._receive(probe, span)
        while self.packets and self.packets[0][0] < probe.t - self.window:
            self.packets.popleft()
        if self.observable == "rate":
            return len(self.packets) / self.window
        if not self.packets:
            return FLOOR_DBM
        return sum(r for _, r in self.packets) / len(self.packets)


class _Ble(Sensor):
    rate_hz = 2.0
    observable = ""
    params = (
        Param("board", str, "dev_board", choices=tuple(PRESETS), description="which measured transmitter"),
        Param("window", float, 1.0, unit="s", min=0.05, max=60.0, description="averaging window of a reading"),
        Param("shadow_length", float, SHADOW_LENGTH_M, unit="m", min=0.1, max=100.0,
              description="correlation length of the shadowing"),
        Param("adv_interval", float, None, unit="s", min=0.001, max=10.0, optional=True,
              description="advertising interval (default: the board's measured rate)"),
    )

    @binding_for("sim")
    def sim_binding(self) -> BleModel:
        p = dict(PRESETS[self.options["board"]])
        if self.options["adv_interval"] is not None:
            p["adv_rate"] = 1.0 / self.options["adv_interval"]
        return BleModel(p, self.options["window"], self.observable, self.options["shadow_length"])


class BleRssi(_Ble):
    """Mean RSSI (dBm) of the BLE advertisements received in the last window."""

    units = "dBm"
    observable = "rssi"
    description = "BLE RSSI (dBm), windowed mean of received advertisements; path loss, shadowing, fading"

    @binding_for("crazyflie")
    def crazyflie_binding(self) -> LogBinding:
        """The authors' nRF52840 deck (over I2C) logs the RSSI as ``nrfI2C.rssi`` (int8, dBm)."""
        return LogBinding("nrfI2C.rssi", "int8_t", "deck.bcNrfI2C", "rssi")


class BleRate(_Ble):
    """BLE packet detection rate (packets/s) over the last window."""

    units = "packets/s"
    observable = "rate"
    description = "BLE packet detection rate (packets/s); logistic detection of each advertisement"

    @binding_for("crazyflie")
    def crazyflie_binding(self) -> LogBinding:
        """The packet rate as the nRF deck driver counts it: ``nrfI2C.rate`` (float, packets/s).

        The authors' driver logged only the RSSI; this variable is bt-seek's convention for a
        driver that also counts advertisements per second.
        """
        return LogBinding("nrfI2C.rate", "float", "deck.bcNrfI2C", "rate")
