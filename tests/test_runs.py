"""Whole runs: determinism, the record's guarantees, stop conditions, and what a crash leaves."""

from __future__ import annotations

import csv
import json

import pytest

from bt_seek import BtSeekError
from bt_seek.contracts.registry import Registry
from bt_seek.run.runner import Runner
from bt_seek.tree.treefile import load_tree_file

from conftest import SHIPPED_TREES, TREES
from helpers import Explodes


def run(path, tmp_path=None, reg=None, **kwargs):
    tf = load_tree_file(path, **kwargs)
    return Runner(tf, reg=reg, record_dir=tmp_path).run()


@pytest.mark.parametrize("tree", SHIPPED_TREES, ids=lambda p: p.stem)
def test_same_seed_same_trajectory_bit_for_bit(tree, tmp_path):
    a = run(tree, tmp_path / "a", seed=11, overrides=["run.max_time=60"])
    b = run(tree, tmp_path / "b", seed=11, overrides=["run.max_time=60"])
    assert (tmp_path / "a" / "trajectory.csv").read_bytes() == (tmp_path / "b" / "trajectory.csv").read_bytes()
    def strip(s):
        return {k: v for k, v in s.items() if k not in ("wall_time_s", "real_time_factor")}
    assert strip(a.summary) == strip(b.summary)


def test_different_seeds_differ(tmp_path):
    run(TREES / "heat.yaml", tmp_path / "a", seed=1, overrides=["run.max_time=30"])
    run(TREES / "heat.yaml", tmp_path / "b", seed=2, overrides=["run.max_time=30"])
    assert (tmp_path / "a" / "trajectory.csv").read_bytes() != (tmp_path / "b" / "trajectory.csv").read_bytes()


def test_runs_in_one_process_do_not_share_a_blackboard(tmp_path):
    # a run after another run of a different tree must match a fresh run of it
    run(TREES / "light.yaml", tmp_path / "x", seed=4, overrides=["run.max_time=40"])
    run(TREES / "heat.yaml", tmp_path / "a", seed=4, overrides=["run.max_time=40"])
    import py_trees

    assert not any(k.startswith("/bt_seek_run") for k in py_trees.blackboard.Blackboard.storage)
    run(TREES / "heat.yaml", tmp_path / "b", seed=4, overrides=["run.max_time=40"])
    assert (tmp_path / "a" / "trajectory.csv").read_bytes() == (tmp_path / "b" / "trajectory.csv").read_bytes()


def test_found_means_declared_within_the_success_radius():
    s = run(TREES / "heat.yaml", seed=0).summary
    assert s["found"] and s["outcome"] == "found" and not s["false_declaration"]
    assert s["declared_distance_m"] <= s["success_radius_m"]
    assert s["events"][0]["kind"] == "declared"


def test_a_declaration_outside_the_radius_is_a_false_declaration():
    s = run(TREES / "heat.yaml", seed=0, overrides=["stop_rise=0.5"]).summary
    assert not s["found"] and s["false_declaration"] and s["outcome"] == "false_declaration"
    assert s["declared_distance_m"] > s["success_radius_m"]


def test_max_time_ends_the_run():
    s = run(TREES / "heat.yaml", seed=0, overrides=["run.max_time=7.5"]).summary
    assert s["outcome"] == "timeout" and s["sim_time_s"] == pytest.approx(7.5) and s["ticks"] == 76


def test_path_length_and_distances_are_ground_truth():
    s = run(TREES / "heat.yaml", seed=2).summary
    assert s["path_length_m"] >= s["start_distance_m"] - s["final_distance_m"] > 0


def test_an_exception_in_a_behaviour_still_leaves_a_complete_record(tmp_path):
    tree = tmp_path / "crash.yaml"
    tree.write_text("sensor: heat\nworld: sim\nscenario: {arena: [3, 3], start: [1, 1]}\ntree: Explodes\n")
    reg = Registry()
    reg.add("behaviour", "Explodes", Explodes)
    with pytest.raises(BtSeekError, match="behaviour 'Explodes' at node 'Explodes' raised RuntimeError in update"):
        run(tree, tmp_path / "rec", reg=reg)
    rows = list(csv.DictReader((tmp_path / "rec" / "trajectory.csv").open()))
    assert len(rows) == 29 and [int(r["tick"]) for r in rows] == list(range(29))  # the 30th tick raised
    summary = json.loads((tmp_path / "rec" / "summary.json").read_text())
    assert summary["outcome"] == "plugin_error" and "RuntimeError in update() at " in summary["error"]
    assert summary["error"].endswith(": boom")
    assert summary["ticks"] == 29
    assert not list((tmp_path / "rec").glob(".*.tmp"))


def test_registry_rejects_objects_that_break_the_contract():
    reg = Registry()
    with pytest.raises(BtSeekError, match="not a subclass of bt_seek.SeekBehaviour"):
        reg.add("behaviour", "Nope", dict)
    with pytest.raises(BtSeekError, match="unknown sensor 'lihgt'; did you mean 'light'"):
        reg.load("sensor", "lihgt")


def test_summary_json_is_complete_json(tmp_path):
    run(TREES / "light.yaml", tmp_path, seed=1, overrides=["run.max_time=20"])
    data = json.loads((tmp_path / "summary.json").read_text())
    assert data["tree_name"] == "light" and data["sensor_units"] == "lux"


AUTHORS_SCRIPTS = {"paper-heat", "paper-light"}  # the authors' flight logic, measured against their logs


#: BLE's run-and-tumble trees find 60-71 % of held-out episodes (docs/results.md, Strategies): their guard is lower
FOUND_AT_LEAST = {"ble": 5, "ble-probe": 5, "ble-return": 5, "swarm-ble": 5}
#: three drones make three chances of a false declaration (swarm-heat: 4-7 % held out; BLE's lower guard, more:
#: docs/results.md, Swarms)
FALSE_AT_MOST = {"swarm-heat": 2, "swarm-ble": 3}


#: the plume trees find 1-61 % of held-out episodes (docs/results.md, Gas plumes): tests/test_gas.py guards them
#: (swarm-plume: tests/test_swarm.py)
PLUME_TREES = {t.stem for t in SHIPPED_TREES if t.stem.startswith("plume-")} | {"swarm-plume"}


@pytest.mark.parametrize("tree", [t for t in SHIPPED_TREES if t.stem not in AUTHORS_SCRIPTS | PLUME_TREES],
                         ids=lambda p: p.stem)
def test_shipped_trees_find_their_source_without_collisions(tree):
    # a regression guard on ten seeds; the rates over thirty are measured by bench/success_rate.py
    summaries = [run(tree, seed=seed).summary for seed in range(10)]
    assert sum(s["found"] for s in summaries) >= FOUND_AT_LEAST.get(tree.stem, 8)
    assert sum(s["collisions"] == 0 for s in summaries) >= 9
    # the fitted world makes near misses real (docs/results.md: 2-4 % false declarations held out)
    assert sum(s["false_declaration"] for s in summaries) <= FALSE_AT_MOST.get(tree.stem, 1)


def test_the_paper_heat_tree_never_reaches_the_scripts_30_degC_in_the_simulation():
    # a finding, documented in docs/algorithm.md: the script's maximum is out of reach of the simulated fire
    # (and of every logged flight); if the fire model changes, revisit the docs
    summaries = [run(TREES / "paper-heat.yaml", seed=seed, overrides=["run.max_time=120"]).summary for seed in range(3)]
    assert all(s["outcome"] == "timeout" and not s["false_declaration"] for s in summaries)


def test_the_summary_counts_decisions_action_time_and_the_first_approach(tmp_path):
    s = run(TREES / "heat.yaml", tmp_path / "r", seed=3).summary
    with open(tmp_path / "r" / "trajectory.csv") as f:
        rows = list(csv.DictReader(f))
    counted: dict[str, int] = {}
    for r in rows:
        if r["decision"]:
            counted[r["decision"]] = counted.get(r["decision"], 0) + 1
    assert s["decisions"] == dict(sorted(counted.items())) and s["decisions"].get("run", 0) > 0
    period = 1.0 / s["tick_hz"]
    assert sum(s["action_time_s"].values()) == pytest.approx(s["sim_time_s"], abs=2 * period)
    near = [r for r in rows if float(r["distance"]) <= s["success_radius_m"]]
    if near:
        assert s["first_within_time_s"] == pytest.approx(float(near[0]["t"]))
        assert 0 < s["first_within_path_m"] <= s["path_length_m"]
    else:
        assert s["first_within_time_s"] is None
