"""Simulation speed: real-time factor and microseconds per tree tick, on one core.

    python bench/bench_sim.py                 # all shipped trees, 5 seeds each
    python bench/bench_sim.py trees/heat.yaml --seeds 10

Prints, per tree: the real-time factor (simulated seconds per wall second) of whole runs
without a record and with one, the mean wall time of one tree tick (the py_trees tick with
its behaviours, excluding physics), and the wall time the world takes per simulated second.
The authors' PyGame simulator is tied to the wall clock: real-time factor 1.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from bt_seek.run.runner import Runner
from bt_seek.tree.treefile import load_tree_file

TREES = sorted((Path(__file__).resolve().parent.parent / "trees").glob("*.yaml"))


def measure(tree: Path, seeds: int, record: bool, rrd: bool = False) -> dict[str, float]:
    sim = wall = tick_wall = world_wall = 0.0
    ticks = 0
    for seed in range(seeds):
        tf = load_tree_file(tree, seed=seed)
        with tempfile.TemporaryDirectory() as tmp:
            runner = Runner(tf, record_dir=Path(tmp) / "rec" if record else None)
            if rrd:
                runner.record_rerun(Path(tmp) / "recording.rrd")
            root, world = runner.built.root, runner.world
            tick_once, advance = root.tick_once, world.advance
            spent = {"tick": 0.0, "world": 0.0}

            def timed_tick() -> None:
                t0 = time.perf_counter()
                tick_once()
                spent["tick"] += time.perf_counter() - t0

            def timed_advance(until: float) -> None:
                t0 = time.perf_counter()
                advance(until)
                spent["world"] += time.perf_counter() - t0

            if not record:  # time the parts only in the unrecorded runs, where nothing else intrudes
                root.tick_once = timed_tick  # type: ignore[method-assign]
                world.advance = timed_advance  # type: ignore[method-assign]
            t0 = time.perf_counter()
            s = runner.run().summary
            wall += time.perf_counter() - t0
        sim += s["sim_time_s"]
        ticks += s["ticks"]
        tick_wall += spent["tick"]
        world_wall += spent["world"]
    out = {"rtf": sim / wall, "sim": sim, "ticks": ticks}
    if not record:
        out["us_per_tick"] = tick_wall / ticks * 1e6
        out["world_ms_per_sim_s"] = world_wall / sim * 1e3
    return out


def machine_reference() -> float:
    """Wall time (ms) of a fixed pure-Python loop: compare figures only between similar values."""
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        s = 0
        for i in range(1_000_000):
            s += i
        best = min(best, time.perf_counter() - t0)
    return best * 1e3


def best_of(n: int, fn, *args):  # noqa: ANN001, ANN202 - the fastest of n repeats, as timeit does
    runs = [fn(*args) for _ in range(n)]
    return max(runs, key=lambda r: r["rtf"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("trees", nargs="*", type=Path, default=TREES)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--repeat", type=int, default=3, help="repeats of each measurement; the fastest is shown")
    args = ap.parse_args()
    print(f"machine reference: 1e6-iteration Python loop in {machine_reference():.1f} ms")
    print("RTF: no record; RTF csv: trajectory.csv and summary.json; RTF rrd: plus the Rerun recording")
    print(f"{'tree':<12} {'sim s':>8} {'ticks':>7} {'RTF':>7} {'RTF csv':>8} {'RTF rrd':>8} {'us/tick':>8} "
          f"{'world ms/sim s':>15}")
    import rerun  # noqa: F401 - imported once here, so its import time is not charged to a run

    for tree in [t for t in args.trees if t.suffix == ".yaml"]:
        bare = best_of(args.repeat, measure, tree, args.seeds, False)
        rec = best_of(args.repeat, measure, tree, args.seeds, True)
        rrd = best_of(args.repeat, measure, tree, args.seeds, True, True)
        print(f"{tree.stem:<12} {bare['sim']:8.0f} {bare['ticks']:7d} {bare['rtf']:7.0f} {rec['rtf']:8.0f} "
              f"{rrd['rtf']:8.0f} {bare['us_per_tick']:8.1f} {bare['world_ms_per_sim_s']:15.3f}")


if __name__ == "__main__":
    main()
