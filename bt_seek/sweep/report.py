"""The sweep report: ``report.md`` and ``report.png`` in the sweep folder."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import BtSeekError
from ..files import write_atomic
from .execution import read_config, read_episodes, warn
from .statistics import cell_stats, has_value as _has, shown as _f


def write_report(out: Path) -> str:
    """report.md and the plots for a sweep folder; returns the table as text."""
    cfg = read_config(out)
    skipped: list[str] = []
    labels = {c["index"]: (", ".join(f"{k}={v}" for k, v in c["settings"]) or "(defaults)") for c in cfg["cells"]}
    rows = sorted((r for r in read_episodes(out / "episodes.jsonl", skipped).values()
                   if r["cell"] in labels and r["episode"] < cfg["episodes"]), key=lambda r: (r["cell"], r["episode"]))
    for line in skipped[:10]:
        warn(line)
    if len(skipped) > 10:
        warn(f"... and {len(skipped) - 10} more lines skipped")
    if not rows:
        raise BtSeekError(f"{out}: no finished episodes yet")
    stats = {i: cell_stats([r for r in rows if r["cell"] == i]) for i in labels}
    head = ("| cell | episodes | success (95 % CI) | collision-free | false decl. | timeouts / battery | "
            "time to source median [IQR] | mean | T/T* median | SPL | path / start distance |")
    lines = [head, "|---|---|---|---|---|---|---|---|---|---|---|"]
    for i, s in stats.items():
        times = (f"{s['time_median']:.1f} s [{_f(s['time_q1'], '.1f')}-{_f(s['time_q3'], '.1f')}]"
                 if _has(s['time_median']) else "-")
        lines.append(f"| {labels[i]} | {s['episodes']} | {s['success']:.0%} ({s['success_lo']:.0%}-{s['success_hi']:.0%}) "
                     f"| {s['collision_free']:.0%} | {s['false_declarations']} | {s['timeouts']} / {s['battery']} | "
                     f"{times} | {_f(s['time_mean'], '.1f', ' s')} | "
                     f"{_f(s['t_over_t_star_median'], '.1f')} | {_f(s['spl'], '.2f')} | {_f(s['path_ratio_median'], '.2f')} |")
    table = "\n".join(lines)
    plot = _plots(out, labels, stats, rows)
    scen = f" in scenario {cfg['scenario']}" if cfg.get("scenario") else ""
    seeds = (f"run seeds {cfg['first_seed']}-{cfg['first_seed'] + cfg['episodes'] - 1} in every cell"
             if cfg.get("first_seed") is not None else f"sweep seed {cfg['seed']}")
    engine = cfg.get("engine", "reference")
    text = (f"# Sweep of {cfg['tree']}{scen}\n\n{len(rows)} episodes on the {engine} engine, {seeds}, overrides "
            f"{cfg['overrides'] or 'none'}. Success: the source declared within the success radius with no "
            f"collision (Wilson 95 % interval). Times are simulated seconds to the declaration, over successful "
            f"episodes. T* is the shortest collision-free path into the success radius (A* on a grid, for the "
            f"drone's radius) at fwd_velocity: the physical limit. SPL weights success by shortest / flown "
            f"path.\n\n{table}\n\n![success and time to source]({plot.name})\n")
    write_atomic(out / "report.md", text)
    return table


def _plots(out: Path, labels: dict[int, str], stats: dict[int, dict[str, Any]], rows: list[dict[str, Any]]) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    idx = list(labels)
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    x = np.arange(len(idx))
    s = np.array([stats[i]["success"] for i in idx])
    err = np.clip(np.array([[stats[i]["success"] - stats[i]["success_lo"] for i in idx],
                            [stats[i]["success_hi"] - stats[i]["success"] for i in idx]]), 0.0, None)
    a.bar(x, s, yerr=err, capsize=4, color="#4c9be8")
    a.set_ylim(0, 1.05)
    a.set_ylabel("success rate (Wilson 95 %)")
    b.boxplot([[r["declared_time_s"] for r in rows if r["cell"] == i and r["found"]] or [np.nan] for i in idx],
              positions=x)
    b.set_ylabel("time to source (s, simulated)")
    for ax in (a, b):
        ax.set_xticks(x, [labels[i] for i in idx], rotation=20, fontsize=8)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    path = out / "report.png"
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp.png")
    try:  # whole or not at all, and a symbolic link in its place is replaced, never written through
        fig.savefig(tmp, dpi=90)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)
        plt.close(fig)
    return path
