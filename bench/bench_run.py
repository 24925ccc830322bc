"""What a single run costs a user: whole processes of `bt-seek`, medians of interleaved repeats.

    python bench/bench_run.py                           # trees/heat.yaml seed 0, 5 repeats
    python bench/bench_run.py --repeats 7 --base /tmp/base   # beside another checkout, interleaved

For each way of running it prints the whole process (wall time, CPU time, peak memory, and the
real-time factor: simulated seconds per wall second of the whole process) and the run loop's own
real-time factor (``wall_time_s`` in summary.json, which starts when the loop does; for
``--no-record``, which writes no summary, the same run is timed in-process). Each figure is the
median over the repeats, with the best beside it. `bt-seek --help` is measured the same way.

Every child runs pinned to one core (``--cpu``), with Python's bytecode cache on (as after a pip
install; the first, unmeasured round writes it). ``--base DIR`` runs the same commands against the
bt-seek in another checkout (``git worktree add /tmp/base <commit>``), interleaved with this one, so
both see the same machine. The machine reference is a fixed pure-Python loop, to scale the
figures between machines.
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
sys.path.insert(0, str(ROOT / "bench"))

from figures import commit_of, machine_reference, rel, save  # noqa: E402

MODES = {"plain (csv + rrd + png)": [], "--no-rrd": ["--no-rrd"], "--no-record": ["--no-record"]}


def checkout_env(checkout: Path | None) -> dict[str, str]:
    """The environment of a measured child: bytecode caching on (as a user has it), and ``checkout``'s bt-seek
    and plugins ahead of the installed one (the installed entry points name the modules; the checkout's are
    the ones imported)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    if checkout is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(checkout), str(checkout / "plugins")])
    return env


def _child(args: list[str], env: dict[str, str], cpu: int | None, cwd: Path) -> tuple[float, float, int, int]:
    """Wall s, CPU s, peak RSS KiB and the exit status of one child process."""
    pre = (lambda: os.sched_setaffinity(0, {cpu})) if cpu is not None else None
    t = time.perf_counter()
    proc = subprocess.Popen(args, env=env, cwd=cwd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            preexec_fn=pre)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(args)} failed ({proc.returncode}): {proc.stderr.read().decode()[-400:]}")
    return wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss, proc.returncode


IN_PROCESS = """
import json, sys
from bt_seek import Runner, load_tree_file
r = Runner(load_tree_file(sys.argv[1], seed=int(sys.argv[2])), record_dir=None, engine=sys.argv[3]).run(catch_sigint=False)
print(json.dumps(r.summary))
"""

PARTS = """
import json, sys, time
from bt_seek import Runner, load_tree_file
runner = Runner(load_tree_file(sys.argv[1], seed=int(sys.argv[2])), record_dir=None)
root, world = runner.built.root, runner.world
tick_once, advance = root.tick_once, world.advance
spent = {"tree": 0.0, "world": 0.0}
def timed_tick():
    t0 = time.perf_counter(); tick_once(); spent["tree"] += time.perf_counter() - t0
def timed_advance(until):
    t0 = time.perf_counter(); advance(until); spent["world"] += time.perf_counter() - t0
root.tick_once, world.advance = timed_tick, timed_advance
summary = runner.run(catch_sigint=False).summary
ticks = summary["ticks"]
print(json.dumps({"tree_us": spent["tree"] / ticks * 1e6, "world_us": spent["world"] / ticks * 1e6,
                  "loop_us": summary["wall_time_s"] / ticks * 1e6}))
"""


def one(label: str, mode: list[str], tree: Path, seed: int, env: dict[str, str], cpu: int | None,
        tmp: Path, engine: str = "reference") -> dict[str, float]:
    out = tmp / f"rec-{label}"
    args = [sys.executable, "-m", "bt_seek.cli", "run", str(tree), "--seed", str(seed), "-q", "--engine", engine, *mode]
    if "--no-record" not in mode:
        args += ["--out", str(out), "--force"]
    wall, cpu_s, rss, _ = _child(args, env, cpu, tmp)
    if "--no-record" in mode:
        pre = (lambda: os.sched_setaffinity(0, {cpu})) if cpu is not None else None
        done = subprocess.run([sys.executable, "-c", IN_PROCESS, str(tree), str(seed), engine], env=env, cwd=tmp,
                              capture_output=True, text=True, check=True, preexec_fn=pre)
        summary = json.loads(done.stdout)
    else:
        summary = json.loads((out / "summary.json").read_text())
    sim = summary["sim_time_s"]
    return {"wall": wall, "cpu": cpu_s, "rss": rss / 1024, "rtf_process": sim / wall,
            "rtf_loop": summary["real_time_factor"], "sim_s": sim, "ticks": summary["ticks"]}


def parts(tree: Path, seed: int, env: dict[str, str], cpu: int | None, tmp: Path) -> dict[str, float]:
    """Microseconds a tick in the py_trees tick and in ``world.advance``, timed around the calls (a run of its own,
    since the timing costs time)."""
    pre = (lambda: os.sched_setaffinity(0, {cpu})) if cpu is not None else None
    done = subprocess.run([sys.executable, "-c", PARTS, str(tree), str(seed)], env=env, cwd=tmp,
                          capture_output=True, text=True, check=True, preexec_fn=pre)
    return json.loads(done.stdout)


def help_cost(env: dict[str, str], cpu: int | None, tmp: Path) -> dict[str, float]:
    wall, cpu_s, rss, _ = _child([sys.executable, "-m", "bt_seek.cli", "--help"], env, cpu, tmp)
    return {"wall": wall, "cpu": cpu_s, "rss": rss / 1024}


def _med(values: list[float]) -> str:
    return f"{statistics.median(values):.3g}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("tree", nargs="?", default=str(ROOT / "trees" / "heat.yaml"))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--cpu", type=int, default=min(os.cpu_count() or 1, 2) - 1,
                    help="pin every child to this core (-1: do not pin)")
    ap.add_argument("--base", type=Path, help="another checkout of bt-seek to measure beside this one")
    ap.add_argument("--write", action="store_true", help="save the samples as docs/figures/bench_run.json")
    ap.add_argument("--engine", default="reference", choices=("reference", "c", "c-double"),
                    help="what ticks the tree (bt-seek run --engine)")
    a = ap.parse_args()
    cpu = None if a.cpu < 0 else a.cpu
    tree = Path(a.tree).resolve()
    sides = {"this": checkout_env(ROOT)}  # the checkout this script is in, whichever bt-seek is installed
    commit = commit_of(ROOT)  # before anything runs: what is measured is the code at this commit
    if a.base is not None:
        sides["base"] = checkout_env(a.base.resolve())
    reference = machine_reference()
    print(f"machine reference: {reference:.2f} s for 10M Python additions; "
          f"{os.cpu_count()} cores; Python {sys.version.split()[0]}; pinned to core {cpu}")
    results: dict[tuple[str, str], list[dict[str, float]]] = {}
    timed_parts: list[dict[str, float]] = []
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        for env in sides.values():  # the first round writes the bytecode cache; not measured
            help_cost(env, cpu, tmp)
        for _ in range(a.repeats):
            for side, env in sides.items():
                results.setdefault((side, "--help"), []).append(help_cost(env, cpu, tmp))
                for label, mode in MODES.items():
                    results.setdefault((side, label), []).append(one(side, mode, tree, a.seed, env, cpu, tmp, a.engine))
            timed_parts.append(parts(tree, a.seed, sides["this"], cpu, tmp))
    print(f"{tree.name} seed {a.seed}, {a.repeats} interleaved repeats; median (best)\n")
    print("| checkout | what | whole process: wall s | CPU s | peak MiB | real-time factor | in the loop: real-time factor |")
    print("|---|---|---|---|---|---|---|")
    for (side, label), rows in results.items():
        col = {k: [r[k] for r in rows] for k in rows[0]}
        if label == "--help":
            print(f"| {side} | `bt-seek --help` | {_med(col['wall'])} ({min(col['wall']):.3g}) | "
                  f"{_med(col['cpu'])} ({min(col['cpu']):.3g}) | {_med(col['rss'])} | | |")
            continue
        print(f"| {side} | {label} | {_med(col['wall'])} ({min(col['wall']):.3g}) | "
              f"{_med(col['cpu'])} ({min(col['cpu']):.3g}) | {_med(col['rss'])} | "
              f"{_med(col['rtf_process'])}x ({max(col['rtf_process']):.0f}x) | "
              f"{_med(col['rtf_loop'])}x ({max(col['rtf_loop']):.0f}x) |")


    if a.write:
        first = results[("this", "--no-record")][0]
        out = {"tree": rel(tree), "seed": a.seed, "repeats": a.repeats, "sim_s": first["sim_s"],
               "ticks": first["ticks"], "parts": timed_parts, "sides": {}}
        for (side, label), rows in results.items():
            out["sides"].setdefault(side, {})[label] = rows
        if a.base is not None:
            out["base_commit"] = commit_of(a.base)
        out["engine"] = a.engine
        save("bench_run" if a.engine == "reference" else f"bench_run-{a.engine}", out, reference, commit=commit)


if __name__ == "__main__":
    main()
