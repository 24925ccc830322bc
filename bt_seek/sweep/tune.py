"""Tuning a tree's parameters on seeded episodes: ``bt-seek tune``.

Optuna proposes the values (TPE by default, CMA-ES as an option) in a search space taken from the
tree's own declared parameters. Each trial runs the same tuning seeds (common random numbers: two
trials differ only in their values), in rungs, so that Optuna's pruner can stop a clearly worse trial
early. The study lives in an SQLite file through Optuna's RDB storage: a finished trial is on disk
as soon as it ends, so Ctrl-C loses none, and the same command resumes. At the end the best values
are written as a ``--params`` file and scored again on held-out seeds that the search never saw,
beside the tree as written, each with its interval, so the overfitting gap is in plain view.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import BtSeekError
from .execution import hold, kill_workers, run_batch_chunk, run_episode, worker_init
from .grid import Cell
from .statistics import mean_ci, median_ci, spl_values, succeeded, wilson

#: Objectives by name: what each scores (higher is better for all but ``time``).
OBJECTIVES = ("success", "spl", "time")
SAMPLERS = ("tpe", "cmaes", "random")
PRUNERS = ("median", "halving", "none")
_RANGE = re.compile(r"^\s*(?P<low>[-+0-9.eE]+)\s*\.\.\s*(?P<high>[-+0-9.eE]+)\s*(?P<flags>(:\s*(int|log)\s*)*)$")


@dataclass(frozen=True)
class Dimension:
    """One parameter of the search: its ``--set`` key, bounds, and whether it is an integer or searched on a log scale."""

    key: str
    low: float
    high: float
    integer: bool = False
    log: bool = False

    def describe(self) -> str:
        """The dimension as ``--space`` takes it."""
        flags = (":int" if self.integer else "") + (":log" if self.log else "")
        return f"{self.key}={_num(self.low, self.integer)}..{_num(self.high, self.integer)}{flags}"


def _num(v: float, integer: bool) -> str:
    return str(int(v)) if integer else f"{v:g}"


def tree_parameters(tree: str, extra: list[str]) -> dict[str, Any]:
    """The parameters the tree takes (the core's, such as ``window``, and its behaviours'): name -> (the
    :class:`bt_seek.Param`, the value the tree runs with)."""
    from ..contracts.registry import registry
    from ..tree.builder import build_tree
    from ..tree.treefile import load_tree_file

    from ..tree.treefile import CORE_PARAMS

    tf = load_tree_file(tree, overrides=extra)
    built = build_tree(tf, registry())
    out = {p.name: (p, built.core.get(p.name, p.default)) for p in CORE_PARAMS}
    for node in built.root.iterate():
        for p in getattr(type(node), "params", ()):
            out.setdefault(p.name, (p, getattr(node.p, p.name, p.default)))
    return out


def parse_space(items: list[str], tree: str, extra: list[str]) -> list[Dimension]:
    """``--space`` options as dimensions. ``key=LOW..HIGH[:int][:log]``; a bare ``key`` takes the bounds (and
    the type) the parameter declares. Keys are the tree's parameters; a dotted setting (``sensor.tau``)
    needs its bounds, and is checked at both."""
    params = tree_parameters(tree, extra)
    numeric = sorted(k for k, (p, _) in params.items() if p.type in (int, float))
    dims: list[Dimension] = []
    for item in items:
        d = _dimension(item, params, numeric, tree)
        if d.key not in params:  # a dotted setting: the world's and the sensor's checks say if it takes both bounds
            from .execution import check_cells

            check_cells(tree, [Cell(0, ((d.key, int(b) if d.integer else b),)) for b in (d.low, d.high)], extra,
                        what="--space")
        if any(x.key == d.key for x in dims):
            raise BtSeekError(f"--space {item!r}: '{d.key}' is given twice")
        dims.append(d)
    if not dims:
        raise BtSeekError("give at least one --space KEY=LOW..HIGH (or a bare KEY: its declared bounds)",
                          choices=numeric)
    return dims


def _dimension(item: str, params: dict[str, Any], numeric: list[str], tree: str) -> Dimension:
    """One ``--space`` item, checked against the parameter it names (if it names one)."""
    key, eq, rng = (part.strip() for part in item.partition("="))
    param = params.get(key, (None, None))[0]
    if param is None and "." not in key:
        raise BtSeekError(f"--space {item!r}: '{key}' is not a parameter of {tree}", choices=numeric, wrong=key)
    if param is not None and param.type not in (int, float):
        raise BtSeekError(f"--space {item!r}: '{key}' is a {param.type.__name__} parameter; only numbers can be searched")
    if not eq:
        if param is None or param.min is None or param.max is None:
            raise BtSeekError(f"--space {item!r}: give its bounds, as {key}=LOW..HIGH (the parameter declares none)")
        return Dimension(key, float(param.min), float(param.max), param.type is int)
    m = _RANGE.match(rng)
    if m is None:
        raise BtSeekError(f"--space {item!r}: expected {key}=LOW..HIGH, optionally followed by :int and :log")
    try:
        low, high = float(m.group("low")), float(m.group("high"))
    except ValueError:
        raise BtSeekError(f"--space {item!r}: the bounds must be numbers") from None
    flags = (m.group("flags") or "").replace(" ", "")
    d = Dimension(key, low, high, ":int" in flags or (param is not None and param.type is int), ":log" in flags)
    why = _bounds_problem(d, param)
    if why is not None:
        raise BtSeekError(f"--space {item!r}: {why}")
    return d


def _bounds_problem(d: Dimension, param: Any) -> str | None:
    """Why a dimension's bounds cannot be searched, or None."""
    for bound in (d.low, d.high):
        if not math.isfinite(bound):
            return f"the bound {bound:g} is not a finite number (beyond a float's range, about 1.8e308)"
    if not d.low < d.high:
        return "the low bound must be below the high one"
    if d.log and d.low <= 0:
        return "a log scale needs a positive low bound"
    if param is not None and (param.min is not None and d.low < param.min or param.max is not None and d.high > param.max):
        own = f"{'-inf' if param.min is None else format(param.min, 'g')}..{'inf' if param.max is None else format(param.max, 'g')}"
        return f"the bounds {d.low:g}..{d.high:g} go outside {d.key}'s own range, {own} ({param.describe()})"
    if d.integer and (d.low != int(d.low) or d.high != int(d.high)):
        return "an integer parameter needs whole-number bounds"
    return None


def read_space_file(path: Path) -> list[str]:
    """A YAML space file as ``--space`` items: ``key: [low, high]``, ``key: {low, high, int, log}`` or ``key:`` (declared bounds)."""
    from ..yamlfile import load_yaml, read_text

    doc = load_yaml(read_text(path), str(path))
    if not hasattr(doc, "keys"):
        raise BtSeekError("a space file is a mapping of parameter: [low, high]", file=str(path), line=1)
    items = []
    for key in doc:
        value = doc[key]
        plain = value.to_plain() if hasattr(value, "to_plain") else value
        if plain is None:
            items.append(str(key))
        elif isinstance(plain, list) and len(plain) == 2:
            items.append(f"{key}={plain[0]}..{plain[1]}")
        elif isinstance(plain, dict) and {"low", "high"} <= set(plain) and set(plain) <= {"low", "high", "int", "log"}:
            flags = (":int" if plain.get("int") else "") + (":log" if plain.get("log") else "")
            items.append(f"{key}={plain['low']}..{plain['high']}{flags}")
        else:
            raise BtSeekError(f"'{key}': expected [low, high], {{low, high, int, log}} or nothing (declared bounds)",
                              file=str(path), line=doc.line_of(key) if hasattr(doc, "line_of") else None)
    return items


@dataclass(frozen=True)
class Objective:
    """What a trial is scored by: ``success`` (rate), ``spl`` (mean SPL), ``time`` (median time to the
    declaration, a failure counted as the battery's length), or a weighted mix of them."""

    weights: tuple[tuple[str, float], ...]

    @property
    def name(self) -> str:
        """As ``--objective`` takes it."""
        if len(self.weights) == 1 and self.weights[0][1] == 1.0:
            return self.weights[0][0]
        return ",".join(f"{k}={w:g}" for k, w in self.weights)

    @property
    def direction(self) -> str:
        """``minimize`` for time alone, else ``maximize``."""
        return "minimize" if self.weights == (("time", 1.0),) else "maximize"

    def score(self, m: dict[str, float]) -> float:
        """The objective of a set of episodes' metrics. In a mix, time counts as the fraction of the
        battery it took, subtracted (a mix is maximised)."""
        if self.direction == "minimize":
            return m["time"]
        total = 0.0
        for key, w in self.weights:
            total += w * (-m["time"] / m["battery"] if key == "time" else m[key])
        return total


def parse_objective(text: str) -> Objective:
    """``success``, ``spl``, ``time``, or a mix ``success=1,spl=0.5,time=0.2``."""
    parts = [p.strip() for p in text.split(",") if p.strip()]
    weights = []
    for part in parts:
        key, eq, w = part.partition("=")
        if key not in OBJECTIVES:
            raise BtSeekError(f"--objective {text!r}: unknown objective '{key}'", choices=OBJECTIVES, wrong=key)
        try:
            weight = float(w) if eq else 1.0
        except ValueError:
            raise BtSeekError(f"--objective {text!r}: the weight of '{key}' must be a number") from None
        if not math.isfinite(weight) or weight <= 0:
            raise BtSeekError(f"--objective {text!r}: weights are positive numbers")
        weights.append((key, weight))
    if not weights or len({k for k, _ in weights}) != len(weights):
        raise BtSeekError(f"--objective {text!r}: name each objective once", choices=OBJECTIVES)
    return Objective(tuple(weights))


def metrics(rows: list[dict[str, Any]], battery: float) -> dict[str, Any]:
    """Success (found, no collision), mean SPL and the median time to the declaration (a failure counts as
    ``battery`` seconds) of some episodes, with their 95 % intervals."""
    n = len(rows)
    ok = [succeeded(r) for r in rows]
    k = sum(ok)
    spl = spl_values(rows)
    times = [r["declared_time_s"] if good else battery for r, good in zip(rows, ok)]
    t, t_lo, t_hi = median_ci(times)
    s, s_lo, s_hi = mean_ci(spl) if spl else (math.nan, math.nan, math.nan)
    lo, hi = wilson(k, n)
    return {"episodes": n, "found": k, "success": k / n if n else math.nan, "success_ci": (lo, hi),
            "spl": s, "spl_ci": (s_lo, s_hi), "time": t, "time_ci": (t_lo, t_hi), "battery": battery}


def describe(m: dict[str, Any]) -> str:
    """One line: success with its Wilson interval, SPL and median time with theirs."""
    from .statistics import shown

    lo, hi = m["success_ci"]
    return (f"success {m['found']}/{m['episodes']} = {shown(m['success'], '.1%')} ({lo:.1%}-{hi:.1%}), "
            f"SPL {shown(m['spl'], '.3f')} ({shown(m['spl_ci'][0], '.3f')}-{shown(m['spl_ci'][1], '.3f')}), "
            f"median time {shown(m['time'], '.1f', ' s')} ({shown(m['time_ci'][0], '.1f')}-"
            f"{shown(m['time_ci'][1], '.1f')})")


def parse_worlds(items: list[str], tree: str, extra: list[str]) -> list[tuple[tuple[str, Any], ...]]:
    """``--vary`` options as the worlds a trial's episodes are spread over: ``KEY=V1,V2,...`` (as ``--grid``
    takes them) or ``KEY=LOW..HIGH:N`` (N evenly spaced values, ends included); several make a product.
    Each world is checked (its sensor's and world's own checks) before anything runs. ``[()]``: one world,
    the tree's own."""
    from .execution import check_cells
    from .grid import parse_grid

    expanded = []
    for item in items:
        key, eq, raw = item.partition("=")
        m = re.fullmatch(r"\s*([-+0-9.eE]+)\s*\.\.\s*([-+0-9.eE]+)\s*:\s*(\d+)\s*", raw)
        if eq and m:
            try:
                low, high, n = float(m.group(1)), float(m.group(2)), int(m.group(3))
            except ValueError:
                raise BtSeekError(f"--vary {item!r}: the bounds must be numbers") from None
            if n < 2 or not low < high:
                raise BtSeekError(f"--vary {item!r}: LOW..HIGH:N needs LOW below HIGH and N of 2 or more")
            raw = ",".join(repr(high if i == n - 1 else low + (high - low) * i / (n - 1)) for i in range(n))
        expanded.append(f"{key}={raw}" if eq else item)
    try:
        cells = parse_grid(expanded)
    except BtSeekError as exc:
        raise BtSeekError(str(exc).replace("--grid", "--vary")) from None
    if items:
        check_cells(tree, cells, extra, what="--vary")
    return [c.settings for c in cells]


@dataclass
class Evaluator:
    """Runs a tree's episodes for given overrides on a process pool (or a Ray cluster) that lives as long
    as the study. ``backend`` is ``local`` or ``ray``; ``address`` a Ray cluster's (None: a local Ray)."""

    tree: str
    extra: list[str]
    workers: int
    engine: str = "batch"
    backend: str = "local"
    address: str | None = None
    pool: ProcessPoolExecutor | None = field(default=None, repr=False)
    ray: Any = field(default=None, repr=False)

    def __enter__(self) -> Evaluator:
        import os

        if self.backend == "ray":
            from .execution import RaySession

            self.ray = RaySession(self.address, self.workers)
        else:
            self.pool = ProcessPoolExecutor(max_workers=self.workers, initializer=worker_init, initargs=(os.getpid(),))
        return self

    def __exit__(self, typ: Any, exc: BaseException | None, tb: Any) -> None:
        if self.ray is not None:
            self.ray.close()
        elif self.pool is not None:
            if exc is not None:
                kill_workers(self.pool)
            else:
                self.pool.shutdown(wait=True, cancel_futures=True)

    def _results(self, fn: Callable[..., Any], calls: list[tuple[Any, ...]]) -> list[Any]:
        """``fn(*call)`` for every call, on the pool or on Ray."""
        if self.ray is not None:
            return list(self.ray.map(fn, calls))
        assert self.pool is not None
        pending = {self.pool.submit(fn, *call) for call in calls}
        out = []
        while pending:
            done, pending = wait(pending, return_when=FIRST_COMPLETED)
            out += [f.result() for f in done]
        return out

    def run(self, overrides: list[str], seeds: list[int],
            worlds: list[tuple[tuple[str, Any], ...]] | None = None) -> list[dict[str, Any]]:
        """The episodes of ``seeds`` (named seeds: episode k is seed ``seeds[k]``) with ``overrides``. With
        several ``worlds``, the episode of seed s runs in world ``s mod len(worlds)``, the same world in
        every trial; each row says which (``world``)."""
        worlds = worlds or [()]
        calls: list[tuple[Any, ...]] = []
        for w, settings in enumerate(worlds):
            mine = [s for s in seeds if s % len(worlds) == w]
            if not mine:
                continue
            cell = Cell(w, settings)
            extra = list(self.extra) + list(overrides)
            episodes = [s - seeds[0] for s in mine]  # named seeds: episode e is seed first + e
            if self.engine in ("batch", "batch-c"):
                size = max(1, math.ceil(len(episodes) / self.workers))
                calls += [(self.tree, cell, episodes[i:i + size], 0, extra, None, seeds[0])
                          for i in range(0, len(episodes), size)]
            else:
                calls += [(self.tree, cell, e, 0, extra, None, seeds[0]) for e in episodes]
        rows: list[dict[str, Any]] = []
        for result in self._results(run_batch_chunk if self.engine in ("batch", "batch-c") else run_episode, calls):
            rows.extend(result if isinstance(result, list) else [result])
        for r in rows:
            r["world"] = r.pop("cell")
        return sorted(rows, key=lambda r: r["seed"])


@dataclass
class Study:
    """What ``bt-seek tune`` was asked for: the tree, the space, the objective and the seeds."""

    tree: str
    space: list[Dimension]
    objective: Objective
    episodes: int
    first_seed: int
    extra: list[str]
    rungs: int = 4
    worlds: list[tuple[tuple[str, Any], ...]] = field(default_factory=lambda: [()])

    def signature(self) -> dict[str, Any]:
        """What a resumed study must agree on."""
        return {"tree": self.tree, "space": [d.describe() for d in self.space], "objective": self.objective.name,
                "episodes": self.episodes, "first_seed": self.first_seed, "extra": list(self.extra),
                "worlds": [", ".join(f"{k}={v}" for k, v in w) for w in self.worlds]}

    def seeds(self) -> list[int]:
        """The tuning seeds, the same for every trial."""
        return list(range(self.first_seed, self.first_seed + self.episodes))


def battery_of(tree: str, extra: list[str]) -> float:
    """How long a failed episode counts for ``time``: the world's battery (its flight-time budget) if it
    declares one, else the run's ``max_time``."""
    from ..contracts.registry import registry
    from ..tree.treefile import load_tree_file

    tf = load_tree_file(tree, overrides=extra)
    cls = registry().load("world", tf.world.name)
    options = tf.world.options.read(cls.params)
    battery = options.get("battery")
    return float(battery) if battery else float(tf.run["max_time"])


def suggest(trial: Any, space: list[Dimension]) -> dict[str, Any]:
    """A trial's values for the space."""
    out: dict[str, Any] = {}
    for d in space:
        if d.integer:
            out[d.key] = trial.suggest_int(d.key, int(d.low), int(d.high), log=d.log)
        else:
            out[d.key] = trial.suggest_float(d.key, d.low, d.high, log=d.log)
    return out


def overrides_of(values: dict[str, Any]) -> list[str]:
    """Values as ``--set`` strings (floats in full, so the params file reproduces the trial exactly)."""
    return [f"{k}={v!r}" for k, v in values.items()]


def make_sampler(name: str, seed: int) -> Any:
    """An Optuna sampler by name, seeded."""
    import optuna

    if name == "tpe":
        return optuna.samplers.TPESampler(seed=seed)
    if name == "cmaes":
        return optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False)
    return optuna.samplers.RandomSampler(seed=seed)


def make_pruner(name: str) -> Any:
    """An Optuna pruner by name (``none``: never prune)."""
    import optuna

    if name == "median":
        return optuna.pruners.MedianPruner(n_startup_trials=4, n_warmup_steps=0)
    if name == "halving":
        return optuna.pruners.SuccessiveHalvingPruner()
    return optuna.pruners.NopPruner()


def open_study(path: Path, study: Study, sampler: str, pruner: str, seed: int) -> Any:
    """The Optuna study in ``path`` (SQLite), made or resumed; a study begun with other settings is refused."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.ERROR)  # bt-seek says what went wrong, in one line
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        storage = optuna.storages.RDBStorage(f"sqlite:///{path.resolve()}")
        opt = optuna.create_study(storage=storage, study_name="bt-seek-tune", direction=study.objective.direction,
                                  sampler=make_sampler(sampler, seed), pruner=make_pruner(pruner), load_if_exists=True)
    except (OSError, ValueError, RuntimeError, ImportError) as exc:
        raise BtSeekError(f"--study {path}: {exc}") from None
    except Exception as exc:  # noqa: BLE001 - SQLAlchemy's errors: a file that is not an Optuna study
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise BtSeekError(f"--study {path}: cannot open it as an Optuna study ({first})") from None
    if opt.trials:  # a resumed study: a sampler seeded afresh would propose its first points again
        opt.sampler = make_sampler(sampler, seed + len(opt.trials))
    begun = opt.user_attrs.get("bt_seek")
    if begun is not None and not isinstance(begun, dict):
        raise BtSeekError(f"--study {path}: its 'bt_seek' settings are a {type(begun).__name__}, not what bt-seek "
                          "writes; give another --study file to start a new one")
    if begun is None:
        opt.set_user_attr("bt_seek", study.signature())
    elif begun != study.signature():
        differ = sorted(k for k in study.signature() if begun.get(k) != study.signature()[k])
        raise BtSeekError(f"--study {path} was begun with other settings ({', '.join(differ)}: "
                          f"{', '.join(f'{k}={begun.get(k)!r}' for k in differ)}); give another --study file to start "
                          "a new one")
    return opt


def lock_study(path: Path) -> int:
    """Hold the study ``path`` for this tuner (``flock`` on ``<path>.lock``): a second tuner on the same study, at
    the same time, is refused rather than racing it for trials and for the ``-best.yaml``. The descriptor to
    close when done (the lock goes with the process in any case)."""
    lock = path.with_name(path.name + ".lock")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(lock, os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0), 0o600)
    except OSError as exc:
        raise BtSeekError(f"--study {path}: cannot open its lock file {lock.name}: {exc.strerror}") from None
    return hold(fd, f"--study {path}: another bt-seek tune is running this study; wait for it, or give another "
                "--study file")


#: What a trial's ``metrics`` must hold for bt-seek to report and compare it (what :func:`metrics` writes).
METRIC_KEYS = ("episodes", "found", "success", "success_ci", "spl", "spl_ci", "time", "time_ci")


def _metrics_problem(m: Any) -> str | None:
    if not isinstance(m, dict) or any(k not in m for k in METRIC_KEYS):
        return "it has no metrics of bt-seek's"
    numbers = [m[k] for k in ("episodes", "found", "success", "spl", "time")]
    pairs = [m[k] for k in ("success_ci", "spl_ci", "time_ci")]
    if (any(not isinstance(v, (int, float)) or isinstance(v, bool) for v in numbers)
            or any(not isinstance(v, (list, tuple)) or len(v) != 2
                   or any(not isinstance(x, (int, float)) or isinstance(x, bool) for x in v) for v in pairs)):
        return "its metrics are not numbers where bt-seek writes numbers"
    return None


def trial_problem(trial: Any, study: Study) -> str | None:
    """Why a finished trial read from a study file cannot be taken as bt-seek's (None when it can): a study is a
    file, and its contents are checked as any input is."""
    import optuna

    if trial.state != optuna.trial.TrialState.COMPLETE:
        return None
    if not isinstance(trial.value, (int, float)) or not math.isfinite(trial.value):
        return f"its value {trial.value!r} is not a finite number"
    problem = _metrics_problem(trial.user_attrs.get("metrics"))
    if problem is not None:
        return problem
    dims = {d.key: d for d in study.space}
    if set(trial.params) != set(dims):
        return f"its parameters ({', '.join(sorted(trial.params)) or 'none'}) are not the space's"
    for key, value in trial.params.items():
        d = dims[key]
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not d.low <= value <= d.high:
            return f"its {key}={value!r} lies outside the space ({d.describe()})"
    return None


def best_trial(opt: Any, study: Study) -> Any:
    """The best complete trial that bt-seek can take (see :func:`trial_problem`).

    Raises:
        BtSeekError: there is none.
    """
    import optuna

    good = [t for t in opt.trials if t.state == optuna.trial.TrialState.COMPLETE and trial_problem(t, study) is None]
    if not good:
        raise BtSeekError("the study has no complete trial that bt-seek can take (each is checked: finite value, "
                          "metrics, values in the space)")
    pick = max if study.objective.direction == "maximize" else min
    return pick(good, key=lambda t: (t.value, -t.number))


def finished(opt: Any) -> list[Any]:
    """The study's trials that ended (complete or pruned)."""
    import optuna

    return [t for t in opt.trials if t.state in (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.PRUNED)]


def run_trials(opt: Any, study: Study, evaluator: Evaluator, trials: int,
               on_done: Callable[[Any], None] | None = None) -> None:
    """Run trials until the study holds ``trials`` finished ones. Each runs the tuning seeds in rungs and
    reports each rung's score, so the pruner can stop it; ``on_done`` gets each trial once it is stored."""
    import optuna

    seeds = study.seeds()
    battery = battery_of(study.tree, study.extra)
    rung = max(1, math.ceil(len(seeds) / study.rungs))

    def objective(trial: Any) -> float:
        values = suggest(trial, study.space)
        rows: list[dict[str, Any]] = []
        for step, start in enumerate(range(0, len(seeds), rung)):
            rows += evaluator.run(overrides_of(values), seeds[start:start + rung], study.worlds)
            m = metrics(rows, battery)
            score = study.objective.score(m)
            if start + rung < len(seeds):
                trial.report(score, step)
                if trial.should_prune():
                    trial.set_user_attr("metrics", _plain(m))
                    raise optuna.TrialPruned()
        trial.set_user_attr("metrics", _plain(m))
        return score

    callbacks = [lambda _study, frozen: on_done(frozen)] if on_done is not None else []
    while len(finished(opt)) < trials:
        opt.optimize(objective, n_trials=1, catch=(), callbacks=callbacks)


def trial_line(trial: Any, opt: Any, study: Study, trials: int) -> str:
    """The line ``bt-seek tune`` prints when a trial ends: its values, its score (or where it was pruned), the best so far."""
    import optuna

    values = ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in trial.params.items())
    m = trial.user_attrs.get("metrics", {})
    shown = f"success {m['found']}/{m['episodes']}" if m else ""
    if trial.state == optuna.trial.TrialState.PRUNED:
        what = f"pruned after {m.get('episodes', 0)} episodes ({shown})"
    else:
        what = f"{study.objective.name} {trial.value:.4g} ({shown})"
    best = best_trial(opt, study)
    return (f"trial {trial.number} ({len(finished(opt))}/{trials}): {values}: {what}; best so far {best.value:.4g} "
            f"(trial {best.number})")


def _plain(m: dict[str, Any]) -> dict[str, Any]:
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in m.items()}


def write_params(path: Path, values: dict[str, Any], study: Study, trial: Any) -> None:
    """The best values as a ``--params`` file, with where they came from."""
    from ..files import write_atomic

    head = (f"# bt-seek tune: trial {trial.number} of {study.tree}, objective {study.objective.name} "
            f"= {trial.value:.6g} on seeds {study.first_seed}-{study.first_seed + study.episodes - 1}\n"
            f"# space: {' '.join(d.describe() for d in study.space)}\n"
            f"# use it: bt-seek run {study.tree} --params {path}\n")
    body = "".join(f"{k}: {v!r}\n" for k, v in values.items())
    write_atomic(path, head + body)


def finish(opt: Any, study: Study, evaluator: Evaluator, out: Path, holdout_episodes: int,
           holdout_first_seed: int) -> Iterator[str]:
    """Write the best trial's values to ``out`` and score them, and the tree as written, on the held-out
    seeds: the lines ``bt-seek tune`` ends with (each world's too, for a robust study)."""
    best = best_trial(opt, study)
    values = dict(best.params)
    write_params(out, values, study, best)
    m = {k: (tuple(v) if isinstance(v, list) else v) for k, v in best.user_attrs["metrics"].items()}
    as_written = bool(best.user_attrs.get("as_written"))
    seeds = study.seeds()
    yield (f"best: trial {best.number} of {len(finished(opt))}: " + ", ".join(f"{k}={v!r}" for k, v in values.items())
           + f" -> {out}")
    yield f"  tuning seeds {seeds[0]}-{seeds[-1]} (the search saw them): {describe(m)}"
    if not holdout_episodes:
        return
    battery = battery_of(study.tree, study.extra)
    held = list(range(holdout_first_seed, holdout_first_seed + holdout_episodes))
    written = evaluator.run([], held, study.worlds)
    # the best trial may be the tree as written (trial 0): its held-out episodes are the same ones, run once
    tuned = written if as_written else evaluator.run(overrides_of(values), held, study.worlds)
    span = f"{held[0]}-{held[-1]}"
    if as_written:
        yield f"  held-out seeds {span} (never seen): the best is the tree as written: {describe(metrics(written, battery))}"
    else:
        yield f"  held-out seeds {span} (never seen), tuned:          {describe(metrics(tuned, battery))}"
        yield f"  held-out seeds {span} (never seen), tree as written: {describe(metrics(written, battery))}"
    if len(study.worlds) > 1:  # tuned values must not exploit one world: each world's own figures
        for w, settings in enumerate(study.worlds):
            name = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in settings)
            yield f"    {name}: tuned {describe(metrics([r for r in tuned if r['world'] == w], battery))}"
            yield f"    {name}: as written {describe(metrics([r for r in written if r['world'] == w], battery))}"
