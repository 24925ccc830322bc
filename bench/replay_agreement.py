"""Replay the authors' seven logged flights through a tree, decision by decision, and print the agreement.

    python bench/replay_agreement.py                      # the paper trees, with each flight's parameters
    python bench/replay_agreement.py --variant            # bt-seek's own trees/heat.yaml and light.yaml
    python bench/replay_agreement.py --mode free          # the free-running replay (activity at logged times)

Needs ../shared/seed-data (the authors' logs). Prints one row per flight, then the confusion table
(recorded decision -> the tree's) over all flights.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bt_seek import Runner, load_tree_file  # noqa: E402
from bt_seek.tree.treefile import read_params_file  # noqa: E402

SEED = ROOT.parent / "shared" / "seed-data"
FLIGHTS = [("heat trial 1", "temp/controller/trial1", "heat", "heat-trial1"),
           ("heat trial 3", "temp/controller/trial3", "heat", "heat-trial3"),
           ("heat trial 4", "temp/controller/trial4", "heat", "heat-trial4"),
           ("heat trial 5", "temp/controller/trial5", "heat", "heat-trial5"),
           ("heat trial 6", "temp/controller/trial6", "heat", "heat-trial6"),
           ("light trial 1", "light/trial1", "light", "light-trial1"),
           ("light trial 2", "light/trial2", "light", "light-trial2")]
KINDS = ("run", "tumble", "avoid", "declare", "none")


def replay(tree: Path, log: Path, sets: list[str], mode: str = "decisions") -> dict:
    """One flight through ``tree``: the replay world's report (agreement and confusion table)."""
    tf = load_tree_file(tree, world="replay", overrides=[f"world.log={log}", f"world.mode={mode}", *sets])
    return Runner(tf, record_dir=None).run(catch_sigint=False).summary["world_report"]


def flights(variant: bool, mode: str, signal_improved: bool = False) -> list[tuple[str, dict]]:
    """Every flight's report, for the paper trees (with their parameters) or bt-seek's variants; with
    ``signal_improved`` the paper trees decide by ``SignalImproved`` instead of ``RawAboveMean``."""
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, rel, kind, params in FLIGHTS:
            if variant:
                tree, sets = ROOT / "trees" / f"{kind}.yaml", []
            else:
                tree = ROOT / "trees" / f"paper-{kind}.yaml"
                sets = read_params_file(ROOT / "trees" / "paper-flights" / f"{params}.yaml")
            if signal_improved:
                text = tree.read_text()
                if text.count("[RawAboveMean, Run") != 1:
                    sys.exit(f"{tree}: expected one [RawAboveMean, Run ...] sequence to swap")
                tree = Path(tmp) / tree.name
                tree.write_text(text.replace("[RawAboveMean, Run", "[SignalImproved, Run"))
            out.append((label, replay(tree, SEED / rel, sets, mode)))
    return out


def main() -> None:
    """Print the per-flight table and the pooled confusion table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--variant", action="store_true", help="bt-seek's own trees instead of the paper trees")
    ap.add_argument("--mode", choices=("decisions", "free"), default="decisions")
    ap.add_argument("--signal-improved", action="store_true",
                    help="the paper trees with SignalImproved in place of RawAboveMean")
    ap.add_argument("--write", action="store_true", help="save docs/figures/replay-{paper,variant,free,...}.json")
    args = ap.parse_args()
    if not SEED.exists():
        sys.exit(f"no seed data at {SEED}")
    if args.variant and args.signal_improved:
        sys.exit("--signal-improved swaps the rule in the paper trees; leave out --variant")
    rows = flights(args.variant, args.mode, args.signal_improved)
    trees = "trees/heat.yaml, trees/light.yaml" if args.variant else "trees/paper-*.yaml + trees/paper-flights/"
    print(f"replay ({args.mode}) through {trees}\n")
    print("| flight | decisions | agree | agreement |\n|---|---|---|---|")
    total = agree = 0
    pooled: dict[str, dict[str, int]] = {}
    for label, r in rows:
        total += r["decisions"]
        agree += r["agree"]
        print(f"| {label} | {r['decisions']} | {r['agree']} | {r['agreement']:.1%} |")
        for rec, row in r["confusion"].items():
            for tree, n in row.items():
                pooled.setdefault(rec, {}).setdefault(tree, 0)
                pooled[rec][tree] += n
    print(f"| all | {total} | {agree} | {agree / total:.1%} |\n")
    print("| recorded, tree: | " + " | ".join(KINDS) + " |\n|---|" + "---|" * len(KINDS))
    for rec in ("run", "tumble", "avoid"):
        print(f"| {rec} | " + " | ".join(str(pooled.get(rec, {}).get(k, 0)) for k in KINDS) + " |")
    if args.write:
        sys.path.insert(0, str(ROOT / "bench"))
        from figures import save

        name = "replay-" + ("variant" if args.variant else "signal-improved" if args.signal_improved else
                            "free" if args.mode == "free" else "paper")
        if args.mode == "free" and (args.variant or args.signal_improved):
            sys.exit("--write saves the free-running replay of the paper trees only")
        save(name, {"mode": args.mode, "confusion": pooled,
                    "flights": [{"label": label, "decisions": r["decisions"], "agree": r["agree"]}
                                for label, r in rows]})


if __name__ == "__main__":
    main()
