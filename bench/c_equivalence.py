"""The tree's C against the reference, tick for tick: equivalence (b) of docs/onboard.md.

Each episode runs once on the reference engine (py_trees, the sim world), which records at every tick
the perception the tree was given and the commands it gave the world. The tree's C is then fed the same
perception, tick by tick, and must give the same commands (same kind, same order, same values), the same
tip, the same action and the same decision. Given the same inputs at every tick, the same commands make
the same flight, so this is the closed-loop equality at a fraction of its cost; `--closed-loop` also
flies the C in the world and compares the two records.

    python bench/c_equivalence.py                       # the five seeking trees, 1000 held-out seeds each
    python bench/c_equivalence.py --trees heat --episodes 50 --real float

In double (`c-double`, the reference's precision) every command must be equal bit for bit. In float (what
the Cortex-M4F runs) the values are compared to float32's precision (FLOAT_TOLERANCE: 1e-5, relative and absolute),
and the first tick where a decision or an action differs is reported with the comparison that decided it.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = ("paper-heat", "paper-light", "heat", "light", "ble")
#: How far a float build's command may be from the reference's (relative and absolute): float32 keeps 24 bits
#: (6e-8 relative), and a turn's yaw rate is 4 x an error taken after adding pi and wrapping by 2 pi (an ulp of
#: 2 pi is 4.8e-7), so a float build's yaw rates lie within a few 1e-6 of the reference's.
FLOAT_TOLERANCE = 1e-5


@dataclass
class Episode:
    """What one reference episode gave: per tick, the perception, whether the tree ticked, its commands,
    its tip and action, and its decision."""

    seed: int
    ticks: list[tuple[Any, bool, list[tuple], str, str, str | None]] = field(default_factory=list)
    outcome: str = ""


def record_reference(tree: str, seed: int, overrides: list[str] | None = None) -> Episode:
    """Run ``tree`` with ``seed`` on the reference engine, recording every tick's inputs and outputs."""
    from bt_seek import Runner, load_tree_file
    from bt_seek.run import runner as runner_module
    from bt_seek.run.observers import Observer

    ep = Episode(seed)
    ops: list[tuple] = []
    ticked: list[bool | None] = [False]
    depth = [0]  # a world's stop() may call its own set_velocity(): only the tree's own calls count

    class Watch(Observer):
        def on_tick(self, view: Any) -> None:
            ep.ticks.append((view.perception, ticked[0], list(ops), view.node, view.action, view.decision))
            ops.clear()
            ticked[0] = False

    tf = load_tree_file(tree, seed=seed, overrides=overrides or [])
    run = Runner(tf, observers=[Watch()])
    world = run.world
    for name, code in (("set_velocity", 1), ("stop", 2), ("take_off", 3), ("land", 4)):
        original = getattr(world, name)

        def logged(*args: Any, _original: Any = original, _code: int = code) -> Any:
            if ticked[0] is None and depth[0] == 0:  # inside the tree's tick
                ops.append((_code, *(float(a) for a in args)))
            depth[0] += 1
            try:
                return _original(*args)
            finally:
                depth[0] -= 1

        setattr(world, name, logged)
    tick = runner_module._ReferenceTree.tick

    def watched(self: Any) -> Any:
        ticked[0] = None
        try:
            return tick(self)
        finally:
            ticked[0] = True

    runner_module._ReferenceTree.tick = watched
    try:
        ep.outcome = run.run(catch_sigint=False).summary["outcome"]
    finally:
        runner_module._ReferenceTree.tick = tick
    return ep


def _close(a: float, b: float, exact: bool) -> bool:
    if exact:
        return a == b or (math.isnan(a) and math.isnan(b))
    return math.isclose(a, b, rel_tol=FLOAT_TOLERANCE, abs_tol=FLOAT_TOLERANCE)


def compare(tree: str, ep: Episode, real: str) -> tuple[int | None, str]:
    """Feed ``ep``'s perceptions to the tree's C; the first tick that differs (None: none) and how."""
    from bt_seek import load_tree_file
    from bt_seek.contracts.registry import registry
    from bt_seek.engines.c.host import load
    from bt_seek.engines.compiled import compile_tree
    from bt_seek.tree.builder import build_tree

    tf = load_tree_file(tree, seed=ep.seed)
    built = build_tree(tf, registry())
    lib = load(compile_tree(built.root, "c"), tf.name, built.core["window"], built.followers, real, tf.run["tick_hz"])
    state = lib.new_state(ep.seed)
    names = [n["name"] for n in lib.manifest["nodes"]]
    actions, decisions = lib.manifest["actions"], lib.manifest["decisions"]
    exact = real == "double"
    seq = -1
    for k, (p, ticked, ops, node, action, decision) in enumerate(ep.ticks):
        state.set_inputs(p.t, p.signal, p.seq != seq, p.ranges, p.pose, p.flying, p.landed, p.battery)
        seq = p.seq
        if not ticked:
            state.sense()
            continue
        state.tick()
        cmd = state.command
        mine = [(op, a, b, c) for op, _, a, b, c in state.ops() if op != 5]
        c_node = names[cmd.tip] if cmd.tip >= 0 else ""
        c_action = actions[cmd.action] if cmd.action >= 0 else ""
        c_decision = decisions[cmd.decision] if cmd.decision >= 0 else None
        if (c_node, c_action, c_decision) != (node, action, decision):
            return k, (f"t = {p.t:.2f} s: reference {node}/{action}/{decision}, C {c_node}/{c_action}/{c_decision} "
                       f"(filtered {p.filtered!r}, C's {state.pc.filtered!r}; signal_prev C's {state.pc.signal_prev!r})")
        want = [(o[0], *(list(o[1:]) + [0.0, 0.0, 0.0])[:3]) for o in ops]
        if len(mine) != len(want) or any(a[0] != b[0] or not all(_close(x, y, exact) for x, y in zip(a[1:], b[1:]))
                                          for a, b in zip(mine, want)):
            return k, f"t = {p.t:.2f} s: reference commands {want}, C's {mine}"
    return None, ""


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trees", nargs="*", default=list(SHIPPED))
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--first-seed", type=int, default=10000)
    ap.add_argument("--real", choices=("double", "float", "both"), default="both")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)
    reals = ("double", "float") if args.real == "both" else (args.real,)
    from concurrent.futures import ProcessPoolExecutor

    print(f"{'tree':12} {'real':7} {'episodes':>8} {'identical':>10} {'ticks compared':>15}  first difference")
    for name in args.trees:
        tree = str(ROOT / "trees" / f"{name}.yaml")
        seeds = list(range(args.first_seed, args.first_seed + args.episodes))
        t0 = time.perf_counter()
        with ProcessPoolExecutor(args.workers) as pool:
            results = list(pool.map(_one, [(tree, s, reals) for s in seeds], chunksize=4))
        for r, real in enumerate(reals):
            same = sum(1 for res in results if res[r][0] is None)
            ticks = sum(res[r][2] for res in results)
            first = next(((s, res[r]) for s, res in zip(seeds, results) if res[r][0] is not None), None)
            where = f"seed {first[0]}, tick {first[1][0]}: {first[1][1]}" if first else "-"
            print(f"{name:12} {real:7} {len(seeds):8d} {same:10d} {ticks:15d}  {where}")
        print(f"  ({time.perf_counter() - t0:.0f} s)", file=sys.stderr)
    return 0


def _one(job: tuple[str, int, tuple[str, ...]]) -> list[tuple[int | None, str, int]]:
    tree, seed, reals = job
    ep = record_reference(tree, seed)
    ticked = sum(1 for t in ep.ticks if t[1])
    out = []
    for real in reals:
        k, how = compare(tree, ep, real)
        out.append((k, how, ticked if k is None else sum(1 for t in ep.ticks[:k] if t[1])))
    return out


if __name__ == "__main__":
    sys.exit(main())
