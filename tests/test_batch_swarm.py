"""A swarm on the batch engine: N rows an episode, the drones seeing and meeting each other as in the reference
world, the runner's team rules, the reference's radio between the drones' C, and one field (a gas swarm's plume
through the reference models)."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys

import numpy as np
import pytest

from bt_seek import BEAM_ANGLES, HORIZONTAL_BEAMS, RANGE_DIRECTIONS, load_tree_file
from bt_seek.contracts.registry import registry
from bt_seek.engines.batch import check_batch, run_batch
from bt_seek.tree.factory import make_batch_world, make_sensor, make_world
from conftest import ROOT

TREES = ROOT / "trees"
HEAT = TREES / "heat.yaml"


def swarm(n: int, *more: str, tree=HEAT):
    return load_tree_file(tree, overrides=[f"scenario.drones={n}", *more])


def test_a_swarm_episode_in_a_batch_does_not_depend_on_its_batch():
    tf = swarm(3)
    seeds = list(range(20000, 20012))  # 36 rows: the batch compacts (whole episodes) as they end
    together = run_batch(tf, seeds)
    for i in (0, 7, 11):
        alone = run_batch(tf, [seeds[i]])[0]
        assert json.dumps(alone, sort_keys=True) == json.dumps(together[i], sort_keys=True)


def test_a_swarm_batch_episode_keeps_the_runners_team_rules():
    rows = run_batch(swarm(3), list(range(20000, 20010)))
    declared = 0
    for r in rows:
        team = r["team"]
        assert r["drones"] == 3 and [m["drone"] for m in team] == [0, 1, 2]
        assert r["path_length_m"] == pytest.approx(sum(m["path_length_m"] for m in team))
        assert r["collisions"] == sum(m["collisions"] for m in team)
        assert r["final_distance_m"] == min(m["final_distance_m"] for m in team)
        ends = [m["end"] for m in team]
        if "declared" in ends:  # the first to declare and land ends the mission: the others were told to land
            declared += 1
            assert r["outcome"] in ("found", "false_declaration")
            assert all(e in ("declared", "team_declared") or e.startswith(("tree_", "battery", "landed"))
                       for e in ends), ends
            times = [m["declared_time_s"] for m in team if m["declared_time_s"] is not None]
            assert r["declared_time_s"] == min(times)
        else:
            assert r["outcome"] == {"timeout": "timeout", "battery": "battery"}.get(ends[0], r["outcome"])
    assert declared >= 8  # heat.yaml's three drones find 96 % held out (docs/results.md)


def _same_episodes_drone_by_drone(tree, overrides, seeds, at_least, scenario=None):
    from bt_seek import Runner

    over = ["scenario.drones=3", "world.range_noise=0", "run.max_time=150", *overrides]
    rows = run_batch(load_tree_file(TREES / tree, overrides=over, scenario=scenario), seeds)
    compared = 0
    for seed, row in zip(seeds, rows):
        ref = Runner(load_tree_file(TREES / tree, overrides=over, seed=seed, scenario=scenario)).run(
            catch_sigint=False).summary
        if ref["collisions"]:
            continue  # contacts are where the engines differ (pymunk's solver against a projection)
        compared += 1
        keys = ("outcome", "declared_time_s", "sim_time_s", "ticks", "collisions", "decisions", "action_time_s")
        assert {k: row[k] for k in keys} == {k: ref[k] for k in keys}, seed
        for mine, theirs in zip(row["team"], ref["team"], strict=True):
            assert (mine["end"], mine["declared_time_s"]) == (theirs["end"], theirs["declared_time_s"]), seed
            assert mine["path_length_m"] == pytest.approx(theirs["path_length_m"], abs=1e-6), seed
            assert mine["final_distance_m"] == pytest.approx(theirs["final_distance_m"], abs=1e-6), seed
    assert compared >= at_least
    return rows


@pytest.mark.parametrize("tree,overrides", [("heat.yaml", []), ("ble.yaml", ["scenario.drone_spacing=2.0"])])
def test_without_the_draws_it_does_not_share_a_batch_swarm_episode_flies_the_reference_swarms(tree, overrides):
    """Each drone's streams are the reference's drone's (its tree's C keyed by its number, bt_seek_init_drone; its
    sensor's), the field is shared as the reference shares it, and the drones share their sub-steps: with the beams'
    noise off, an episode without contact is the reference's, drone by drone."""
    _same_episodes_drone_by_drone(tree, overrides, [20000, 20001, 20002, 20003, 20004, 20005], 4)


@pytest.mark.parametrize("tree,overrides", [
    ("swarm-heat.yaml", []),
    # lossy, late (2.5 ticks), over budget (4 packets a second at 10 ticks) and out of range now and then
    ("swarm-heat.yaml", ["scenario.radio.loss=0.6", "scenario.radio.latency_s=0.25", "scenario.radio.budget_hz=4",
                         "scenario.radio.range_m=3"]),
    ("swarm-heat-spaced.yaml", ["scenario.radio.loss=0.3"]),
])
def test_a_cooperative_batch_swarm_episode_is_the_reference_swarms_radio_and_all(tree, overrides):
    """The cooperative trees' C (TeamBetter and TeamTooClose read the team with self.heard, as derived C) and the
    batch's radio (the reference's channel: its loss draws, latency, budget and range): drone by drone, the
    reference's episodes. The drones act on what they heard: they join and move apart."""
    rows = _same_episodes_drone_by_drone(tree, overrides, [20000, 20001, 20002, 20003, 20004, 20005], 4)
    assert sum(r["decisions"].get("join", 0) for r in rows) >= 20
    if "spaced" in tree:
        assert sum(r["decisions"].get("apart", 0) for r in rows) >= 10


def test_the_radio_changes_a_cooperative_batch_episode_as_it_changes_the_reference():
    """The same seeds with the radio out of range: no drone joins another, and the episodes differ from the lossless
    ones (what was heard was acted on)."""
    tf = load_tree_file(TREES / "swarm-heat.yaml", overrides=["scenario.radio.range_m=0"])
    deaf = run_batch(tf, [20000, 20001, 20002])
    heard = run_batch(load_tree_file(TREES / "swarm-heat.yaml"), [20000, 20001, 20002])
    assert all(r["decisions"].get("join", 0) == 0 for r in deaf)
    assert [r["decisions"] for r in deaf] != [r["decisions"] for r in heard]


def _wall_distance(x: float, y: float, angle: float, w: float, h: float) -> float:
    c, s = math.cos(angle), math.sin(angle)
    ts = [t for t in ((w - x) / c if c > 1e-12 else math.inf, -x / c if c < -1e-12 else math.inf,
                      (h - y) / s if s > 1e-12 else math.inf, -y / s if s < -1e-12 else math.inf)]
    return min(ts)


def test_in_a_batch_the_drones_see_each_other_in_their_beams_as_the_reference_world_has_them():
    reg = registry()
    sees_a_teammate = 0
    for seed in range(8):
        tf = swarm(4, "scenario.arena=[1.6,1.6]", "scenario.source=[0.8,0.8]", "scenario.start_distance=[0.2,0.7]",
                   "scenario.drone_spacing=0.2", "scenario.random_obstacles.count=0", "world.range_noise=0",
                   "world.beam_rays=1", f"run.seed={seed}")
        ref = make_world(tf, reg)
        batch = make_batch_world(tf, reg, make_sensor(tf, reg), [seed])
        assert batch.team == 4 and batch.n == 4
        for k, view in enumerate(ref.drones()):
            pose, got = view.pose(), batch.ranges()[k]
            assert (batch.x[k], batch.y[k], batch.yaw[k]) == pytest.approx((pose.x, pose.y, pose.yaw))
            for j, name in enumerate(RANGE_DIRECTIONS[:4]):
                want = view.ranges()[name]
                assert (math.isnan(got[j]) and want is None) or got[j] == pytest.approx(want, abs=1e-9), (seed, k, name)
                wall = _wall_distance(pose.x, pose.y, pose.yaw + BEAM_ANGLES[name], 1.6, 1.6)
                sees_a_teammate += want is not None and want < wall - 1e-6  # something nearer than the wall
    assert sees_a_teammate >= 3
    assert HORIZONTAL_BEAMS == RANGE_DIRECTIONS[:4]


def test_two_drones_flown_into_each_other_touch_count_a_collision_each_and_do_not_pass_through():
    reg = registry()
    tf = swarm(2, "scenario.arena=[3.0,2.0]", "scenario.source=[2.8,1.8]", "scenario.start=[1.0,1.0]",
               "scenario.drone_starts=[[1.8,1.0]]", "scenario.random_obstacles.count=0")
    w = make_batch_world(tf, reg, make_sensor(tf, reg), [3])
    both = np.ones(2, dtype=bool)
    w.take_off(both, 0.3, 0.5)
    t = 0.0
    for _ in range(15):
        t += 0.1
        w.advance(t)
    toward = np.array([1.0, -1.0])  # drone 0 east, drone 1 west, in each one's body frame
    c, s = np.cos(w.yaw), np.sin(w.yaw)
    closest = math.inf
    for _ in range(40):
        c, s = np.cos(w.yaw), np.sin(w.yaw)
        w.set_velocity(both, c * toward * 0.3, -s * toward * 0.3, np.zeros(2))
        t += 0.1
        w.advance(t)
        closest = min(closest, math.hypot(w.x[0] - w.x[1], w.y[0] - w.y[1]))
    assert list(w.collisions) == [1, 1]  # one contact, counted for both, held while they push
    assert closest >= 2 * w.radius - 0.01  # pushed apart: at most the depth of one sub-step
    assert math.hypot(w.x[0] - w.x[1], w.y[0] - w.y[1]) < 2 * w.radius + 0.01  # still against each other


@pytest.mark.parametrize("tree", ["plume-cast-tuned.yaml", "swarm-plume.yaml"])
def test_a_gas_swarm_in_a_batch_is_the_reference_swarm_in_one_plume(tree):
    """The gas plume's batch form shares one plume between an episode's drones as GasModel.share does (one plume,
    each drone's MOX its own; a teammate's response where it last read): drone by drone, the reference's
    episodes, searching alone and with the shared best."""
    tf = swarm(3, tree=TREES / tree)
    assert check_batch(tf) == []
    reg = registry()
    assert type(make_batch_world(tf, reg, make_sensor(tf, reg), [1, 2]).field).__name__ == "GasBatch"
    rows = _same_episodes_drone_by_drone(tree, [], [20000, 20001, 20002, 20003], 3)
    assert all(r["drones"] == 3 for r in rows)


def test_a_gas_swarm_among_obstacles_in_a_batch_is_the_reference_swarm_and_does_not_depend_on_its_batch():
    """plume-clutter's obstacles hold each episode's puffs back (the plume asks the world about its own episode's
    rows, through compaction): drone by drone the reference's, and an episode alone is the same in a batch."""
    _same_episodes_drone_by_drone("swarm-plume.yaml", [], [20010, 20011, 20012, 20013], 2, scenario="plume-clutter")
    tf = load_tree_file(TREES / "swarm-plume.yaml", overrides=["scenario.drones=2", "run.max_time=120"],
                        scenario="plume-clutter")
    seeds = list(range(20000, 20008))
    together = run_batch(tf, seeds)
    assert len({r["sim_time_s"] for r in together}) > 2  # episodes end apart: the batch compacts between them
    for i in (0, 5, 7):
        alone = run_batch(tf, [seeds[i]])[0]
        assert json.dumps(alone, sort_keys=True) == json.dumps(together[i], sort_keys=True)


def test_the_gas_batch_shares_only_an_episodes_consecutive_rows():
    from bt_seek_gas.gas import GasBatch

    model = make_sensor(swarm(1, tree=TREES / "plume-cast-tuned.yaml"), registry()).binding("sim")
    GasBatch(model, 6).share(np.repeat([0, 3], 3))  # two episodes of three drones
    for leaders in ([0, 0, 2, 2, 2, 2], [1, 1, 1, 4, 4, 4], [0, 0, 0, 0, 4, 4], []):
        with pytest.raises(NotImplementedError):
            GasBatch(model, max(len(leaders), 1)).share(np.array(leaders, dtype=int))


def test_a_tree_whose_shares_do_not_fit_a_packet_is_refused_by_the_batch_as_by_the_runner(tmp_path):
    text = re.sub(r"^scenario:.*$", "scenario:\n  drones: 2", HEAT.read_text(), count=1, flags=re.M)
    path = tmp_path / "sharing.yaml"
    path.write_text(text)
    assert check_batch(load_tree_file(path)) == []  # shares nothing: independent searchers
    from bt_seek.engines import batch as engine

    class Many:
        shares = tuple(f"k{i}" for i in range(12))

    class Root:
        def iterate(self):
            return iter([Many()])

    class Built:
        root = Root()

    class World:
        team = 2

    with pytest.raises(Exception, match=r"12 values make a packet of 63 bytes, over the radio's 60"):
        engine._check_team(Built(), World())


def test_a_batch_sweep_of_a_swarm_keeps_each_drones_path_and_shortest_path(tmp_path):
    out = tmp_path / "s"
    r = subprocess.run([sys.executable, "-m", "bt_seek", "sweep", str(HEAT), "--engine", "batch", "--episodes", "4",
                        "--first-seed", "20000", "--set", "scenario.drones=3", "--out", str(out), "-q"],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "reference" not in r.stderr  # it did not fall back
    rows = [json.loads(x) for x in (out / "episodes.jsonl").read_text().splitlines()]
    assert len(rows) == 4
    for row in rows:
        team = row["team"]
        assert len(team) == 3 and team[0]["shortest_path_m"] == row["shortest_path_m"]
        assert all(m["shortest_path_m"] > 0 for m in team)


def test_one_fit_over_the_team_uses_the_teammates_readings_and_without_them_is_each_drones_own_fit():
    """swarm-ble-fit (ShareReading, FitSourceTeam): with the radio out of range each drone's fit has its own
    readings only, and the episodes are ble-fit.yaml's three drones', decision for decision; with the radio, the
    teammates' readings change the fits, and the drones find the transmitter sooner (docs/results.md, Swarms)."""
    seeds = [20000, 20001, 20002, 20003, 20004, 20005]
    alone = run_batch(load_tree_file(TREES / "ble-fit.yaml", overrides=["scenario.drones=3",
                                                                         "scenario.drone_spacing=2.0"]), seeds)
    deaf = run_batch(load_tree_file(TREES / "swarm-ble-fit.yaml", overrides=["scenario.radio.range_m=0"]), seeds)
    keys = ("outcome", "declared_time_s", "ticks", "decisions", "path_length_m", "team")
    assert [{k: r[k] for k in keys} for r in deaf] == [{k: r[k] for k in keys} for r in alone]
    shared = run_batch(load_tree_file(TREES / "swarm-ble-fit.yaml"), seeds)
    assert [r["decisions"] for r in shared] != [r["decisions"] for r in alone]
    found = [r["declared_time_s"] for r in shared if r["outcome"] == "found"]
    assert len(found) >= 5
