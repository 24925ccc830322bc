"""How far a float C flight (``run --engine c``) drifts from the reference's, tick by tick.

For each tree, speed and seed it flies the episode on the reference engine and on the float C build and
prints the gap between the two positions: after 10 and 100 ticks, the largest growth in one tick before the
gap first passes 1 mm (the drift of the arithmetic, before a decision parts the flights), the tick where it
passes 1 mm (a comparison fell inside the drift), and both outcomes.

    python bench/float_drift.py                      # the seeking trees, their own speeds and 0.25 m/s
    python bench/float_drift.py --trees heat --speeds 0.25 --seeds 10000-10004

The held-out seeds (10000 up) by default. It prints numbers; nothing is asserted.
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "plugins")]  # this checkout, whatever is installed

TREES = ("heat", "heat-tuned", "heat-fit", "light", "light-fit", "ble", "paper-heat")
MM = 1e-3


def seeds(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def gaps(tree: str, seed: int, speed: str | None) -> tuple[list[float], str, str]:
    from bt_seek import Runner, load_tree_file

    overrides = [f"fwd_velocity={speed}"] if speed else []
    runs = [Runner(load_tree_file(ROOT / "trees" / f"{tree}.yaml", seed=seed, overrides=overrides),
                   keep_trajectory=True, engine=engine).run(catch_sigint=False) for engine in ("reference", "c")]
    a, b = (r.trajectory for r in runs)
    out = [math.hypot(float(p["x"]) - float(q["x"]), float(p["y"]) - float(q["y"])) for p, q in zip(a, b)]
    return out, runs[0].summary["outcome"], runs[1].summary["outcome"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trees", default=",".join(TREES))
    ap.add_argument("--speeds", default="tree,0.25", help="'tree' is the tree's own fwd_velocity")
    ap.add_argument("--seeds", default="10000-10004")
    args = ap.parse_args()
    warnings.simplefilter("ignore")
    print("tree | speed | seed | gap at 10 ticks | at 100 | largest one-tick growth before 1 mm | tick past 1 mm "
          "| outcome reference / c")
    growth_all = []
    for tree in args.trees.split(","):
        for speed in args.speeds.split(","):
            for seed in seeds(args.seeds):
                g, ref, c = gaps(tree, seed, None if speed == "tree" else speed)
                past = next((i for i, d in enumerate(g) if d > MM), None)
                before = g[:past] if past is not None else g
                growth = max((y - x for x, y in zip(before, before[1:])), default=0.0)
                growth_all.append(growth)
                at = lambda k: f"{g[k]:.1e}" if k < len(g) else "-"  # noqa: E731
                print(f"{tree} | {speed} | {seed} | {at(10)} | {at(100)} | {growth:.1e} | "
                      f"{past if past is not None else '-'} | {ref} / {c}", flush=True)
    print(f"largest one-tick growth before 1 mm: median {statistics.median(growth_all):.1e} m, "
          f"worst {max(growth_all):.1e} m, over {len(growth_all)} episodes")


if __name__ == "__main__":
    main()
