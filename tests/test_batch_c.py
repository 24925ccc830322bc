"""The batch engine ticks the tree's C (``run_batch``, ``bt-seek sweep --engine batch``; ``batch-c`` is the same):
every episode's C ticked in one call a tick, fed by the numpy batch world; a plugin behaviour written only in Python
runs there in its derived C and flies the reference's episodes; a tree with a node that has no C runs on the
reference engine, with one line; a plugin's batch form is deprecated and unused."""

from __future__ import annotations

import json
import os
import sys

import pytest

from bt_seek import load_tree_file
from bt_seek.engines.batch import run_batch
from bt_seek.engines.c.build import find_compiler
from conftest import ROOT
from helpers import bt_seek, installed_plugin

IN_CI = bool(os.environ.get("CI"))
if not IN_CI and find_compiler() is None:  # under CI a missing compiler is a failure, not a skip
    pytest.skip("no C compiler", allow_module_level=True)

TREES = ROOT / "trees"


sys.path.insert(0, str(ROOT / "examples"))
from pyrun_plugin import PyRun  # noqa: E402  (a plugin behaviour written only in Python)


def _heat_with(tmp_path, monkeypatch, cls, max_time, *overrides):
    """heat.yaml with its Run replaced by behaviour ``cls``, registered for the test under its class name."""
    from bt_seek.contracts.registry import registry

    reg = registry()
    reg.names("behaviour")
    monkeypatch.setitem(reg._eps["behaviour"], cls.__name__, reg._eps["behaviour"].get("Run"))
    monkeypatch.setitem(reg._loaded, ("behaviour", cls.__name__), cls)
    tree = tmp_path / f"{cls.__name__}.yaml"
    tree.write_text((TREES / "heat.yaml").read_text().replace("- Run ", f"- {cls.__name__} "))
    return load_tree_file(tree, overrides=[f"run.max_time={max_time}", *overrides])


KEYS = ("outcome", "found", "declared_time_s", "sim_time_s", "ticks", "collisions", "decisions", "action_time_s")


def test_a_python_only_plugin_behaviour_runs_in_its_derived_c_in_a_batch_and_flies_the_reference_episode(
        tmp_path, monkeypatch):
    import dataclasses

    from bt_seek.run.runner import Runner

    tf = _heat_with(tmp_path, monkeypatch, PyRun, 120, "world.range_noise=0")
    seeds = list(range(10000, 10006))
    rows = run_batch(tf, seeds)
    assert any(r["decisions"].get("run", 0) > 0 for r in rows)
    compared = 0
    for seed, row in zip(seeds, rows):  # with the beams' noise off, a batch episode is the reference's (test_batch)
        ref = Runner(dataclasses.replace(tf, run={**tf.run, "seed": seed})).run(catch_sigint=False).summary
        if ref["collisions"]:
            continue
        assert {k: row[k] for k in KEYS} == {k: ref[k] for k in KEYS}, seed
        compared += 1
    assert compared >= 3


def test_sweep_engine_batch_c_gives_the_batch_engines_episodes_and_says_so(tmp_path):
    outs = {}
    for engine in ("batch", "batch-c"):
        out = tmp_path / engine
        r = bt_seek("sweep", str(TREES / "heat.yaml"), "--episodes", "8", "--first-seed", "10000", "--engine", engine,
                    "--workers", "1", "--set", "run.max_time=120", "--out", str(out))
        assert r.returncode == 0, r.stderr
        outs[engine] = out
    assert "on the batch engine (--engine batch-c: the tree's C" in r.stderr
    assert json.loads((outs["batch-c"] / "sweep.json").read_text())["engine"] == "batch"

    def rows(out):
        got = [json.loads(line) for line in (out / "episodes.jsonl").read_text().splitlines()]
        return sorted(({k: v for k, v in g.items() if k != "wall_time_s"} for g in got),
                      key=lambda g: (g["cell"], g["episode"]))

    assert rows(outs["batch"]) == rows(outs["batch-c"])
    old = outs["batch-c"] / "sweep.json"  # a folder begun by bt-seek 0.3 with --engine batch-c resumes on batch
    old.write_text(old.read_text().replace('"engine": "batch"', '"engine": "batch-c"'))
    again = bt_seek("sweep", str(TREES / "heat.yaml"), "--episodes", "9", "--first-seed", "10000", "--engine", "batch",
                    "--workers", "1", "--set", "run.max_time=120", "--out", str(outs["batch-c"]))
    assert again.returncode == 0, again.stderr
    assert len((outs["batch-c"] / "episodes.jsonl").read_text().splitlines()) == 9


def test_a_tree_with_no_c_runs_on_the_reference_engine_with_one_line(tmp_path):
    env = installed_plugin(tmp_path, "bt_seek.behaviours", "Listy", """
        from bt_seek import SeekBehaviour, Status


        class Listy(SeekBehaviour):
            description = "succeeds, keeping a list (outside the subset C is derived from)"

            def update(self):
                seen = [self.now()]
                return Status.SUCCESS if seen else Status.FAILURE
    """)
    tree = tmp_path / "t.yaml"
    tree.write_text((TREES / "heat.yaml").read_text().replace("- Run ", "- Listy\n                            - Run ", 1))
    r = bt_seek("sweep", str(tree), "--episodes", "4", "--engine", "batch-c", "--workers", "1", "--set",
                "run.max_time=30", "--out", str(tmp_path / "o"), env=env)
    assert r.returncode == 0, r.stderr
    warning = [line for line in r.stderr.splitlines() if "--engine batch cannot run" in line]
    assert len(warning) == 1 and "(Listy) has no C form" in warning[0], r.stderr
    assert "running it on the reference engine" in warning[0]
    assert json.loads((tmp_path / "o" / "sweep.json").read_text())["engine"] == "reference"
    assert len((tmp_path / "o" / "episodes.jsonl").read_text().splitlines()) == 4


def test_a_plugins_batch_form_the_c_replaces_warns_once_at_its_class(tmp_path, monkeypatch):
    import warnings

    from bt_seek.errors import BtSeekDeprecationWarning
    from bt_seek_behaviours.motion import Run

    class OldRun(Run):
        """A plugin written before the batch engine ticked C: its own batch form, no longer used."""

        batch_form = "old_plugin.batch:RunLeaf"  # never imported

    tf = _heat_with(tmp_path, monkeypatch, OldRun, 30)
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        rows = run_batch(tf, [10000, 10001])
        run_batch(tf, [10002])  # once per class
    mine = [w for w in seen if issubclass(w.category, BtSeekDeprecationWarning)]
    assert len(mine) == 1, [str(w.message) for w in seen]
    assert "OldRun names a batch form (batch_form = 'old_plugin.batch:RunLeaf'), but the batch engine now ticks" \
        in str(mine[0].message) and mine[0].filename.endswith("test_batch_c.py")
    heat = load_tree_file(TREES / "heat.yaml", overrides=["run.max_time=30"])
    assert [r["outcome"] for r in rows] == [r["outcome"] for r in run_batch(heat, [10000, 10001])]  # Run's C ran


def test_a_plugin_written_against_the_batch_forms_still_imports_and_runs_with_warnings(tmp_path, monkeypatch):
    """The compatibility promise, for bt-seek 0.3's batch forms: a module that subclasses BatchLeaf, a behaviour that
    overrides batch(), and bt_seek.PerEpisodeLeaf all still load; each warns, and the tree runs in its C."""
    import warnings

    import numpy as np

    import bt_seek
    from bt_seek import BatchLeaf, BatchStatus
    from bt_seek.errors import BtSeekDeprecationWarning
    from bt_seek_behaviours.motion import Run

    class RunLeaf(BatchLeaf):  # a 0.3 batch form: it imports and subclasses; nothing runs it
        def update(self, b, m):
            return np.full(self.n, BatchStatus.SUCCESS, dtype=np.int8)

    class OlderRun(Run):
        def batch(self):
            return RunLeaf

    with pytest.warns(BtSeekDeprecationWarning, match="PerEpisodeLeaf is gone"):
        assert bt_seek.PerEpisodeLeaf is BatchLeaf
    tf = _heat_with(tmp_path, monkeypatch, OlderRun, 30)
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        rows = run_batch(tf, [10000, 10001])
    mine = [str(w.message) for w in seen if issubclass(w.category, BtSeekDeprecationWarning)]
    assert len(mine) == 1 and mine[0].startswith("OlderRun overrides batch() to give a batch form"), mine
    heat = load_tree_file(TREES / "heat.yaml", overrides=["run.max_time=30"])
    assert rows == run_batch(heat, [10000, 10001])  # Run's C ran, not the form


def test_one_build_serves_every_set_of_a_trees_parameter_values(tmp_path, monkeypatch):
    """The tree's C is built for its shape; each state is given its own values (a sweep's grid builds once), and
    each set still gives the reference node's episodes."""
    cache = tmp_path / "cache"
    monkeypatch.setenv("BT_SEEK_C_CACHE", str(cache))
    seeds = list(range(10000, 10004))
    rows = {}
    for values in (["fwd_velocity=0.2", "stop_rise=4"], ["fwd_velocity=0.35", "stop_rise=6"]):
        tf = load_tree_file(TREES / "heat.yaml", overrides=["run.max_time=60", *values])
        rows[values[0]] = run_batch(tf, seeds, tree="c")
        assert rows[values[0]] == run_batch(tf, seeds)  # "c" and the default are the same engine
    assert rows["fwd_velocity=0.2"] != rows["fwd_velocity=0.35"]  # the values reached the C
    assert len(list(cache.glob("*.so"))) == 1
