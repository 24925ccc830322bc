"""How much of the floor the clutter scenarios' obstacles actually cover, on held-out seeds.

    python bench/clutter_cover.py                  # seeds 10000-10019
    python bench/clutter_cover.py --seeds 50 --write

``random_obstacles.cover`` sets the obstacle count from the wanted share and the mean obstacle
size, so the share actually covered varies with the drawn sizes and overlaps. For each clutter
scenario this lays out the obstacles of each seed (the sim world's own layout, as a run gets it)
and measures the covered share of the floor on a 1 cm grid (overlaps counted once).
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

from bt_seek import load_tree_file  # noqa: E402
from bt_seek.contracts.registry import registry  # noqa: E402
from bt_seek.run.runner import make_sensor, make_world  # noqa: E402
from figures import save  # noqa: E402

SCENARIOS = ("clutter-5", "clutter-10", "clutter-15")
CELL = 0.01  # m


def covered(world) -> float:  # noqa: ANN001 - the sim world, whose scenario holds the laid-out obstacles
    """The share of the floor inside at least one obstacle, on a CELL grid."""
    sc = world.sc
    xs = (np.arange(round(sc.width / CELL)) + 0.5) * CELL
    ys = (np.arange(round(sc.height / CELL)) + 0.5) * CELL
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    inside = np.zeros(gx.shape, dtype=bool)
    for o in sc.obstacles:
        if hasattr(o, "r"):
            inside |= (gx - o.x) ** 2 + (gy - o.y) ** 2 <= o.r ** 2
        else:
            inside |= (np.abs(gx - o.x) <= o.w / 2) & (np.abs(gy - o.y) <= o.h / 2)
    return float(inside.mean())


def main() -> None:
    """Print the covered share per scenario (median and range over the seeds); --write saves them."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--first-seed", type=int, default=10000)
    ap.add_argument("--write", action="store_true", help="save docs/figures/clutter_cover.json")
    a = ap.parse_args()
    seeds = list(range(a.first_seed, a.first_seed + a.seeds))
    out = {"seeds": [seeds[0], seeds[-1]], "tree": "trees/heat.yaml", "scenarios": {}}
    for name in SCENARIOS:
        shares = []
        for seed in seeds:
            tf = load_tree_file(ROOT / "trees" / "heat.yaml", scenario=name, seed=seed)
            shares.append(covered(make_world(tf, registry(), make_sensor(tf, registry()))))
        out["scenarios"][name] = shares
        print(f"{name}: median {statistics.median(shares):.1%}, range {min(shares):.1%}-{max(shares):.1%} "
              f"over seeds {seeds[0]}-{seeds[-1]}")
    if a.write:
        save("clutter_cover", out)


if __name__ == "__main__":
    main()
