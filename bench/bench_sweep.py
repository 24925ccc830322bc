"""Sweep throughput: episodes per second for paper-sim and heat-flight, 1 and 2 workers, and Ray.

    python bench/bench_sweep.py                      # 40 episodes per setting
    python bench/bench_sweep.py --episodes 100 --no-ray

Each setting runs the same sweep (same seeds) into a fresh folder, and the script checks that
every backend produced identical episodes. Times include start-up (the process pool's, or
starting a local Ray on 127.0.0.1), as a user would see them.

    python bench/bench_sweep.py --whole-process trees/heat.yaml --episodes 200 [--base /tmp/base]

times the `bt-seek sweep --engine reference` command itself (the whole process: start-up, the pool,
the report), on 1 and 2 workers, and with ``--base`` the same command against another checkout,
interleaved. ``bench/batch_agreement.py`` times both engines on 1000 episodes.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from bench_run import checkout_env  # bench/ is on the path when this script runs
from figures import commit_of, rel, save
from bt_seek.sweep import parse_grid, run_sweep

ROOT = Path(__file__).resolve().parent.parent
SETTINGS = [  # (label, tree, scenario)
    ("paper-sim", ROOT / "trees" / "paper-sim.yaml", None),
    ("heat-flight", ROOT / "trees" / "heat.yaml", str(ROOT / "scenarios" / "heat-flight.yaml")),
]


def whole_process(tree: Path, episodes: int, base: Path | None, repeats: int, write: bool = False) -> None:
    """Time the whole ``bt-seek sweep`` command on 1 and 2 workers (and at ``base``), interleaved; ``write`` saves
    the samples as docs/figures/bench_sweep.json."""
    import json
    import statistics
    import subprocess
    import sys

    sides = {"this": ROOT} if base is None else {"this": ROOT, "base": base.resolve()}
    commit = commit_of(ROOT)  # before anything runs
    times: dict[tuple[str, int], list[float]] = {}
    found: dict[tuple[str, int], list[bool]] = {}
    for _ in range(repeats):
        for side, checkout in sides.items():
            env = checkout_env(checkout)
            for workers in (1, 2):
                with tempfile.TemporaryDirectory() as tmp:
                    t0 = time.perf_counter()
                    # the reference engine (a base from before --engine had no other)
                    engine = ["--engine", "reference"] if side == "this" else []
                    subprocess.run([sys.executable, "-m", "bt_seek.cli", "sweep", str(tree), "--episodes",
                                    str(episodes), "--first-seed", "0", "--workers", str(workers), *engine, "--out",
                                    f"{tmp}/s", "-q"], env=env, check=True, stdout=subprocess.DEVNULL)
                    times.setdefault((side, workers), []).append(time.perf_counter() - t0)
                    rows = [json.loads(line) for line in open(f"{tmp}/s/episodes.jsonl")]
                    found.setdefault((side, workers), []).append(sorted((r["seed"], r["found"]) for r in rows))
    print(f"{tree.name}: {episodes} episodes (seeds 0-{episodes - 1}), whole `bt-seek sweep` process, "
          f"median of {repeats} (best)")
    print("| checkout | workers | seconds | episodes/s |")
    print("|---|---|---|---|")
    for (side, workers), ts in times.items():
        med = statistics.median(ts)
        print(f"| {side} | {workers} | {med:.1f} ({min(ts):.1f}) | {episodes / med:.2f} ({episodes / min(ts):.2f}) |")
    outcomes = {json.dumps(v) for v in found.values()}
    print("identical episodes on every side and worker count:", len(outcomes) == 1)
    if write:
        out = {"tree": rel(tree.resolve()), "episodes": episodes, "repeats": repeats,
               "identical": len(outcomes) == 1,
               "times": [{"side": side, "workers": w, "seconds": ts} for (side, w), ts in times.items()]}
        if base is not None:
            out["base_commit"] = commit_of(base)
        save("bench_sweep", out, commit=commit)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--episodes", type=int, default=40)
    ap.add_argument("--no-ray", action="store_true")
    ap.add_argument("--whole-process", type=Path, metavar="TREE", help="time the bt-seek sweep command on TREE")
    ap.add_argument("--base", type=Path, help="with --whole-process: another checkout, measured beside this one")
    ap.add_argument("--repeats", type=int, default=1, help="with --whole-process: repeats (the median is shown)")
    ap.add_argument("--write", action="store_true", help="with --whole-process: save docs/figures/bench_sweep.json")
    a = ap.parse_args()
    if a.whole_process is not None:
        return whole_process(a.whole_process, a.episodes, a.base, a.repeats, a.write)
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
