"""Sweep statistics: success with Wilson intervals, times to the source, T/T* and SPL per cell."""

from __future__ import annotations

import math
import statistics
from typing import Any


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of ``k`` successes in ``n`` trials (95 % for z = 1.96), clamped to hold k/n."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, min(p, centre - half)), min(1.0, max(p, centre + half))


def median_ci(values: list[float], z: float = 1.96) -> tuple[float, float, float]:
    """The median and a distribution-free 95 % interval for it (binomial order statistics, normal
    approximation): (median, low, high). NaNs for no values; the whole range for very few."""
    v = sorted(values)
    n = len(v)
    if n == 0:
        return math.nan, math.nan, math.nan
    half = z * math.sqrt(n) / 2
    lo, hi = max(0, math.floor(n / 2 - half)), min(n - 1, math.ceil(n / 2 + half) - 1)
    return statistics.median(v), v[lo], v[hi]


def mean_ci(values: list[float], resamples: int = 2000, seed: int = 0) -> tuple[float, float, float]:
    """The mean and a 95 % percentile-bootstrap interval for it (seeded, so reproducible)."""
    import numpy as np

    v = np.asarray(values, dtype=float)
    if len(v) == 0:
        return math.nan, math.nan, math.nan
    means = np.random.default_rng(seed).choice(v, size=(resamples, len(v))).mean(axis=1)
    return float(v.mean()), float(np.percentile(means, 2.5)), float(np.percentile(means, 97.5))


def succeeded(r: dict[str, Any]) -> bool:
    """An episode's success: the source declared inside the radius, with no collision."""
    return bool(r["found"]) and r["collisions"] in (0, None)


def finder(r: dict[str, Any]) -> dict[str, Any]:
    """Who an episode's SPL is of: the episode itself for one drone; for a swarm (its ``team``), the drone that
    declared first (a tie: the lowest), or drone 0 when none did."""
    team = r.get("team")
    if not team:
        return r
    declared = [m for m in team if m.get("declared_time_s") is not None]
    return min(declared, key=lambda m: (m["declared_time_s"], m["drone"])) if declared else team[0]


def spl_values(rows: list[dict[str, Any]]) -> list[float]:
    """SPL (success weighted by path length), S * l* / max(l, l*), of every episode that has a shortest path. A
    swarm's is its finder's (:func:`finder`): the declaring drone's path over its own shortest, as
    ``bench/swarm_table.py``'s "finder's path"; the team's summed path over drone 0's shortest meant nothing."""
    out = []
    for r in rows:
        f = finder(r)
        if f.get("shortest_path_m"):
            out.append((1.0 if succeeded(r) else 0.0) * f["shortest_path_m"] / max(f["path_length_m"], f["shortest_path_m"]))
    return out


def cell_stats(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """What the report shows of one cell's episodes. Success is a declaration inside the radius with no collision."""
    n = len(rows)
    found = [r for r in rows if succeeded(r)]
    lo, hi = wilson(len(found), n)
    times = sorted(r["declared_time_s"] for r in found)
    q = statistics.quantiles(times, n=4) if len(times) >= 2 else [math.nan, math.nan, math.nan]
    ratio = [r["path_length_m"] / r["start_distance_m"] for r in found if r["start_distance_m"]]
    t_ratio = [r["declared_time_s"] / r["t_star_s"] for r in found if r.get("t_star_s")]
    spl = spl_values(rows)
    return {
        "episodes": n,
        "success": len(found) / n if n else math.nan,
        "success_lo": lo,
        "success_hi": hi,
        "false_declarations": sum(r["false_declaration"] for r in rows),
        "timeouts": sum(r["outcome"] == "timeout" for r in rows),
        "battery": sum(r["outcome"] == "battery" for r in rows),
        "collision_free": sum(r["collisions"] == 0 for r in rows) / n if n else math.nan,
        "time_median": statistics.median(times) if times else math.nan,
        "time_q1": q[0],
        "time_q3": q[2],
        "time_mean": statistics.fmean(times) if times else math.nan,
        "path_ratio_median": statistics.median(ratio) if ratio else math.nan,
        "t_over_t_star_median": statistics.median(t_ratio) if t_ratio else math.nan,
        "spl": statistics.fmean(spl) if spl else math.nan,
    }


def has_value(value: Any) -> bool:
    """A figure that has a value: a finite number (not the NaN a statistic of no episodes is)."""
    return isinstance(value, (int, float)) and math.isfinite(value)


def shown(value: Any, spec: str, unit: str = "") -> str:
    """``value`` formatted with ``spec`` (and ``unit``), or ``-`` where there is none (no success, no T*): a
    report never says nan."""
    return f"{value:{spec}}{unit}" if has_value(value) else "-"
