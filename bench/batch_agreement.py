"""The batch engine against the reference engine: speed, memory, and agreement in distribution.

    python bench/batch_agreement.py                          # trees/heat.yaml, seeds 10000-10999
    python bench/batch_agreement.py --reference-one-worker --write   # docs/figures/batch_agreement.json
    python bench/batch_agreement.py --first-seed 11000 --name batch_agreement_11000 --write
    python bench/batch_agreement.py --set scenario.drones=3 --repeats 1 --name batch_agreement_swarm3 --write

Runs the same held-out sweep (``--first-seed 10000``) as whole ``bt-seek sweep`` processes: the batch
engine on 1 and 2 workers (``--repeats`` times each, interleaved: the median and the best), the
reference engine on 2 once (and on 1 with ``--reference-one-worker``).
Then it compares the two engines' episodes: success rates with Wilson 95 % intervals, the median
time to the source with its 95 % interval, and a two-sample Kolmogorov-Smirnov test on the times
to the source of the episodes each found (scipy). The batch engine's episodes are not the
reference's draw for draw (its contacts and beam noise are its own), so agreement here is
agreement in distribution.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from figures import commit_of, rel, save  # bench/ is on the path when this script runs

ROOT = Path(__file__).resolve().parent.parent


def sweep(tree: Path, episodes: int, first_seed: int, engine: str, workers: int, out: Path,
          sets: list[str] | None = None) -> dict:
    """One whole ``bt-seek sweep`` process; its wall time, the largest child's peak memory so far, the rows."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "bt_seek.cli", "sweep", str(tree), "--episodes", str(episodes),
                    "--first-seed", str(first_seed), "--workers", str(workers), "--engine", engine, "--out",
                    str(out), "-q", *(a for x in sets or [] for a in ("--set", x))], check=True,
                   stdout=subprocess.DEVNULL, cwd=ROOT)
    wall = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
    rows = sorted((json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()),
                  key=lambda r: (r["cell"], r["episode"]))
    return {"engine": engine, "workers": workers, "seconds": wall, "peak_mib_so_far": round(peak, 1), "rows": rows}


def compare(a: list[dict], b: list[dict]) -> dict:
    """Success rates, median times to the source and a KS test on them, for two engines' episodes."""
    from scipy.stats import ks_2samp

    from bt_seek.sweep.statistics import median_ci, wilson

    out = {}
    for name, rows in (("batch", a), ("reference", b)):
        k, n = sum(r["found"] for r in rows), len(rows)
        times = [r["declared_time_s"] for r in rows if r["found"]]
        out[name] = {"found": k, "episodes": n, "wilson": wilson(k, n), "median_time": median_ci(times),
                     "collision_free": sum(r["collisions"] == 0 for r in rows),
                     "false_declarations": sum(r["false_declaration"] for r in rows),
                     "battery": sum(r["outcome"] == "battery" for r in rows)}
    ta = [r["declared_time_s"] for r in a if r["found"]]
    tb = [r["declared_time_s"] for r in b if r["found"]]
    ks = ks_2samp(ta, tb)
    out["ks"] = {"statistic": float(ks.statistic), "p": float(ks.pvalue)}
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--tree", type=Path, default=ROOT / "trees" / "heat.yaml")
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--first-seed", type=int, default=10000)
    ap.add_argument("--repeats", type=int, default=5, help="runs of each batch setting (default 5)")
    ap.add_argument("--reference-one-worker", action="store_true", help="also time the reference engine on 1 worker")
    ap.add_argument("--write", action="store_true", help="save docs/figures/NAME.json")
    ap.add_argument("--name", default="batch_agreement", help="the figure's name (default: batch_agreement)")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                    help="an override for both engines' sweeps (scenario.drones=3: a swarm)")
    args = ap.parse_args()
    commit = commit_of(ROOT)
    plan = [("batch", 1), ("batch", 2)] * args.repeats + [("reference", 2)]
    plan += [("reference", 1)] if args.reference_one_worker else []
    runs: list[dict] = []
    with tempfile.TemporaryDirectory() as tmp:
        for i, (engine, workers) in enumerate(plan):  # a 1-worker batch first: its peak is the first child's
            r = sweep(args.tree, args.episodes, args.first_seed, engine, workers, Path(tmp) / f"s{i}", args.sets)
            runs.append(r)
            print(f"{engine:9s} {workers} worker(s): {r['seconds']:.1f} s, {args.episodes / r['seconds']:.1f} "
                  f"episodes/s (peak {r['peak_mib_so_far']:.0f} MiB so far)")
    batch = next(r for r in runs if r["engine"] == "batch" and r["workers"] == 2)
    ref = next(r for r in runs if r["engine"] == "reference" and r["workers"] == 2)
    same = all(json.dumps(x["rows"], sort_keys=True) == json.dumps(y["rows"], sort_keys=True)
               for x in runs for y in runs if x["engine"] == y["engine"])
    stats = compare(batch["rows"], ref["rows"])
    for name in ("batch", "reference"):
        s = stats[name]
        lo, hi = s["wilson"]
        med, mlo, mhi = s["median_time"]
        print(f"{name:9s}: found {s['found']}/{s['episodes']} ({lo:.1%}-{hi:.1%}), median time {med:.1f} s "
              f"[{mlo:.1f}-{mhi:.1f}], collision-free {s['collision_free']}, battery {s['battery']}")
    print(f"KS on times to the source: D = {stats['ks']['statistic']:.3f}, p = {stats['ks']['p']:.3f}; "
          f"each engine's sweeps identical on 1 and 2 workers: {same}")
    if args.write:
        save(args.name, {
            "tree": rel(args.tree.resolve()), "episodes": args.episodes, "first_seed": args.first_seed,
            "sets": args.sets,
            "runs": [{k: v for k, v in r.items() if k != "rows"} for r in runs], "same_on_every_worker_count": same,
            "repeats": args.repeats,
            "stats": stats}, commit=commit)


if __name__ == "__main__":
    main()
