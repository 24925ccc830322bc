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


def test_a_gas_plume_is_not_shared_between_drones_yet_and_says_so(tmp_path):
    r = subprocess.run([sys.executable, "-m", "bt_seek", "run", str(swarm_tree(tmp_path, 2, "plume-cast")),
                        "--no-record"], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "a swarm (scenario.drones > 1) in one gas plume is not modelled yet" in r.stderr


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


def test_a_swarm_is_refused_where_it_cannot_fly_yet(tmp_path):
    path = swarm_tree(tmp_path, 2)
    r = subprocess.run([sys.executable, "-m", "bt_seek", "run", str(path), "--engine", "c", "--no-record"],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert r.returncode == 2 and "a swarm (scenario.drones: 2) flies on the reference engine" in r.stderr, r.stderr
    from bt_seek.engines.batch import NotCompilable, check_batch

    with pytest.raises(NotCompilable, match=r"the batch world flies one drone \(scenario.drones: 2\)"):
        check_batch(load_tree_file(path))
