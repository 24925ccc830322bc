"""The batch engine, old and new side by side: a checkout with the numpy batch forms against this one, which ticks
the tree's C.

What a user gets: the whole ``bt-seek sweep`` process, default options (``--engine batch``), held-out seeds, the
median of ``--runs`` runs, wall time and episodes per second, each checkout's sweeps interleaved; and the same with a
plugin behaviour written only in Python (the tree's ``Run`` replaced by ``PyRun``, examples/pyrun_plugin.py, installed
as a plugin on PYTHONPATH), which the numpy batch engine runs one reference node per episode and the C batch engine
in its derived C. Each pair of sweeps is checked to give the same episodes (every summary field, bit for bit).

``--old`` is a checkout of the commit to compare with (``git worktree add /tmp/old 6b9564e``: the last commit with
the numpy batch forms as the default). The numpy machine this checkout once had in their place is gone, so the
old engine is always another checkout.

    python bench/batch_c.py --old /tmp/old                  # 1000 heat episodes, 2 workers; 200 with the plugin
    python bench/batch_c.py --old /tmp/old --episodes 200 --plugin-episodes 50 --runs 1
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: The plugin: examples/pyrun_plugin.py, copied into a folder on PYTHONPATH with an entry point.
PLUGIN = ROOT / "examples" / "pyrun_plugin.py"


def plugin_env(folder: Path, root: Path) -> dict[str, str]:
    """The environment a sweep of checkout ``root`` runs in, with the plugin in ``folder`` installed."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "pyrun_plugin.py").write_text(PLUGIN.read_text())
    info = folder / "pyrun_plugin-0.1.dist-info"
    info.mkdir(exist_ok=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: pyrun-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[bt_seek.behaviours]\nPyRun = pyrun_plugin:PyRun\n")
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(folder), str(root), str(root / "plugins")])}


def sweep(root: Path, tree: Path, episodes: int, workers: int, out: Path, env: dict[str, str]) -> float:
    cmd = [sys.executable, "-m", "bt_seek", "sweep", str(tree), "--episodes", str(episodes), "--first-seed", "10000",
           "--engine", "batch", "--workers", str(workers), "--out", str(out), "-q"]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=root)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed: {r.stderr.strip()[-500:]}")
    return wall


def episodes_of(out: Path) -> list[dict]:
    rows = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    for r in rows:
        r.pop("wall_time_s", None)
    return sorted(rows, key=lambda r: (r["cell"], r["episode"]))


def compare(label: str, trees: dict[str, Path], setups: dict[str, tuple[Path, dict[str, str]]], episodes: int,
            workers: int, runs: int, tmp: Path) -> None:
    walls: dict[str, list[float]] = {name: [] for name in setups}
    outs = {}
    for k in range(runs):
        for name, (root, env) in setups.items():
            out = tmp / f"{label}-{name}-{k}".replace(" ", "-")
            walls[name].append(sweep(root, trees[name], episodes, workers, out, env))
            outs[name] = out
    old, new = list(setups)
    same = episodes_of(outs[old]) == episodes_of(outs[new])
    for name, w in walls.items():
        med = statistics.median(w)
        print(f"{label:16s} {name:34s} {episodes:5d} episodes, {workers} workers: median {med:6.2f} s "
              f"({episodes / med:6.1f} episodes/s; best {min(w):.2f} s of {runs})")
    speed = statistics.median(walls[old]) / statistics.median(walls[new])
    print(f"{label:16s} new: {speed:.2f}x the old engine's episodes per second; the same episodes: {same}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", type=Path, required=True,
                    help="a checkout of the commit to compare with (its numpy batch forms)")
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--plugin-episodes", type=int, default=200)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        old_root = args.old.resolve()
        old_env = plugin_env(tmp / "old-plugin", old_root)
        old_name = f"old ({old_root.name}, numpy)"
        setups = {old_name: (old_root, old_env), "new (this checkout, the tree's C)": (ROOT, plugin_env(tmp / "new-plugin", ROOT))}
        heat = {name: root / "trees" / "heat.yaml" for name, (root, _) in setups.items()}
        compare("heat", heat, setups, args.episodes, args.workers, args.runs, tmp)
        pyrun = {}
        for name, (root, _) in setups.items():
            pyrun[name] = tmp / f"heat-pyrun-{len(pyrun)}.yaml"
            pyrun[name].write_text((root / "trees" / "heat.yaml").read_text().replace("- Run ", "- PyRun "))
        compare("heat with PyRun", pyrun, setups, args.plugin_episodes, args.workers, args.runs, tmp)


if __name__ == "__main__":
    main()
