"""The docs' measured figures, in one place: files the benchmarks write, and the tables made from them.

    python bench/figures.py            # rewrite every figure block in README.md and docs/*.md
    python bench/figures.py --check    # list the blocks that differ from their files (exit 1 if any)

A benchmark run with ``--write`` saves what it measured, raw samples included, with how it was
measured (the command, the commit, the date, the machine reference) in ``docs/figures/NAME.json``.
A doc holds the table made from that file between two markers::

    <!-- figure: NAME -->
    ...made by this script, never typed...
    <!-- end figure -->

``tests/test_docs.py`` fails when a block differs from what its file makes, when a block names a
file that does not exist, and when a table row in one of ``GENERATED_ONLY`` stands outside a block.
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"
DOCS = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
GENERATED_ONLY = ("performance.md",)  # every table in these is a figure block
BLOCK = re.compile(r"<!-- figure: ([a-z0-9_-]+) -->\n(.*?)<!-- end figure -->", re.S)


def machine_reference() -> float:
    """Seconds for 10 million additions in a Python loop (a fixed workload; smaller is faster)."""
    t = time.perf_counter()
    s = 0
    for i in range(10_000_000):
        s += i
    return time.perf_counter() - t


def commit_of(checkout: Path = ROOT) -> str:
    """The checkout's commit, with ``+changes`` when a tracked file outside docs/ differs from it (what the docs
    hold, the figures among them, does not change what is measured)."""
    def git(*args: str) -> str:
        return subprocess.run(["git", *args], cwd=checkout, check=True, capture_output=True, text=True).stdout.strip()

    try:
        changed = git("status", "--porcelain", "--untracked-files=no", "--", ".", ":(exclude)docs")
        return git("rev-parse", "--short=7", "HEAD") + ("+changes" if changed else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def save(name: str, results: dict, reference_s: float | None = None, commit: str | None = None) -> Path:
    """Write ``docs/figures/NAME.json``: ``results`` and how they were measured (``commit``: the checkout's when
    the measuring began; by default, now). Returns the path."""
    data = {
        "command": " ".join(["python", *[rel(a) for a in sys.argv]]),
        "commit": commit or commit_of(),
        "date": datetime.date.today().isoformat(),
        "machine": {"reference_s": round(reference_s if reference_s is not None else machine_reference(), 3),
                    "cores": os.cpu_count() or 1, "python": platform.python_version()},
        "results": results,
    }
    FIGURES.mkdir(parents=True, exist_ok=True)
    path = FIGURES / f"{name}.json"
    tmp = path.with_suffix(".tmp")
    tmp.write_text(json.dumps(data, indent=1) + "\n")
    tmp.replace(path)
    print(f"wrote {path.relative_to(ROOT)}; now run python bench/figures.py")
    return path


def rel(arg: str | Path) -> str:
    """A path inside the checkout as a relative one (how commands and files are named in the docs)."""
    p = Path(arg)
    if p.is_absolute() and p.is_relative_to(ROOT):
        return str(p.relative_to(ROOT))
    return str(arg)


def _provenance(d: dict, what: str) -> str:
    m = d["machine"]
    return (f"*{what}. Measured by `{d['command']}` at commit `{d['commit']}` on {d['date']}; machine reference "
            f"{m['reference_s']:.2f} s (10 million Python additions; a recent laptop takes about 0.5 s), "
            f"{m['cores']} cores, Python {m['python']}.*")


def _med(xs: list[float]) -> float:
    return statistics.median(xs)


def _g(x: float) -> str:
    return f"{x:.3g}"


# ---------------------------------------------------------------- bench_run.py


def _run_rows(side: dict) -> list[str]:
    rows = []
    for label, samples in side.items():
        col = {k: [s[k] for s in samples] for k in samples[0]}
        wall = f"{_g(_med(col['wall']))} ({_g(min(col['wall']))})"
        cpu = f"{_g(_med(col['cpu']))} ({_g(min(col['cpu']))})"
        mib = f"{_med(col['rss']):.0f}"
        if label == "--help":
            rows.append(f"| `bt-seek --help` | {wall} | {cpu} | {mib} | | |")
            continue
        rtf_p = f"{_med(col['rtf_process']):.0f}x ({max(col['rtf_process']):.0f}x)"
        rtf_l = f"{_med(col['rtf_loop']):.0f}x ({max(col['rtf_loop']):.0f}x)"
        label = f"`{label}`" if label.startswith("--") else label
        rows.append(f"| {label} | {wall} | {cpu} | {mib} | {rtf_p} | {rtf_l} |")
    return rows


def _cpu(side: dict, label: str) -> float:
    return _med([s["cpu"] for s in side[label]])


def render_bench_run(d: dict) -> str:
    """The single-run table (this checkout, and the base beside it when one was measured) and where the time goes."""
    r = d["results"]
    head = ("| what | whole process: wall s | CPU s | peak MiB | real-time factor | in the loop |\n"
            "|---|---|---|---|---|---|\n")
    out = [_provenance(d, f"`{r['tree']}` seed {r['seed']} ({r['sim_s']:.1f} s simulated, {r['ticks']} ticks), "
                          f"{r['repeats']} interleaved repeats, each child pinned to one core; median (best)"), "",
           head + "\n".join(_run_rows(r["sides"]["this"]))]
    if "base" in r["sides"]:
        base = r["sides"]["base"]
        out += ["", f"The same commands at `{r['base_commit']}`, interleaved with the rows above:", "",
                head + "\n".join(_run_rows(base)), ""]
        changes = [f"{label if not label.startswith('--') else f'`{label}`'} "
                   f"{100 * (_cpu(r['sides']['this'], label) / _cpu(base, label) - 1):+.0f} %" for label in base]
        out.append("Median CPU time against it: " + ", ".join(changes) + ".")
    this = r["sides"]["this"]
    loop_s = r["sim_s"] / _med([s["rtf_loop"] for s in this["--no-record"]])
    parts = {k: _med([p[k] for p in r["parts"]]) for k in r["parts"][0]}
    rest = parts["loop_us"] - parts["tree_us"] - parts["world_us"]
    out += ["", "Where a plain run's CPU time goes (differences of the medians above):", "",
            f"- the Rerun recording (plain minus `--no-rrd`): {_cpu(this, 'plain (csv + rrd + png)') - _cpu(this, '--no-rrd'):.2f} s;",
            f"- the record and summary.png (`--no-rrd` minus `--no-record`): {_cpu(this, '--no-rrd') - _cpu(this, '--no-record'):.2f} s;",
            f"- the loop: {loop_s:.2f} s for {r['ticks']} ticks, {loop_s / r['ticks'] * 1e6:.0f} us a tick. Timed around the "
            f"calls in a separate run ({parts['loop_us']:.0f} us a tick in that run, timing included): "
            f"{parts['tree_us']:.0f} us in the py_trees tick with the behaviours, "
            f"{parts['world_us']:.0f} us in `world.advance` (five 50 Hz physics steps, the range beams at 10 Hz, the "
            f"sensor), {rest:.0f} us in the runner's perception, observers and bookkeeping;",
            f"- start-up and the rest (`--no-record` minus the loop): {_cpu(this, '--no-record') - loop_s:.2f} s.", ""]
    return "\n".join(out)


# ---------------------------------------------------------------- bench_sweep.py


def render_bench_sweep(d: dict) -> str:
    """The whole-process sweep table and the projection to 1000 episodes."""
    r = d["results"]
    n = r["episodes"]
    out = [_provenance(d, f"`bt-seek sweep {r['tree']} --episodes {n} --first-seed 0 --engine reference` (seeds 0-"
                          f"{n - 1}), the whole command, median of {r['repeats']} interleaved (best)"), "",
           "| checkout | workers | seconds | episodes/s |", "|---|---|---|---|"]
    for t in r["times"]:
        med = _med(t["seconds"])
        who = "this" if t["side"] == "this" else f"`{r['base_commit']}`"
        out.append(f"| {who} | {t['workers']} | {med:.1f} ({min(t['seconds']):.1f}) | {n / med:.2f} "
                   f"({n / min(t['seconds']):.2f}) |")
    two = [t for t in r["times"] if t["side"] == "this" and t["workers"] == 2][0]
    one = [t for t in r["times"] if t["side"] == "this" and t["workers"] == 1][0]
    out += ["", f"Every row produced the same episodes: {'yes' if r['identical'] else '**no**'}. At the median rate, "
                f"1000 such episodes on 2 workers take about {1000 / n * _med(two['seconds']) / 60:.1f} minutes; "
                f"2 workers run {_med(one['seconds']) / _med(two['seconds']):.2f}x as fast as 1.", ""]
    return "\n".join(out)


# ---------------------------------------------------------------- bench_crazyflie.py


def render_bench_crazyflie(d: dict) -> str:
    """Tick-to-setpoint latency and the sustained tick rate over loopback."""
    r = d["results"]
    out = [_provenance(d, f"the real cflib against a `bt-seek cfsim` peer in its own process over "
                          f"udp://127.0.0.1, {r['seconds']:g} s per rate"), "",
           "| tick Hz | setpoints arrived | latency median ms | p99 ms | max ms |", "|---|---|---|---|---|"]
    for x in r["latency"]:
        out.append(f"| {x['rate']:g} | {x['n']}/{x['sent']} | {x['median_ms']:.2f} | {x['p99_ms']:.2f} | "
                   f"{x['max_ms']:.2f} |")
    out += ["", "The heat tree through the Runner against the peer (wall clock):", "",
            "| tick Hz | ticks | achieved Hz | late p99 ms | CPU us/tick |", "|---|---|---|---|---|"]
    for x in r["sustained"]:
        out.append(f"| {x['rate']:g} | {x['ticks']} | {x['achieved_hz']:.1f} | {x['late_p99_ms']:.2f} | "
                   f"{x['cpu_us_per_tick']:.0f} |")
    return "\n".join(out) + "\n"


# ---------------------------------------------------------------- replay_agreement.py

REPLAYS = [  # (file, what the rows are)
    ("replay-paper", "`trees/paper-*.yaml` with `trees/paper-flights/`"),
    ("replay-variant", "bt-seek's `trees/heat.yaml`, `trees/light.yaml`"),
    ("replay-signal-improved", "the paper trees with `SignalImproved` in place of `RawAboveMean` (the "
                               "filtered-versus-previous rule)"),
    ("replay-free", "the paper trees, free-running (`--mode free`: the tree's own clock and tumble draws)"),
]


def _agreement(r: dict) -> tuple[int, int, dict[str, tuple[int, int]]]:
    total = sum(f["decisions"] for f in r["flights"])
    agree = sum(f["agree"] for f in r["flights"])
    by_kind = {}
    for kind in ("run", "tumble", "avoid"):
        row = r["confusion"].get(kind, {})
        by_kind[kind] = (row.get(kind, 0), sum(row.values()))
    return agree, total, by_kind


def render_replay(_d: dict) -> str:
    """The agreement of each tree set with the seven logged flights, decision by decision."""
    files = {name: load(name) for name, _ in REPLAYS}
    first = files["replay-paper"]
    _, total, kinds = _agreement(first["results"])
    out = [_provenance(first, "The seven logged flights in ../shared/seed-data; one file per row, "
                              "docs/figures/replay-*.json"), "",
           f"| trees | decisions agreeing ({total} logged: " + ", ".join(f"{n} {k}" for k, (_, n) in kinds.items())
           + ") | per flight | command |", "|---|---|---|---|"]
    for name, label in REPLAYS:
        d = files[name]
        agree, n, by_kind = _agreement(d["results"])
        kinds_text = ", ".join(f"{a}/{m} {k}s" for k, (a, m) in by_kind.items())
        flights = ", ".join(f"{f['agree']}/{f['decisions']}" for f in d["results"]["flights"])
        out.append(f"| {label} | **{agree} ({100 * agree / n:.1f} %)**: {kinds_text} | {flights} | `{d['command']}` |")
    names = ", ".join(f["label"] for f in first["results"]["flights"])
    out += ["", f"Per flight, in the order {names}.", ""]
    return "\n".join(out)


# ---------------------------------------------------------------- clutter_cover.py


def render_clutter_cover(d: dict) -> str:
    """The floor share the clutter scenarios' obstacles cover: one line, for the scenario table."""
    r = d["results"]
    parts = []
    for name, shares in r["scenarios"].items():
        parts.append(f"{100 * _med(shares):.1f} % for `{name}` ({100 * min(shares):.1f}-{100 * max(shares):.1f})")
    return (f"The share of the floor the obstacles actually cover, median (range) over seeds "
            f"{r['seeds'][0]}-{r['seeds'][1]}: " + ", ".join(parts) + f" (`{d['command']}`, commit "
            f"`{d['commit']}`).\n")


# ---------------------------------------------------------------- bench_groot2.py


def render_groot2_cost(d: dict) -> str:
    """What a Groot2 server nobody connects to costs a run, in one sentence."""
    r = d["results"]
    served, plain = _med(r["served"]), _med(r["plain"])
    noise = max(r["plain"]) - min(r["plain"])
    verdict = ("within the spread of the runs without it" if abs(served - plain) <= noise else
               "more than the spread of the runs without it")
    return (f"With the whole process measured (`{d['command']}`: `bt-seek run trees/heat.yaml --no-record -q`, "
            f"{r['repeats']} interleaved pairs pinned to one core, commit `{d['commit']}`, machine reference "
            f"{d['machine']['reference_s']:.2f} s), the median CPU time was {served:.2f} s with `--groot2` and "
            f"{plain:.2f} s without, a difference of {served - plain:+.2f} s: {verdict} "
            f"({min(r['plain']):.2f}-{max(r['plain']):.2f} s).\n")


# ---------------------------------------------------------------- batch_agreement.py


def render_batch_agreement(d: dict) -> str:
    """Both engines' sweep times and memory, and how their episodes agree in distribution."""
    r = d["results"]
    n, first = r["episodes"], r["first_seed"]
    reps = r.get("repeats", 1)
    sets = "".join(f" --set {x}" for x in r.get("sets", []))
    out = [_provenance(d, f"`bt-seek sweep {r['tree']} --episodes {n} --first-seed {first}{sets}` (seeds {first}-"
                          f"{first + n - 1}), the whole command: "
                          + (f"the batch engine {reps} times on each worker count, interleaved, median (best)"
                             if reps > 1 else "each engine once on each worker count")), "",
           "| engine | workers | seconds | episodes/s |", "|---|---|---|---|"]
    settings: dict[tuple[str, int], list[float]] = {}
    for run in r["runs"]:
        settings.setdefault((run["engine"], run["workers"]), []).append(run["seconds"])
    for (engine, workers), ts in settings.items():
        med = _med(ts)
        best = f" ({min(ts):.1f})" if len(ts) > 1 else ""
        rate = f" ({n / min(ts):.1f})" if len(ts) > 1 else ""
        out.append(f"| {engine} | {workers} | {med:.1f}{best} | {n / med:.1f}{rate} |")
    one = next(x for x in r["runs"] if x["engine"] == "batch" and x["workers"] == 1)
    out += ["", f"Peak memory of the 1-worker batch sweep (all {n} episodes in one batch): "
                f"{one['peak_mib_so_far']:.0f} MiB. Each engine gave the same episodes on every worker count: "
                f"{'yes' if r['same_on_every_worker_count'] else '**no**'}.", "",
            "| engine | found (95 % interval) | time to the source, median (95 % interval) | collision-free "
            "| false declarations | battery ran out |", "|---|---|---|---|---|---|"]
    for name in ("batch", "reference"):
        s = r["stats"][name]
        lo, hi = s["wilson"]
        med, mlo, mhi = s["median_time"]
        out.append(f"| {name} | {s['found']}/{s['episodes']} ({lo:.1%}-{hi:.1%}) | {med:.1f} s ({mlo:.1f}-{mhi:.1f}) "
                   f"| {s['collision_free']} | {s['false_declarations']} | {s['battery']} |")
    ks = r["stats"]["ks"]
    out += ["", f"Two-sample Kolmogorov-Smirnov test on the times to the source of the episodes each engine found: "
                f"D = {ks['statistic']:.3f}, p = {ks['p']:.3f}.", ""]
    return "\n".join(out)


# ---------------------------------------------------------------- swarm_speed.py

def render_swarm_speed(d: dict) -> str:
    """The batch engine's swarm against one drone: whole sweep commands, episodes a second."""
    r = d["results"]
    n, first = r["episodes"], r["first_seed"]
    sets = "".join(f" --set {x}" for x in r.get("sets", []))
    out = [_provenance(d, f"`bt-seek sweep {r['tree']} --engine batch --episodes {n} --first-seed {first}{sets} "
                          f"--set scenario.drones=N`, the whole command, {r['repeats']} runs of each setting, "
                          "interleaved, median (best)"), "",
           "| drones | workers | seconds | episodes/s | drone-seconds simulated a second (median) | "
           "episodes/s against one drone's (median) |", "|---|---|---|---|---|---|"]
    runs = {(x["drones"], x["workers"]): x for x in r["runs"]}
    for (k, w), x in sorted(runs.items()):
        med, one = _med(x["seconds"]), _med(runs[(min(d for d, _ in runs), w)]["seconds"])
        out.append(f"| {k} | {w} | {med:.1f} ({min(x['seconds']):.1f}) | {n / med:.1f} ({n / min(x['seconds']):.1f}) "
                   f"| {x['simulated_drone_s'] / med:,.0f} | {one / med:.2f} |")
    return "\n".join(out + [""])


# ---------------------------------------------------------------- onboard.py

def render_onboard(d: dict) -> str:
    """The trees' C on the microcontrollers: flash, RAM, stack, instructions per tick and per decision."""
    r = d["results"]
    out = [_provenance(d, f"arm-none-eabi-gcc {r['compiler']} -Os; instructions counted on unicorn's Cortex-M4 over "
                          f"the inputs of held-out seed {r['seed']}'s reference episode, tick by tick; CPU: one "
                          f"instruction a cycle at {r['cpu_hz'] / 1e6:g} MHz"), "",
           "| tree | target | flash B (linked) | RAM B (linked) | largest frame B | stack B | instructions per tick: "
           "mean, max | per decision: mean, max | ticks, decisions | rate | CPU |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for x in r["rows"]:
        out.append(f"| {x['tree']} | {x['target']} | {x['flash_objects']:,} ({x['flash_linked']:,}) | "
                   f"{x['ram_objects']:,} ({x['ram_linked']:,}) | {x['max_frame']} | {x['stack_measured']} | "
                   f"{x['instr_mean']:,.0f}, {x['instr_max']:,} | {x['decision_mean']:,.0f}, {x['decision_max']:,} | "
                   f"{x['ticks']:,}, {x['decisions']} | {x['tick_hz']:g} Hz | {100 * x['cpu_share']:.3f} % |")
    return "\n".join(out) + "\n"


RENDER: dict[str, Callable[[dict], str]] = {
    **{f"batch_agreement{suffix}": render_batch_agreement  # one per seed set or tree
       for suffix in ("", "_11000", "_light", "_ble", "_paper-sim", "_random_walk", "_swarm3", "_swarm_heat")},
    "bench_run": render_bench_run,
    "bench_sweep": render_bench_sweep,
    "bench_crazyflie": render_bench_crazyflie,
    "replay": render_replay,
    "clutter_cover": render_clutter_cover,
    "groot2_cost": render_groot2_cost,
    "onboard": render_onboard,
    "swarm_speed": render_swarm_speed,
    "swarm_speed_shared": render_swarm_speed,
    "strategies": lambda d: _strategies().render(d),
}
FILE_OF = {"replay": "replay-paper"}  # a figure made from several files names its first


def _strategies():  # bench/strategies.py renders its own tables (it imports this module)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import strategies

    return strategies


def load(name: str) -> dict:
    """The saved file ``docs/figures/NAME.json``; SystemExit naming it when it is missing or unreadable."""
    path = FIGURES / f"{name}.json"
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise SystemExit(f"{rel(path)}: cannot read the figure file ({e.__class__.__name__}: {e}); run the "
                         f"benchmark that writes it with --write") from None


def render(name: str) -> str:
    """The text of the block ``<!-- figure: NAME -->``, made from its file."""
    if name not in RENDER:
        raise SystemExit(f"unknown figure {name!r}; valid: {', '.join(sorted(RENDER))}")
    return RENDER[name](load(FILE_OF.get(name, name)))


def problems(docs: list[Path] | None = None) -> list[str]:
    """One line per block that differs from its file, and per table row outside a block in GENERATED_ONLY."""
    out = []
    for doc in docs or DOCS:
        text = doc.read_text()
        for m in BLOCK.finditer(text):
            line = text.count("\n", 0, m.start()) + 1
            try:
                want = render(m.group(1))
            except SystemExit as e:
                out.append(f"{doc.name}:{line}: {e}")
                continue
            if m.group(2) != want:
                out.append(f"{doc.name}:{line}: figure {m.group(1)!r} differs from docs/figures "
                           f"(run python bench/figures.py)")
        if doc.name in GENERATED_ONLY:
            outside = BLOCK.sub(lambda m: "\n" * m.group(0).count("\n"), text)
            for i, row in enumerate(outside.splitlines(), 1):
                if row.startswith("|"):
                    out.append(f"{doc.name}:{i}: a table outside a figure block: figures here come from "
                               f"docs/figures, never typed")
    return out


def rewrite(docs: list[Path] | None = None) -> list[Path]:
    """Rewrite every block from its file; the docs that changed."""
    changed = []
    for doc in docs or DOCS:
        text = doc.read_text()
        new = BLOCK.sub(lambda m: f"<!-- figure: {m.group(1)} -->\n{render(m.group(1))}<!-- end figure -->", text)
        if new != text:
            doc.write_text(new)
            changed.append(doc)
    return changed


def main() -> None:
    """Rewrite the blocks, or with --check list the stale ones."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="change nothing; exit 1 if a block is stale")
    a = ap.parse_args()
    if a.check:
        found = problems()
        print("\n".join(found) or "every figure block matches its file")
        sys.exit(1 if found else 0)
    for doc in rewrite():
        print(f"rewrote {doc.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
