"""The authors'-simulator replica (trees/authors-sim.yaml) against their 20 saved rollouts, then Table II.

    python bench/authors_sim.py                     # 200 episodes, seeds 10000-10199
    python bench/authors_sim.py --episodes 400 --table2

Prints the seek-time distribution of the replica beside that of the 20 rollouts in
../shared/seed-data/light_simulation (median with a distribution-free 95 % interval, mean with a
bootstrap one, and a two-sample Kolmogorov-Smirnov test), and with ``--table2`` the replica's
mean seek time at the four obstacle thresholds of the paper's Table II. Sweeps are kept in
``--cache`` (default sweeps/authors-sim) and resume from it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bt_seek.sweep import parse_grid, run_sweep  # noqa: E402
from bt_seek.sweep.statistics import mean_ci, median_ci  # noqa: E402

PAPER_TABLE2 = {0.2: 6.54, 0.4: 11.10, 0.8: 13.74, 1.0: 22.88}  # s, "average seek time for 10 runs"


def rollout_times(root: Path) -> np.ndarray:
    """The booked seek time of each saved rollout (its last ``rollout_t``)."""
    return np.array([float(np.load(f)["rollout_t"][-1]) for f in sorted((root / "light_simulation").glob("*.npz"))])


def replica_rows(cache: Path, episodes: int, first_seed: int, workers: int, grid: list[str]) -> list[dict]:
    cells = parse_grid(grid)
    return run_sweep(str(ROOT / "trees" / "authors-sim.yaml"), cache, cells, episodes, workers, 0, [],
                     first_seed=first_seed)


def seek_times(rows: list[dict]) -> np.ndarray:
    """Seek times of the episodes that declared the source (the replica's declaration is its success)."""
    return np.array([r["declared_time_s"] for r in rows if r["found"]], dtype=float)


def compare(times: np.ndarray, theirs: np.ndarray) -> dict:
    from scipy.stats import ks_2samp

    ks = ks_2samp(times, theirs)
    return {"replica_n": len(times), "rollouts_n": len(theirs), "replica_median": median_ci(list(times)),
            "rollouts_median": median_ci(list(theirs)), "replica_mean": mean_ci(list(times)),
            "rollouts_mean": mean_ci(list(theirs)), "ks_statistic": float(ks.statistic), "ks_p": float(ks.pvalue)}


def fmt(ci: tuple[float, float, float]) -> str:
    return f"{ci[0]:.1f} s ({ci[1]:.1f}-{ci[2]:.1f})"


def main() -> None:
    from calibration.seeddata import seed_dir

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--first-seed", type=int, default=10000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--cache", type=Path, default=ROOT / "sweeps" / "authors-sim")
    ap.add_argument("--table2", action="store_true", help="also sweep obst_threshold over Table II's values")
    args = ap.parse_args()
    root = seed_dir()
    if root is None:
        raise SystemExit("no seed data found (set BT_SEEK_SEED_DATA)")
    rows = replica_rows(args.cache / "replica", args.episodes, args.first_seed, args.workers, [])
    c = compare(seek_times(rows), rollout_times(root))
    print(f"replica: {c['replica_n']}/{len(rows)} declared; median {fmt(c['replica_median'])}, mean {fmt(c['replica_mean'])}")
    print(f"rollouts: {c['rollouts_n']}; median {fmt(c['rollouts_median'])}, mean {fmt(c['rollouts_mean'])}")
    print(f"two-sample KS: D = {c['ks_statistic']:.3f}, p = {c['ks_p']:.3f}")
    if args.table2:
        grid = ["obst_threshold=" + ",".join(str(k) for k in PAPER_TABLE2)]
        t2 = replica_rows(args.cache / "table2", args.episodes, args.first_seed, args.workers, grid)
        for cell in parse_grid(grid):
            thr = dict(cell.settings)["obst_threshold"]
            times = seek_times([r for r in t2 if r["cell"] == cell.index])
            print(f"obst_threshold {thr:g} m: paper {PAPER_TABLE2[thr]:.2f} s; replica mean {fmt(mean_ci(list(times)))}, "
                  f"median {fmt(median_ci(list(times)))}, {len(times)} declared")


if __name__ == "__main__":
    main()
