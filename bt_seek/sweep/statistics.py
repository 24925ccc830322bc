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


def cell_stats(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """What the report shows of one cell's episodes. Success is a declaration inside the radius with no collision."""
    n = len(rows)
    found = [r for r in rows if r["found"] and r["collisions"] in (0, None)]
    lo, hi = wilson(len(found), n)
    times = sorted(r["declared_time_s"] for r in found)
    q = statistics.quantiles(times, n=4) if len(times) >= 2 else [math.nan, math.nan, math.nan]
    ratio = [r["path_length_m"] / r["start_distance_m"] for r in found if r["start_distance_m"]]
    t_ratio = [r["declared_time_s"] / r["t_star_s"] for r in found if r.get("t_star_s")]
    # SPL (success weighted by path length): S * l* / max(l, l*), over every episode
    spl = [(1.0 if (r["found"] and r["collisions"] in (0, None)) else 0.0) * r["shortest_path_m"]
           / max(r["path_length_m"], r["shortest_path_m"]) for r in rows if r.get("shortest_path_m")]
    return {
        "episodes": n,
        "success": len(found) / n if n else math.nan,
        "success_lo": lo,
        "success_hi": hi,
        "false_declarations": sum(r["false_declaration"] for r in rows),
        "timeouts": sum(r["outcome"] == "timeout" for r in rows),
        "collision_free": sum(r["collisions"] == 0 for r in rows) / n if n else math.nan,
        "time_median": statistics.median(times) if times else math.nan,
        "time_q1": q[0],
        "time_q3": q[2],
        "time_mean": statistics.fmean(times) if times else math.nan,
        "path_ratio_median": statistics.median(ratio) if ratio else math.nan,
        "t_over_t_star_median": statistics.median(t_ratio) if t_ratio else math.nan,
        "spl": statistics.fmean(spl) if spl else math.nan,
    }


