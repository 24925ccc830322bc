"""The range beams' cast, one segment at a time (the reference) and many at once (the batch form).

    python bench/bench_raycast.py             # heat-flight's scene, 12 beams per drone

Prints microseconds per beam for N drones at once (12 beams each) with ``raycast.first_hits``, beside
``Scene.first_hit`` called per beam, on the same random segments, and checks they agree to the last bit.
Best of 5 for each.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bench"))

from bt_seek import load_tree_file  # noqa: E402
from bt_seek.contracts.registry import registry  # noqa: E402
from bt_seek.run.runner import make_sensor, make_world  # noqa: E402
from bt_seek_sim.raycast import first_hits  # noqa: E402
from figures import machine_reference  # noqa: E402


def best(fn, repeats: int = 5) -> float:  # noqa: ANN001 - a callable
    """The fastest of ``repeats`` wall times of ``fn()``."""
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    """Print the per-beam cost of both forms for several drone counts."""
    tf = load_tree_file(ROOT / "trees" / "heat.yaml", seed=0)
    scene = make_world(tf, registry(), make_sensor(tf, registry())).scene
    print(f"machine reference: {machine_reference():.2f} s for 10M Python additions; scene "
          f"{scene.width:g} x {scene.height:g} m, {len(scene.discs)} discs, {len(scene.boxes)} boxes")
    print(f"{'drones':>7} {'beams':>7} {'reference us/beam':>18} {'batch us/beam':>14} {'same':>5}")
    rng = np.random.default_rng(0)
    for n in (1, 10, 100, 1000):
        m = 12 * n
        ax, ay = rng.uniform(0, scene.width, m), rng.uniform(0, scene.height, m)
        ang = rng.uniform(-math.pi, math.pi, m)
        bx, by = ax + 4.0 * np.cos(ang), ay + 4.0 * np.sin(ang)
        segs = list(zip(ax.tolist(), ay.tolist(), bx.tolist(), by.tolist()))
        ref = best(lambda: [scene.first_hit(*s) for s in segs])
        bat = best(lambda: first_hits(scene, ax, ay, bx, by))
        want = np.array([np.nan if (t := scene.first_hit(*s)) is None else t for s in segs])
        got = first_hits(scene, ax, ay, bx, by)
        same = np.array_equal(np.isnan(got), np.isnan(want)) and np.array_equal(got[~np.isnan(got)], want[~np.isnan(want)])
        print(f"{n:7d} {m:7d} {ref / m * 1e6:18.2f} {bat / m * 1e6:14.3f} {str(same):>5}")


if __name__ == "__main__":
    main()
