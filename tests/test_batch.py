"""The batch engine against the reference engine.

(a) Node by node: the batch engine ticks the tree's C, which tests/test_c_engine.py holds to the reference node by
    node, tick for tick, on the same input streams (and on random trees).
(b) Episode by episode: with the beams' noise off (the one set of draws the two engines do not
    share) and no contact, a batch episode flies the reference episode of its seed.
Also: an episode's result does not depend on what else is in its batch; sweeps run on the batch
engine, refuse to mix engines in one folder, and fall back (with a warning) for a tree it cannot run.
(c), the agreement in distribution over 1000 held-out episodes, is a benchmark
(``bench/batch_agreement.py``), as it takes minutes.
"""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from bt_seek import load_tree_file
from bt_seek.engines.batch import NotCompilable, check_batch, run_batch
from zoos import NODE_ZOO, tree_of
from bt_seek.contracts.registry import registry
from conftest import ROOT

TREES = ROOT / "trees"


def test_a_tree_with_a_node_without_c_says_which(tmp_path):
    tf = load_tree_file(TREES / "baselines" / "heat-oracle.yaml")
    with pytest.raises(NotCompilable, match=r"\(OracleTurn\) has no C form: it reads the world"):
        check_batch(tf)
    check_batch(load_tree_file(TREES / "ble.yaml"))  # a sensor model without a batch form runs per episode
    tf = tree_of(tmp_path, NODE_ZOO.replace("- AlwaysSuccess", "- Parallel: {children: [AlwaysSuccess]}"))
    with pytest.raises(NotCompilable, match=r"\(Parallel\) has no C form"):
        check_batch(tf)
    with pytest.raises(ValueError, match=r"the numpy machine is gone"):
        run_batch(load_tree_file(TREES / "heat.yaml"), [1], tree="numpy")


# -- (b) episode by episode -------------------------------------------------------------------------

KEYS = ("outcome", "found", "declared_time_s", "sim_time_s", "ticks", "collisions", "decisions", "action_time_s")


@pytest.mark.parametrize("tree,overrides", [("heat.yaml", []), ("paper-light.yaml", ["world.sensor_noise=0"]),
                                            ("paper-sim.yaml", ["world.sensor_noise=0"]), ("ble.yaml", [])])
def test_without_the_draws_it_does_not_share_a_batch_episode_flies_the_reference_episode(tree, overrides):
    """The heat model's draws are the reference's own, and so are the BLE model's (it runs per episode,
    PerEpisodeField); the light model's are not, so it runs noiseless."""
    from bt_seek.run.runner import Runner

    tf = load_tree_file(TREES / tree, overrides=["world.range_noise=0", "run.max_time=150", *overrides])
    seeds = [10000, 10001, 10002, 10003, 10004, 10005]
    rows = run_batch(tf, seeds)
    for seed, row in zip(seeds, rows):
        ref = Runner(dataclasses.replace(tf, run={**tf.run, "seed": seed})).run(catch_sigint=False).summary
        if ref["collisions"]:
            continue  # contacts are where the engines differ (pymunk's solver against a projection)
        assert {k: row[k] for k in KEYS} == {k: ref[k] for k in KEYS}, seed
        for k in ("path_length_m", "final_distance_m", "start_distance_m"):
            assert row[k] == pytest.approx(ref[k], abs=1e-6), (seed, k)


def test_the_batch_line_of_sight_is_the_reference_worlds():
    from bt_seek.engines.batch import _world_batch
    from bt_seek.run.runner import make_sensor, make_world

    tf = load_tree_file(TREES / "heat.yaml", overrides=["scenario.random_obstacles.count=4"])
    seeds = list(range(10000, 10012))
    world = _world_batch(tf, registry(), make_sensor(tf), seeds)
    refs = [make_world(dataclasses.replace(tf, run={**tf.run, "seed": seed})) for seed in seeds]
    rng = np.random.default_rng(7)
    for _ in range(40):
        a, b = rng.uniform(0, 3.6, (len(seeds), 2)), rng.uniform(0, 2.2, (len(seeds), 2))
        got = world._line_of_sight(a, b)
        rows = [3, 5, 11]
        assert list(world._line_of_sight(a[rows], b[rows], rows=rows)) == [got[i] for i in rows]
        assert list(got) == [ref.line_of_sight(tuple(a[i]), tuple(b[i])) for i, ref in enumerate(refs)]
    for ref in refs:
        ref.close()


def test_an_episode_does_not_depend_on_its_batch():
    tf = load_tree_file(TREES / "heat.yaml", overrides=["run.max_time=60"])
    alone = run_batch(tf, [10007])[0]
    together = run_batch(tf, list(range(10000, 10040)))
    assert together[7] == alone
    assert run_batch(tf, list(range(10000, 10040))) == together  # and it is a function of its seed


# -- sweeps ------------------------------------------------------------------------------------------

def _sweep(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "bt_seek", "sweep", *args], cwd=cwd, capture_output=True,
                          text=True, timeout=600)


def test_a_batch_sweep_writes_every_episode_and_keeps_its_engine(tmp_path):
    out = tmp_path / "s"
    r = _sweep(str(TREES / "heat.yaml"), "--engine", "batch", "--episodes", "6", "--workers", "2",
               "--grid", "fwd_velocity=0.25,0.3", "--set", "run.max_time=40", "--out", str(out), "-q")
    assert r.returncode == 0, r.stderr
    lines = (out / "episodes.jsonl").read_text().splitlines()
    assert len(lines) == 12 and "12 episodes" in r.stdout
    import json

    assert json.loads((out / "sweep.json").read_text())["engine"] == "batch"
    same = ("--grid", "fwd_velocity=0.25,0.3", "--set", "run.max_time=40", "--out", str(out), "-q")
    again = _sweep(str(TREES / "heat.yaml"), "--engine", "reference", "--episodes", "6", *same)
    assert again.returncode == 2
    assert "was begun with --engine batch" in again.stderr and len(again.stderr.strip().splitlines()) == 1
    more = _sweep(str(TREES / "heat.yaml"), "--episodes", "8", *same)  # auto: on the engine it was begun with
    assert more.returncode == 0, more.stderr
    assert len((out / "episodes.jsonl").read_text().splitlines()) == 16
    assert "on the batch engine" in (out / "report.md").read_text()


def test_a_batch_sweep_of_a_tree_it_cannot_run_falls_back_with_a_warning(tmp_path):
    r = _sweep(str(TREES / "baselines" / "heat-oracle.yaml"), "--engine", "batch", "--episodes", "1", "--set",
               "run.max_time=3", "--out", str(tmp_path / "s"), "-q")
    assert r.returncode == 0, r.stderr
    assert "--engine batch cannot run" in r.stderr and "(OracleTurn) has no C form" in r.stderr
    assert "running it on the reference engine" in r.stderr


def test_auto_takes_the_batch_engine_where_it_applies_and_pays(tmp_path):
    from bt_seek.sweep import parse_grid
    from bt_seek.sweep.execution import AUTO_BATCH_PER_WORKER, choose_engine

    cells, heat, oracle = parse_grid([]), str(TREES / "heat.yaml"), str(TREES / "baselines" / "heat-oracle.yaml")
    big = AUTO_BATCH_PER_WORKER * 2

    def pick(*args):
        c = choose_engine(*args)
        return c.engine, c.warning

    assert pick("auto", heat, tmp_path / "new", cells, big, 2, []) == ("batch", None)
    assert pick("auto", heat, tmp_path / "new", cells, big - 1, 2, []) == ("reference", None)
    assert "under 50 episodes a worker" in choose_engine("auto", heat, tmp_path / "new", cells, big - 1, 2, []).reason
    engine, why = pick("auto", oracle, tmp_path / "new", cells, 10 * big, 2, [])  # says why, naming the node
    assert engine == "reference" and "--engine auto" in why and "'OracleTurn'" in why and "no C form" in why
    assert pick("reference", heat, tmp_path / "new", cells, 10 * big, 2, []) == ("reference", None)
    engine, why = pick("batch", oracle, tmp_path / "new", cells, 4, 2, [])
    assert engine == "reference" and "(OracleTurn) has no C form" in why
    ble = str(TREES / "ble.yaml")  # a sensor model without a batch form of its own runs per episode
    assert pick("auto", ble, tmp_path / "new", cells, big, 2, []) == ("batch", None)
    assert pick("batch", heat, tmp_path / "new", cells, 4, 2, []) == ("batch", None)
    assert choose_engine("batch", heat, tmp_path / "new", cells, 4, 2, []).line(4) == (
        "sweep: 4 episodes on the batch engine (--engine batch: the tree's C, every episode of a batch in one call)")
    begun = tmp_path / "begun"
    begun.mkdir()
    (begun / "sweep.json").write_text('{"engine": "batch"}')
    assert pick("auto", heat, begun, cells, 4, 2, []) == ("batch", None)  # a folder keeps its engine
