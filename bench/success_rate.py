"""Success and collision rates of a tree file over many seeds (simulation, no records).

    python bench/success_rate.py trees/heat.yaml --seeds 30 [--set key=value ...]

Prints one line per seed and a summary: found rate with a Wilson 95 % interval, zero-collision
rate, false declarations, timeouts, median time to declaration and real-time factor.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time

from bt_seek.runner import Runner
from bt_seek.treefile import load_tree_file


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    if n == 0:
        return 0.0, 1.0
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("tree")
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--first", type=int, default=0)
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("-q", "--quiet", action="store_true")
    args = ap.parse_args()
    rows = []
    wall0 = time.perf_counter()
    for seed in range(args.first, args.first + args.seeds):
        tf = load_tree_file(args.tree, overrides=args.sets, seed=seed)
        s = Runner(tf).run().summary
        rows.append(s)
        if not args.quiet:
            print(f"seed {seed:3d}: {s['outcome']:<17} t {s['sim_time_s']:7.1f} s  collisions {s['collisions']:2d}  "
                  f"start {s['start_distance_m']:.2f} m  final {s['final_distance_m']:.2f} m")
    wall = time.perf_counter() - wall0
    n = len(rows)
    found = sum(r["found"] for r in rows)
    clean = sum(r["collisions"] == 0 for r in rows)
    false = sum(r["false_declaration"] for r in rows)
    timeouts = sum(r["outcome"] == "timeout" for r in rows)
    lo, hi = wilson(found, n)
    times = [r["declared_time_s"] for r in rows if r["found"]]
    sim = sum(r["sim_time_s"] for r in rows)
    print(f"{args.tree}: found {found}/{n} = {found / n:.0%} (Wilson 95% {lo:.0%}-{hi:.0%}), "
          f"zero collisions {clean}/{n} = {clean / n:.0%}, false declarations {false}, timeouts {timeouts}, "
          f"median time to source {statistics.median(times) if times else float('nan'):.1f} s, "
          f"real-time factor {sim / wall:.0f}")


if __name__ == "__main__":
    main()
