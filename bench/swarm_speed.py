"""The batch engine's speed for a swarm: 1000 episodes of N drones against 1000 of one drone, whole commands.

    python bench/swarm_speed.py                              # heat.yaml, N = 1 and 3, 1 and 2 workers, 3 runs each
    python bench/swarm_speed.py --drones 1 3 5 --set scenario.drone_spacing=0.3 --set "scenario.start_distance=[0.9,2.0]"
    python bench/swarm_speed.py --write                      # docs/figures/swarm_speed.json
    python bench/swarm_speed.py --tree trees/swarm-heat.yaml --name swarm_speed_shared --write   # the radio too

Each run is one whole ``bt-seek sweep TREE --engine batch --episodes 1000 --first-seed 10000 --set
scenario.drones=N`` process (what a user gets: start-up, the C build cached after the first run, the report),
interleaved over N and workers ``--repeats`` times; the median and the best of each are printed, labelled. The
issue's goal is a batch of 1000 three-drone episodes at least a third of the speed of 1000 single ones (episodes a
second, not drone-episodes). An episode of N drones also lasts another time (three drones find the fire sooner),
so the table gives the simulated drone-seconds a wall second too.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from figures import commit_of, rel, save  # bench/ is on the path when this script runs

ROOT = Path(__file__).resolve().parent.parent


def sweep(tree: Path, episodes: int, first_seed: int, drones: int, workers: int, sets: list[str],
          out: Path) -> tuple[float, list[dict]]:
    """One whole batch sweep process: its wall seconds and its episodes."""
    cmd = [sys.executable, "-m", "bt_seek.cli", "sweep", str(tree), "--engine", "batch", "--episodes", str(episodes),
           "--first-seed", str(first_seed), "--workers", str(workers), "--out", str(out), "-q",
           "--set", f"scenario.drones={drones}", *(a for s in sets for a in ("--set", s))]
    t0 = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    wall = time.perf_counter() - t0
    if done.returncode != 0 or "reference engine" in done.stderr:
        raise SystemExit(f"{' '.join(cmd)}: {done.stderr.strip()[-400:]}")
    rows = [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines() if x.strip()]
    return wall, rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tree", type=Path, default=ROOT / "trees" / "heat.yaml")
    ap.add_argument("--drones", type=int, nargs="+", default=[1, 3])
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--first-seed", type=int, default=10000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE")
    ap.add_argument("--write", action="store_true", help="save docs/figures/NAME.json")
    ap.add_argument("--name", default="swarm_speed", help="the figure's name (default: swarm_speed)")
    a = ap.parse_args()
    commit = commit_of(ROOT)
    times: dict[tuple[int, int], list[float]] = {}
    sim: dict[int, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(a.repeats):
            for w in a.workers:
                for n in a.drones:
                    wall, rows = sweep(a.tree, a.episodes, a.first_seed, n, w, a.sets, Path(tmp) / f"{n}-{w}-{r}")
                    times.setdefault((n, w), []).append(wall)
                    sim[n] = sum(row["sim_time_s"] for row in rows) * n  # every drone flies the episode's time
                    print(f"drones {n}, {w} worker(s), run {r + 1}: {wall:.1f} s", flush=True)
    print("| drones | workers | seconds, median (best) | episodes/s, median (best) | drone-seconds simulated "
          "a second, median | speed against one drone's, median |")
    print("|---|---|---|---|---|---|")
    out = []
    for (n, w), ts in sorted(times.items()):
        med = statistics.median(ts)
        one = statistics.median(times[(min(a.drones), w)])
        out.append({"drones": n, "workers": w, "seconds": ts, "simulated_drone_s": sim[n]})
        print(f"| {n} | {w} | {med:.1f} ({min(ts):.1f}) | {a.episodes / med:.1f} ({a.episodes / min(ts):.1f}) | "
              f"{sim[n] / med:,.0f} | {one / med:.2f} |")
    if a.write:
        save(a.name, {"tree": rel(a.tree.resolve()), "episodes": a.episodes, "first_seed": a.first_seed,
                             "sets": a.sets, "repeats": a.repeats, "runs": out}, commit=commit)


if __name__ == "__main__":
    main()
