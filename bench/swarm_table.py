"""The swarm table of docs/results.md: N drones searching alone (the baseline) against N drones sharing their best
reading over the radio, lossless and lossy, on held-out seeds, every rate and median with its 95 % interval.

    python bench/swarm_table.py                                   # heat, N = 1 2 3 5, loss 0 0.3 0.6, 200 seeds
    python bench/swarm_table.py --drones 3 --loss 0 --episodes 50 --out /tmp/swarm

Each cell is one `bt-seek sweep` on the reference engine (a swarm flies there; the batch world flies one drone),
held-out seeds from ``--first-seed`` (20000), into ``--out``/NAME (a folder already holding the same sweep is resumed, not run again). The
baseline is ``trees/heat.yaml --set scenario.drones=N``: the same drones, the same starts and the same fields,
without the radio; the cooperative tree is ``trees/swarm-heat.yaml``. Success is the first declaration within the
success radius (any drone's); "time" is its median over the found episodes (95 % interval of the median), "path"
the team's total path, median (quartiles).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bt_seek.sweep.statistics import median_ci, wilson  # noqa: E402


def sweep(tree: str, out: Path, episodes: int, workers: int, sets: list[str], first_seed: int) -> list[dict]:
    """Run (or resume) one sweep; its episodes."""
    cmd = [sys.executable, "-m", "bt_seek", "sweep", str(ROOT / "trees" / tree), "--engine", "reference",
           "--first-seed", str(first_seed), "--episodes", str(episodes), "--workers", str(workers), "--out", str(out), "-q"]
    for s in sets:
        cmd += ["--set", s]
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)}: {done.stderr.strip()[-400:]}")
    return [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines() if line.strip()]


def row(label: str, n_drones: int, radio: str, rows: list[dict]) -> str:
    n = len(rows)
    found = [r for r in rows if r["found"]]
    lo, hi = wilson(len(found), n)
    times = [r["declared_time_s"] for r in found]
    if times:
        m, tlo, thi = median_ci(times)
        time = f"{m:.0f} s ({tlo:.0f}-{thi:.0f})"
    else:
        time = "-"
    q1, pm, q3 = np.quantile([r["path_length_m"] for r in rows], [0.25, 0.5, 0.75])
    false = sum(bool(r["false_declaration"]) for r in rows)
    flo, fhi = wilson(false, n)
    collided = sum((r["collisions"] or 0) > 0 for r in rows)
    return (f"| {label} | {n_drones} | {radio} | {n} | {100 * len(found) / n:.1f} % ({100 * lo:.1f}-{100 * hi:.1f}) | "
            f"{time} | {pm:.1f} m [{q1:.1f}-{q3:.1f}] | {100 * false / n:.1f} % ({100 * flo:.1f}-{100 * fhi:.1f}) | "
            f"{collided} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--drones", type=int, nargs="+", default=[1, 2, 3, 5])
    ap.add_argument("--loss", type=float, nargs="+", default=[0.0, 0.3, 0.6])
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=ROOT / "sweeps" / "swarm")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                    help="an override for every cell (scenario.drone_spacing=0.3: five drones in the paper's arena)")
    ap.add_argument("--first-seed", type=int, default=20000,
                    help="held-out seeds from here (20000: a first version of the shared best was looked at on "
                         "10000-10199)")
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    print("| tree | drones | radio | episodes | success | time to the source | team path | false declarations | "
          "with a collision |")
    print("|---|---|---|---|---|---|---|---|---|")
    for n in a.drones:
        tag = "".join(f"-{x}" for x in a.sets).replace("scenario.", "").replace("=", "")
        rows = sweep("heat.yaml", a.out / f"alone-{n}{tag}", a.episodes, a.workers, [f"scenario.drones={n}", *a.sets],
                     a.first_seed)
        print(row("heat (searching alone)" + (f" {' '.join(a.sets)}" if a.sets else ""), n, "none", rows), flush=True)
        if n < 2:
            continue
        for loss in a.loss:
            rows = sweep("swarm-heat.yaml", a.out / f"shared-{n}-loss{loss:g}{tag}", a.episodes, a.workers,
                         [f"scenario.drones={n}", f"scenario.radio.loss={loss:g}", *a.sets], a.first_seed)
            print(row("swarm-heat (shared best)" + (f" {' '.join(a.sets)}" if a.sets else ""), n,
                      f"{100 * loss:.0f} % loss", rows), flush=True)


if __name__ == "__main__":
    main()
