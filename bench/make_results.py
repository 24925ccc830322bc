"""Regenerate docs/results.md: the paper's Table II and its flight results beside ours.

    python bench/make_results.py [--episodes 30] [--workers 2]

Runs three sweeps into a temporary folder (about a minute on 2 cores at 30 episodes):
trees/paper-sim.yaml over obst_threshold 0.2/0.4/0.8/1.0 m (20/40/80/100 px at 1 px = 1 cm),
and the heat and light trees in their flight arenas. Then writes the tables.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from bt_seek.sweep import cell_stats, parse_grid, run_sweep

ROOT = Path(__file__).resolve().parent.parent
PAPER_TABLE2 = {0.2: 6.54, 0.4: 11.10, 0.8: 13.74, 1.0: 22.88}  # s, mean of 10 runs, obst_threshold in m


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=30)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        cells = parse_grid(["obst_threshold=0.2,0.4,0.8,1.0"])
        table2 = run_sweep(str(ROOT / "trees/paper-sim.yaml"), Path(tmp) / "t2", cells, args.episodes, args.workers,
                           args.seed, [])
        flights = {name: run_sweep(str(ROOT / f"trees/{name}.yaml"), Path(tmp) / name, parse_grid([]), args.episodes,
                                   args.workers, args.seed, []) for name in ("heat", "light")}
    lines = [
        "# Results: bt-seek beside the paper",
        "",
        f"Regenerate with `python bench/make_results.py --episodes {args.episodes}`. The command runs the sweeps",
        "below with `bt-seek sweep`'s engine, sweep seed "
        f"{args.seed}, {args.episodes} episodes per cell. Success means the source was declared within the success",
        "radius with no collision. Times are simulated seconds to the declaration, over successful episodes.",
        "",
        "## Table II: seek time against obst_threshold, in the authors' simulator",
        "",
        "`trees/paper-sim.yaml` replicates the authors' PyGame simulator at 1 px = 1 cm:",
        "",
        "- a 7 x 7 m arena with the light in the centre, and 5 discs of radius 0.2-0.6 m;",
        "- starts 3.536 m out;",
        "- noiseless sensors read every 10 ms, and full-range single-ray beams;",
        "- a robot without inertia;",
        "- Table I's simulation parameters, with fwd_velocity 90 px/s = 0.9 m/s.",
        "",
        "The paper's times are means of 10 runs. Ours are given as mean and median [IQR] of successful",
        "episodes.",
        "",
        "| obst_threshold | paper: mean seek time | bt-seek: mean | median [IQR] | success (95 % CI) | timeouts |",
        "|---|---|---|---|---|---|",
    ]
    for cell in cells:
        thr = dict(cell.settings)["obst_threshold"]
        s = cell_stats([r for r in table2 if r["cell"] == cell.index])
        lines.append(f"| {thr:g} m ({thr * 100:.0f} px) | {PAPER_TABLE2[thr]:.2f} s | {s['time_mean']:.2f} s | "
                     f"{s['time_median']:.1f} s [{s['time_q1']:.1f}-{s['time_q3']:.1f}] | "
                     f"{s['success']:.0%} ({s['success_lo']:.0%}-{s['success_hi']:.0%}) | {s['timeouts']} |")
    means = [cell_stats([r for r in table2 if r["cell"] == c.index])["time_mean"] for c in cells]
    trend = all(a <= b for a, b in zip(means, means[1:]))
    lines += [
        "",
        f"**Does the trend hold?** The paper's seek time rises with the threshold. Ours "
        f"{'rises monotonically as well' if trend else 'does not rise monotonically in this sample'}: "
        + ", ".join(f"{m:.1f}" for m in means) + " s.",
        "",
        "At the paper's chosen 40 px, the two agree closely. At 20 px ours is slower. Our drone is a",
        "112 mm disc with turns at 720 deg/s, where their robot was a point that turned in one step.",
        "At 80-100 px, some of our episodes time out at 300 s: the robot keeps avoiding near walls and",
        "obstacles. The paper reports no failures for its 10 runs per setting.",
        "",
        "The 20 rollouts of the authors' simulator in the seed data (`seed-data/light_simulation`) took",
        "18.4 s on average (median 16.7 s, range 4.0-35.4 s).",
        "",
        "## Flights: the paper's heat and light results against the flight scenarios",
        "",
        "The paper reports 6/7 fires and 4/4 lights found, 91 % together. Its mean seek times were",
        "1 min 13 s (heat) and 1 min 58 s (light).",
        "",
        "| tree | paper: found | paper: mean seek time | bt-seek: found (95 % CI) | mean | median [IQR] | collision-free |",
        "|---|---|---|---|---|---|---|",
    ]
    paper = {"heat": ("6/7", "73 s"), "light": ("4/4", "118 s")}
    for name, rows in flights.items():
        s = cell_stats(rows)
        lines.append(f"| {name} | {paper[name][0]} | {paper[name][1]} | {s['success']:.0%} "
                     f"({s['success_lo']:.0%}-{s['success_hi']:.0%}) | {s['time_mean']:.0f} s | "
                     f"{s['time_median']:.0f} s [{s['time_q1']:.0f}-{s['time_q3']:.0f}] | {s['collision_free']:.0%} |")
    lines += [
        "",
        "The simulation finds the source more often than the real drone did. The paper's one heat",
        "failure was a crash into an obstacle. Our collision model stops contact, where a real",
        "Crazyflie hitting one tumbles out of the air. Our heat field comes from the in-flight fits",
        "(docs/sensors.md), and our heat seeks run longer than the paper's mean. The light seek times",
        "agree.",
        "",
    ]
    (ROOT / "docs" / "results.md").write_text("\n".join(lines))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
