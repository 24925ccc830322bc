"""Swarms (issue #39): several drones in one arena (``scenario.drones``), each with its own tree, blackboard, sensor
and streams; one drone is the one-drone run, bit for bit."""

from __future__ import annotations

import csv
import json
import math
import re
import subprocess
import sys

import pytest

from bt_seek import BtSeekError, Param, Runner, load_tree_file
from bt_seek.section import to_section
from bt_seek_sensors.heat import Heat
from bt_seek_sensors.light import Light
from bt_seek_sim import scenario as scen
from bt_seek_sim.world import SimWorld
from conftest import ROOT
from helpers import installed_plugin

TREES = ROOT / "trees"


def defaults(params: tuple[Param, ...], **over) -> dict:
    values = {p.name: p.default for p in params}
    values.update(over)
    return values


def make_world(scenario: dict, seed: int = 0, sensor=None, **options) -> SimWorld:
    sensor = sensor or Heat(defaults(Heat.params))
    opts = defaults(SimWorld.params, **{"range_noise": 0.0, **options})
    return SimWorld(options=opts, scenario=to_section(scenario, "test.yaml", 1, "scenario"), sensor=sensor,
                    seed=seed)


def fly_all(world: SimWorld) -> None:
    for d in world.drones():
        d.take_off(0.3, 1.0)
    t = world.clock.now()
    while not all(d.flying for d in world.drones()):
        t += 0.1
        world.advance(t)


def swarm_tree(tmp_path, n: int, name: str = "heat", extra: str = "") -> object:
    text = re.sub(r"^scenario:.*$", lambda m: f"{m.group(0)}\n  drones: {n}\n{extra}".rstrip("\n"),
                  (TREES / f"{name}.yaml").read_text(), count=1, flags=re.M)
    path = tmp_path / f"{name}-{n}.yaml"
    path.write_text(text)
    return path


# -- the arena ------------------------------------------------------------------------------------------------

def test_other_drones_start_apart_clear_of_obstacles_and_drone_0_where_one_drone_would():
    base = {"arena": [4.0, 3.0], "source": [3.0, 1.5], "start_distance": [1.0, 2.5],
            "obstacles": [{"disc": [2.0, 1.5, 0.3]}]}
    one = scen.parse(to_section(base, "t.yaml", 1, "scenario"), 7, 0.056)
    five = scen.parse(to_section({**base, "drones": 5, "drone_spacing": 0.6}, "t.yaml", 1, "scenario"), 7, 0.056)
    assert (five.start, five.start_yaw, five.obstacles) == (one.start, one.start_yaw, one.obstacles)
    assert five.drones == 5 and one.drones == 1 and one.team == ()
    points = [five.start, *((x, y) for x, y, _ in five.team)]
    for i, (x, y) in enumerate(points):
        assert five.clearance(x, y) > 0.056
        assert 1.0 - 1e-9 <= math.hypot(x - 3.0, y - 1.5) <= 2.5 + 1e-9  # start_distance holds for each
        for px, py in points[:i]:
            assert math.hypot(x - px, y - py) >= 0.6
    again = scen.parse(to_section({**base, "drones": 5, "drone_spacing": 0.6}, "t.yaml", 1, "scenario"), 7, 0.056)
    assert again.team == five.team  # a function of the seed
    assert "team" in five.to_json() and "team" not in one.to_json()


@pytest.mark.parametrize("scenario, words", [
    ({"drones": 16, "drone_spacing": 2.0}, "16 drones do not fit in the 4 x 3 m arena"),
    ({"drones": 17}, "drones"),
    ({"drones": 2, "drone_spacing": 0.05}, "less than a drone's width"),
    ({"drones": 3, "drone_starts": [[1.0, 1.0]]}, "must list the starts of drones 1 .. 2"),
    ({"drones": 2, "drone_starts": [[1.02, 1.5]]}, "under drone_spacing 0.5 m"),
    ({"drones": 2, "drone_starts": [[9.0, 1.0]]}, "outside the arena"),
])
def test_a_swarm_that_does_not_fit_is_one_line_naming_the_file_and_line(scenario, words):
    base = {"arena": [4.0, 3.0], "source": [3.0, 1.5], "start": [1.0, 1.5]}
    with pytest.raises(BtSeekError) as err:
        scen.parse(to_section({**base, **scenario}, "t.yaml", 1, "scenario"), 0, 0.056)
    text = str(err.value)
    assert words in text and "\n" not in text and "t.yaml" in text, text


def test_drones_collide_with_each_other_and_never_pass_through():
    w = make_world({"arena": [4.0, 3.0], "source": [3.5, 2.5], "start": [1.0, 1.5], "start_yaw": 0.0,
                    "drones": 2, "drone_starts": [[2.0, 1.5]]})
    a, b = w.drones()
    assert a is w
    fly_all(w)
    b.set_velocity(-0.3, 0.0, 0.0)  # b faces +x too: backwards, toward a; a flies forward, toward b
    a.set_velocity(0.3, 0.0, 0.0)
    t = w.clock.now()
    closest = 10.0
    for _ in range(40):
        t += 0.1
        w.advance(t)
        closest = min(closest, math.hypot(a.pose().x - b.pose().x, a.pose().y - b.pose().y))
    assert a.ground_truth().collisions >= 1 and b.ground_truth().collisions >= 1
    assert closest >= 2 * 0.056 - 5e-3  # pymunk keeps them apart (to a few mm of solver overlap)


def test_a_drone_sees_another_in_its_beams():
    w = make_world({"arena": [4.0, 3.0], "source": [3.5, 2.5], "start": [1.0, 1.5], "start_yaw": 0.0,
                    "drones": 2, "drone_starts": [[2.0, 1.5]]})
    a, b = w.drones()
    w.advance(0.2)
    assert a.ranges()["front"] == pytest.approx(1.0 - 0.056, abs=2e-3)  # b's disc, 1 m ahead
    assert b.ranges()["back"] == pytest.approx(1.0 - 0.056, abs=2e-3)  # and b sees a behind it
    alone = make_world({"arena": [4.0, 3.0], "source": [3.5, 2.5], "start": [1.0, 1.5], "start_yaw": 0.0})
    alone.advance(0.2)
    assert alone.ranges()["front"] == pytest.approx(3.0, abs=2e-3)  # without it: the wall


def test_the_drones_sense_one_field_each_with_its_own_sensor():
    w = make_world({"arena": [4.0, 3.0], "source": [3.0, 1.5], "start": [1.0, 1.5], "drones": 3}, seed=5)
    models = [d.reading_source() for d in w.drones()]
    assert len({id(m) for m in models}) == 3
    assert len({m.ambient for m in models}) == 1  # heat: the same day's air for every drone
    w.advance(5.0)
    assert len({d.signal().value for d in w.drones()}) == 3  # each its own noise and place
    light = make_world({"arena": [4.0, 3.0], "source": [3.0, 1.5], "start": [1.0, 1.5], "drones": 2}, seed=5,
                       sensor=Light(defaults(Light.params)))
    light.advance(2.0)
    assert light.drones()[0].signal().value != light.drones()[1].signal().value


def _gas_world(n: int, starts: list | None = None, seed: int = 4) -> SimWorld:
    from bt_seek_gas.gas import Gas

    scenario = {"arena": [10.0, 6.0], "source": [1.5, 3.0], "start": [3.0, 3.0], "drones": n}
    if starts:
        scenario["drone_starts"] = starts
    return make_world(scenario, seed=seed, sensor=Gas(defaults(Gas.params)))


def _readings(world: SimWorld, seconds: float) -> list[list[float]]:
    out = [[] for _ in world.drones()]
    t = world.clock.now()
    seq = [-1] * len(out)
    while t < seconds:
        t += 0.1
        world.advance(t)
        for k, d in enumerate(world.drones()):
            s = d.signal()
            if s is not None and s.seq != seq[k]:
                seq[k] = s.seq
                out[k].append(s.value)
    return out


def test_a_swarm_flies_in_one_gas_plume_each_drone_with_its_own_sensor():
    """One plume for every drone: stepped once an instant, each drone's MOX response at its own place. Drone 0
    reads what it reads alone (the plume is its, stepped as alone); a drone 1 m downwind of the leak on the
    plume's axis reads it far more than one 2.5 m across the wind, and two drones in the same place read the same
    plume through their own noise."""
    alone = _readings(_gas_world(1), 30.0)[0]
    w = _gas_world(3, [[2.5, 3.0], [3.0, 0.5]])
    models = [d.reading_source() for d in w.drones()]
    assert models[0]._team is models[1]._team is models[2]._team is not None
    assert {id(m._m.plume) for m in models} == {id(models[0]._m.plume), id(None)}  # one plume: drone 0's
    team = _readings(w, 30.0)
    assert team[0] == alone  # drone 0, on the ground at (3, 3), bit for bit
    on_axis, across = sum(team[1]) / len(team[1]), sum(team[2]) / len(team[2])
    assert on_axis > 0.5 and across < 0.1 * on_axis, (on_axis, across)
    assert len(team[1]) == len(team[2]) == len(alone)
    # the plume's concentration at several points is its concentration at each
    plume = models[0]._m.plume
    xs, ys = [0.5, 1.0, 2.0], [0.0, 0.1, -0.2]
    import numpy as np

    for x, y, c in zip(xs, ys, plume.points(np.array(xs), np.array(ys))):
        assert c == pytest.approx(plume.concentration(np.array([x]), np.array([y]))[0], rel=1e-12)


def test_a_gas_swarm_runs_and_its_drones_search_one_plume(tmp_path):
    r = subprocess.run([sys.executable, "-m", "bt_seek", "run", str(swarm_tree(tmp_path, 3, "plume-cast-tuned")),
                        "--seed", "10001", "--out", str(tmp_path / "rec"), "--no-rrd", "-q"], capture_output=True,
                       text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    summary = json.loads((tmp_path / "rec" / "summary.json").read_text())
    assert summary["drones"] == 3 and len(summary["team"]) == 3 and summary["outcome"] in ("found", "declared", "timeout")


# -- the runner ------------------------------------------------------------------------------------------------

def test_drones_1_is_the_one_drone_run_bit_for_bit(tmp_path):
    path = swarm_tree(tmp_path, 1)
    for seed in (3, 10001):
        plain = Runner(load_tree_file(TREES / "heat.yaml", seed=seed), keep_trajectory=True).run(catch_sigint=False)
        one = Runner(load_tree_file(path, seed=seed), keep_trajectory=True).run(catch_sigint=False)
        assert one.trajectory == plain.trajectory
        keys = ("outcome", "sim_time_s", "ticks", "path_length_m", "collisions", "final_distance_m", "decisions")
        assert {k: one.summary[k] for k in keys} == {k: plain.summary[k] for k in keys}
        assert "team" not in one.summary and "drones" not in one.summary


def test_each_drone_flies_its_own_tree_and_the_record_keeps_every_trajectory(tmp_path):
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "bt_seek", "run", str(swarm_tree(tmp_path, 3)), "--seed", "10000",
                        "--out", str(out)], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["drones"] == 3 and [d["drone"] for d in summary["team"]] == [0, 1, 2]
    with (out / "team.csv").open() as f:
        rows = list(csv.DictReader(f))
    by = {k: [r for r in rows if r["drone"] == str(k)] for k in range(3)}
    assert len(by[0]) == len(by[1]) == len(by[2]) == summary["ticks"]  # every drone, every tick
    with (out / "trajectory.csv").open() as f:
        own = list(csv.DictReader(f))
    assert [r["x"] for r in own] == [r["x"] for r in by[0]]  # trajectory.csv is drone 0's
    paths = [sum(math.dist((float(a["true_x"]), float(a["true_y"])), (float(b["true_x"]), float(b["true_y"])))
                 for a, b in zip(by[k], by[k][1:])) for k in range(3)]
    assert summary["path_length_m"] == pytest.approx(sum(paths), rel=1e-5)  # the team's path
    for k in range(3):
        assert summary["team"][k]["path_length_m"] == pytest.approx(paths[k], rel=1e-5)
        assert by[k][0]["action"] == "takeoff"
    starts = {(by[k][0]["true_x"], by[k][0]["true_y"]) for k in range(3)}
    assert len(starts) == 3
    assert any(d["end"] == "declared" for d in summary["team"]) == (summary["outcome"] in ("found",
                                                                                          "false_declaration"))
    assert (out / "summary.png").stat().st_size > 10_000


def test_a_swarm_run_is_a_function_of_its_tree_world_and_seed(tmp_path):
    path = swarm_tree(tmp_path, 3)
    runs = [Runner(load_tree_file(path, seed=10004)).run(catch_sigint=False).summary for _ in range(2)]
    keys = ("outcome", "sim_time_s", "ticks", "path_length_m", "collisions", "team")
    assert {k: runs[0][k] for k in keys} == {k: runs[1][k] for k in keys}


def test_when_one_drone_declares_the_others_land_and_the_run_ends_declared(tmp_path):
    path = swarm_tree(tmp_path, 3)
    for seed in range(10000, 10012):
        s = Runner(load_tree_file(path, seed=seed)).run(catch_sigint=False).summary
        ends = [d["end"] for d in s["team"]]
        if "declared" in ends:
            assert s["outcome"] in ("found", "false_declaration")
            assert all(e in ("declared", "team_declared") or e.startswith(("tree_", "battery", "landed"))
                       for e in ends), ends
            declared = [d for d in s["team"] if d["end"] == "declared"]
            assert s["declared_time_s"] == pytest.approx(min(d["declared_time_s"] for d in declared))
            return
    pytest.fail("no seed of 12 declared")


@pytest.mark.parametrize("tree,overrides", [
    ("swarm-heat.yaml", ["scenario.radio.loss=0.3", "scenario.radio.latency_s=0.15"]),
    ("swarm-heat-spaced.yaml", []),
])
def test_a_cooperative_swarm_with_engine_c_double_is_the_reference_swarm(tree, overrides):
    """--engine c-double: each drone's tree is its C (its streams keyed by its number), packing its own packets
    (bt_seek_share) and hearing the others' (bt_seek_hear) through the runner's radio: the reference's run, drone by
    drone; the float build (the drone's) flies too."""
    def run(engine, seed):
        tf = load_tree_file(TREES / tree, overrides=["run.max_time=120", *overrides], seed=seed)
        return Runner(tf, engine=engine).run(catch_sigint=False).summary

    joined = 0
    for seed in (20000, 20001, 20004):
        ref, c = run("reference", seed), run("c-double", seed)
        keys = ("outcome", "declared_time_s", "ticks", "collisions", "decisions", "action_time_s", "team",
                "path_length_m")
        assert {k: c[k] for k in keys} == {k: ref[k] for k in keys}, seed
        joined += ref["decisions"].get("join", 0)
    assert joined >= 5  # the drones acted on what they heard
    assert run("c", 20000)["outcome"] in ("found", "false_declaration", "timeout")


# -- the radio and what the drones share ---------------------------------------------------------------------------

def test_what_a_drone_shares_reaches_the_others_and_radio_csv_says_what_became_of_every_packet(tmp_path):
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, "-m", "bt_seek", "run", str(TREES / "swarm-heat.yaml"), "--seed", "10000",
                        "--out", str(out)], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    with (out / "radio.csv").open() as f:
        packets = list(csv.DictReader(f))
    assert packets and {p["outcome"] for p in packets} == {"delivered"}  # lossless, in range, within budget
    assert {p["bytes"] for p in packets} <= {"3", "8", "13", "18"}  # header + 5 bytes a value shared
    assert {(p["sender"], p["receiver"]) for p in packets} == {(a, b) for a in "012" for b in "012" if a != b}
    assert summary["decisions"].get("join", 0) > 0  # a drone flew to a teammate's best


def test_a_radio_that_loses_every_packet_leaves_each_drone_alone(tmp_path):
    path = TREES / "swarm-heat.yaml"
    lossy = Runner(load_tree_file(path, seed=10000, overrides=["scenario.radio.loss=1.0"])).run(
        catch_sigint=False).summary
    assert lossy["decisions"].get("join", 0) == 0
    alone = Runner(load_tree_file(TREES / "heat.yaml", seed=10000, overrides=["scenario.drones=3"])).run(
        catch_sigint=False).summary  # the same drones without the radio's behaviours
    assert lossy["drones"] == alone["drones"] == 3
    again = Runner(load_tree_file(path, seed=10000, overrides=["scenario.radio.loss=0.3"])).run(catch_sigint=False)
    twice = Runner(load_tree_file(path, seed=10000, overrides=["scenario.radio.loss=0.3"])).run(catch_sigint=False)
    assert again.summary["team"] == twice.summary["team"]  # the radio's losses are a function of the seed


def run_leaf(cls, keys, out=("team_x", "team_y")):
    """Tick a fresh ``cls`` node once with the blackboard ``keys``: its status's name and the blackboard's ``out``."""
    from conftest import Harness

    h = Harness(cls("node"))
    try:
        for k, v in keys.items():
            h.set(k, v)
        h.root.tick_once()
        return h.root.status.name, {k: h.get(k) for k in out}
    finally:
        h.close()


def test_team_better_picks_the_fresh_far_best_and_ignores_the_rest():
    from bt_seek import Pose
    from bt_seek_behaviours.team import TeamBetter

    pose = Pose(1.0, 1.0, 0.3, 0.0)
    team = {1: {"best_rise": 4.0, "best_x": 3.0, "best_y": 1.0, "age_s": 0.1},
            2: {"best_rise": 6.0, "best_x": 2.0, "best_y": 2.0, "age_s": 9.0},  # stale
            3: {"best_rise": 9.0, "best_x": 1.1, "best_y": 1.0, "age_s": 0.1},  # here already
            4: {"best_x": 0.0, "best_y": 0.0, "age_s": 0.1}}  # its best not heard
    status, bb = run_leaf(TeamBetter, {"team": team, "best_rise": 2.0, "pose": pose})
    assert status == "SUCCESS" and (bb["team_x"], bb["team_y"]) == (3.0, 1.0)
    status, _ = run_leaf(TeamBetter, {"team": team, "best_rise": 3.8, "pose": pose})  # within team_margin 0.5
    assert status == "FAILURE"
    assert run_leaf(TeamBetter, {"team": None, "best_rise": None, "pose": pose})[0] == "FAILURE"  # one drone


def test_team_too_close_moves_spacing_away_from_the_nearest_fresh_teammate():
    from bt_seek import Pose
    from bt_seek_behaviours.team import TeamTooClose

    pose = Pose(1.0, 1.0, 0.3, 0.0)
    team = {1: {"place_x": 1.3, "place_y": 1.0, "age_s": 0.1},   # 0.3 m east
            2: {"place_x": 1.0, "place_y": 0.8, "age_s": 0.1},   # 0.2 m south: the nearest
            3: {"place_x": 1.0, "place_y": 1.05, "age_s": 9.0},  # nearer, but stale
            4: {"best_rise": 9.0, "age_s": 0.1}}                 # its place not heard
    out = ("apart_x", "apart_y")
    status, bb = run_leaf(TeamTooClose, {"team": team, "pose": pose}, out)
    assert status == "SUCCESS" and bb["apart_x"] == pytest.approx(1.0) and bb["apart_y"] == pytest.approx(1.5)
    far = {1: {"place_x": 1.6, "place_y": 1.0, "age_s": 0.1}}  # 0.6 m: beyond spacing 0.5
    assert run_leaf(TeamTooClose, {"team": far, "pose": pose}, out)[0] == "FAILURE"
    same = {1: {"place_x": 1.0, "place_y": 1.0, "age_s": 0.1}}  # on the same spot: away along +x
    status, bb = run_leaf(TeamTooClose, {"team": same, "pose": pose}, out)
    assert status == "SUCCESS" and (bb["apart_x"], bb["apart_y"]) == (1.5, 1.0)
    assert run_leaf(TeamTooClose, {"team": None, "pose": pose}, out)[0] == "FAILURE"  # one drone


def test_spaced_drones_share_their_places_and_move_apart(tmp_path):
    """swarm-heat-spaced: each drone's place goes out with its best (packets of more than ShareBest's three values),
    and drones that start closer than spacing move apart."""
    out = tmp_path / "spaced"
    r = subprocess.run([sys.executable, "-m", "bt_seek", "run", str(TREES / "swarm-heat-spaced.yaml"), "--seed", "2",
                        "--out", str(out), "--max-time", "20", "--set", "scenario.drone_spacing=0.3",
                        "--set", "spacing=1.0"], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    with (out / "radio.csv").open() as f:
        sizes = {int(p["bytes"]) for p in csv.DictReader(f)}
    assert max(sizes) > 18 and sizes <= {3 + 5 * k for k in range(6)}  # header + 5 bytes a value, up to five
    with (out / "team.csv").open() as f:
        assert "apart" in {row["action"] for row in csv.DictReader(f)}
    assert json.loads((out / "summary.json").read_text())["decisions"].get("apart", 0) > 0


def test_a_share_nobody_writes_and_shares_over_a_packet_are_refused_on_one_line(tmp_path):
    env = installed_plugin(tmp_path, "bt_seek.behaviours", "Leaky", """
        from bt_seek import SeekBehaviour, Status


        class Leaky(SeekBehaviour):
            writes = ("mine",)
            shares = ("mine", "yours")

            def update(self):
                return Status.SUCCESS
    """)
    tree = tmp_path / "t.yaml"
    tree.write_text((TREES / "heat.yaml").read_text().replace("- SignalRisen ", "- Leaky\n                      - SignalRisen ", 1))
    r = subprocess.run([sys.executable, "-m", "bt_seek", "validate", str(tree)], capture_output=True, text=True,
                       env=env, cwd=tmp_path, timeout=300)
    assert r.returncode == 2 and "shares blackboard key 'yours', which it does not write" in r.stdout, r.stdout
    big = tmp_path / "big"
    big.mkdir()
    keys = tuple(f"k{i}" for i in range(12))
    env = installed_plugin(big, "bt_seek.behaviours", "Chatty", f"""
        from bt_seek import SeekBehaviour, Status


        class Chatty(SeekBehaviour):
            writes = {keys!r}
            shares = {keys!r}

            def update(self):
                return Status.SUCCESS
    """)
    tree2 = big / "t.yaml"
    tree2.write_text(tree.read_text().replace("Leaky", "Chatty"))
    r = subprocess.run([sys.executable, "-m", "bt_seek", "validate", str(tree2)], capture_output=True, text=True,
                       env=env, cwd=big, timeout=300)
    found = [x for x in r.stdout.splitlines() if "12 values make a packet of 63 bytes, over the radio's 60" in x]
    assert r.returncode == 2 and len(found) == 1 and "t.yaml" in found[0], r.stdout + r.stderr


def test_a_bad_radio_setting_names_its_line_and_range(tmp_path):
    text = (TREES / "swarm-heat.yaml").read_text().replace("    loss: 0.0 ", "    loss: 2.0 ")
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    r = subprocess.run([sys.executable, "-m", "bt_seek", "run", str(path), "--no-record"], capture_output=True,
                       text=True, cwd=ROOT, timeout=300)
    line = next(i for i, x in enumerate(text.splitlines(), 1) if "loss: 2.0" in x)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and f"bad.yaml:{line}" in r.stderr, r.stderr
    assert "loss" in r.stderr and "1" in r.stderr


def test_a_swarm_sweep_takes_the_batch_engine_cooperative_or_not_gas_or_not():
    from bt_seek.sweep import parse_grid
    from bt_seek.sweep.execution import choose_engine

    c = choose_engine("batch", str(TREES / "heat.yaml"), ROOT / "nowhere", parse_grid([]), 400, 2, ["scenario.drones=3"])
    assert c.engine == "batch"  # independent searchers: tests/test_batch_swarm.py
    c = choose_engine("auto", str(TREES / "swarm-heat.yaml"), ROOT / "nowhere", parse_grid([]), 400, 2, [])
    assert c.engine == "batch"  # the team perception is C, the radio the batch's (tests/test_batch_swarm.py)
    c = choose_engine("auto", str(TREES / "swarm-plume.yaml"), ROOT / "nowhere", parse_grid([]), 400, 2, [])
    assert c.engine == "batch"  # one plume, through the reference models (tests/test_batch_swarm.py)


def test_one_drone_of_any_size_needs_no_spacing():
    """drone_spacing holds only between drones: a wide one-drone world is not refused for it."""
    sc = scen.parse(to_section({"arena": [4.0, 3.0], "source": [3.0, 1.5], "start": [1.0, 1.5]}, "t.yaml", 1,
                               "scenario"), 0, 0.3)
    assert sc.team == ()


@pytest.mark.parametrize("tuned,origin,team", [("swarm-plume-tuned", "swarm-plume", True),
                                               ("plume-cast-tuned-3", "plume-cast-tuned", False)])
def test_the_gas_trees_tuned_for_three_drones_are_their_origins_with_other_values(tuned, origin, team):
    """swarm-plume-tuned and its baseline plume-cast-tuned-3 change only the values the header's tune searched
    (the same twelve, and the two team parameters for the shared best), and fly three drones."""
    import yaml

    new, old = (yaml.safe_load((ROOT / "trees" / f"{n}.yaml").read_text()) for n in (tuned, origin))
    assert new["tree"] == old["tree"] and new["sensor"] == old["sensor"] and new["run"] == old["run"]
    def arena(scenario):
        return {k: v for k, v in scenario.items() if k not in ("drones", "drone_spacing")}

    assert new["scenario"]["drones"] == 3 and arena(new["scenario"]) == arena(old["scenario"])
    searched = {"rise_level", "surge_time", "approach_level", "approach_speed", "near_level", "near_hits", "near_peak",
                "cast_leg", "cast_growth", "cast_drift", "surge_speed", "cast_speed"} | (
                   {"team_margin", "max_age"} if team else set())
    changed = {k for k in old["parameters"] if new["parameters"][k] != old["parameters"][k]}
    assert set(new["parameters"]) == set(old["parameters"]) and changed <= searched and len(changed) >= 10
    header = (ROOT / "trees" / f"{tuned}.yaml").read_text().split("\nversion:")[0]
    assert all(f"--space {k}=" in header for k in searched)  # the command that made it is in its header
    tf = load_tree_file(ROOT / "trees" / f"{tuned}.yaml")
    assert tf.scenario.value(scen.SCENARIO_PARAMS_BY_NAME["drones"]) == 3
