"""Success and collision rates of a tree file over many seeds (simulation, no records).

    python bench/success_rate.py trees/heat.yaml --seeds 30 [--set key=value ...]

Prints one line per seed and a summary: found rate with a Wilson 95 % interval, zero-collision
rate, false declarations, timeouts, median time to declaration and real-time factor.
"""

from __future__ import annotations

import argparse
import statistics
import time

from bt_seek.run.runner import Runner
from bt_seek.sweep import wilson
from bt_seek.tree.treefile import load_tree_file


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
