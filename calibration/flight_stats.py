"""The same signal statistics, computed the same way, on the logged flights and on simulated ones.

A logged flight is a 5 Hz (heat) or 8.3 Hz (light) series from the start of its log (the
propellers spin up about 3.6 s before the drone lifts off). A simulated flight is the series of
readings a run of the shipped tree (trees/heat.yaml, light.yaml) received, flown at the speed the
logged drone flew (Table I: 0.2 m/s heat, 0.1 m/s light), from the start of the run, for as long as one of the logged
flights lasted (the k-th simulated flight as long as logged flight k modulo their number). No logged flight declared the
source (the operators ended them by
hand), so the simulated ones do not either: their ``stop_rise`` is set out of reach. (The paper
trees, flown in the simulation, barely approach the fire, so their rise says more about the
script than about the world.) On both:

- ``start``: the first reading;
- ``drop``: the first reading minus the lowest 1 s moving average (the sensor leaves the ground
  warm and the downwash cools it);
- ``drop_time``: how long after the start the 1 s moving average first fell 63 % of the drop;
- ``rise``: the highest 1 s moving average after that minimum, minus the minimum;
- ``white``: the standard deviation of first differences / sqrt 2;
- ``resid``: the standard deviation of the residual around a centred 3 s moving average.

Light's noise is multiplicative, so its ``white`` and ``resid`` are taken on log(lux), and only
where the reading is at least 40 lux (below, one 0.83 lux step is a large share of the reading).
The light logs hold a reading every 200 ms; a simulated light run is sampled the same way.

    python -m calibration.flight_stats            # logged against simulated, both sensors
    python -m calibration.flight_stats --fit      # the heat model fitted along the logged paths
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bt_seek import Observer, TickView
from bt_seek.run.runner import Runner
from bt_seek.tree.treefile import load_tree_file

from .fit import robust_sd
from .seeddata import Flight, flights

ROOT = Path(__file__).resolve().parent.parent
HEAT_STATS = ("drop", "drop_time", "rise", "white", "resid")
LIGHT_STATS = ("start", "white", "resid")


@dataclass
class Series:
    name: str
    t: np.ndarray
    v: np.ndarray


def _moving(v: np.ndarray, n: int) -> np.ndarray:
    return np.convolve(v, np.ones(n) / n, mode="valid")


def signal_stats(s: Series, rate_hz: float, log: bool = False, floor: float | None = None) -> dict[str, float]:
    """The statistics of one series (see the module docstring); the noise only where ``v >= floor``."""
    v = s.v.astype(float)
    n1 = max(1, round(rate_hz))
    n3 = max(3, round(3 * rate_hz) | 1)  # odd, so the 3 s window is centred
    smooth = _moving(v, n1)
    ts = s.t[n1 // 2: n1 // 2 + len(smooth)]
    i = int(np.argmin(smooth))
    drop = float(v[0] - smooth[i])
    fell = np.nonzero(smooth <= v[0] - 0.63 * drop)[0] if drop > 0 else np.array([], dtype=int)
    x = np.log(np.maximum(v, 0.8)) if log else v
    centre = slice(n3 // 2, n3 // 2 + len(_moving(x, n3)))
    resid = x[centre] - _moving(x, n3)
    steps = np.diff(x)
    if floor is not None:
        resid, steps = resid[v[centre] >= floor], steps[v[:-1] >= floor]
    return {
        "start": float(v[0]),
        "drop": drop,
        "drop_time": float(ts[fell[0]] - s.t[0]) if len(fell) else math.nan,
        "rise": float(smooth[i:].max() - smooth[i]),
        "white": float(np.std(steps) / math.sqrt(2)) if len(steps) > 1 else math.nan,
        "resid": float(np.std(resid)) if len(resid) > 1 else math.nan,
    }


def logged(root: Path, kind: str) -> list[Series]:
    """The logged controller flights of ``kind`` (``heat``: temp/controller; ``light``: light/)."""
    out = []
    for f in flights(root):
        if f.kind == kind and (kind == "light" or "/controller/" in f.name):
            out.append(Series(f.name, f.signal[:, 0] - f.signal[0, 0], f.signal[:, 1]))
    return out


class _Readings(Observer):
    """Keeps each new reading of a run once, with its time."""

    def __init__(self) -> None:
        self.t: list[float] = []
        self.v: list[float] = []
        self._seq = -1

    def on_tick(self, view: TickView) -> None:
        p = view.perception
        if p.signal is not None and p.seq != self._seq:
            self._seq = p.seq
            self.t.append(p.t)
            self.v.append(p.signal)


def resample(s: Series, period: float) -> Series:
    """The latest reading every ``period`` seconds, as a logger polling the sensor sees it."""
    t = np.arange(s.t[0], s.t[-1] + 1e-9, period)
    i = np.searchsorted(s.t, t + 1e-9, side="right") - 1
    return Series(s.name, t, s.v[i])


def simulated(tree: Path, seeds: range, durations: list[float], overrides: tuple[str, ...] = ()) -> list[Series]:
    """The readings of ``tree``'s runs on ``seeds``, the k-th cut at ``durations[k % len(durations)]``."""
    out = []
    for k, seed in enumerate(seeds):
        max_time = durations[k % len(durations)]
        tf = load_tree_file(tree, seed=seed, overrides=[f"run.max_time={max_time}", *overrides])
        obs = _Readings()
        Runner(tf, observers=[obs]).run()
        out.append(Series(f"{tree.stem} seed {seed}", np.array(obs.t), np.array(obs.v)))
    return out


def table(series: list[Series], rate_hz: float, keys: tuple[str, ...], log: bool = False,
          floor: float | None = None) -> dict[str, list[float]]:
    """Each statistic over the series, in order."""
    rows = [signal_stats(s, rate_hz, log, floor) for s in series]
    return {k: [r[k] for r in rows] for k in keys}


def inside(sim: dict[str, list[float]], real: dict[str, list[float]]) -> dict[str, tuple[float, float, float, bool]]:
    """Per statistic: (simulated median, logged min, logged max, median inside [min, max])."""
    out = {}
    for k in real:
        med = float(np.nanmedian(sim[k]))
        lo, hi = float(np.nanmin(real[k])), float(np.nanmax(real[k]))
        out[k] = (med, lo, hi, lo <= med <= hi)
    return out


LOG_RATE, LIGHT_FLOOR = 5.0, 40.0
LOGGED_SPEED = {"heat": 0.2, "light": 0.1}  # m/s, Table I, as the logged flights flew


def compare(root: Path, kind: str, seeds: range = range(12), overrides: tuple[str, ...] = ()
            ) -> dict[str, tuple[float, float, float, bool]]:
    """Logged against simulated (the shipped tree of ``kind`` on its own scenario), statistic by statistic."""
    keys, log, floor = (HEAT_STATS, False, None) if kind == "heat" else (LIGHT_STATS, True, LIGHT_FLOOR)
    logs, runs = logged_and_simulated(root, kind, seeds, overrides)
    return inside(table(runs, LOG_RATE, keys, log, floor), table(logs, LOG_RATE, keys, log, floor))


def logged_and_simulated(root: Path, kind: str, seeds: range = range(12), overrides: tuple[str, ...] = ()
                         ) -> tuple[list[Series], list[Series]]:
    """The logged flights of ``kind`` and the shipped tree's simulated ones on ``seeds``, flown at the logged
    speed, each as long as a logged one, not declaring, at the logs' 5 Hz."""
    logs = logged(root, kind)
    durations = [float(s.t[-1]) for s in logs]  # each simulated flight lasts as long as a logged one
    flown = simulated(ROOT / "trees" / f"{kind}.yaml", seeds, durations,
                      overrides=("stop_rise=1e9", f"fwd_velocity={LOGGED_SPEED[kind]}", *overrides))
    return logs, [resample(s, 1.0 / LOG_RATE) for s in flown]


# -- the heat model along the logged paths ---------------------------------------------------------

def _path(f: Flight) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(t, x, y, reading) with the position held at the first airborne estimate before lift-off
    (the estimate is junk on the ground)."""
    t = f.signal[:, 0]
    air = f.pos[f.pos[:, 3] > 0.15]
    return t, np.interp(t, air[:, 0], air[:, 1]), np.interp(t, air[:, 0], air[:, 2]), f.signal[:, 1]


def lagged_field(th: np.ndarray, t: np.ndarray, x: np.ndarray, y: np.ndarray, amplitude: float,
                 length: float, tau: float) -> np.ndarray:
    """The noiseless heat model's readings along a path: th = (ambient, start excess, sx, sy)."""
    ta, e0, sx, sy = th
    field = ta + amplitude * np.exp(-np.hypot(x - sx, y - sy) / length)
    out = np.empty_like(field)
    out[0] = field[0] + e0
    alpha = 1.0 - np.exp(-np.diff(t) / tau)
    for k in range(1, len(t)):
        out[k] = out[k - 1] + (field[k] - out[k - 1]) * alpha[k - 1]
    return out


def fit_heat_flights(root: Path, length: float, max_amplitude: float = 13.0) -> dict:
    """Pooled fit of the five controller flights with the decay length fixed at ``length``: shared
    amplitude (up to ``max_amplitude``, the top of the in-flight range) and lag; per flight the air,
    the take-off excess and the fire's position. Returns the parameters and per-flight RMSE."""
    from scipy.optimize import least_squares

    fs = [f for f in flights(root) if f.kind == "heat" and "/controller/" in f.name]
    data = [_path(f) for f in fs]

    def res(th: np.ndarray) -> np.ndarray:
        a, tau = th[:2]
        per = th[2:].reshape(len(fs), 4)
        return np.concatenate([lagged_field(p, t, x, y, a, length, tau) - v for (t, x, y, v), p in zip(data, per)])

    th0, lo, hi = [8.0, 4.0], [0.1, 0.3], [max_amplitude, 40.0]
    for _t, x, y, v in data:
        th0 += [float(v.min()), float(v[0] - v.min()), float(x[-1]), float(y[-1])]
        lo += [-10.0, -5.0, -10.0, -10.0]
        hi += [40.0, 15.0, 10.0, 10.0]
    r = least_squares(res, th0, bounds=(lo, hi), x_scale="jac")
    per = r.x[2:].reshape(len(fs), 4)
    rmse, i = [], 0
    for t, *_ in data:
        rmse.append(float(np.sqrt(np.mean(r.fun[i:i + len(t)] ** 2))))
        i += len(t)
    closest = [float(np.hypot(x - p[2], y - p[3]).min()) for (t, x, y, v), p in zip(data, per)]
    return {"length": length, "amplitude": float(r.x[0]), "tau": float(r.x[1]),
            "pooled_rmse": float(np.sqrt(np.mean(r.fun ** 2))), "flights": [f.name for f in fs],
            "ambient": per[:, 0].tolist(), "start_excess": per[:, 1].tolist(), "sources": per[:, 2:4].tolist(),
            "closest": closest, "rmse": rmse}


def step_tails(series: list[Series], floor: float = LIGHT_FLOOR) -> tuple[float, float, float]:
    """The steps of log(lux) from one 5 Hz reading to the next where the first is at least ``floor``, pooled
    over ``series``: their robust spread and standard deviation (each / √2, the per-reading noise) and the
    share of steps beyond three robust spreads of the median step (a Gaussian gives 0.3 %)."""
    steps = []
    for s in series:
        v = s.v.astype(float)
        x = np.log(np.maximum(v, 0.8))
        steps.append(np.diff(x)[v[:-1] >= floor])
    d = np.concatenate(steps)
    robust = robust_sd(d)
    tail = float(np.mean(np.abs(d - np.median(d)) > 3 * robust))
    return robust / math.sqrt(2), float(np.std(d)) / math.sqrt(2), tail


def light_tails(root: Path, seeds: range = range(12)) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """:func:`step_tails` of the logged light flights and of ``trees/light.yaml``'s simulated ones (as in
    :func:`compare`)."""
    logs, runs = logged_and_simulated(root, "light", seeds)
    return step_tails(logs), step_tails(runs)


def tails_text(logged_: tuple[float, float, float], model: tuple[float, float, float]) -> str:
    """How docs/sensors.md states :func:`light_tails`."""
    (r, sd, tail), (mr, msd, mtail) = logged_, model
    return (f"a robust spread of {100 * r:.1f} % but a standard deviation of {100 * sd:.1f} %, with "
            f"{100 * tail:.1f} % of the steps beyond three robust spreads (a Gaussian gives 0.3 %): heavy tails. "
            f"The model's simulated flights give {100 * mr:.1f} %, {100 * msd:.1f} % and {100 * mtail:.1f} %.")


def resid_ratio_text(root: Path) -> str:
    """How docs/sensors.md states the residual around a 3 s moving average against the step spread, per logged
    light flight, beside what independent noise gives (sqrt(1 - 1/15) for a 15-reading window)."""
    ratios = []
    for s in logged(root, "light"):
        st = signal_stats(s, LOG_RATE, True, LIGHT_FLOOR)
        ratios.append(st["resid"] / st["white"])
    n3 = max(3, round(3 * LOG_RATE) | 1)
    return (f"The residual around a 3 s moving average is {min(ratios):.2f}–{max(ratios):.2f} times the step spread "
            f"on the flights, where independent noise gives {math.sqrt(1 - 1 / n3):.2f}")


def fit_row(r: dict, max_amplitude: float = 13.0) -> str:
    """The row docs/sensors.md shows for one pooled fit (:func:`fit_heat_flights`)."""
    bound = " (bound)" if r["amplitude"] > max_amplitude - 1e-3 else ""

    def span(v: list[float], dec: int, unit: str = "") -> str:
        return f"{min(v):.{dec}f}–{max(v):.{dec}f}{unit}"

    return (f"| {r['length']:.2f} m | {r['amplitude']:.1f} °C{bound} | {r['tau']:.2f} s | {r['pooled_rmse']:.3f} °C | "
            f"{span(r['rmse'], 2)} | {span(r['ambient'], 1, ' °C')} | {span(r['start_excess'], 1, ' °C')} |")


#: how docs/sensors.md labels each statistic, and its unit and decimals
STAT_ROWS = {
    "heat": {"drop": ("take-off drop (first reading − lowest 1 s mean)", "°C", 2),
             "drop_time": ("time to 63 % of the drop", "s", 1),
             "rise": ("rise from the in-flight minimum", "°C", 2),
             "white": ("white: sd of first differences / √2", "°C", 3),
             "resid": ("residual around a 3 s moving average", "°C", 3)},
    "light": {"start": ("first reading", "lux", 1),
              "white": ("step spread of log(lux), sd / √2, above 40 lux", "", 3),
              "resid": ("residual around a 3 s moving average, above 40 lux", "", 3)},
}


def markdown(kind: str, verdict: dict[str, tuple[float, float, float, bool]]) -> str:
    """The table docs/sensors.md shows for ``kind``: each statistic's logged range and simulated median."""
    n = {"heat": 5, "light": 2}[kind]
    rows = [f"| statistic | logged flights ({n}) | simulated median |", "|---|---|---|"]
    for key, (label, unit, dec) in STAT_ROWS[kind].items():
        med, lo, hi, _ = verdict[key]
        u = f" {unit}" if unit else ""
        rows.append(f"| {label} | {lo:.{dec}f}–{hi:.{dec}f}{u} | {med:.{dec}f}{u} |")
    return "\n".join(rows) + "\n"


def main() -> None:
    from .seeddata import seed_dir

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fit", action="store_true", help="fit the heat model along the logged paths")
    ap.add_argument("--seeds", type=int, default=12, help="simulated flights per sensor")
    args = ap.parse_args()
    root = seed_dir()
    if root is None:
        raise SystemExit("no seed data found (set BT_SEEK_SEED_DATA)")
    if args.fit:
        fits = [fit_heat_flights(root, length) for length in (0.3, 0.5, 0.68, 0.9)]
        for r in fits:
            print(f"L {r['length']:.2f} m: " + "; ".join(
                f"{n.split('/')[-1]} Ta {a:.2f} E0 {e:.2f} closest {c:.2f} m RMSE {m:.3f}"
                for n, a, e, c, m in zip(r["flights"], r["ambient"], r["start_excess"], r["closest"], r["rmse"])))
        print("\n| L (fixed) | A | τ | pooled RMSE | per flight | in-flight air | take-off excess |\n"
              "|---|---|---|---|---|---|---|")
        print("\n".join(fit_row(r) for r in fits))
        return
    for kind in ("heat", "light"):
        verdict = compare(root, kind, range(args.seeds))
        print(f"{kind} ({args.seeds} runs of trees/{kind}.yaml at {LOGGED_SPEED[kind]} m/s); outside the logged "
              f"range: {', '.join(k for k, v in verdict.items() if not v[3]) or 'none'}\n")
        print(markdown(kind, verdict))
    print("light noise: " + tails_text(*light_tails(root, range(args.seeds))))


if __name__ == "__main__":
    main()
