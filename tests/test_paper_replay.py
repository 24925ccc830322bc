"""The paper's drone, decision for decision: the authors' flight logic as trees, against their seven flight logs.

The flight logs are read from ../shared/seed-data (the tests fail under CI when it is absent, skip
elsewhere). The paper trees with each flight's parameters must reproduce every logged decision;
bt-seek's own trees are measured, not required to.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from bt_seek import Runner, load_tree_file
from conftest import ROOT, FakeWorld
from helpers import FLIGHTS, paper, seed_data

TREES = ROOT / "trees"
def replay(tree: Path, log: Path, sets=(), seed: int = 0, mode: str = "decisions", record=None) -> dict:
    tf = load_tree_file(tree, world="replay", seed=seed, overrides=[f"world.log={log}", f"world.mode={mode}", *sets])
    return Runner(tf, record_dir=record).run(catch_sigint=False).summary["world_report"]


@pytest.mark.parametrize("rel, kind, params, n", FLIGHTS, ids=[f[2] for f in FLIGHTS])
def test_the_paper_trees_reproduce_every_logged_decision(rel, kind, params, n):
    tree, sets = paper(kind, params)
    r = replay(tree, seed_data(rel), sets)
    assert r["decisions"] == n and r["agree"] == n, r["confusion"]


def figure_agreement(name: str) -> list[int]:
    """The per-flight agreement docs/algorithm.md shows, from its figure file (bench/figures.py)."""
    return [f["agree"] for f in json.loads((ROOT / "docs" / "figures" / f"{name}.json").read_text())["results"]["flights"]]


def test_bt_seeks_own_trees_depart_from_the_authors_rule(tmp_path):
    # measured, not required; the figure file docs/algorithm.md is made from must hold what is measured
    agree = total = 0
    per_flight = []
    for rel, kind, _, _ in FLIGHTS:
        r = replay(TREES / f"{kind}.yaml", seed_data(rel))
        agree, total = agree + r["agree"], total + r["decisions"]
        per_flight.append(r["agree"])
        assert r["confusion"]["avoid"].get("avoid", 0) >= 0.9 * sum(r["confusion"]["avoid"].values())
    assert total == 367 and 0.5 < agree / total < 0.9
    assert per_flight == figure_agreement("replay-variant"), "rerun python bench/replay_agreement.py --variant --write"


def test_a_wrong_rule_filtered_versus_previous_falls_below_80_percent(tmp_path):
    agree = total = 0
    per_flight = []
    for rel, kind, params, _ in FLIGHTS:
        tree, sets = paper(kind, params)
        wrong = tmp_path / tree.name
        wrong.write_text(tree.read_text().replace("[RawAboveMean, Run", "[SignalImproved, Run"))
        r = replay(wrong, seed_data(rel), sets)
        agree, total = agree + r["agree"], total + r["decisions"]
        per_flight.append(r["agree"])
    assert agree / total < 0.8, f"{agree} of {total}"
    assert per_flight == figure_agreement("replay-signal-improved"), \
        "rerun python bench/replay_agreement.py --signal-improved --write"


def test_the_free_running_replay_is_still_there_and_says_what_it_measures():
    tree, sets = paper("heat", "heat-trial4")
    r = replay(tree, seed_data("temp/controller/trial4"), sets, mode="free")
    assert r["replay_mode"] == "free" and r["decisions"] == 13 and 0 <= r["agree"] <= 13


@pytest.mark.parametrize("tree, extra", [("heat", []), ("light", []), ("light", ["sensor.quantise=false"]),
                                         ("paper-heat", []), ("paper-light", [])])
def test_a_simulated_run_replayed_through_its_tree_agrees_on_every_decision_with_any_seed(tmp_path, tree, extra):
    path = TREES / f"{tree}.yaml"
    Runner(load_tree_file(path, seed=3, overrides=["run.max_time=60", *extra]), record_dir=tmp_path / "sim").run(
        catch_sigint=False)
    for seed in (3, 9):  # with another seed the tree would draw other tumble angles: the log's are used
        r = replay(path, tmp_path / "sim", extra, seed=seed)
        assert r["decisions"] >= 10 and r["agree"] == r["decisions"], (seed, r["confusion"])


def test_equal_consecutive_readings_are_still_readings(tmp_path):
    # a quantised light run repeats values; each is a reading of its own and enters the window
    from bt_seek_crazyflie.flightlog import read_trajectory

    Runner(load_tree_file(TREES / "light.yaml", seed=4, overrides=["run.max_time=60"]),
           record_dir=tmp_path / "sim").run(catch_sigint=False)
    import csv

    rows = list(csv.DictReader((tmp_path / "sim" / "trajectory.csv").open()))
    readings = len({r["signal_seq"] for r in rows if r["signal"]})
    assert len(read_trajectory(tmp_path / "sim").sensor) == readings


# -- the behaviours, timed on the simulated clock --------------------------------------------------

def harness(node, harness_factory, **ranges):
    h = harness_factory(node)
    h.world.range_values.update(ranges)
    return h


def test_paper_tumble_turns_open_loop_at_72_deg_per_s_then_goes_forward(harness_factory):
    from bt_seek_behaviours.paper import PaperTumble

    h = harness_factory(PaperTumble(name="t", fwd_velocity=0.2), tick_hz=100)
    h.tick()
    angle = float(h.root.feedback_message.split()[2])
    side = 1 if "left" in h.root.feedback_message else -1
    ticks = 1
    while h.tick().name == "RUNNING":
        ticks += 1
    expected = (angle / 72.0 + 0.5) * 100
    assert abs(ticks - expected) <= 1.5
    assert math.degrees(h.world.yaw) == pytest.approx(side * angle, abs=0.8)  # ideal kinematics in the fake world
    assert h.world.cmd == (0.2, 0.0, 0.0)


@pytest.mark.parametrize("beams, strafe, yaw_sign, seconds", [
    ({"left": 0.2, "front": 0.3}, (0.0, -0.1), -1, 1.0 + 20 / 72 + 0.5),
    ({"front": 0.2, "left": 0.2}, (0.0, -0.1), -1, 1.0 + 20 / 72 + 0.5),   # a tie: left comes first
    ({"front": 0.2}, (-0.1, 0.0), 1, 1.0 + 20 / 72 + 0.5),
    ({"right": 0.2}, (0.0, 0.1), 1, 1.0 + 20 / 72 + 0.5),
    ({"back": 0.2}, None, 0, 0.5),
])
def test_paper_avoid_picks_the_manoeuvre_by_the_nearest_beam(harness_factory, beams, strafe, yaw_sign, seconds):
    from bt_seek_behaviours.paper import PaperAvoid

    h = harness(PaperAvoid(name="a", fwd_velocity=0.2), harness_factory, **beams)
    h.period = 0.01
    commands, ticks = [], 0
    while True:
        status = h.tick()
        ticks += 1
        commands.append(h.world.cmd)
        if status.name != "RUNNING":
            break
    assert abs(ticks - seconds * 100) <= 1.5
    if strafe is not None:
        assert commands[0][:2] == strafe and any(c[2] * yaw_sign > 0 for c in commands)
    assert commands[-1] == (0.2, 0.0, 0.0)


def test_the_paper_conditions(harness_factory):
    from bt_seek_behaviours.paper import AnyBeamWithin, RawAboveMean, ReadingAbove

    h = harness(AnyBeamWithin(name="o", obst_threshold=0.35), harness_factory, front=0.35)
    assert h.tick().name == "SUCCESS"  # at the threshold: avoid (the authors' test is "all > threshold")
    h.world.range_values["front"] = 0.351
    assert h.tick().name == "FAILURE"
    h = harness_factory(ReadingAbove(name="r", stop_threshold=30.0))
    assert h.tick(filtered=29.99).name == "FAILURE" and h.tick(filtered=30.0).name == "SUCCESS"
    r = harness_factory(RawAboveMean(name="m"))
    assert r.tick().name == "SUCCESS"  # no reading yet: the scripts started by running
    assert r.tick(filtered=10.0).name == "FAILURE"  # a window of one: the reading is its own mean


# -- the paper trees fly like any other --------------------------------------------------------------

@pytest.mark.parametrize("tree", ["paper-heat", "paper-light"])
def test_the_paper_trees_fly_in_the_simulation_and_their_xml_twins_match(tree, tmp_path):
    s = Runner(load_tree_file(TREES / f"{tree}.yaml", seed=2, overrides=["run.max_time=45"])).run().summary
    x = Runner(load_tree_file(TREES / f"{tree}.xml", seed=2, overrides=["run.max_time=45"])).run().summary
    assert s["ticks"] == x["ticks"] and s["path_length_m"] == x["path_length_m"]
    assert s["outcome"] in ("timeout", "found", "false_declaration") and s["path_length_m"] > 1.0


def test_a_sweep_over_a_paper_tree_works(tmp_path):
    from bt_seek.sweep import parse_grid, run_sweep

    rows = run_sweep(str(TREES / "paper-light.yaml"), tmp_path / "sw", parse_grid(["obst_threshold=0.4,0.5"]), 2, 1,
                     0, ["run.max_time=30"])
    assert len(rows) == 4 and all(r["ticks"] > 100 for r in rows)


def test_params_files_refuse_what_is_not_a_mapping(tmp_path):
    bad = tmp_path / "p.yaml"
    bad.write_text("- window: 10\n")
    r = subprocess.run([sys.executable, "-m", "bt_seek", "run", str(TREES / "paper-heat.yaml"), "--params", str(bad),
                        "--no-record"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2 and f"{bad}:1: a parameters file is a mapping" in r.stderr
    typo = tmp_path / "t.yaml"
    typo.write_text("windw: 10\n")
    r = subprocess.run([sys.executable, "-m", "bt_seek", "run", str(TREES / "paper-heat.yaml"), "--params", str(typo),
                        "--no-record"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 2 and "windw" in r.stderr and "did you mean 'window'" in r.stderr


def test_decisions_in_a_memory_sequence_count_once():
    from bt_seek.engines.compiled import decision_nodes

    tf = load_tree_file(TREES / "heat.yaml")
    from bt_seek.tree.builder import build_tree
    from bt_seek.contracts.registry import registry

    names = [n.name for n in decision_nodes(build_tree(tf, registry()).root)]
    assert names == ["SourceDeclared", "AvoidObstacle", "Run", "Tumble"]  # not "run after tumble"
    assert FakeWorld  # the harness' world
