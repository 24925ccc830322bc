"""The replay world: recorded flights through a tree, decisions compared, bad logs refused."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import pytest

from bt_seek import Pose, load_tree_file
from bt_seek.run.runner import Runner
from bt_seek_crazyflie.flightlog import FlightLogWriter, read_flight
from helpers import seed_data

ROOT = Path(__file__).resolve().parents[1]
HEAT = ROOT / "trees" / "heat.yaml"
LIGHT = ROOT / "trees" / "light.yaml"
SEED = ROOT.parent / "shared" / "seed-data"
BT_SEEK = [sys.executable, "-m", "bt_seek.cli"]


def replay(tree, log, out, seed=0):
    tf = load_tree_file(tree, world="replay", seed=seed, overrides=[f"world.log={log}"])
    result = Runner(tf, record_dir=out).run(catch_sigint=False)
    rows = list(csv.DictReader((out / "replay.csv").open()))
    return result, rows


def test_a_simulated_run_replays_with_the_same_decisions(tmp_path):
    original = Runner(load_tree_file(HEAT, seed=5), record_dir=tmp_path / "sim").run(catch_sigint=False)
    assert original.summary["found"]
    result, rows = replay(HEAT, tmp_path / "sim", tmp_path / "replay", seed=5)
    assert len(rows) >= 8 and {r["recorded"] for r in rows} == {"run", "tumble", "avoid", "declare"}
    # the tree sees at each tick what it saw when it flew, so it decides the same, decision for decision
    assert all(r["agree"] == "1" for r in rows), rows
    assert result.summary["outcome"] in ("declared", "landed")
    # deterministic: the same replay twice gives the same file
    _, again = replay(HEAT, tmp_path / "sim", tmp_path / "replay2", seed=5)
    assert again == rows


def test_an_authors_heat_flight_replays_decision_by_decision(tmp_path):
    log = seed_data("temp/controller/trial3")
    recorded = (log / "action.csv").read_text().split()
    result, rows = replay(HEAT, log, tmp_path / "rec")
    assert len(rows) == len([line for line in (log / "action.csv").read_text().splitlines() if line.strip()])
    names = {"1": "run", "2": "tumble", "3": "avoid"}
    assert [r["recorded"] for r in rows] == [names[line.split(",")[1].strip()]
                                            for line in (log / "action.csv").read_text().splitlines() if line.strip()]
    assert int(rows[0]["t_ms"]) == int(recorded[0].rstrip(","))  # on the drone's own clock
    assert all(r["tree"] in ("run", "tumble", "avoid", "settle", "declare", "land", "takeoff", "") for r in rows)
    assert any(r["tree"] for r in rows)


def test_an_authors_light_flight_replays(tmp_path):
    log = seed_data("light/trial1")
    result, rows = replay(LIGHT, log, tmp_path / "rec")
    assert rows and result.summary["world"] == "replay"


def test_the_world_writes_what_the_replay_reads(tmp_path):
    w = FlightLogWriter(tmp_path / "flight", "temp")
    for i in range(50):
        w.pos(1000 + 10 * i, Pose(0.01 * i, 0.0, 0.3, 0.0))
        w.ranges(1000 + 10 * i, {"left": 500, "front": 8191 if i % 2 else 1200, "right": 300, "back": 900})
        if i % 20 == 0:
            w.sensor(1000 + 10 * i, 15.0 + i)
    w.action(1100, "takeoff")
    w.action(1200, "run")
    w.action(1250, "run")
    w.action(1300, "tumble")
    w.close()
    f = read_flight(tmp_path / "flight")
    assert f.t0_ms == 1000 and f.pos.shape == (50, 4) and f.sensor.shape == (3, 2)
    assert f.actions.tolist() == [[0.2, 1.0], [0.3, 2.0]]
    assert f.ranges[0, 2] == pytest.approx(1.2)
    assert (tmp_path / "flight" / "action.csv").read_text() == "1200, 1\n1300, 2\n"


def cli(*args):
    return subprocess.run([*BT_SEEK, *args], capture_output=True, text=True, cwd=ROOT)


def test_replay_without_a_log_is_a_usage_error(tmp_path):
    r = cli("run", str(HEAT), "--world", "replay", "--out", str(tmp_path / "rec"))
    assert r.returncode == 2 and "needs a recorded flight: --log DIR" in r.stderr
    assert not (tmp_path / "rec").exists()


def test_replay_of_a_missing_folder_names_it(tmp_path):
    r = cli("run", str(HEAT), "--world", "replay", "--log", str(tmp_path / "nowhere"), "--out", str(tmp_path / "rec"))
    assert r.returncode == 2 and "nowhere: no such folder" in r.stderr and len(r.stderr.splitlines()) == 1
    assert not (tmp_path / "rec").exists()


def test_a_malformed_log_line_is_named_with_its_line(tmp_path):
    d = tmp_path / "flight"
    d.mkdir()
    (d / "pos.csv").write_text("100,0,0,0.3\n110,0,zero,0.3\n")
    (d / "temp.csv").write_text("100,15\n")
    r = cli("run", str(HEAT), "--world", "replay", "--log", str(d), "--out", str(tmp_path / "rec"))
    assert r.returncode == 2 and f"{d / 'pos.csv'}:2: expected 4 numbers" in r.stderr
    assert not (tmp_path / "rec").exists()


def test_a_log_without_the_sensors_file_names_the_file_it_wants(tmp_path):
    d = tmp_path / "flight"
    d.mkdir()
    (d / "pos.csv").write_text("100,0,0,0.3\n")
    r = cli("run", str(LIGHT), "--world", "replay", "--log", str(d))
    assert r.returncode == 2 and "no sensor log" in r.stderr and "intensity.csv" in r.stderr


def test_a_log_whose_times_never_advance_is_refused(tmp_path):
    # a record whose every row has one time: nothing to replay, said in one line
    folder = tmp_path / "rec"
    folder.mkdir()
    head = "t,x,y,z,yaw,signal,left,front,right,back,action\n"
    (folder / "trajectory.csv").write_text(head + "".join(f"1.0,{k * 0.01},0,0.3,0,20,,,,,run\n" for k in range(20)))
    r = subprocess.run([sys.executable, "-m", "bt_seek", "run", str(HEAT), "--world", "replay", "--log", str(folder),
                        "--no-record", "-q"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "every row has the same time (1 s): nothing to replay" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("name", ["inf", "1e3", "true", "null"])
def test_a_log_folder_named_like_a_yaml_value_is_a_folder(tmp_path, name):
    # --log is a path: never read as YAML (once `--log inf` was the number inf)
    r = subprocess.run([sys.executable, "-m", "bt_seek", "run", str(HEAT), "--world", "replay", "--log", name,
                        "--no-record", "-q"], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 2 and f"{name}: no such folder" in r.stderr, r.stderr
