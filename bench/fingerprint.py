"""Digests of what every shipped tree does, to prove a refactoring changed nothing.

For each tree file under trees/ (YAML and XML), it runs the reference engine on a few seeds and
the batch engine on a batch of seeds, and prints one SHA-256 per tree and engine over every
trajectory row (``repr`` of each value, so a float that moves in its last bit changes the digest)
and every summary (less the wall time). With the seed data beside the checkout, it also replays
the paper's logged flights (``--world replay``). Run it before and after a change and compare:

    python bench/fingerprint.py --out /tmp/before.json
    ... change the code ...
    python bench/fingerprint.py --compare /tmp/before.json

A simulated run is a function of its tree, world config and seed, so equal digests mean equal
behaviour, bit for bit (on one machine: another CPU or numpy build may round differently).
``bench/fingerprint-e31254e.json`` holds the digests of e31254e, the commit before issue 29's
refactoring, measured on the project's machine.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "plugins")]  # this checkout, whatever is installed

REFERENCE_SEEDS = (0, 1, 2)
BATCH_SEEDS = list(range(10000, 10016))
MAX_TIME = "run.max_time=150"
#: summary keys that measure the machine, not the run (and the tree file's path)
_MACHINE = ("wall_time_s", "real_time_factor", "tree", "bt_seek_version",
            "pose_frame")  # added in 0.3 (the same "arena" for every simulated run): not a change of the run


def _unversioned(value):
    """A summary's plugins without their distributions' versions: a release is not a change of behaviour."""
    if isinstance(value, dict):
        return {k: _unversioned(v) for k, v in value.items() if k != "version"}
    return value


def _digest(items: list) -> str:
    h = hashlib.sha256()
    for item in items:
        h.update(repr(item).encode())
    return h.hexdigest()[:16]


def _summary(summary: dict) -> list:
    return sorted((k, _unversioned(v) if k == "plugins" else v) for k, v in summary.items() if k not in _MACHINE)


def _reference(path: Path) -> str:
    from bt_seek import Runner, load_tree_file

    items = []
    for seed in REFERENCE_SEEDS:
        result = Runner(load_tree_file(str(path), seed=seed, overrides=[MAX_TIME]), keep_trajectory=True).run()
        items.append(_summary(result.summary))
        items.extend(sorted(row.items()) for row in result.trajectory)
    return _digest(items)


def _batch(path: Path) -> str:
    from bt_seek import load_tree_file

    try:
        from bt_seek.engines.batch import NotCompilable, run_batch
    except ImportError:
        from bt_seek.engines.batch import run_batch
        from bt_seek.engines.compiled import NotCompilable
    try:
        rows = run_batch(load_tree_file(str(path), seed=0, overrides=[MAX_TIME]), BATCH_SEEDS)
    except NotCompilable as exc:
        return f"not compilable: {exc}"
    return _digest([_summary(r) for r in rows])


FLIGHTS = [("temp/controller/trial1", "heat", "heat-trial1"), ("temp/controller/trial3", "heat", "heat-trial3"),
           ("temp/controller/trial4", "heat", "heat-trial4"), ("temp/controller/trial5", "heat", "heat-trial5"),
           ("temp/controller/trial6", "heat", "heat-trial6"), ("light/trial1", "light", "light-trial1"),
           ("light/trial2", "light", "light-trial2")]


def _replays() -> dict[str, str]:
    """Each logged flight replayed through its paper tree, decision by decision."""
    seed = ROOT.parent / "shared" / "seed-data"
    if not seed.exists():
        return {}
    from bt_seek import Runner, load_tree_file

    try:
        from bt_seek.tree.treefile import read_params_file
    except ImportError:  # the layout before issue 29
        from bt_seek.treefile import read_params_file
    out = {}
    for rel, kind, params in FLIGHTS:
        sets = read_params_file(ROOT / "trees" / "paper-flights" / f"{params}.yaml")
        tf = load_tree_file(ROOT / "trees" / f"paper-{kind}.yaml", world="replay", seed=0,
                            overrides=[f"world.log={seed / rel}", *sets])
        result = Runner(tf, keep_trajectory=True).run(catch_sigint=False)
        out[f"replay {params}"] = _digest([_summary(result.summary)] + [sorted(r.items()) for r in result.trajectory])
        print(f"replay {params}: {out[f'replay {params}']}", flush=True)
    return out


def fingerprints() -> dict[str, str]:
    out: dict[str, str] = {}
    trees = sorted(ROOT.glob("trees/*.yaml")) + sorted(ROOT.glob("trees/*.xml")) + sorted(ROOT.glob("trees/baselines/*.yaml"))
    for path in trees:
        name = str(path.relative_to(ROOT))
        out[f"reference {name}"] = _reference(path)
        out[f"batch {name}"] = _batch(path)
        print(f"{name}: reference {out[f'reference {name}']}, batch {out[f'batch {name}']}", flush=True)
    out.update(_replays())
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", help="write the digests to this JSON file")
    ap.add_argument("--compare", help="compare with the digests in this JSON file; exit 1 on any difference")
    args = ap.parse_args()
    got = fingerprints()
    if args.out:
        Path(args.out).write_text(json.dumps(got, indent=1, sort_keys=True) + "\n")
    if args.compare:
        want = json.loads(Path(args.compare).read_text())
        differ = sorted(k for k in set(want) if want.get(k) != got.get(k))
        for k in differ:
            print(f"DIFFERS {k}: before {want.get(k)}, now {got.get(k)}")
        for k in sorted(set(got) - set(want)):
            print(f"new since: {k}")
        print(f"{len(want) - len(differ)} of {len(want)} digests equal")
        return 1 if differ else 0
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
