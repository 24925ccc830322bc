"""Monte-Carlo sweeps: many seeded episodes of a tree over a grid of parameters.

Every episode is independent and seeded from (sweep seed, cell, episode) alone, so the numbers
are the same whatever the worker count. Finished episodes are appended to ``episodes.jsonl`` as
they arrive, one whole line each, so an interrupted sweep keeps them and resumes where it
stopped.
"""

from __future__ import annotations

import itertools
import json
import math
import os
import statistics
import time
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .errors import BtSeekError
from .record import write_atomic
from .treefile import build_tree, load_tree_file, parse_override

EPISODE_KEYS = ("found", "outcome", "false_declaration", "declared_time_s", "sim_time_s", "ticks",
                "path_length_m", "collisions", "start_distance_m", "final_distance_m")


@dataclass(frozen=True)
class Cell:
    index: int
    settings: tuple[tuple[str, Any], ...]

    @property
    def label(self) -> str:
        return ", ".join(f"{k}={v}" for k, v in self.settings) or "(defaults)"


def parse_grid(items: list[str]) -> list[Cell]:
    """``--grid key=v1,v2`` options as the cells of their cartesian product, in a stable order."""
    axes: list[tuple[str, list[Any]]] = []
    for item in items:
        key, _, raw = item.partition("=")
        if not key or not raw:
            raise BtSeekError(f"--grid {item!r}: expected key=value1,value2,...")
        values = [parse_override(f"{key}={v}")[1] for v in raw.split(",")]
        axes.append((key.strip(), values))
    keys = [k for k, _ in axes]
    if len(set(keys)) != len(keys):
        raise BtSeekError(f"--grid names a key twice: {keys}")
    return [Cell(i, tuple(zip(keys, combo))) for i, combo in
            enumerate(itertools.product(*(v for _, v in axes)))]


def episode_seed(sweep_seed: int, cell: int, episode: int) -> int:
    """A run seed that depends only on (sweep seed, cell, episode)."""
    ss = np.random.SeedSequence(sweep_seed, spawn_key=(cell, episode))
    return int(ss.generate_state(1, dtype=np.uint64)[0] >> 1)


def _overrides(cell: Cell, extra: list[str]) -> list[str]:
    return list(extra) + [f"{k}={json.dumps(v) if not isinstance(v, str) else v}" for k, v in cell.settings]


def check_cells(tree: str, cells: list[Cell], extra: list[str], scenario: str | None = None) -> None:
    """Build every cell's tree once, so a bad key or value fails before any episode runs."""
    from .registry import registry
    from .runner import make_sensor

    for cell in cells:
        try:
            tf = load_tree_file(tree, overrides=_overrides(cell, extra), scenario=scenario)
            build_tree(tf, registry())
            make_sensor(tf, registry())
        except BtSeekError as exc:
            raise BtSeekError(f"--grid cell {cell.label}: {exc}") from None


def run_episode(tree: str, cell: Cell, episode: int, sweep_seed: int, extra: list[str],
                scenario: str | None = None) -> dict[str, Any]:
    """One episode, with no record; what the report needs of its summary."""
    from .runner import Runner

    from .metrics import shortest_path_length

    seed = episode_seed(sweep_seed, cell.index, episode)
    tf = load_tree_file(tree, overrides=_overrides(cell, extra), seed=seed, scenario=scenario)
    runner = Runner(tf, record_dir=None)
    summary = runner.run(catch_sigint=False).summary  # Ctrl-C stops the sweep, not one episode
    shortest = shortest_path_length(runner.world.static_scene())
    speed = next((n.p.fwd_velocity for n in runner.built.root.iterate() if type(n).__name__ == "Run"), None)
    t_star = shortest / speed if shortest is not None and speed else None
    return {"cell": cell.index, "episode": episode, "seed": seed, **{k: summary[k] for k in EPISODE_KEYS},
            "shortest_path_m": shortest, "t_star_s": t_star}


def _done(path: Path) -> dict[tuple[int, int], dict[str, Any]]:
    done: dict[tuple[int, int], dict[str, Any]] = {}
    if path.exists():
        for line in path.read_text().splitlines():
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue  # a line cut by a crash: that episode runs again
            done[(row["cell"], row["episode"])] = row
    return done


def run_sweep(tree: str, out: Path, cells: list[Cell], episodes: int, workers: int, sweep_seed: int,
              extra: list[str], progress: Callable[[int, int, float], None] | None = None,
              scenario: str | None = None, backend: str = "local", address: str | None = None) -> list[dict[str, Any]]:
    """Run (or resume) a sweep into ``out``; returns every episode's result, sorted.

    ``backend`` is ``local`` (a process pool of ``workers``) or ``ray`` (Ray tasks on the cluster at
    ``address``, or on a local Ray of ``workers`` CPUs bound to 127.0.0.1 when ``address`` is None).
    Either way each episode is the same pure function of (tree, cell, episode, sweep seed).
    """
    ray_session = RaySession(address, workers) if backend == "ray" else None  # fails before anything is written
    try:
        return _run_sweep(tree, out, cells, episodes, workers, sweep_seed, extra, progress, scenario, ray_session)
    finally:
        if ray_session is not None:
            ray_session.close()


def _run_sweep(tree: str, out: Path, cells: list[Cell], episodes: int, workers: int, sweep_seed: int,
               extra: list[str], progress: Callable[[int, int, float], None] | None, scenario: str | None,
               ray_session: "RaySession | None") -> list[dict[str, Any]]:
    out.mkdir(parents=True, exist_ok=True)
    config = {"tree": tree, "scenario": scenario, "episodes": episodes, "seed": sweep_seed, "overrides": extra,
              "cells": [{"index": c.index, "settings": [list(kv) for kv in c.settings]} for c in cells]}
    cfg_path = out / "sweep.json"
    if cfg_path.exists():
        old = json.loads(cfg_path.read_text())
        same = {k: old.get(k) for k in ("tree", "scenario", "seed", "overrides", "cells")} == \
            {k: config[k] for k in ("tree", "scenario", "seed", "overrides", "cells")}
        if not same:
            raise BtSeekError(f"{out}: holds a different sweep (tree, seed, overrides or grid); use another --out")
        config["episodes"] = max(episodes, old.get("episodes", 0))
    write_atomic(cfg_path, json.dumps(config, indent=2) + "\n")
    results_path = out / "episodes.jsonl"
    if results_path.exists():  # drop a line a crash cut short, so new lines start clean
        text = results_path.read_text(encoding="utf-8")
        if text and not text.endswith("\n"):
            write_atomic(results_path, text[: text.rfind("\n") + 1])
    done = _done(results_path)
    todo = [(c, e) for c in cells for e in range(episodes) if (c.index, e) not in done]
    total, finished = len(todo), 0
    t0 = time.perf_counter()  # progress and ETA only
    with results_path.open("a", encoding="utf-8", buffering=1) as sink:
        def keep(row: dict[str, Any]) -> None:
            nonlocal finished
            sink.write(json.dumps(row) + "\n")
            done[(row["cell"], row["episode"])] = row
            finished += 1
            if progress is not None:
                progress(finished, total, time.perf_counter() - t0)

        if ray_session is not None:
            absolute = str(Path(tree).resolve())  # Ray workers need not share the driver's working directory
            for row in ray_session.map(run_episode, [(absolute, c, e, sweep_seed, extra, scenario) for c, e in todo]):
                keep(row)
        elif workers <= 1:
            for c, e in todo:
                keep(run_episode(tree, c, e, sweep_seed, extra, scenario))
        else:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                futures = [pool.submit(run_episode, tree, c, e, sweep_seed, extra, scenario) for c, e in todo]
                for f in as_completed(futures):
                    keep(f.result())
    return sorted((r for (ci, e), r in done.items() if e < episodes and ci < len(cells)),
                  key=lambda r: (r["cell"], r["episode"]))


# -- Ray ---------------------------------------------------------------------------------------------

class RaySession:
    """A connection to a Ray cluster (``address``: ``auto``, ``host:port`` or ``ray://host:port``), or a
    local Ray of ``cpus`` CPUs when ``address`` is None.

    A local Ray is bound to 127.0.0.1 with no dashboard and no usage statistics. An address is
    checked with a plain TCP connect (bounded) before Ray is asked, because ``ray.init`` waits a long
    time for an address that does not answer.
    """

    CONNECT_TIMEOUT = 5.0

    def __init__(self, address: str | None, cpus: int) -> None:
        import os

        os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
        try:
            import ray
        except ImportError:
            raise BtSeekError("--backend ray needs Ray: pip install 'bt-seek[ray]'") from None
        self.ray = ray
        self.local = address is None
        if address is not None:
            address = self._resolve(address)
            self._reachable(address)
            self._init(address=address, log_to_driver=False)
        else:
            self._init(num_cpus=cpus, include_dashboard=False, _node_ip_address="127.0.0.1", log_to_driver=False,
                       configure_logging=False)

    @staticmethod
    def _resolve(address: str) -> str:
        import os

        if address != "auto":
            return address
        found = os.environ.get("RAY_ADDRESS")
        current = Path(os.environ.get("TMPDIR", "/tmp")) / "ray" / "ray_current_cluster"
        if not found and current.exists():
            found = current.read_text().strip()
        if not found:
            raise BtSeekError("--address auto: no running Ray cluster found (RAY_ADDRESS is unset and there is no "
                              f"{current}); start one with 'ray start --head', or leave out --address for a local Ray")
        return found

    def _reachable(self, address: str) -> None:
        import socket

        hostport = address.split("://", 1)[-1]
        host, _, port = hostport.rpartition(":")
        if not host or not port.isdigit():
            raise BtSeekError(f"--address {address}: expected host:port, ray://host:port or auto")
        try:
            with socket.create_connection((host.strip("[]"), int(port)), timeout=self.CONNECT_TIMEOUT):
                pass
        except OSError as exc:
            why = "timed out" if isinstance(exc, TimeoutError) else (exc.strerror or str(exc))
            raise BtSeekError(f"--address {address}: no Ray cluster answers there ({why})") from None

    def _init(self, **kwargs: Any) -> None:
        # in the main thread: Ray installs signal handlers, and started from another thread a local Ray's
        # workers never reach its GCS; an address has passed the TCP check above, so this does not hang
        where = kwargs.get("address", "a local Ray")
        try:
            self.ray.init(**kwargs)
        except Exception as exc:  # noqa: BLE001 - Ray raises several kinds; each becomes one line
            raise BtSeekError(f"--backend ray: cannot start or reach {where}: "
                              f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}") from None

    def map(self, fn: Callable[..., dict[str, Any]], calls: list[tuple[Any, ...]]) -> Any:
        """Yield ``fn(*args)`` for every call as each finishes, keeping a bounded number in flight."""
        ray = self.ray
        remote = ray.remote(fn)
        window = max(4, 4 * int(ray.cluster_resources().get("CPU", 1)))
        pending: list[Any] = []
        queue = list(calls)
        while queue or pending:
            while queue and len(pending) < window:
                pending.append(remote.remote(*queue.pop(0)))
            ready, pending = ray.wait(pending, num_returns=1)
            for ref in ready:
                yield ray.get(ref)

    def close(self) -> None:
        if self.ray.is_initialized():
            self.ray.shutdown()


# -- statistics -----------------------------------------------------------------------------------

def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    if n == 0:
        return 0.0, 1.0
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, min(p, centre - half)), min(1.0, max(p, centre + half))


def cell_stats(rows: list[dict[str, Any]]) -> dict[str, Any]:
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


def write_report(out: Path) -> str:
    """report.md and the plots for a sweep folder; returns the table as text."""
    cfg = json.loads((out / "sweep.json").read_text())
    rows = sorted(_done(out / "episodes.jsonl").values(), key=lambda r: (r["cell"], r["episode"]))
    if not rows:
        raise BtSeekError(f"{out}: no finished episodes yet")
    labels = {c["index"]: (", ".join(f"{k}={v}" for k, v in c["settings"]) or "(defaults)") for c in cfg["cells"]}
    stats = {i: cell_stats([r for r in rows if r["cell"] == i]) for i in labels}
    head = ("| cell | episodes | success (95 % CI) | collision-free | false decl. | timeouts | "
            "time to source median [IQR] | mean | T/T* median | SPL | path / start distance |")
    lines = [head, "|---|---|---|---|---|---|---|---|---|---|---|"]
    for i, s in stats.items():
        lines.append(f"| {labels[i]} | {s['episodes']} | {s['success']:.0%} ({s['success_lo']:.0%}-{s['success_hi']:.0%}) "
                     f"| {s['collision_free']:.0%} | {s['false_declarations']} | {s['timeouts']} | "
                     f"{s['time_median']:.1f} s [{s['time_q1']:.1f}-{s['time_q3']:.1f}] | {s['time_mean']:.1f} s | "
                     f"{s['t_over_t_star_median']:.1f} | {s['spl']:.2f} | {s['path_ratio_median']:.2f} |")
    table = "\n".join(lines)
    plot = _plots(out, labels, stats, rows)
    scen = f" in scenario {cfg['scenario']}" if cfg.get("scenario") else ""
    text = (f"# Sweep of {cfg['tree']}{scen}\n\n{len(rows)} episodes, sweep seed {cfg['seed']}, overrides "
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
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def default_workers() -> int:
    return max(1, min(os.cpu_count() or 1, 8))
