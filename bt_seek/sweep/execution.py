"""Running a sweep: every episode once, in a process pool or on Ray, resumable from ``episodes.jsonl``.

Finished episodes are appended to ``episodes.jsonl`` as they arrive, one whole line each, so
an interrupted sweep keeps them and resumes where it stopped.
"""

from __future__ import annotations

import dataclasses
import functools
import json
from dataclasses import dataclass
import os
import time
import threading
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from pathlib import Path
from typing import Any

from ..tree.builder import build_tree
from ..errors import BtSeekError
from ..files import write_atomic
from ..tree.treefile import RUN_PARAMS, TreeFile, load_tree_file, resolve_scenario
from .grid import Cell, episode_seed

#: What an episode keeps of its run's summary.
EPISODE_KEYS = ("found", "outcome", "false_declaration", "declared_time_s", "sim_time_s", "ticks",
                "path_length_m", "collisions", "start_distance_m", "final_distance_m", "decisions", "action_time_s",
                "first_within_time_s", "first_within_path_m")


#: Episodes in flight at once on the local pool, per worker (the rest wait unsubmitted).
WINDOW_PER_WORKER = 4


def check_cells(tree: str, cells: list[Cell], extra: list[str], scenario: str | None = None,
                sweep_seed: int = 0, first_seed: int | None = None, what: str | None = "--grid cell") -> None:
    """Build every cell's tree, sensor and world (for its first episode's seed) once, so a bad key or
    value fails before anything is written or run. An error names the cell after ``what`` (None: the
    error alone, for a check of the tree's own settings)."""
    from ..contracts.registry import registry
    from ..tree.factory import make_sensor, make_world

    for cell in cells:
        try:
            seed = episode_seed(sweep_seed, cell.index, 0, first_seed)
            tf = load_tree_file(tree, overrides=cell.overrides(extra), scenario=scenario, seed=seed)
            build_tree(tf, registry())
            make_world(tf, registry(), make_sensor(tf, registry())).close()
        except BtSeekError as exc:
            raise BtSeekError(f"{what} {cell.label}: {exc}" if what else str(exc)) from None


@functools.lru_cache(maxsize=16)
def _parsed(tree: str, overrides: tuple[str, ...], scenario: str | None, stamp: tuple[int, ...]) -> TreeFile:
    return load_tree_file(tree, overrides=list(overrides), scenario=scenario)


def _stamp(tree: str, scenario: str | None) -> tuple[int, ...]:
    """The tree's and the scenario file's modification times and sizes: a worker that outlives one sweep
    (on Ray) reads an edited file again."""
    try:
        paths = [Path(tree)] + ([resolve_scenario(scenario, Path(tree))] if scenario is not None else [])
        return tuple(v for p in paths for v in (p.stat().st_mtime_ns, p.stat().st_size))
    except (OSError, BtSeekError):
        return ()  # load_tree_file says what is wrong


def episode_tree(tree: str, cell: Cell, seed: int, extra: list[str], scenario: str | None = None) -> TreeFile:
    """The cell's tree file for one episode's seed. Each worker reads and checks the file once per cell
    (not once per episode); an episode differs from its cell only in ``run.seed``, which is all
    ``load_tree_file(..., seed=)`` changes."""
    tf = _parsed(tree, tuple(cell.overrides(extra)), scenario, _stamp(tree, scenario))
    return dataclasses.replace(tf, run={**tf.run, "seed": RUN_PARAMS[2].coerce(seed, "seed")})


def run_episode(tree: str, cell: Cell, episode: int, sweep_seed: int, extra: list[str],
                scenario: str | None = None, first_seed: int | None = None) -> dict[str, Any]:
    """One episode, with no record; what the report needs of its summary."""
    from ..run.runner import Runner

    seed = episode_seed(sweep_seed, cell.index, episode, first_seed)
    tf = episode_tree(tree, cell, seed, extra, scenario)
    runner = Runner(tf, record_dir=None)
    summary = runner.run(catch_sigint=False).summary  # Ctrl-C stops the sweep, not one episode
    scene = runner.world.static_scene()
    shortest, t_star = _t_star(runner.built, scene)
    row = {"cell": cell.index, "episode": episode, "seed": seed, **{k: summary[k] for k in EPISODE_KEYS},
           "shortest_path_m": shortest, "t_star_s": t_star}
    if "team" in summary:  # a swarm: each drone's end, path and declaration, and its own shortest path
        row["team"] = _team_rows(summary["team"], scene, shortest)
    return row


def _team_rows(team: list[dict[str, Any]], scene: dict[str, Any], first: float | None) -> list[dict[str, Any]]:
    """A swarm's ``team`` summary, each drone with its own shortest path (drone 0's is ``first``)."""
    return [{**member, "shortest_path_m": _drone_shortest(scene, member["drone"], first)} for member in team]


def _drone_shortest(scene: dict[str, Any], k: int, first: float | None) -> float | None:
    """Drone ``k``'s shortest path to the source: from its own start (the scene's ``team``; drone 0's is
    ``first``)."""
    from ..metrics import shortest_path_length

    team = scene.get("team") or []
    if k == 0 or k > len(team):
        return first if k == 0 else None
    return shortest_path_length({**scene, "start": team[k - 1]["start"]})


def _t_star(built: Any, scene: dict[str, Any]) -> tuple[float | None, float | None]:
    """The shortest path to the source and the time T* it takes at the tree's travel speed."""
    from ..metrics import shortest_path_length

    shortest = shortest_path_length(scene)
    speed = next((v for n in built.root.iterate()
                  if (v := getattr(n, "nominal_speed", lambda: None)()) is not None), None)
    return shortest, (shortest / speed if shortest is not None and speed else None)


#: The episode-ticks this process's batch chunks have stepped, shared with the sweep's parent (a
#: ``multiprocessing.Value``, set by :func:`worker_init`, or by the parent itself when it runs the chunks), from
#: which the parent estimates the sweep's progress while the chunks run; None outside such a sweep.
_TICKS: Any = None
#: How often (wall seconds) a batch sweep's progress is said while its chunks run.
PROGRESS_EVERY_S = 1.0


def _count_ticks(n: int) -> None:
    counter = _TICKS
    if counter is not None:
        with counter.get_lock():
            counter.value += n


class TickMeter:
    """A batch sweep's progress while its chunks run, from the episode-ticks they have stepped (the chunks of a batch
    finish together, so finished episodes say nothing until the end): the share of the ticks expected, where an
    episode is expected to take as many as the finished ones took on average, and the tree's whole ``max_time``
    before one has finished. ``report`` (the sweep's progress callback) hears it every :data:`PROGRESS_EVERY_S`, from a thread."""

    def __init__(self, total: int, max_ticks: float, report: Callable[..., None], t0: float) -> None:
        import multiprocessing

        self.counter = multiprocessing.Value("q", 0)
        self.total, self.max_ticks, self.report, self.t0 = total, max(1.0, max_ticks), report, t0
        self.done = self.done_ticks = 0
        self.lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._watch, daemon=True)

    def finished(self, rows: list[dict[str, Any]]) -> None:
        """A chunk's rows are in: counted, and the progress said."""
        with self.lock:
            self.done += len(rows)
            self.done_ticks += sum(int(r.get("ticks") or 0) for r in rows)
        self.say()

    def fraction(self) -> float:
        """The share of the sweep's episode-ticks stepped (below 1 until the last chunk is in)."""
        per = self.done_ticks / self.done if self.done else self.max_ticks
        expected = max(1.0, self.total * per)
        return 1.0 if self.done >= self.total else min(0.99, self.counter.value / expected)

    def say(self) -> None:
        """Report the progress now."""
        with self.lock:
            self.report(self.done, self.total, time.perf_counter() - self.t0, self.fraction())

    def _watch(self) -> None:
        while not self._stop.wait(PROGRESS_EVERY_S):
            self.say()

    def __enter__(self) -> "TickMeter":
        global _TICKS
        _TICKS = self.counter  # chunks run here (one worker) count into it too
        self._thread.start()
        return self

    def __exit__(self, *exc: Any) -> None:
        global _TICKS
        self._stop.set()
        self._thread.join(5)
        _TICKS = None


def run_batch_chunk(tree: str, cell: Cell, episodes: list[int], sweep_seed: int, extra: list[str],
                    scenario: str | None = None, first_seed: int | None = None) -> list[dict[str, Any]]:
    """Episodes ``episodes`` of ``cell`` at once on the batch engine (:mod:`bt_seek.engines.batch`): the same
    rows as :func:`run_episode` gives each."""
    from ..engines.batch import prepare, run_batch

    seeds = [episode_seed(sweep_seed, cell.index, e, first_seed) for e in episodes]
    tf = episode_tree(tree, cell, seeds[0], extra, scenario)
    prepared = prepare(tf)
    rows = run_batch(tf, seeds, with_scenes=True, prepared=prepared, on_tick=_count_ticks if _TICKS is not None else None)
    built = prepared[0]
    out = []
    for e, seed, row in zip(episodes, seeds, rows):
        scene = row.pop("scene")
        shortest, t_star = _t_star(built, scene)
        out.append({"cell": cell.index, "episode": e, "seed": seed, **{k: row[k] for k in EPISODE_KEYS},
                    "shortest_path_m": shortest, "t_star_s": t_star})
        if "team" in row:  # a swarm, as run_episode keeps it
            out[-1]["team"] = _team_rows(row["team"], scene, shortest)
    return out


def batch_problem(tree: str, cells: list[Cell], extra: list[str], scenario: str | None = None,
                  sweep_seed: int = 0, first_seed: int | None = None) -> str | None:
    """Why the batch engine cannot run this sweep (a node with no C, no C compiler, the world or the sensor
    without a batch form), or None when it can."""
    from ..engines.batch import NotCompilable, check_batch

    for cell in cells:
        seed = episode_seed(sweep_seed, cell.index, 0, first_seed)
        try:
            check_batch(episode_tree(tree, cell, seed, extra, scenario), seed)
        except NotCompilable as exc:
            return f"--grid cell {cell.label}: {exc}" if len(cells) > 1 else str(exc)
    return None


#: The most episodes one batch steps at once (memory grows with it: about 0.1 MiB an episode).
BATCH_MAX = 1000
#: ``--engine auto`` takes the batch engine from this many episodes of a cell per worker: a batch pays a
#: fixed cost per tick until its longest episode ends, so below it the reference engine is as fast.
AUTO_BATCH_PER_WORKER = 50


@dataclass(frozen=True)
class EngineChoice:
    """The engine a sweep runs on (:func:`choose_engine`).

    Attributes:
        engine: ``batch`` or ``reference``.
        warning: set when it is not the engine asked for, saying why.
        reason: why this engine, in a few words, for the line the sweep prints.
    """

    engine: str
    warning: str | None
    reason: str

    def line(self, episodes: int) -> str:
        """``sweep: 200 episodes on the batch engine (--engine auto; ...)``."""
        return f"sweep: {episodes} episodes on the {self.engine} engine ({self.reason})"


def choose_engine(requested: str, tree: str, out: Path, cells: list[Cell], episodes: int, workers: int,
                  extra: list[str], scenario: str | None = None, sweep_seed: int = 0,
                  first_seed: int | None = None) -> EngineChoice:
    """The engine a sweep runs on, why, and a warning when it is not the one asked for.

    ``auto`` resumes a folder on the engine it was begun with; a new sweep takes the batch engine
    when it can run the tree and there are at least :data:`AUTO_BATCH_PER_WORKER` episodes of a
    cell per worker, else the reference engine. ``batch`` falls back to ``reference``, with a
    warning, for a tree the batch engine cannot run; ``auto`` says so too, naming the part that has
    no C (or batch form, for the world and sensor), when the sweep is large enough that the batch engine would have
    been taken. ``batch-c`` is ``batch`` (the batch engine ticks a tree's C: the name stays for the commands
    written with it)."""
    if requested == "reference":
        return EngineChoice("reference", None, "--engine reference")
    if requested == "auto":
        try:
            begun = json.loads((out / "sweep.json").read_text()).get("engine", "reference")
        except (OSError, ValueError, AttributeError):
            begun = None
        if begun in ("batch", "batch-c", "reference"):
            begun = "batch" if begun == "batch-c" else begun
            return EngineChoice(begun, None, f"--engine auto: the engine {out} was begun with")
        if episodes < AUTO_BATCH_PER_WORKER * max(1, workers):
            return EngineChoice("reference", None, f"--engine auto: under {AUTO_BATCH_PER_WORKER} episodes a worker, "
                                                   "where the batch engine does not pay")
    why = batch_problem(tree, cells, extra, scenario, sweep_seed, first_seed)
    if why is None:
        return EngineChoice("batch", None, f"--engine {requested}: the tree's C, every episode of a batch in one call")
    if requested == "auto":
        return EngineChoice("reference", f"--engine auto: the batch engine cannot run {tree} ({why}); running it on "
                            "the reference engine", f"the batch engine cannot run it: {why}")
    return EngineChoice("reference", f"--engine batch cannot run {tree} ({why}); running it on the reference engine",
                        f"the batch engine cannot run it: {why}")


def batch_chunks(cells: list[Cell], todo: list[tuple[Cell, int]], workers: int) -> list[tuple[Cell, list[int]]]:
    """The episodes to run, by cell, cut into one batch per worker (at most :data:`BATCH_MAX` each)."""
    out = []
    for cell in cells:
        eps = [e for c, e in todo if c.index == cell.index]
        if not eps:
            continue
        size = min(BATCH_MAX, max(1, -(-len(eps) // max(1, workers))))
        out += [(cell, eps[i:i + size]) for i in range(0, len(eps), size)]
    return out


_BOOL_KEYS = ("found", "false_declaration")
_MAP_KEYS = ("decisions", "action_time_s")
_NUMBER_KEYS = tuple(k for k in EPISODE_KEYS if k not in (*_BOOL_KEYS, *_MAP_KEYS, "outcome"))


def episode_problem(row: Any) -> str | None:
    """Why a parsed line of ``episodes.jsonl`` is not an episode, or None when it is one."""
    if not isinstance(row, dict):
        return f"a {type(row).__name__}, not an episode"
    for key in ("cell", "episode", "seed"):
        if not isinstance(row.get(key), int) or isinstance(row.get(key), bool) or row[key] < 0:
            return f"'{key}' is missing or not a whole number"
    for key in _BOOL_KEYS:
        if not isinstance(row.get(key), bool):
            return f"'{key}' is missing or not true/false"
    if not isinstance(row.get("outcome"), str):
        return "'outcome' is missing or not text"
    for key in _MAP_KEYS:
        if key in row and not isinstance(row[key], (dict, type(None))):
            return f"'{key}' is not a mapping"
    for key in _NUMBER_KEYS:
        if key not in row:
            return f"'{key}' is missing"
        v = row[key]
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
            return f"'{key}' is not a number"
    if row["found"] and not isinstance(row["declared_time_s"], (int, float)):
        return "'found' without a 'declared_time_s'"
    return None


def read_episodes(path: Path, skipped: list[str] | None = None) -> dict[tuple[int, int], dict[str, Any]]:
    """The finished episodes in ``episodes.jsonl`` by (cell, episode).

    A line cut by a crash, a line that is not UTF-8 or not JSON, and JSON that is not an episode are
    skipped (that episode runs again on resume); each is named in ``skipped`` when given."""
    done: dict[tuple[int, int], dict[str, Any]] = {}
    if not path.exists():
        return done
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise BtSeekError(f"{path}: cannot read ({exc.strerror or exc})") from None
    for n, raw in enumerate(data.split(b"\n"), 1):
        if not raw.strip():
            continue
        try:
            row = json.loads(raw.decode("utf-8"))
            why = episode_problem(row)
        except UnicodeDecodeError:
            why = "not UTF-8"
        except (json.JSONDecodeError, RecursionError):
            why = "not JSON (a line cut short?)"
        if why is not None:
            if skipped is not None:
                skipped.append(f"{path}:{n}: {why}; skipped")
            continue
        done[(row["cell"], row["episode"])] = row
    return done


def read_config(out: Path) -> dict[str, Any]:
    """A sweep folder's ``sweep.json``, checked enough to resume or report from."""
    path = out / "sweep.json"
    try:
        cfg = json.loads(path.read_bytes().decode("utf-8"))
    except OSError as exc:
        raise BtSeekError(f"{path}: cannot read ({exc.strerror or exc})") from None
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError):
        raise BtSeekError(f"{path}: not a sweep's configuration (not JSON); use another --out") from None
    ok = (isinstance(cfg, dict) and isinstance(cfg.get("cells"), list) and isinstance(cfg.get("episodes"), int)
          and all(isinstance(c, dict) and isinstance(c.get("index"), int) and isinstance(c.get("settings"), list)
                  and all(isinstance(kv, list) and len(kv) == 2 and isinstance(kv[0], str) for kv in c["settings"])
                  for c in cfg["cells"]))
    if not ok:
        raise BtSeekError(f"{path}: not a sweep's configuration (cells or episodes missing or malformed); "
                          "use another --out")
    return cfg


def run_sweep(tree: str, out: Path, cells: list[Cell], episodes: int, workers: int, sweep_seed: int,
              extra: list[str], progress: Callable[[int, int, float], None] | None = None,
              scenario: str | None = None, backend: str = "local", address: str | None = None,
              first_seed: int | None = None, engine: str = "reference") -> list[dict[str, Any]]:
    """Run (or resume) a sweep into ``out``; returns every episode's result, sorted.

    ``backend`` is ``local`` (a process pool of ``workers``) or ``ray`` (Ray tasks on the cluster at
    ``address``, or on a local Ray of ``workers`` CPUs bound to 127.0.0.1 when ``address`` is None).
    Either way each episode is the same pure function of (tree, cell, episode, sweep seed), or of
    (tree, cell, ``first_seed`` + episode) when ``first_seed`` is given.

    ``engine`` is ``reference`` (py_trees and the world, an episode at a time) or ``batch`` (the
    compiled tree and the world's batch form, a batch of episodes per worker); the caller checks
    with :func:`batch_problem` that the batch engine can run the tree. A folder keeps the engine it
    was begun with.
    """
    ray_session = RaySession(address, workers) if backend == "ray" else None  # fails before anything is written
    try:
        return _run_sweep(tree, out, cells, episodes, workers, sweep_seed, extra, progress, scenario, ray_session,
                          first_seed, engine)
    finally:
        if ray_session is not None:
            ray_session.close()


def _engine_of(name: str) -> str:
    """The engine a sweep folder's ``engine`` names: ``batch-c`` is ``batch`` (one batch engine, the tree's C)."""
    return "batch" if name == "batch-c" else name


def _begin(out: Path, config: dict[str, Any], episodes: int) -> None:
    """Write ``sweep.json``, or check that the folder's own describes the same sweep (resume)."""
    cfg_path = out / "sweep.json"
    if cfg_path.exists():
        old = read_config(out)
        keys = ("tree", "scenario", "seed", "first_seed", "overrides", "cells")
        if {k: old.get(k) for k in keys} != {k: config[k] for k in keys}:
            raise BtSeekError(f"{out}: holds a different sweep (tree, seeds, overrides or grid); use another --out")
        begun = old.get("engine", "reference")
        if _engine_of(begun) != _engine_of(config["engine"]):
            raise BtSeekError(f"{out}: was begun with --engine {begun}; resume it with that engine, or use another "
                              "--out", choices=[f"--engine {begun}"])
        for k, what in (("tree_sha256", "tree file"), ("scenario_sha256", "scenario file")):
            if old.get(k) != config[k]:
                raise BtSeekError(f"{out}: the {what} has changed since this sweep began, so its episodes would "
                                  "mix two versions; use another --out")
        config["episodes"] = max(episodes, old.get("episodes", 0))
    write_atomic(cfg_path, json.dumps(config, indent=2) + "\n")


def _finished(results_path: Path) -> dict[tuple[int, int], dict[str, Any]]:
    """The episodes already in ``episodes.jsonl`` (a line a crash cut short is dropped, so new lines start
    clean); the lines that are not episodes are named in warnings."""
    if results_path.exists():
        data = results_path.read_bytes()
        if data and not data.endswith(b"\n"):
            write_atomic(results_path, data[: data.rfind(b"\n") + 1])
    skipped: list[str] = []
    done = read_episodes(results_path, skipped)
    for line in skipped[:10]:
        warn(line)
    if len(skipped) > 10:
        warn(f"... and {len(skipped) - 10} more lines skipped")
    return done


def _digest(path: str) -> str:
    """SHA-256 of a file's bytes, so a sweep never resumes over an edited tree or scenario."""
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _run_sweep(tree: str, out: Path, cells: list[Cell], episodes: int, workers: int, sweep_seed: int,
               extra: list[str], progress: Callable[[int, int, float], None] | None, scenario: str | None,
               ray_session: "RaySession | None", first_seed: int | None = None,
               engine: str = "reference") -> list[dict[str, Any]]:
    out.mkdir(parents=True, exist_ok=True)
    if not (out / "sweep.json").exists() and any(out.iterdir()):
        raise BtSeekError(f"--out {out}: holds files but no sweep.json, so it is not a sweep's folder; choose another "
                          "--out (an empty or new folder, or a sweep's to resume it)")
    for name in ("sweep.json", "episodes.jsonl"):
        if (out / name).is_symlink():
            raise BtSeekError(f"--out {out}: its {name} is a symbolic link; a sweep writes only its own files, so "
                              "remove the link or choose another --out")
    lock = _lock_folder(out)
    try:
        return _sweep_into(tree, out, cells, episodes, workers, sweep_seed, extra, progress, scenario, ray_session,
                           first_seed, engine)
    finally:
        os.close(lock)  # releases the flock


def _lock_folder(out: Path) -> int:
    """Hold ``out`` for this sweep (``flock`` on the folder): a second sweep into it, at the same time, is refused
    rather than running every episode again beside the first. The descriptor to close when done."""
    return hold(os.open(out, os.O_RDONLY), f"--out {out}: another bt-seek sweep is writing this folder; wait for it, "
                "or choose another --out")


def hold(fd: int, busy: str) -> int:
    """``fd`` locked (``flock``, exclusive, not waiting), or closed and ``busy`` raised as the error."""
    import fcntl

    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        raise BtSeekError(busy) from None
    return fd


def _sweep_into(tree: str, out: Path, cells: list[Cell], episodes: int, workers: int, sweep_seed: int,
                extra: list[str], progress: Callable[[int, int, float], None] | None, scenario: str | None,
                ray_session: "RaySession | None", first_seed: int | None, engine: str) -> list[dict[str, Any]]:
    config = {"tree": tree, "tree_sha256": _digest(tree), "scenario": scenario,
              "scenario_sha256": _digest(scenario) if scenario else None, "episodes": episodes, "seed": sweep_seed,
              "first_seed": first_seed, "overrides": extra, "engine": engine,
              "cells": [{"index": c.index, "settings": [list(kv) for kv in c.settings]} for c in cells]}
    _begin(out, config, episodes)
    results_path = out / "episodes.jsonl"
    done = _finished(results_path)
    total = sum(1 for c in cells for e in range(episodes) if (c.index, e) not in done)
    todo = ((c, e) for c in cells for e in range(episodes) if (c.index, e) not in done)
    finished = 0
    t0 = time.perf_counter()  # progress and ETA only
    if progress is not None:
        progress(0, total, 0.0)  # begun: the folder and the backend are good
    fd = os.open(results_path, os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_NOFOLLOW, 0o666)
    with os.fdopen(fd, "a", encoding="utf-8", buffering=1) as sink:
        def keep(row: dict[str, Any], say: bool = True) -> None:
            nonlocal finished
            sink.write(json.dumps(row) + "\n")
            done[(row["cell"], row["episode"])] = row
            finished += 1
            if progress is not None and say:
                progress(finished, total, time.perf_counter() - t0)

        absolute = str(Path(tree).resolve())  # Ray workers need not share the driver's working directory
        if engine in ("batch", "batch-c"):
            _batch_sweep(tree, absolute, cells, list(todo), workers, (sweep_seed, extra, scenario, first_seed),
                         ray_session, keep, progress, t0)
        elif ray_session is not None:
            for row in ray_session.map(run_episode, ((absolute, c, e, sweep_seed, extra, scenario, first_seed)
                                                     for c, e in todo)):
                keep(row)
        elif workers <= 1:
            for c, e in todo:
                keep(run_episode(tree, c, e, sweep_seed, extra, scenario, first_seed))
        else:
            for row in pool_map(workers, ((tree, c, e, sweep_seed, extra, scenario, first_seed) for c, e in todo)):
                keep(row)
    return sorted((r for (ci, e), r in done.items() if e < config["episodes"] and ci < len(cells)),
                  key=lambda r: (r["cell"], r["episode"]))


def _batch_sweep(tree: str, absolute: str, cells: list[Cell], todo: list[tuple[Cell, int]], workers: int,
                 common: tuple[Any, ...], ray_session: "RaySession | None", keep: Callable[..., None],
                 progress: Callable[..., None] | None, t0: float) -> None:
    """The batch engine's chunks of a sweep, each chunk's rows kept together; with a process pool or none, the
    progress said once a second from the ticks stepped (:class:`TickMeter`), with Ray once a chunk."""
    chunks = batch_chunks(cells, todo, workers)
    calls = ((tree, c, eps, *common) for c, eps in chunks)
    if ray_session is not None:
        for rows in ray_session.map(run_batch_chunk, ((absolute, *call[1:]) for call in calls)):
            for i, row in enumerate(rows):
                keep(row, say=i == len(rows) - 1)
        return
    first = episode_tree(tree, cells[0], 0, common[1], common[2])
    meter = TickMeter(len(todo), first.run["max_time"] * first.run["tick_hz"], progress or (lambda *a: None), t0)
    with meter:
        results: Iterator[Any] = ((run_batch_chunk(*call) for call in calls) if workers <= 1 or len(chunks) <= 1
                                  else pool_map(workers, calls, run_batch_chunk, ticks=meter.counter))
        for rows in results:
            for row in rows:
                keep(row, say=False)
            meter.finished(rows)


def warn(text: str) -> None:
    """A warning on standard error, one line."""
    import sys

    print(f"bt-seek: warning: {' '.join(text.split())}", file=sys.stderr)


def worker_init(parent: int, ticks: Any = None) -> None:
    """In each pool worker: die with the parent (Linux), and leave Ctrl-C to the parent; count batch ticks into
    ``ticks`` (a :class:`TickMeter`'s shared counter), when given."""
    import signal

    global _TICKS
    _TICKS = ticks

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent cancels and ends the workers
    try:
        import ctypes

        libc = ctypes.CDLL(None)
        libc.prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG: killed when the parent dies, even by kill -9
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:  # the parent died before prctl took effect
        os._exit(1)


#: How many times a sweep starts its process pool afresh after a worker died (``kill -9``, the out-of-memory
#: killer) and runs the lost calls again, before it stops with an error.
POOL_RESTARTS = 2


def pool_map(workers: int, calls: Iterator[tuple[Any, ...]], fn: Callable[..., Any] = run_episode,
             ticks: Any = None) -> Iterator[Any]:
    """``fn(*call)`` (one episode, or a batch of them) for every call on a process pool, as each finishes,
    with a bounded window in flight. Ctrl-C or SIGTERM (or any error) cancels what is queued and ends the workers at once.
    A worker that dies (killed) breaks the pool: the calls in flight are run again on a fresh pool, with a warning,
    up to :data:`POOL_RESTARTS` times; then a :class:`BtSeekError` says what happened (the finished results are
    the caller's, kept)."""
    import signal
    from concurrent.futures.process import BrokenProcessPool

    def on_term(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, on_term) if threading.current_thread() is threading.main_thread() else None
    pool = _new_pool(workers, ticks)
    restarts = 0
    try:
        inflight: dict[Any, tuple[Any, ...]] = {}
        window = WINDOW_PER_WORKER * workers
        exhausted = False
        again: list[tuple[Any, ...]] = []
        while True:
            while (again or not exhausted) and len(inflight) < window:
                call = again.pop() if again else next(calls, None)
                if call is None:
                    exhausted = True
                    break
                inflight[pool.submit(fn, *call)] = call
            if not inflight:
                break
            ready, _ = wait(set(inflight), return_when=FIRST_COMPLETED)
            try:
                for f in ready:
                    result = f.result()
                    del inflight[f]
                    yield result
            except BrokenProcessPool:
                restarts += 1
                if restarts > POOL_RESTARTS:
                    raise BtSeekError(f"sweep workers died {restarts} times (killed by a signal: the out-of-memory "
                                      "killer, or kill -9); the finished episodes are kept, so the same command "
                                      "resumes the sweep (with fewer --workers if memory is short)") from None
                warn(f"a sweep worker died (killed by a signal); running its {len(inflight)} unfinished call(s) again "
                     "on a fresh pool")
                again = list(inflight.values())
                inflight.clear()
                kill_workers(pool)
                pool = _new_pool(workers, ticks)
    except BaseException:
        killed = True
        kill_workers(pool)
        raise
    else:
        killed = False
    finally:
        if not killed:  # after a kill, waiting on the pool can hang; its workers are gone already
            pool.shutdown(wait=True, cancel_futures=True)
        if old is not None:
            signal.signal(signal.SIGTERM, old)


def _new_pool(workers: int, ticks: Any = None) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(max_workers=workers, initializer=worker_init, initargs=(os.getpid(), ticks))


def kill_workers(pool: ProcessPoolExecutor) -> None:
    """Kill the pool's workers (there is no public way to stop a running task), also one that was being
    started when the signal came and is not registered with the pool yet; then drop the queue."""
    import multiprocessing

    for _ in range(3):
        procs = {*getattr(pool, "_processes", {}).values(), *multiprocessing.active_children()}
        for proc in procs:
            proc.kill()
        for proc in procs:
            proc.join(timeout=5)
        if not multiprocessing.active_children():
            break
    pool.shutdown(wait=False, cancel_futures=True)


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

    def map(self, fn: Callable[..., dict[str, Any]], calls: Iterable[tuple[Any, ...]]) -> Any:
        """Yield ``fn(*args)`` for every call as each finishes, keeping a bounded number in flight."""
        ray = self.ray
        remote = ray.remote(fn)
        window = max(4, 4 * int(ray.cluster_resources().get("CPU", 1)))
        pending: list[Any] = []
        queue = iter(calls)
        exhausted = False
        while not exhausted or pending:
            while not exhausted and len(pending) < window:
                call = next(queue, None)
                if call is None:
                    exhausted = True
                    break
                pending.append(remote.remote(*call))
            if not pending:
                break
            ready, pending = ray.wait(pending, num_returns=1)
            for ref in ready:
                yield ray.get(ref)

    def close(self) -> None:
        if self.ray.is_initialized():
            self.ray.shutdown()



def default_workers() -> int:
    """One worker per core, at most eight."""
    return max(1, min(os.cpu_count() or 1, 8))
