"""The drone's own tick against `run --engine c`: success over held-out seeds, on board in cfsim, on a simulated clock.

For each tree and seed, two flights of the same scenario episode:

- `--engine c`: the runner ticks the tree's C on the PC against the simulation (bt_seek.Runner, engine "c");
- on board: cfsim's peer (bt_seek_crazyflie.peer) runs the tree's C in its on-board app, as the Crazyflie's own
  firmware would, with `btseek.run` set and nothing else sent over the link; the drone's clock is a SimClock
  stepped 5 ms at a time, so a 300 s flight takes seconds.

A flight succeeds when it declares the source within the success radius. The two rates are printed with Wilson 95 %
intervals, and the seeds where the outcomes differ are listed. They are different flights (on board, the app flies
the tree around its take-off and the firmware's controller; the peer's drone is the cfsim model, not the runner's
sim world), so a difference inside the intervals is not a finding.

    python bench/onboard_rate.py                         # heat-fit and light-fit, held-out seeds 10000-10099
    python bench/onboard_rate.py --trees heat --episodes 20
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "plugins")]


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    if n == 0:
        return (math.nan, math.nan)
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


def engine_c(tree: Path, seed: int, max_time: float) -> bool:
    from bt_seek import Runner, load_tree_file

    tf = load_tree_file(tree, seed=seed, overrides=[f"run.max_time={max_time}"])
    return bool(Runner(tf, engine="c").run(catch_sigint=False).summary["found"])


def on_board(tree: Path, seed: int, max_time: float) -> bool:
    from bt_seek import SimClock
    from bt_seek_crazyflie.peer import peer_for_tree

    clock = SimClock()
    peer = peer_for_tree(tree, seed=seed, port=0, clock=clock, onboard=True, overrides=[f"run.max_time={max_time}"])
    try:
        report = peer.fly_onboard(max_time + 30)
    finally:
        peer.close()
    runs = report["onboard"]["runs"]
    return bool(runs and runs[0]["end"] == "declared" and report["distance_to_source_m"] is not None
                and report["distance_to_source_m"] <= report["success_radius_m"])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trees", nargs="*", default=["heat-fit", "light-fit"])
    ap.add_argument("--episodes", type=int, default=100)
    ap.add_argument("--first-seed", type=int, default=10000)
    ap.add_argument("--max-time", type=float, default=360.0, help="each flight's limit (s of the drone's clock)")
    args = ap.parse_args()
    print(f"{'tree':10s} {'engine':9s} {'found':>7s}  95 % interval   (held-out seeds {args.first_seed}-"
          f"{args.first_seed + args.episodes - 1})")
    for name in args.trees:
        tree = ROOT / "trees" / f"{name}.yaml"
        seeds = range(args.first_seed, args.first_seed + args.episodes)
        c = [engine_c(tree, s, args.max_time) for s in seeds]
        board = [on_board(tree, s, args.max_time) for s in seeds]
        for label, got in (("engine c", c), ("on board", board)):
            lo, hi = wilson(sum(got), len(got))
            print(f"{name:10s} {label:9s} {sum(got):3d}/{len(got):<3d}  {lo:.2f}-{hi:.2f}")
        differ = [s for s, a, b in zip(seeds, c, board) if a != b]
        print(f"{name:10s} outcomes differ on {len(differ)} seed(s){': ' + ', '.join(map(str, differ)) if differ else ''}")


if __name__ == "__main__":
    main()
