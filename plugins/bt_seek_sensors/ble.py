"""Bluetooth Low Energy advertisements received by an nRF52840: windowed RSSI and packet rate.

Per packet: RSSI = P0 - 10 n log10(d / 1 m) + N(0, s); a packet is received
with probability 1 / (1 + exp(-(RSSI - r50) / w)) (the logistic detection
curve, whose ceiling is the advertising rate). Two observables: the mean
RSSI of the packets received in the last ``window`` seconds (``ble_rssi``)
and their count per second (``ble_rate``).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from bt_seek import FieldModel, Param, Probe, Sensor

# Open-field fits to the paper's measurements (seed-data README): log-distance path loss per packet
# and the logistic packet-rate curve, for the smartphone-size board and the insect-scale one.
PRESETS: dict[str, dict[str, float]] = {
    "dev_board": {"p0": -62.9, "n": 0.98, "sigma": 2.7, "adv_rate": 64.8, "r50": -79.7, "w": 1.76},
    "small_board": {"p0": -63.2, "n": 1.19, "sigma": 2.7, "adv_rate": 71.4, "r50": -78.0, "w": 1.55},
}
FLOOR_DBM = -100.0  # reported as the RSSI when no packet arrived in the window


class BleModel(FieldModel):
    def __init__(self, preset: dict[str, float], window: float, period: float, observable: str) -> None:
        self.p = preset
        self.window, self.period, self.observable = window, period, observable
        self.rng: np.random.Generator | None = None
        self.packets: deque[tuple[float, float]] = deque()
        self.last_t = 0.0

    def mean_rssi(self, d: float) -> float:
        return self.p["p0"] - 10.0 * self.p["n"] * math.log10(max(d, 0.1))

    def detect_probability(self, rssi: float | np.ndarray) -> float | np.ndarray:
        return 1.0 / (1.0 + np.exp(-(rssi - self.p["r50"]) / self.p["w"]))

    def expected(self, x: float, y: float, z: float, source: tuple[float, float, float]) -> float:
        d = math.dist((x, y, z), source)
        mu = self.mean_rssi(d)
        if self.observable == "rssi":
            return mu
        # expected detected rate: mean of the logistic over the per-packet noise (numerical, 33 nodes)
        g = np.linspace(-4, 4, 33)
        wts = np.exp(-0.5 * g * g)
        return float(self.p["adv_rate"] * np.sum(wts * self.detect_probability(mu + self.p["sigma"] * g)) / np.sum(wts))

    def reset(self, rng: np.random.Generator, probe: Probe) -> None:
        self.rng = rng
        self.packets.clear()
        self.last_t = probe.t - self.window
        self._receive(probe, self.window)

    def _receive(self, probe: Probe, span: float) -> None:
        assert self.rng is not None
        n = int(self.rng.poisson(self.p["adv_rate"] * span))
        if n == 0:
            return
        d = math.dist((probe.x, probe.y, probe.z), probe.source)
        sigma = self.p["sigma"] * self.noise_scale
        rssi = self.mean_rssi(d) + sigma * self.rng.standard_normal(n)
        got = self.rng.random(n) < self.detect_probability(rssi)
        times = np.sort(probe.t - span * self.rng.random(n))
        for t, r, ok in zip(times, rssi, got):
            if ok:
                self.packets.append((float(t), float(round(r))))  # the radio reports whole dBm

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


_BLE_PARAMS = (
    Param("board", str, "dev_board", choices=tuple(PRESETS), description="which measured transmitter"),
    Param("window", float, 1.0, unit="s", min=0.05, max=60.0, description="averaging window"),
)


class _Ble(Sensor):
    rate_hz = 2.0
    params = _BLE_PARAMS
    observable = ""

    def sim_binding(self) -> BleModel:
        return BleModel(PRESETS[self.options["board"]], self.options["window"], self.period, self.observable)


class BleRssi(_Ble):
    """Mean RSSI (dBm) of the BLE advertisements received in the last window."""

    units = "dBm"
    observable = "rssi"
    description = "BLE RSSI (dBm), windowed mean of received advertisements; log-distance path loss"


class BleRate(_Ble):
    """BLE packet detection rate (packets/s) over the last window."""

    units = "packets/s"
    observable = "rate"
    description = "BLE packet detection rate (packets/s); logistic detection in RSSI"
