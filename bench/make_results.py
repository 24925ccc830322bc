"""Regenerate docs/results.md: every shipped tree on held-out seeds, the authors' simulator, the flights.

    python bench/make_results.py                       # 200 episodes per cell, 2 workers
    python bench/make_results.py --episodes 400 --workers 8

Every sweep runs named seeds: the held-out set is 10000 to 10000 + episodes - 1 (no tree or world
parameter was tuned on them), a second held-out set starts at 20000, and the tuning set is 0 to
episodes - 1 (heat.yaml was tuned on seeds 0-199, light.yaml on 0-59, ble.yaml on 0-49). Sweeps
are kept under ``--cache`` (default sweeps/results) and an interrupted run resumes. With seed data present (../shared/seed-data)
the flight and rollout comparisons are added; without it they are left out, and said so.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bt_seek.sweep import parse_grid, run_sweep  # noqa: E402
from bt_seek.sweep.statistics import cell_stats, mean_ci, median_ci, wilson  # noqa: E402

sys.path.insert(0, str(ROOT / "bench"))
from authors_sim import PAPER_TABLE2, rollout_times  # noqa: E402

T2_GRID = ["obst_threshold=" + ",".join(str(k) for k in PAPER_TABLE2)]

HELD_OUT, TUNING, FRESH = 10000, 0, 20000
# every shipped tree, on the scenario in its own file
TREES = ["heat", "light", "ble", "paper-heat", "paper-light", "authors-sim", "paper-sim",
         "baselines/heat-oracle", "baselines/heat-random-walk"]
TUNED = ["heat", "light", "ble"]
# heat.yaml and ble.yaml were retuned (on tuning seeds only) after a first look at the held-out
# seeds; what that first look showed, and the retuned trees on seeds no version was looked at with:
FIRST_LOOK = {
    "heat": ("stop_rise 4.5 (chosen on seeds 0-59)", "171/200 = 86 % (80-90 %), 17 false declarations, all at "
             "0.50-0.61 m, 12 out of battery"),
    "ble": ("3 s runs, -65 dBm (chosen on seeds 200-219)", "122/200 = 61 % (54-67 %), 22 false declarations, "
            "56 out of battery"),
}
BLE_V1 = ["run_time=2", "window=4", "stop_threshold=-63"]  # ble.yaml before this work, as overrides
NEAR_M = 0.5  # "first within": the success radius of the heat and light scenarios


class Sweeps:
    def __init__(self, cache: Path, episodes: int, workers: int) -> None:
        self.cache, self.episodes, self.workers = cache, episodes, workers

    def rows(self, tree: str, first_seed: int, grid: list[str] | None = None, overrides: list[str] | None = None,
             tag: str = "") -> list[dict]:
        kind = {HELD_OUT: "held", TUNING: "tune", FRESH: "fresh"}[first_seed]
        name = f"{tree.replace('/', '-')}{tag}-{kind}"
        print(f"sweep {name} ...", file=sys.stderr, flush=True)
        return run_sweep(str(ROOT / "trees" / f"{tree}.yaml"), self.cache / name, parse_grid(grid or []),
                         self.episodes, self.workers, 0, list(overrides or []), first_seed=first_seed)


def pct(k: int, n: int) -> str:
    lo, hi = wilson(k, n)
    return f"{k}/{n} = {k / n:.0%} ({lo:.0%}-{hi:.0%})" if n else "-"


def med(values: list[float], unit: str = "s", digits: int = 0) -> str:
    if not values:
        return "-"
    m, lo, hi = median_ci(values)
    return f"{m:.{digits}f} ({lo:.{digits}f}-{hi:.{digits}f}) {unit}".rstrip()


def num(x: float, fmt: str = ".1f") -> str:
    return "-" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)


def success(rows: list[dict]) -> str:
    k = sum(r["found"] and r["collisions"] in (0, None) for r in rows)
    lo, hi = wilson(k, len(rows))
    return f"{k / len(rows):.0%} ({lo:.0%}-{hi:.0%})"


def outcome_row(label: str, rows: list[dict]) -> str:
    s = cell_stats(rows)
    n = s["episodes"]
    found = [r for r in rows if r["found"] and r["collisions"] in (0, None)]
    clean = sum(r["collisions"] == 0 for r in rows)
    return (f"| {label} | {pct(len(found), n)} | {pct(s['false_declarations'], n)} | {pct(clean, n)} | "
            f"{s['battery']} / {s['timeouts']} | {med([r['declared_time_s'] for r in found])} | "
            f"{num(s['t_over_t_star_median'])} | {num(s['spl'], '.2f')} |")


OUTCOME_HEAD = ["| tree | success (95 % CI) | false declarations | collision-free | battery / timeout | "
                "time to declaration, median (95 % CI) | T/T* | SPL |", "|---|---|---|---|---|---|---|---|"]


# -- the logged flights on the quantities the simulation also has -----------------------------------

def flight_quantities(root: Path) -> list[dict]:
    """Per logged flight: duration, tumbles a minute, share of time avoiding, and where the source
    position can be estimated, time and path to first come within NEAR_M of it."""
    from calibration import fit
    from calibration.flight_stats import fit_heat_flights
    from calibration.seeddata import flights

    heat_fit = fit_heat_flights(root, 0.5)
    heat_sources = dict(zip(heat_fit["flights"], heat_fit["sources"]))
    out = []
    for f in flights(root):
        if f.kind == "heat" and "/controller/" not in f.name:
            continue  # temp/cf: no actions logged
        act = f.action
        if len(act) == 0:
            continue
        t0, t1 = act[0, 0], f.pos[-1, 0]
        codes, times = act[:, 1].astype(int), np.append(act[:, 0], t1)
        avoid = float(sum(times[i + 1] - times[i] for i in range(len(codes)) if codes[i] == 3))
        air = f.pos[(f.pos[:, 0] >= t0) & (f.pos[:, 3] > 0.15)]
        if f.kind == "light":
            src = fit.light_path_fit(f)[0][:2]
        else:
            src = heat_sources[f.name]
        d = np.hypot(air[:, 1] - src[0], air[:, 2] - src[1])
        steps = np.concatenate([[0.0], np.cumsum(np.hypot(np.diff(air[:, 1]), np.diff(air[:, 2])))])
        within = np.nonzero(d <= NEAR_M)[0]
        first = int(within[0]) if len(within) else None
        out.append({
            "name": f.name, "kind": f.kind, "duration_s": float(t1 - t0),
            "tumbles_per_min": float((codes == 2).sum() / ((t1 - t0) / 60)),
            "avoid_share": avoid / float(t1 - t0),
            "start_distance_m": float(d[0]),
            "first_within_time_s": float(air[first, 0] - t0) if first is not None else None,
            "first_within_path_m": float(steps[first]) if first is not None else None,
        })
    return out


def sim_quantities(rows: list[dict]) -> dict:
    """The same quantities over simulated episodes (all of them, whatever their outcome)."""
    tpm = [r["decisions"].get("tumble", 0) / (r["sim_time_s"] / 60) for r in rows if r["sim_time_s"]]
    avoid = [r["action_time_s"].get("avoid", 0.0) / r["sim_time_s"] for r in rows if r["sim_time_s"]]
    reached = [r for r in rows if r["first_within_time_s"] is not None]
    ratio = [r["first_within_path_m"] / max(r["start_distance_m"] - NEAR_M, 1e-9) for r in reached]
    return {"n": len(rows), "reached": len(reached), "tumbles_per_min": tpm, "avoid_share": avoid,
            "first_within_time_s": [r["first_within_time_s"] for r in reached], "ratio": ratio}


#: The sections of results.md their own benches write (bench/plume_table.py, bench/swarm_table.py, by hand from their
#: output): kept as they are when the rest is regenerated.
KEPT = ("## Gas plumes", "## Swarms")


def kept_sections(path: Path) -> list[str]:
    """The :data:`KEPT` sections of the results.md there is, each up to the next ``## `` heading."""
    if not path.exists():
        return []
    lines = path.read_text().splitlines()
    out: list[str] = []
    i = 0
    while i < len(lines):
        if lines[i] in KEPT:
            j = i + 1
            while j < len(lines) and not lines[j].startswith("## "):
                j += 1
            out += lines[i:j]
            i = j
        else:
            i += 1
    return out


def main() -> None:
    from calibration.seeddata import seed_dir

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=200)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--cache", type=Path, default=ROOT / "sweeps" / "results")
    args = ap.parse_args()
    sw = Sweeps(args.cache, args.episodes, args.workers)
    n = args.episodes
    root = seed_dir()

    held = {t: sw.rows(t, HELD_OUT) for t in TREES}
    fresh = {t: sw.rows(t, FRESH) for t in FIRST_LOOK}
    tuned = {t: sw.rows(t, TUNING) for t in TUNED}
    table2 = sw.rows("authors-sim", HELD_OUT, grid=T2_GRID, tag="-table2")
    ble_v1 = sw.rows("ble", HELD_OUT, overrides=BLE_V1, tag="-v1")
    lengths = {L: sw.rows("heat", HELD_OUT, overrides=[f"sensor.length={L}"], tag=f"-L{L}") for L in (0.3, 0.68)}

    t2_cells = parse_grid(T2_GRID)
    gaps = [statistics.fmean([r["declared_time_s"] for r in table2 if r["cell"] == c.index and r["found"]])
            - PAPER_TABLE2[dict(c.settings)["obst_threshold"]] for c in t2_cells]
    L = [
        "# Results: bt-seek beside the paper, like for like",
        "",
        f"Regenerate with `python bench/make_results.py --episodes {n}` (sweeps cached in `sweeps/results`).",
        f"Every cell below is {n} episodes on named seeds. **Held-out** seeds are {HELD_OUT}-{HELD_OUT + n - 1}: no",
        "tree or world parameter was chosen on them. The **tuning** seeds are "
        f"{TUNING}-{TUNING + n - 1}: `heat.yaml`'s declaration",
        "threshold was chosen on all of them, `light.yaml`'s on 0-59, `ble.yaml`'s run time and threshold on 0-49.",
        "The world's parameters were fitted to the flights, never to a tree's success. Success is a declaration within the",
        "success radius with no collision; a false declaration is one outside it. Rates carry Wilson 95 % intervals,",
        "medians a distribution-free 95 % interval, means a bootstrap one. Times are simulated seconds to the",
        "declaration over successful episodes. T* is the shortest collision-free path into the success radius at",
        "fwd_velocity (the physical limit), so T/T* is how many times slower than that a tree is; SPL weights",
        "success by shortest over flown path. The simulated drone has a 6-minute battery (`world.battery`, 360 s",
        "airborne): a run that spends it lands and ends with outcome `battery`.",
        "",
        "The world is the one fitted to the flights (docs/sensors.md): a heat sensor that leaves the ground warm and",
        "cools through a 3.8 s lag, an additive plume correlated over 4 s, another day's air each episode, and a",
        "light that flickers and wavers as the fire did. Its statistics lie inside the logged flights' range",
        "(`python -m calibration.flight_stats`, tested in tests/test_calibration.py).",
        "",
        "## Findings",
        "",
        f"- **bt-seek's trees on held-out seeds:** `heat.yaml` {success(held['heat'])} (second held-out set "
        f"{success(fresh['heat'])}), `light.yaml` {success(held['light'])}, `ble.yaml` {success(held['ble'])} "
        f"(second set {success(fresh['ble'])}). Heat sits at the 90 % mark, not clearly above it; BLE is well "
        "below it (the reason, and the better tree, under BLE below).",
        f"- **The paper's trees in the fitted world:** `paper-heat.yaml` {success(held['paper-heat'])}: its raw 30 degC "
        "maximum is never reached, so every episode flies until the battery is spent, and "
        f"{sum(r['collisions'] > 0 for r in held['paper-heat'])} of {len(held['paper-heat'])} touch an obstacle on "
        "the way (its manoeuvres are blocking, as the script's were); `paper-light.yaml` "
        f"{success(held['paper-light'])}. Neither is retuned: they are the authors' scripts.",
        f"- **The authors' simulator:** the replica's seek times match their 20 saved rollouts (KS test below), "
        f"but not Table II, which is {min(gaps):.0f}-{max(gaps):.0f} s faster than the replica at every threshold "
        "it lists.",
        f"- **The unpinned field:** moving the fire's decay length to either end of the range the flights allow "
        f"gives `heat.yaml` {success(lengths[0.3])} (L 0.3 m) and {success(lengths[0.68])} (L 0.68 m), against "
        f"{success(held['heat'])} at the shipped 0.5 m.",
        "",
        "## Every shipped tree on its own scenario, held-out seeds",
        "",
        *OUTCOME_HEAD,
    ]
    for t in TREES:
        L.append(outcome_row(f"`{t}.yaml`", held[t]))
    L += ["", f"### Retuned after a first look, and a fresh held-out set ({FRESH}-{FRESH + n - 1})", "",
          "The first held-out evaluation of two trees fell short; each was then retuned on tuning seeds only, and",
          "is reported here on the same held-out seeds (above) and on a second held-out set that no version of",
          "any tree was looked at with:", ""]
    for t, (was, saw) in FIRST_LOOK.items():
        L.append(f"- `{t}.yaml` with {was}, on seeds {HELD_OUT}-{HELD_OUT + n - 1}: {saw}.")
    L += ["", *OUTCOME_HEAD]
    for t in FIRST_LOOK:
        L.append(outcome_row(f"`{t}.yaml`, seeds {FRESH}-{FRESH + n - 1}", fresh[t]))
    L += ["", "### The tuned trees on their tuning seeds, for comparison", "", *OUTCOME_HEAD]
    for t in TUNED:
        L.append(outcome_row(f"`{t}.yaml` (tuning seeds)", tuned[t]))
    L += ["", "### BLE: before and after", "",
          "`ble.yaml` before this work (2 s runs, a 2 s moving average, -63 dBm) against the shipped one, on the",
          "same held-out seeds, both within the 6-minute battery:", "", *OUTCOME_HEAD,
          outcome_row("`ble.yaml` before (" + ", ".join(BLE_V1) + ")", ble_v1),
          outcome_row("`ble.yaml` shipped", held["ble"]), ""]
    L += ["", "### What the unpinned field parameter changes", "",
          "The flights cannot pin the fire's decay length L apart from its amplitude (docs/sensors.md). "
          "`heat.yaml` on the held-out seeds with L moved to either end of the range the fits allow:", "",
          *OUTCOME_HEAD, outcome_row("`heat.yaml`, sensor.length 0.3 m", lengths[0.3]),
          outcome_row("`heat.yaml`, sensor.length 0.5 m (shipped)", held["heat"]),
          outcome_row("`heat.yaml`, sensor.length 0.68 m", lengths[0.68]), ""]

    # -- the authors' simulator
    L += ["## The authors' simulator, in its own terms", "",
          "`trees/authors-sim.yaml` reproduces their PyGame simulator as it produced the 20 rollouts saved in the",
          "seed data (the tree file's header says how each part was measured). It is not `paper-sim.yaml`, an",
          "earlier replica that moves at Table I's 0.9 m/s and turns at 720 deg/s: its seek times matched Table II",
          "at 40 px only because two differences cancelled.", ""]
    rep = held["authors-sim"]
    rep_times = [r["declared_time_s"] for r in rep if r["found"]]
    if root is not None:
        from scipy.stats import ks_2samp

        theirs = list(rollout_times(root))
        ks = ks_2samp(rep_times, theirs)
        m1, m2 = mean_ci(rep_times), mean_ci(theirs)
        L += ["| seek time | their 20 rollouts | replica, held-out seeds |", "|---|---|---|",
              f"| declared | 20/20 | {pct(len(rep_times), len(rep))} |",
              f"| median (95 % CI) | {med(theirs, digits=1)} | {med(rep_times, digits=1)} |",
              f"| mean (95 % CI) | {m2[0]:.1f} ({m2[1]:.1f}-{m2[2]:.1f}) s | {m1[0]:.1f} ({m1[1]:.1f}-{m1[2]:.1f}) s |",
              f"| range | {min(theirs):.1f}-{max(theirs):.1f} s | {min(rep_times):.1f}-{max(rep_times):.1f} s |",
              "",
              f"Two-sample Kolmogorov-Smirnov test, replica against rollouts: D = {ks.statistic:.3f}, "
              f"p = {ks.pvalue:.2f}. " + ("The test finds no difference between the two distributions at the 5 % "
                                          "level." if ks.pvalue >= 0.05 else
                                          "The distributions differ at the 5 % level."), ""]
    else:
        L += ["(The comparison with the 20 saved rollouts needs ../shared/seed-data, absent here.)", ""]
    L += ["### Table II beside the replica", "",
          "The paper's Table II gives a mean of 10 runs per obstacle threshold, with no spread. The replica's",
          "column is the same setting on the held-out seeds.", "",
          "| obst_threshold | paper: mean of 10 | replica: mean (95 % CI) | median (95 % CI) | declared |",
          "|---|---|---|---|---|"]
    for cell in t2_cells:
        thr = dict(cell.settings)["obst_threshold"]
        rows = [r for r in table2 if r["cell"] == cell.index]
        times = [r["declared_time_s"] for r in rows if r["found"]]
        m = mean_ci(times)
        L.append(f"| {thr * 100:.0f} px ({thr:g} m) | {PAPER_TABLE2[thr]:.2f} s | {m[0]:.1f} ({m[1]:.1f}-{m[2]:.1f}) s | "
                 f"{med(times, digits=1)} | {pct(len(times), len(rows))} |")
    means = {dict(c.settings)["obst_threshold"]: mean_ci([r["declared_time_s"] for r in table2
                                                          if r["cell"] == c.index and r["found"]])
             for c in t2_cells}
    inside = [thr for thr, (m, lo, hi) in means.items() if lo <= PAPER_TABLE2[thr] <= hi]
    rising = all(a[0] < b[0] for a, b in zip(list(means.values()), list(means.values())[1:]))
    trend = ('rises with the threshold, as the paper' if rising
             else 'does not rise monotonically with the threshold, unlike the paper')
    L += ["", f"The replica's mean seek time {trend}'s "
          f"does. The paper's mean lies inside the replica's 95 % interval at "
          f"{', '.join(f'{t * 100:.0f} px' for t in inside) or 'no threshold'}. A mean of 10 runs of a distribution this "
          "wide (the rollouts' standard deviation is about 8 s) has a standard error near 2.5 s, so single "
          "cells of Table II cannot separate much; the rollouts saved at the paper's 40 px average "
          "18.3 s, not the table's 11.10 s, which suggests Table II came from a different set-up than the saved "
          "rollouts.", ""]

    # -- the flights
    L += ["## The flights beside the simulated flight scenarios", "",
          "On quantities both have. The logged flights were ended by hand and none declared, so time to the",
          f"source is taken as the time and path until the drone first came within {NEAR_M} m of it. The source's",
          "position in a flight is an estimate: for light, fitted from the readings along the path; for heat, from",
          "the pooled fit of the field along the paths (L 0.5 m), which cannot pin the fire's distance well. Sim",
          "quantities are over all held-out episodes (tumbles a minute, share of time avoiding) or over those that",
          f"came within {NEAR_M} m (time, path / (start distance - {NEAR_M} m)).", ""]
    if root is not None:
        logged = flight_quantities(root)
        L += ["| flight | duration | tumbles / min | time avoiding | start distance (est.) | "
              f"first within {NEAR_M} m | path by then |", "|---|---|---|---|---|---|---|"]
        for q in logged:
            fw = f"{q['first_within_time_s']:.0f} s" if q["first_within_time_s"] is not None else "never"
            fp = f"{q['first_within_path_m']:.1f} m" if q["first_within_path_m"] is not None else "-"
            L.append(f"| {q['name']} | {q['duration_s']:.0f} s | {q['tumbles_per_min']:.1f} | "
                     f"{q['avoid_share']:.0%} | {q['start_distance_m']:.2f} m | {fw} | {fp} |")
        L += ["", "Simulated, held-out seeds:", "",
              f"| tree | tumbles / min, median (95 % CI) | time avoiding, median | reached {NEAR_M} m | "
              "time to it, median (95 % CI) | path / straight line, median |", "|---|---|---|---|---|---|"]
        for t in ("paper-heat", "heat", "paper-light", "light"):
            s = sim_quantities(held[t])
            L.append(f"| `{t}.yaml` | {med(s['tumbles_per_min'], '', 1)} | "
                     f"{statistics.median(s['avoid_share']):.0%} | {pct(s['reached'], s['n'])} | "
                     f"{med(s['first_within_time_s'])} | "
                     f"{statistics.median(s['ratio']) if s['ratio'] else math.nan:.1f} |")
        for kind in ("heat", "light"):
            qs = [q for q in logged if q["kind"] == kind]
            k = sum(q["first_within_time_s"] is not None for q in qs)
            L.append("")
            L.append(f"Logged {kind} flights that came within {NEAR_M} m of the estimated source: {pct(k, len(qs))}; "
                     f"tumbles a minute {min(q['tumbles_per_min'] for q in qs):.1f}-"
                     f"{max(q['tumbles_per_min'] for q in qs):.1f}.")
        L.append("")
    else:
        L += ["(The flight comparison needs ../shared/seed-data, absent here.)", ""]
    from strategies import section  # the Strategies section: bench/strategies.py measures it

    L += section().splitlines() + [""]
    L += kept_sections(ROOT / "docs" / "results.md")
    L += ["## What the paper reported", "",
          "The paper reports 6/7 fires and 4/4 lights found in flight (mean seek times 1 min 13 s and 1 min 58 s),",
          "with absolute thresholds (Table I) that no logged flight reached: the operators ended those flights by",
          "hand. Its numbers are not set beside the simulated success rates above, because they are not the same",
          "quantity: a flight the operator judged successful against a declaration the drone made itself.", ""]
    out = ROOT / "docs" / "results.md"
    out.write_text("\n".join(L))
    (args.cache / "results.json").write_text(json.dumps({"episodes": n}, indent=1))
    print("\n".join(L))


if __name__ == "__main__":
    main()
