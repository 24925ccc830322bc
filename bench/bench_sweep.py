"""Sweep throughput: episodes per second for paper-sim and heat-flight, 1 and 2 workers, and Ray.

    python bench/bench_sweep.py                      # 40 episodes per setting
    python bench/bench_sweep.py --episodes 100 --no-ray

Each setting runs the same sweep (same seeds) into a fresh folder, and the script checks that
every backend produced identical episodes. Times include start-up (the process pool's, or
starting a local Ray on 127.0.0.1), as a user would see them.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from bt_seek.sweep import parse_grid, run_sweep

ROOT = Path(__file__).resolve().parent.parent
SETTINGS = [  # (label, tree, scenario)
    ("paper-sim", ROOT / "trees" / "paper-sim.yaml", None),
    ("heat-flight", ROOT / "trees" / "heat.yaml", str(ROOT / "scenarios" / "heat-flight.yaml")),
]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=40)
    ap.add_argument("--no-ray", action="store_true")
    a = ap.parse_args()
    backends = [("local", 1), ("local", 2)] + ([] if a.no_ray else [("ray", 2)])
    print(f"{'scenario':<12} {'backend':<10} {'episodes':>8} {'seconds':>8} {'episodes/s':>11} {'speed-up':>9}")
    for label, tree, scenario in SETTINGS:
        base = None
        reference = None
        for backend, workers in backends:
            with tempfile.TemporaryDirectory() as tmp:
                t0 = time.perf_counter()
                rows = run_sweep(str(tree), Path(tmp) / "s", parse_grid([]), a.episodes, workers, 0, [],
                                 scenario=scenario, backend=backend)
                dt = time.perf_counter() - t0
            reference = rows if reference is None else reference
            same = "" if rows == reference else "  DIFFERENT EPISODES"
            base = base or dt
            print(f"{label:<12} {backend + ' x' + str(workers):<10} {len(rows):>8} {dt:8.2f} {len(rows) / dt:11.2f} "
                  f"{base / dt:9.2f}{same}")


if __name__ == "__main__":
    main()
