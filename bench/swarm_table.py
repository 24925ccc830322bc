"""The swarm table of docs/results.md: N drones searching alone (the baseline) against N drones sharing their best
reading over the radio, lossless and lossy, on held-out seeds, every rate and median with its 95 % interval.

    python bench/swarm_table.py                                   # heat, N = 1 2 3 5, loss 0 0.3 0.6, 200 seeds
    python bench/swarm_table.py --drones 3 --loss 0 --episodes 50 --out /tmp/swarm
    python bench/swarm_table.py --sensor gas --drones 1 3 --loss 0 0.3   # the gas plume: plume-cast-tuned, swarm-plume
    python bench/swarm_table.py --drones 3 --loss 0 --swarm-tree swarm-heat-spaced.yaml   # another cooperative tree
    python bench/swarm_table.py --engine batch --episodes 1000 --drones 1 2 3 5      # every cell on the batch engine
    python bench/swarm_table.py --sensor gas --alone-tree plume-cast-tuned-3.yaml --swarm-tree swarm-plume-tuned.yaml

Each cell is one `bt-seek sweep` on ``--engine`` (the reference engine by default; ``batch`` flies every cell there,
the radio and the cooperative trees' C included, but for a gas swarm), held-out seeds from ``--first-seed`` (20000),
into ``--out``/NAME (a folder already holding the same sweep is resumed, not run again; a batch cell's NAME ends in
``-batch``). The
baseline is ``trees/heat.yaml --set scenario.drones=N`` (``--sensor``'s baseline tree, or ``--alone-tree``): the same
drones, the same starts and the same fields, without the radio; the cooperative tree is ``trees/swarm-heat.yaml``
(its swarm tree, or ``--swarm-tree``).
Success is the first declaration within the success radius (any drone's); "time" is its median over the found
episodes (95 % interval of the median), "path" the team's total path, median (quartiles); "finder's path" is, over
the found episodes, the path of the drone that declared over its own shortest path from its start into the success
radius, median (quartiles).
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

from bt_seek.sweep.statistics import finder, median_ci, wilson  # noqa: E402


def sweep(tree: str, out: Path, episodes: int, workers: int, sets: list[str], first_seed: int,
          engine: str = "reference") -> list[dict]:
    """Run (or resume) one sweep; its episodes."""
    cmd = [sys.executable, "-m", "bt_seek", "sweep", str(ROOT / "trees" / tree), "--engine", engine,
           "--first-seed", str(first_seed), "--episodes", str(episodes), "--workers", str(workers), "--out", str(out), "-q"]
    for s in sets:
        cmd += ["--set", s]
    done = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)}: {done.stderr.strip()[-400:]}")
    return [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines() if line.strip()]


#: Per sensor: the baseline tree (searching alone), the cooperative tree, and the settings both fly with.
SENSORS = {"heat": ("heat.yaml", "swarm-heat.yaml", []),
           "light": ("light.yaml", "swarm-light.yaml", []),
           "ble": ("ble.yaml", "swarm-ble.yaml", ["scenario.drone_spacing=2.0"]),
           "gas": ("plume-cast-tuned.yaml", "swarm-plume.yaml", []),
           # the path-loss fit: each drone fitting its own readings, against one fit of every drone's
           "ble-fit": ("ble-fit.yaml", "swarm-ble-fit.yaml", ["scenario.drone_spacing=2.0"])}

#: what each cooperative tree does, for its rows' label
STRATEGY = {"swarm-heat-spaced": "shared best, kept apart", "swarm-ble-fit": "shared readings, one fit"}


def finders_ratio(rows: list[dict]) -> str:
    """The declaring drone's path over its own shortest path, over the found episodes: median [quartiles]."""
    ratios = []
    for r in rows:
        f = finder(r)  # one drone: the run itself; a swarm: the first to declare, as its SPL is
        if r["found"] and f.get("shortest_path_m"):
            ratios.append(f["path_length_m"] / f["shortest_path_m"])
    if not ratios:
        return "-"
    q1, m, q3 = np.quantile(ratios, [0.25, 0.5, 0.75])
    return f"{m:.2f} [{q1:.2f}-{q3:.2f}]"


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
            f"{time} | {pm:.1f} m [{q1:.1f}-{q3:.1f}] | {finders_ratio(rows)} | "
            f"{100 * false / n:.1f} % ({100 * flo:.1f}-{100 * fhi:.1f}) | {collided} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sensor", choices=sorted(SENSORS), default="heat",
                    help="which trees: heat (heat.yaml, swarm-heat.yaml), light (light.yaml, swarm-light.yaml), ble "
                         "(ble.yaml, swarm-ble.yaml), gas (plume-cast-tuned.yaml, swarm-plume.yaml) or ble-fit "
                         "(ble-fit.yaml, swarm-ble-fit.yaml)")
    ap.add_argument("--drones", type=int, nargs="+", default=[1, 2, 3, 5])
    ap.add_argument("--loss", type=float, nargs="+", default=[0.0, 0.3, 0.6])
    ap.add_argument("--swarm-tree", metavar="FILE",
                    help="the cooperative tree, a file in trees/ (default: the sensor's, e.g. swarm-heat.yaml)")
    ap.add_argument("--alone-tree", metavar="FILE",
                    help="the baseline tree, a file in trees/ (default: the sensor's, e.g. heat.yaml)")
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=ROOT / "sweeps" / "swarm")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                    help="an override for every cell (scenario.drone_spacing=0.3: five drones in the paper's arena)")
    ap.add_argument("--engine", choices=("reference", "batch"), default="reference",
                    help="every cell on this engine, like with like (batch: the gas plume's swarm cannot)")
    ap.add_argument("--first-seed", type=int, default=20000,
                    help="held-out seeds from here (20000: a first version of the shared best was looked at on "
                         "10000-10199)")
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    alone, shared, base_sets = SENSORS[a.sensor]
    for flag, given in (("--swarm-tree", a.swarm_tree), ("--alone-tree", a.alone_tree)):
        if given and not (ROOT / "trees" / given).is_file():
            ap.error(f"{flag}: no trees/{given} (valid: "
                     f"{', '.join(sorted(p.name for p in (ROOT / 'trees').glob('*.yaml')))})")
    alone_tag = "" if not a.alone_tree or a.alone_tree == alone else f"{a.alone_tree.removesuffix('.yaml')}-"
    alone = a.alone_tree or alone
    # the sensor's own cooperative tree keeps its folders' names (earlier sweeps are resumed); another is named
    tree_tag = "" if not a.swarm_tree or a.swarm_tree == shared else f"{a.swarm_tree.removesuffix('.yaml')}-"
    shared = a.swarm_tree or shared
    strategy = STRATEGY.get(shared.removesuffix(".yaml"), "shared best")
    sets = [*base_sets, *a.sets]
    print("| tree | drones | radio | episodes | success | time to the source | team path | finder's path / shortest | "
          "false declarations | with a collision |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    prefix = "" if a.sensor == "heat" else f"{a.sensor}-"
    for n in a.drones:
        tag = "".join(f"-{x}" for x in a.sets).replace("scenario.", "").replace("=", "")
        tag += "-batch" if a.engine == "batch" else ""
        rows = sweep(alone, a.out / f"{prefix}{alone_tag}alone-{n}{tag}", a.episodes, a.workers, [f"scenario.drones={n}", *sets],
                     a.first_seed, a.engine)  # every N on one engine: like with like
        name = alone.removesuffix(".yaml")
        print(row(f"{name} (searching alone)" + (f" {' '.join(a.sets)}" if a.sets else ""), n, "none", rows), flush=True)
        if n < 2:
            continue
        for loss in a.loss:
            rows = sweep(shared, a.out / f"{prefix}{tree_tag}shared-{n}-loss{loss:g}{tag}", a.episodes, a.workers,
                         [f"scenario.drones={n}", f"scenario.radio.loss={loss:g}", *sets], a.first_seed, a.engine)
            print(row(f"{shared.removesuffix('.yaml')} ({strategy})" + (f" {' '.join(a.sets)}" if a.sets else ""), n,
                      f"{100 * loss:.0f} % loss", rows), flush=True)


if __name__ == "__main__":
    main()
