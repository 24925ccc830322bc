"""The batch engine with the tree's numpy forms against the tree's C (``--engine batch-c``), side by side.

What a user gets: the whole ``bt-seek sweep`` process, default options but the engine, held-out seeds, the median of
``--runs`` runs, wall time and episodes per second; and the same with a plugin behaviour written only in Python
(the tree's ``Run`` replaced by ``PyRun``, examples/pyrun_plugin.py, installed as a plugin on PYTHONPATH), which the numpy batch engine runs
one reference node per episode and ``batch-c`` runs in its derived C. Each pair of sweeps is checked to give the
same episodes (every summary field, bit for bit).

    python bench/batch_c.py                                 # 1000 heat episodes, 2 workers; 200 with the plugin
    python bench/batch_c.py --episodes 200 --plugin-episodes 50 --runs 1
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


def plugin_env(folder: Path) -> dict[str, str]:
    (folder / "pyrun_plugin.py").write_text(PLUGIN.read_text())
    info = folder / "pyrun_plugin-0.1.dist-info"
    info.mkdir(exist_ok=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: pyrun-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[bt_seek.behaviours]\nPyRun = pyrun_plugin:PyRun\n")
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(folder), str(ROOT), str(ROOT / "plugins")])}


def sweep(tree: Path, engine: str, episodes: int, workers: int, out: Path, env: dict[str, str]) -> float:
    cmd = [sys.executable, "-m", "bt_seek", "sweep", str(tree), "--episodes", str(episodes), "--first-seed", "10000",
           "--engine", engine, "--workers", str(workers), "--out", str(out), "-q"]
    t0 = time.perf_counter()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=ROOT)
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed: {r.stderr.strip()[-500:]}")
    return wall


def episodes_of(out: Path) -> list[dict]:
    rows = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
    for r in rows:
        r.pop("wall_time_s", None)
    return sorted(rows, key=lambda r: (r["cell"], r["episode"]))


def compare(label: str, tree: Path, episodes: int, workers: int, runs: int, env: dict[str, str], tmp: Path) -> None:
    walls: dict[str, list[float]] = {"batch": [], "batch-c": []}
    outs = {}
    for k in range(runs):
        for engine in walls:
            out = tmp / f"{label}-{engine}-{k}"
            walls[engine].append(sweep(tree, engine, episodes, workers, out, env))
            outs[engine] = out
    same = episodes_of(outs["batch"]) == episodes_of(outs["batch-c"])
    for engine, w in walls.items():
        med = statistics.median(w)
        print(f"{label:22s} {engine:8s} {episodes:5d} episodes, {workers} workers: median {med:6.2f} s "
              f"({episodes / med:6.1f} episodes/s; best {min(w):.2f} s of {runs})")
    speed = statistics.median(walls["batch"]) / statistics.median(walls["batch-c"])
    print(f"{label:22s} batch-c {speed:.2f}x the batch engine's episodes per second; the same episodes: {same}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--plugin-episodes", type=int, default=200)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        env = plugin_env(tmp)
        compare("heat", ROOT / "trees" / "heat.yaml", args.episodes, args.workers, args.runs, env, tmp)
        tree = tmp / "heat-pyrun.yaml"
        tree.write_text((ROOT / "trees" / "heat.yaml").read_text().replace("- Run ", "- PyRun "))
        compare("heat with PyRun", tree, args.plugin_episodes, args.workers, args.runs, env, tmp)


if __name__ == "__main__":
    main()
