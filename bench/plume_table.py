"""The plume table of docs/results.md, from sweep folders: success, false declarations, battery out, time and path
over the shortest, each rate with its 95 % Wilson interval, each median with its quartiles.

    bt-seek sweep trees/plume-cast-tuned.yaml --first-seed 10000 --episodes 200 --out sweeps/plume-cast-tuned
    python bench/plume_table.py sweeps/plume-cast-tuned [more sweep folders...]

A found episode counts when it had no collision, as in every table of results.md; "path / shortest" is over the
found episodes: the path flown over the straight line from the start to the success circle.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from bt_seek.sweep.statistics import wilson


def _rate(k: int, n: int) -> str:
    lo, hi = wilson(k, n)
    return f"{100 * k / n:.1f} % ({100 * lo:.1f}-{100 * hi:.1f} %)"


def _quartiles(values: list[float], fmt: str) -> str:
    if not values:
        return "-"
    q1, m, q3 = np.quantile(values, [0.25, 0.5, 0.75])
    return f"{m:{fmt}} [{q1:{fmt}}-{q3:{fmt}}]"


def row(folder: Path) -> str:
    rows = [json.loads(line) for line in (folder / "episodes.jsonl").read_text().splitlines() if line.strip()]
    n = len(rows)
    found = [r for r in rows if r["found"] and r["collisions"] in (0, None)]
    false = sum(bool(r["false_declaration"]) for r in rows)
    battery = sum(r["outcome"] == "battery" for r in rows)
    time = [r["declared_time_s"] for r in found]
    path = [r["path_length_m"] / r["shortest_path_m"] for r in found if r.get("shortest_path_m")]
    reached = sum(r.get("first_within_time_s") is not None for r in rows)
    return (f"| {folder.name} | {_rate(len(found), n)} | {_rate(false, n)} | {battery} | {_quartiles(time, '.0f')} s | "
            f"{_quartiles(path, '.2f')} | {reached} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("folders", nargs="+", type=Path, help="sweep folders (each with its episodes.jsonl)")
    a = ap.parse_args()
    print("| sweep | success | false declarations | battery out | time | path / shortest | came within the radius |")
    print("|---|---|---|---|---|---|---|")
    for f in a.folders:
        print(row(f))


if __name__ == "__main__":
    main()
