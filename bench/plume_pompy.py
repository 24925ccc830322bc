"""bt-seek's filament plume against pompy 0.1.1 on the same settings: the statistics side by side, and the speed of each.

pompy (Matt Graham's implementation of Farrell et al. 2002, MIT) fails under numpy 2, so it runs in an environment of
its own, never as bt-seek's dependency:

    python3 -m venv /tmp/pompyenv && /tmp/pompyenv/bin/pip install "numpy<2" "scipy<1.14" pompy==0.1.1
    python bench/plume_pompy.py --pompy-python /tmp/pompyenv/bin/python

Both step pompy's default plume (source at (5, 0), mean wind 1 m/s along x, 10 puffs a second), the wind modelled
over the plume's own region (0-50 m by -12.5-12.5 m), at dt = 0.01 s, and read the concentration every 0.1 s, after
a warm-up, on the centre line at 5, 10 and 20 m downwind and across it 10 m downwind. At each point: the time-mean
concentration, the intermittency (the share of readings under ``--threshold``) and the burst rate (how often a
second the concentration rises through the threshold), pooled over the runs, with the runs' spread. The speed: wall
seconds per simulated second for one episode (both), and for a batch of ``--batch`` episodes (bt-seek's).
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "plugins")]

from bt_seek_gas.plume import FilamentPlume, PlumeSettings  # noqa: E402

DT = 0.01
EVERY = 10  # a reading every 0.1 s
SOURCE = (5.0, 0.0, 0.0)
REGION = (0.0, 50.0, -12.5, 12.5)
#: Where the concentration is read: (label, x, y).
POINTS = [("5 m downwind", 10.0, 0.0), ("10 m downwind", 15.0, 0.0), ("20 m downwind", 25.0, 0.0),
          ("10 m, 2 m across", 15.0, 2.0), ("10 m, 4 m across", 15.0, 4.0)]

POMPY_DRIVER = r'''
import json, sys, time
import numpy as np
from pompy import models, processors
a = json.loads(sys.argv[1])
region = models.Rectangle(*a["region"])
out = {"series": [], "wall": 0.0, "sim": 0.0, "puff_steps": 0}
for seed in a["seeds"]:
    rng = np.random.RandomState(seed)
    wind = models.WindModel(region, rng=rng)
    plume = models.PlumeModel(region, tuple(a["source"]), wind, rng=rng)
    conc = processors.ConcentrationValueCalculator(1.0)
    rows = []
    t0 = time.perf_counter()
    for k in range(a["steps"]):
        wind.update(a["dt"])
        plume.update(a["dt"])
        out["puff_steps"] += len(plume.puffs)
        if k >= a["warm"] and (k - a["warm"]) % a["every"] == 0:
            puffs = plume.puff_array
            rows.append([float(conc.calc_conc_point(puffs, x, y, 0.0)) if len(puffs) else 0.0 for x, y in a["points"]])
    out["wall"] += time.perf_counter() - t0
    out["sim"] += a["steps"] * a["dt"]
    out["series"].append(rows)
print(json.dumps(out))
'''


def run_pompy(python: str, seeds: list[int], steps: int, warm: int) -> tuple[np.ndarray, float, int]:
    """pompy's readings, shape (runs, readings, points); wall seconds per simulated second; puff-steps stepped."""
    args = {"region": REGION, "source": SOURCE, "dt": DT, "steps": steps, "warm": warm, "every": EVERY,
            "points": [(x, y) for _, x, y in POINTS], "seeds": seeds}
    r = subprocess.run([python, "-c", POMPY_DRIVER, json.dumps(args)], capture_output=True, text=True, check=True)
    out = json.loads(r.stdout)
    return np.array(out["series"]), out["wall"] / out["sim"], out["puff_steps"]


def run_ours(seeds: list[int], steps: int, warm: int) -> tuple[np.ndarray, float]:
    """bt-seek's readings for each seed as one batch, shape (runs, readings, points); wall seconds per simulated
    second of the batch."""
    s = PlumeSettings(region=REGION, source=SOURCE)
    plume = FilamentPlume(s, [np.random.default_rng(seed) for seed in seeds])
    rows = []
    t0 = time.perf_counter()
    for k in range(steps):
        plume.step(DT)
        if k >= warm and (k - warm) % EVERY == 0:
            rows.append([plume.concentration(np.full(len(seeds), x), np.full(len(seeds), y), 0.0) for _, x, y in POINTS])
    wall = time.perf_counter() - t0
    return np.array(rows).transpose(2, 0, 1), wall / (steps * DT)


def statistics(series: np.ndarray, threshold: float) -> list[dict[str, float]]:
    """Per point: the mean concentration, the intermittency and the burst rate, pooled over runs, and their
    run-to-run standard errors."""
    out = []
    runs, readings, _ = series.shape
    seconds = readings * DT * EVERY
    for j in range(series.shape[2]):
        c = series[:, :, j]
        above = c >= threshold
        bursts = (above[:, 1:] & ~above[:, :-1]).sum(axis=1) / seconds
        per_run = {"mean": c.mean(axis=1), "intermittency": 1.0 - above.mean(axis=1), "burst_rate": bursts}
        row = {}
        for name, values in per_run.items():
            row[name] = float(values.mean())
            row[name + "_se"] = float(values.std(ddof=1) / math.sqrt(runs)) if runs > 1 else math.nan
        out.append(row)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pompy-python", default="/tmp/pompyenv/bin/python", help="a Python with pompy 0.1.1 and numpy<2")
    ap.add_argument("--pompy-runs", type=int, default=4)
    ap.add_argument("--runs", type=int, default=32, help="bt-seek's runs (one batch)")
    ap.add_argument("--seconds", type=float, default=60.0, help="simulated seconds read, after the warm-up")
    ap.add_argument("--warm", type=float, default=30.0, help="simulated seconds before the first reading")
    ap.add_argument("--threshold", type=float, default=0.01, help="a reading under this counts as zero")
    ap.add_argument("--batch", type=int, default=1000, help="episodes in the batch whose speed is measured")
    ap.add_argument("--pompy-cache", type=Path, default=None,
                    help="keep pompy's readings here and reuse them while the settings are the same (pompy is slow)")
    args = ap.parse_args()
    warm, steps = int(round(args.warm / DT)), int(round((args.warm + args.seconds) / DT))
    key = {"runs": args.pompy_runs, "steps": steps, "warm": warm, "points": POINTS, "region": REGION, "source": SOURCE}
    cached = json.loads(args.pompy_cache.read_text()) if args.pompy_cache and args.pompy_cache.exists() else None
    if cached is not None and cached["key"] == json.loads(json.dumps(key)):
        theirs, their_speed, puff_steps = np.array(cached["series"]), cached["speed"], cached["puff_steps"]
        print(f"pompy's readings from {args.pompy_cache} (its speed as measured then)")
    else:
        theirs, their_speed, puff_steps = run_pompy(args.pompy_python, list(range(args.pompy_runs)), steps, warm)
        if args.pompy_cache:
            args.pompy_cache.write_text(json.dumps({"key": key, "series": theirs.tolist(), "speed": their_speed,
                                                    "puff_steps": puff_steps}))
    ours, _ = run_ours(list(range(1000, 1000 + args.runs)), steps, warm)
    _, one_speed = run_ours([7], steps // 4, 0)
    _, batch_speed = run_ours(list(range(args.batch)), 200, 0)
    st_theirs, st_ours = statistics(theirs, args.threshold), statistics(ours, args.threshold)
    print(f"threshold {args.threshold}; {args.pompy_runs} pompy runs, {args.runs} bt-seek runs, each {args.seconds:.0f} s "
          f"read every {DT * EVERY:.1f} s after {args.warm:.0f} s")
    print(f"{'point':18s} {'statistic':14s} {'pompy':>18s} {'bt-seek':>18s} {'bt-seek / pompy':>16s}")
    for (label, _, _), a, b in zip(POINTS, st_theirs, st_ours):
        for name in ("mean", "intermittency", "burst_rate"):
            ratio = b[name] / a[name] if a[name] else math.nan
            print(f"{label:18s} {name:14s} {a[name]:9.4f} +- {a[name + '_se']:6.4f} {b[name]:9.4f} +- {b[name + '_se']:6.4f}"
                  f" {ratio:16.3f}")
    print(f"speed, wall seconds per simulated second: pompy one episode {their_speed:.3f} "
          f"({puff_steps / (their_speed * steps * DT * args.pompy_runs):,.0f} puff-steps a second); "
          f"bt-seek one episode {one_speed:.4f}; bt-seek a batch of {args.batch} {batch_speed:.3f} "
          f"({batch_speed / args.batch:.5f} an episode: {their_speed / (batch_speed / args.batch):,.0f}x pompy's speed "
          "per episode)")


if __name__ == "__main__":
    main()
