"""The strategies table and the robustness table of docs/results.md: every strategy tree beside the paper's
tree and bt-seek's own, on the same held-out seeds, with intervals.

    python bench/strategies.py --write                 # 500 episodes a row, 2 workers, the batch engine
    python bench/strategies.py --episodes 1000 --workers 8 --write

Every row is a batch sweep on named seeds: the held-out set is 10000 to 10000 + episodes - 1 (no tree or
world parameter was chosen on them). Trees whose parameters were tuned (by hand or by ``bt-seek tune``)
are also run on a fresh set from 30000, which nothing was ever looked at with. The robustness table runs
the heat trees with the fire's decay length at either end of the range the flights allow (0.3 and 0.68
m) and at the shipped 0.5 m. Sweeps are kept under ``--cache`` (default sweeps/strategies); an
interrupted run resumes. With ``--write`` the figures go to docs/figures/strategies.json, and
``python bench/figures.py`` makes the tables from it.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bt_seek.sweep import parse_grid, run_sweep  # noqa: E402
from bt_seek.sweep.statistics import mean_ci, median_ci, spl_values, succeeded, wilson  # noqa: E402

sys.path.insert(0, str(ROOT / "bench"))
import figures  # noqa: E402

HELD_OUT, FRESH = 10000, 30000
#: per sensor: (tree, what it is); the paper's tree first, then bt-seek's, then the strategies
TABLE = {
    "heat": [("paper-heat", "the paper's"), ("heat", "bt-seek's run-and-tumble"),
             ("heat-tuned", "run-and-tumble, tuned"), ("heat-adaptive", "(b) run-length-adaptive"),
             ("heat-probe", "(a) heading probe"), ("heat-return", "(c) return-to-best"),
             ("heat-fit", "(e) source estimate + (c)")],
    "light": [("paper-light", "the paper's"), ("light", "bt-seek's run-and-tumble"),
              ("light-return", "(c) return-to-best"), ("light-fit", "(e) source estimate + (c)")],
    "ble": [("ble", "bt-seek's run-and-tumble"), ("ble-probe", "(a)/(d) heading probe, 3 s averages"),
            ("ble-return", "(c) return-to-best"), ("ble-fit", "(d)/(e) path-loss fit")],
}
#: trees with parameters chosen on tuning seeds: also run on the fresh set
TUNED = ["heat-tuned", "heat-adaptive", "heat-return", "heat-fit", "light-fit", "ble-fit"]
#: the unpinned world parameter: the fire's decay length (m), its ends and the shipped value
LENGTHS = [0.3, 0.5, 0.68]
ROBUST = ["heat", "heat-tuned", "heat-return", "heat-fit", "heat-probe"]


def summarise(rows: list[dict]) -> dict:
    """One row's figures, each with its interval: rates (Wilson), medians (order statistics), SPL (bootstrap)."""
    n = len(rows)
    ok = [r for r in rows if succeeded(r)]
    false = sum(bool(r["false_declaration"]) for r in rows)
    hit = sum((r["collisions"] or 0) > 0 for r in rows)
    times = [r["declared_time_s"] for r in ok]
    ratio = [r["declared_time_s"] / r["t_star_s"] for r in ok if r.get("t_star_s")]
    spl = spl_values(rows)
    return {"episodes": n, "found": len(ok), "found_ci": wilson(len(ok), n), "false": false,
            "false_ci": wilson(false, n), "collided": hit, "collided_ci": wilson(hit, n),
            "battery": sum(r["outcome"] == "battery" for r in rows),
            "time": median_ci(times) if times else None, "t_ratio": median_ci(ratio) if ratio else None,
            "spl": mean_ci(spl) if spl else None, "seeds": [rows[0]["seed"], rows[-1]["seed"]] if rows else None}


class Sweeps:
    """Cached batch sweeps of the shipped trees on named seeds."""

    def __init__(self, cache: Path, episodes: int, workers: int) -> None:
        self.cache, self.episodes, self.workers = cache, episodes, workers

    def run(self, tree: str, first_seed: int, overrides: list[str] | None = None, tag: str = "") -> dict:
        name = f"{tree.replace('/', '-')}{tag}-{first_seed}"
        t = time.perf_counter()
        rows = run_sweep(str(ROOT / "trees" / f"{tree}.yaml"), self.cache / name, parse_grid([]), self.episodes,
                         self.workers, 0, list(overrides or []), first_seed=first_seed, engine="batch")
        rows = sorted(rows, key=lambda r: r["episode"])
        print(f"{name}: {sum(map(succeeded, rows))}/{len(rows)} found ({time.perf_counter() - t:.0f} s)",
              file=sys.stderr, flush=True)
        return summarise(rows)


def main() -> None:
    """Run every row, print the tables, and with --write save them for the docs."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=500)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--cache", type=Path, default=ROOT / "sweeps" / "strategies")
    ap.add_argument("--write", action="store_true", help="save docs/figures/strategies.json")
    a = ap.parse_args()
    commit = figures.commit_of()
    s = Sweeps(a.cache, a.episodes, a.workers)
    out: dict = {"episodes": a.episodes, "held_out": HELD_OUT, "fresh": FRESH, "engine": "batch",
                 "tables": {}, "fresh_rows": {}, "robust": {}}
    for sensor, trees in TABLE.items():
        out["tables"][sensor] = [{"tree": t, "what": what, **s.run(t, HELD_OUT)} for t, what in trees]
    for t in TUNED:
        out["fresh_rows"][t] = s.run(t, FRESH)
    for t in ROBUST:
        out["robust"][t] = {str(length): s.run(t, HELD_OUT, [f"sensor.length={length}"], f"-L{length}")
                            for length in LENGTHS}
    d = {"command": "", "commit": commit, "date": "", "machine": {"reference_s": 0, "cores": 0, "python": ""},
         "results": out}
    print(render(d))
    if a.write:
        figures.save("strategies", out, commit=commit)


SECTION_HEAD = """## Strategies

The strategies of [strategies.md](strategies.md) beside the paper's trees and bt-seek's run-and-tumble,
each sensor's trees on the same seeds (the same fields, starts, obstacles and air), in the fitted world
unchanged. Regenerate with `python bench/strategies.py --write`, then `python bench/figures.py`. Every row
is a batch sweep ([sweeps.md](sweeps.md): the batch engine agrees with the reference in distribution). A
collision is an episode that touched an obstacle at least once; T/T* and the time are over the successful
episodes; SPL is over all of them. A lead counts only where the two success intervals do not overlap.
"""


def section() -> str:
    """results.md's Strategies section: the text, and the figure block made from docs/figures/strategies.json."""
    return f"{SECTION_HEAD}\n<!-- figure: strategies -->\n{figures.render('strategies')}<!-- end figure -->\n"


def _rate(k: int, n: int, ci: list[float]) -> str:
    return f"{k}/{n} = {100 * k / n:.1f}% ({100 * ci[0]:.1f}-{100 * ci[1]:.1f})" if n else "-"


def _med(m: list[float] | None, digits: int = 1, unit: str = "") -> str:
    return "-" if m is None else f"{m[0]:.{digits}f}{unit} ({m[1]:.{digits}f}-{m[2]:.{digits}f})"


HEAD = ["| tree | strategy | success (95 % CI) | false declarations | collisions | battery | "
        "time to declaration, median (95 % CI) | T/T*, median (95 % CI) | SPL, mean (95 % CI) |",
        "|---|---|---|---|---|---|---|---|---|"]


def _row(label: str, what: str, r: dict) -> str:
    n = r["episodes"]
    return (f"| {label} | {what} | {_rate(r['found'], n, r['found_ci'])} | {_rate(r['false'], n, r['false_ci'])} | "
            f"{_rate(r['collided'], n, r['collided_ci'])} | {r['battery']} | {_med(r['time'], 0, ' s')} | "
            f"{_med(r['t_ratio'])} | {_med(r['spl'], 3)} |")


def render(d: dict) -> str:
    """The tables: per sensor on the held-out seeds, the tuned trees on the fresh seeds, and the decay lengths."""
    r = d["results"]
    n, h, f = r["episodes"], r["held_out"], r["fresh"]
    lines = []
    for sensor in r["tables"]:
        lines.append(f"- {leader(d, sensor)}")
    lines.append("")
    for sensor, rows in r["tables"].items():
        lines += [f"**{sensor}**, held-out seeds {h}-{h + n - 1}, {n} episodes a row, {r['engine']} engine:", "",
                  *HEAD, *[_row(f"`{x['tree']}.yaml`", x["what"], x) for x in rows], ""]
    lines += [f"**The tuned trees on fresh seeds** {f}-{f + n - 1}, which nothing was chosen or looked at with:", "",
              *HEAD, *[_row(f"`{t}.yaml`", "fresh seeds", x) for t, x in r["fresh_rows"].items()], ""]
    lines += [f"**Robustness: the fire's decay length** (`--set sensor.length=L`, the range the flights allow), "
              f"held-out seeds {h}-{h + n - 1}:", "", *HEAD]
    for t, by_length in r["robust"].items():
        lines += [_row(f"`{t}.yaml`", f"L = {length} m", x) for length, x in by_length.items()]
    if d.get("command"):
        lines += ["", figures._provenance(d, "Batch sweeps, simulated seconds")]
    return "\n".join(lines) + "\n"


def leader(d: dict, sensor: str) -> str:
    """One sentence: the sensor's best tree by success (a tie broken by the lower median time), its lead over
    the next and over bt-seek's run-and-tumble, and whether each lead is outside the intervals."""
    rows = [x for x in d["results"]["tables"][sensor] if not x["tree"].startswith("baselines/")]
    ranked = sorted(rows, key=lambda x: (-x["found"] / x["episodes"], x["time"][0] if x["time"] else 1e9))
    top, runner = ranked[0], ranked[1]
    base = next(x for x in rows if x["what"].startswith("bt-seek's"))

    def lead(other: dict) -> str:
        gap = 100 * (top["found"] / top["episodes"] - other["found"] / other["episodes"])
        apart = top["found_ci"][0] > other["found_ci"][1]
        return (f"{gap:+.1f} points over `{other['tree']}.yaml` "
                f"({'outside the intervals' if apart else 'inside the noise: the intervals overlap'})")

    vs = [lead(runner)] + ([lead(base)] if base is not runner and base is not top else [])
    return (f"**{sensor}**: the best is `{top['tree']}.yaml` ({top['what']}), "
            f"{100 * top['found'] / top['episodes']:.1f}% found; " + "; ".join(vs) + ".")


if __name__ == "__main__":
    main()
