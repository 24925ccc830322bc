"""The comparisons between the sensor models and the paper's measurements.

Each function takes model parameters and the seed data and returns the statistic the
validation tests judge and the figures draw, so that a test can also be run with a
deliberately wrong parameter to show it would catch it.

    python -m calibration.fit          # print every statistic for the shipped parameters
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from bt_seek import Probe
from bt_seek_sensors.ble import PRESETS, BleModel
from bt_seek_sensors.heat import HANDHELD, HeatModel, Heat
from bt_seek_sensors.light import FLICKER, FLICKER_SHARE, H_M, K_LUX_M2, LightModel, REL_NOISE
from bt_seek_sim import ranger

from .seeddata import BleRecord, Flight, ble_records, flights, manual_temperatures


def _probe(t: float, x: float, y: float = 0.0, z: float = 0.0, source=(0.0, 0.0, 0.0)) -> Probe:
    return Probe(t, x, y, z, source, lambda a, b: True)


def robust_sd(x: np.ndarray) -> float:
    """1.4826 x the median absolute deviation: the sd of the Gaussian core, blind to outliers."""
    x = np.asarray(x, dtype=float)
    return float(1.4826 * np.median(np.abs(x - np.median(x))))


# -- BLE ----------------------------------------------------------------------------------------

@dataclass
class BleCoverage:
    board: str
    files: int
    rate_inside: float  # share of recorded files whose packet rate is inside the model's 95 % range
    rssi_inside: float  # same for the mean received RSSI
    rate_log_rmse: float  # rms of log(recorded rate / model median rate)
    rssi_rmse: float  # rms of recorded mean RSSI - model median (dB)


def simulate_ble_file(p: dict[str, float], distance: float, duration: float,
                      rng: np.random.Generator) -> tuple[float, float]:
    """(packet rate, mean received RSSI) of one simulated recording at ``distance``, a new place."""
    model = BleModel(p, window=duration, observable="rate", shadow_length=3.0)
    model.reset(rng, _probe(0.0, distance, z=0.0))  # receives ``duration`` seconds of packets
    n = len(model.packets)
    mean = float(np.mean([r for _, r in model.packets])) if n else float("nan")
    return n / duration, mean


def ble_coverage(board: str, records: list[BleRecord], p: dict[str, float] | None = None,
                 sims: int = 200, seed: int = 0) -> BleCoverage:
    p = dict(PRESETS[board] if p is None else p)
    rng = np.random.default_rng(seed)
    mine = [r for r in records if r.board == board]
    rate_in = rssi_in = 0
    rate_err, rssi_err = [], []
    rssi_files = 0
    for rec in mine:
        duration = max(rec.t[-1], 1.0)
        sims_ = np.array([simulate_ble_file(p, rec.distance, duration, rng) for _ in range(sims)])
        lo, hi = np.nanpercentile(sims_, [2.5, 97.5], axis=0)
        rate_in += lo[0] <= rec.rate <= hi[0]
        rate_err.append(math.log(max(rec.rate, 0.1) / max(np.median(sims_[:, 0]), 0.1)))
        if np.isfinite(lo[1]):
            rssi_files += 1
            rssi_in += lo[1] - 0.5 <= rec.rssi.mean() <= hi[1] + 0.5  # the radio's whole-dBm steps
            rssi_err.append(rec.rssi.mean() - np.nanmedian(sims_[:, 1]))
    return BleCoverage(board, len(mine), rate_in / len(mine), rssi_in / max(rssi_files, 1),
                       float(np.sqrt(np.mean(np.square(rate_err)))), float(np.sqrt(np.mean(np.square(rssi_err)))))


# -- heat ----------------------------------------------------------------------------------------

def heat_model(**over: float) -> HeatModel:
    """The heat model with the shipped parameters except ``over``; no day-to-day draws unless asked
    (the hand-held records and the hover noise are about the field and the sensor, not the day)."""
    opts = {p.name: p.default for p in Heat.params}
    opts.update(ambient_spread=0.0, start_excess=0.0, start_excess_spread=0.0)
    opts.update(over)
    return Heat(opts).sim_binding()


def heat_manual_replay(trial_files: dict[float, np.ndarray], **params: float) -> dict[float, np.ndarray]:
    """The model's readings for each hand-held record: the sensor held at distance d from the
    fire, starting where the record starts, sampled at 5 Hz, noiseless."""
    out = {}
    for d, rec in trial_files.items():
        m = heat_model(**params)
        m.noise_scale = 0.0
        m.reset(np.random.default_rng(0), _probe(0.0, d))
        m.reading = float(rec[0])
        m.last_t = 0.0
        out[d] = np.array([rec[0]] + [m.sample(_probe(k * 0.2, d)) for k in range(1, len(rec))])
    return out


def heat_manual_rmse(trial_files: dict[float, np.ndarray], **params: float) -> float:
    pred = heat_manual_replay(trial_files, **params)
    err = np.concatenate([pred[d] - rec for d, rec in trial_files.items()])
    return float(np.sqrt(np.mean(err**2)))


def heat_best_fit(trial_files: dict[float, np.ndarray]) -> tuple[np.ndarray, float]:
    """The least-squares (Ta, A, L, tau) of the same replay: the floor any parameter set can reach."""
    def res(th: np.ndarray) -> np.ndarray:
        ta, a, length, tau = th
        out = []
        for d, rec in trial_files.items():
            t = np.arange(len(rec)) / 5.0
            tinf = ta + a * np.exp(-d / length)
            out.append(tinf + (rec[0] - tinf) * np.exp(-t / tau) - rec)
        return np.concatenate(out)

    r = least_squares(res, [14.0, 30.0, 0.9, 18.0], bounds=([-10, 0, 0.05, 0.5], [60, 200, 10, 200]))
    return r.x, float(np.sqrt(np.mean(r.fun**2)))


def heat_step_noise(seconds: float = 120.0, seed: int = 0, **params: float) -> float:
    """Robust reading-to-reading spread of the model hovering 1 m from the fire (the flight estimator)."""
    m = heat_model(**params)
    m.reset(np.random.default_rng(seed), _probe(0.0, 1.0))
    v = np.array([m.sample(_probe(k * 0.2, 1.0)) for k in range(1, int(seconds * 5))])
    return robust_sd(np.diff(v)) / math.sqrt(2)


def flight_step_noise(f: Flight) -> float:
    """Robust reading-to-reading spread of a flight's signal (an upper bound: the drone moves)."""
    return robust_sd(np.diff(f.signal[:, 1])) / math.sqrt(2)


def flight_relative_step_noise(f: Flight) -> float:
    """The same for the logarithm of a light flight's intensity (multiplicative noise)."""
    _, _, _, lux = airborne(f)
    return robust_sd(np.diff(np.log(np.maximum(lux, 0.8)))) / math.sqrt(2)


# -- light ---------------------------------------------------------------------------------------

def airborne(f: Flight, min_z: float = 0.2) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(t, x, y, signal) of the readings taken while the drone was up (the estimate is junk before)."""
    air = f.pos[f.pos[:, 3] > min_z]
    s = f.signal[(f.signal[:, 0] >= air[0, 0]) & (f.signal[:, 0] <= air[-1, 0])]
    return s[:, 0], np.interp(s[:, 0], air[:, 0], air[:, 1]), np.interp(s[:, 0], air[:, 0], air[:, 2]), s[:, 1]


def light_path_fit(f: Flight, k: float = K_LUX_M2, h: float = H_M) -> tuple[np.ndarray, float, np.ndarray]:
    """With the model's K and h fixed, fit the unknown source position and ambient light of a flight.

    Returns (sx, sy, ambient), the rms log error, and the model's intensity along the path.
    The comparison is in log space because the noise is multiplicative.
    """
    _, x, y, lux = airborne(f)

    def predict(th: np.ndarray) -> np.ndarray:
        m = LightModel(k, h, max(th[2], 0.0), 0.0, False, 0.0)
        return m.expected(x, y, 0.0, (th[0], th[1], 0.0))  # the model's formula, over the whole path

    def res(th: np.ndarray) -> np.ndarray:
        return np.log(np.maximum(predict(th), 0.4)) - np.log(np.maximum(lux, 0.4))

    best = min((least_squares(res, [x[-1] + dx, y[-1] + dy, 3.0], bounds=([-10, -10, 0], [10, 10, 100]))
                for dx, dy in ((0, 0), (-0.4, 0), (0.4, 0), (0, -0.4), (0, 0.4))), key=lambda r: r.cost)
    return best.x, float(np.sqrt(np.mean(best.fun**2))), predict(best.x)


def light_path_rmse(fs: list[Flight], k: float = K_LUX_M2, h: float = H_M) -> float:
    """Sample-weighted rms log error over the light flights."""
    sq, n = 0.0, 0
    for f in fs:
        _, rmse, pred = light_path_fit(f, k, h)
        sq += rmse**2 * len(pred)
        n += len(pred)
    return math.sqrt(sq / n)


def light_step_noise(lux: float, rel_noise: float = REL_NOISE, seconds: float = 200.0, seed: int = 0,
                     flicker_share: float = FLICKER_SHARE, flicker: float = FLICKER) -> float:
    """Robust reading-to-reading relative spread of the model at a steady ``lux``."""
    m = LightModel(k=lux, h=1.0, ambient=0.0, rel_noise=rel_noise, shadows=False, diffuse=0.0,  # lux at r = 0
                   flicker_share=flicker_share, flicker=flicker)
    m.reset(np.random.default_rng(seed), _probe(0.0, 0.0))
    v = np.array([m.sample(_probe(k * 0.2, 0.0)) for k in range(int(seconds * 5))])
    return robust_sd(np.diff(np.log(np.maximum(v, 0.8)))) / math.sqrt(2)


# -- multiranger -----------------------------------------------------------------------------------

RANGE_BINS = ((0.0, 0.3), (0.3, 0.5), (0.5, 0.75), (0.75, 1.0), (1.0, 1.5), (1.5, 2.0), (2.0, 3.0), (3.0, 4.0))


def range_noise_table(fs: list[Flight]) -> list[tuple[float, float, int]]:
    """(bin centre, robust sd, pairs) of the change between consecutive 10 Hz refreshes, per distance bin."""
    dv_all, d_all = [], []
    for f in fs:
        if f.ranges.shape[0] == 0:
            continue
        t = f.ranges[:, 0]
        for j in range(1, 5):
            col = f.ranges[:, j]
            fresh = np.concatenate([[True], np.diff(col) != 0])
            v, tt = col[fresh], t[fresh]
            ok = (np.diff(tt) < 0.15) & (v[:-1] < 4.0) & (v[1:] < 4.0)
            dv_all.append(np.diff(v)[ok])
            d_all.append(((v[:-1] + v[1:]) / 2)[ok])
    dv, d = np.concatenate(dv_all), np.concatenate(d_all)
    out = []
    for lo, hi in RANGE_BINS:
        m = (d >= lo) & (d < hi)
        out.append(((lo + hi) / 2, robust_sd(dv[m]) / math.sqrt(2), int(m.sum())))
    return out


def range_odd_fractions(fs: list[Flight]) -> tuple[float, float]:
    """Shares of refreshes reading 4-8 m (spurious far; the logged ones all lie in 4-5.5 m) and 8 m or more
    (invalid), over all beams."""
    v = np.concatenate([f.ranges[:, 1:].ravel() for f in fs if f.ranges.shape[0]])
    return float(((v > 4.0) & (v < 8.0)).mean()), float((v >= 8.0).mean())


def model_range_noise(d: float, n: int = 4000, seed: int = 0, scale: float = 1.0) -> float:
    """The same estimator on the model's readings of a still target at ``d``."""
    rng = np.random.default_rng(seed)
    v = np.array([ranger.reading(d, rng, scale, 4.0) for _ in range(n)], dtype=object)
    v = np.array([x for x in v if x is not None and x < 4.0], dtype=float)
    return robust_sd(np.diff(v)) / math.sqrt(2)


def ble_plain_fit(records: list[BleRecord], board: str) -> tuple[float, float]:
    """(P0 at 1 m in dBm, n) of a plain least-squares fit of every received packet's RSSI on log10 distance."""
    mine = [r for r in records if r.board == board]
    x = np.concatenate([np.full(len(r.rssi), math.log10(r.distance)) for r in mine])
    y = np.concatenate([r.rssi for r in mine])
    slope, p0 = np.polyfit(x, y, 1)
    return float(p0), float(-slope / 10)


def ble_within_sd(records: list[BleRecord], board: str) -> float:
    """The rms over a board's files of the packets' RSSI standard deviation within each file (dB)."""
    return float(np.sqrt(np.mean([r.rssi.var(ddof=1) for r in records if r.board == board and len(r.rssi) > 1])))


def ble_text(records: list[BleRecord], coverages: dict[str, BleCoverage]) -> str:
    """How docs/sensors.md states the plain regression and the two spreads (dev_board / small_board)."""
    (pd, nd), (ps, ns) = (ble_plain_fit(records, b) for b in ("dev_board", "small_board"))
    within = sorted(ble_within_sd(records, b) for b in ("dev_board", "small_board"))
    between = sorted(c.rssi_rmse for c in coverages.values())
    minus = "−"
    return (f"which gives P0 {minus}{-pd:.1f} / {minus}{-ps:.1f} dBm and n {nd:.2f} / {ns:.2f}|"
            f"The within-file spread (the rms of each file's packet sd) is {within[0]:.1f}–{within[1]:.1f} dB. The "
            f"file means scatter {between[0]:.1f}–{between[1]:.1f} dB around the fit (the rms RSSI error below)")


def ble_row(c: BleCoverage) -> str:
    """The row docs/sensors.md shows for one board's coverage."""
    return (f"| `{c.board}` | {c.rate_inside:.0%} of {c.files} | {c.rssi_inside:.0%} | {c.rate_log_rmse:.2f} | "
            f"{c.rssi_rmse:.1f} dB |").replace("%", " %")


def heat_fit_text(x: np.ndarray, best: float) -> str:
    """The hand-held fit as docs/sensors.md states it."""
    return f"Ta {x[0]:.1f} °C, A {x[1]:.1f} °C, L {x[2]:.2f} m, τ {x[3]:.1f} s, RMSE {best:.2f} °C"


def main() -> None:
    from .seeddata import seed_dir

    root = seed_dir()
    if root is None:
        raise SystemExit("no seed data found (set BT_SEEK_SEED_DATA)")
    recs = ble_records(root)
    for board in PRESETS:  # 100 simulated recordings per file, as docs/sensors.md says and the tests use
        print(f"BLE: {ble_row(ble_coverage(board, recs, sims=100))}")
    trial3 = manual_temperatures(root)[3]
    x, best = heat_best_fit(trial3)
    print(f"heat hand-held trial 3: best fit Ta {x[0]:.2f} A {x[1]:.1f} L {x[2]:.2f} tau {x[3]:.1f}, RMSE {best:.3f} C; "
          f"shipped HANDHELD RMSE {heat_manual_rmse(trial3, **HANDHELD):.3f} C")
    fl = flights(root)
    heat_fl = [f for f in fl if f.kind == "heat"]
    print(f"heat step noise: model {heat_step_noise():.3f} C, flights "
          + ", ".join(f"{flight_step_noise(f):.3f}" for f in heat_fl))
    light_fl = [f for f in fl if f.kind == "light"]
    for f in light_fl:
        th, rmse, _ = light_path_fit(f)
        print(f"light {f.name}: fitted source ({th[0]:.2f}, {th[1]:.2f}) ambient {th[2]:.1f} lux, rms log error {rmse:.3f}")
    print(f"light all flights: rms log error {light_path_rmse(light_fl):.3f}; relative step noise: model at "
          f"136 lux {light_step_noise(136.0):.3f}, trial 1 {flight_relative_step_noise(light_fl[0]):.3f}")
    for centre, sd, n in range_noise_table(fl):
        print(f"range {centre:4.2f} m: data {sd:.3f} m (n {n}), model {model_range_noise(centre):.3f} m")
    far, invalid = range_odd_fractions(fl)
    print(f"range spurious far {far:.3%} (model {ranger.SPURIOUS_FAR:.1%}), invalid {invalid:.3%} "
          f"(model {ranger.INVALID:.1%})")


if __name__ == "__main__":
    main()
