"""Sweeps: the same numbers whatever the worker count, resuming, the report, and bad grids."""

from __future__ import annotations

import json
import math
import os
import socket
import subprocess
import sys

import pytest

from bt_seek import BtSeekError
from bt_seek.sweep import check_cells, episode_seed, parse_grid, run_sweep, wilson, write_report
from bt_seek.tree.treefile import load_tree_file

from conftest import TREES
from helpers import bt_seek

TREE = str(TREES / "heat.yaml")
FAST = ["run.max_time=120"]


def test_one_and_two_workers_give_identical_episodes(tmp_path):
    cells = parse_grid(["fwd_velocity=0.15,0.25"])
    one = run_sweep(TREE, tmp_path / "one", cells, 3, 1, 5, FAST)
    two = run_sweep(TREE, tmp_path / "two", cells, 3, 2, 5, FAST)
    assert one == two and len(one) == 6
    assert {r["seed"] for r in one} == {episode_seed(5, c, e) for c in (0, 1) for e in range(3)}


def test_a_local_ray_gives_the_same_episodes_as_the_process_pool(tmp_path):
    pytest.importorskip("ray") if not os.environ.get("CI") else None
    cells = parse_grid(["fwd_velocity=0.15,0.25"])
    local = run_sweep(TREE, tmp_path / "local", cells, 3, 2, 5, FAST)
    on_ray = run_sweep(TREE, tmp_path / "ray", cells, 3, 2, 5, FAST, backend="ray")  # Ray on 127.0.0.1
    assert on_ray == local and len(on_ray) == 6
    assert (tmp_path / "ray" / "episodes.jsonl").read_text().count("\n") == 6


def _closed_port():
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def test_a_ray_address_that_does_not_answer_is_a_clear_error_and_writes_nothing(tmp_path):
    pytest.importorskip("ray") if not os.environ.get("CI") else None
    port = _closed_port()
    r = bt_seek("sweep", "trees/heat.yaml", "--episodes", "2", "--backend", "ray", "--address", f"127.0.0.1:{port}",
                "--out", str(tmp_path / "s"))
    assert r.returncode == 2, r.stderr
    assert r.stderr.strip().splitlines()[-1] == (f"bt-seek: error: --address 127.0.0.1:{port}: no Ray cluster "
                                                 "answers there (Connection refused)")
    assert not (tmp_path / "s").exists()


def test_ray_address_auto_without_a_cluster_says_how_to_start_one(tmp_path):
    pytest.importorskip("ray") if not os.environ.get("CI") else None
    env = {k: v for k, v in os.environ.items() if k != "RAY_ADDRESS"}
    env["TMPDIR"] = str(tmp_path)
    r = subprocess.run([sys.executable, "-m", "bt_seek.cli", "sweep", TREE, "--backend", "ray", "--address", "auto",
                        "--out", str(tmp_path / "s")], capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 2 and "no running Ray cluster found" in r.stderr and "ray start --head" in r.stderr
    assert not (tmp_path / "s").exists()


def test_address_without_the_ray_backend_is_refused(tmp_path):
    r = bt_seek("sweep", "trees/heat.yaml", "--address", "auto", "--out", str(tmp_path / "s"))
    assert r.returncode == 2 and "--address needs --backend ray" in r.stderr and not (tmp_path / "s").exists()


def test_an_interrupted_sweep_resumes_without_rerunning(tmp_path):
    cells = parse_grid(["obst_threshold=0.3,0.4"])
    first = run_sweep(TREE, tmp_path / "s", cells, 2, 1, 0, FAST)
    lines = (tmp_path / "s" / "episodes.jsonl").read_text().splitlines()
    (tmp_path / "s" / "episodes.jsonl").write_text("\n".join(lines[:3]) + "\n" + lines[3][:20])  # a torn last line
    again = run_sweep(TREE, tmp_path / "s", cells, 3, 1, 0, FAST)
    assert [r for r in again if r["episode"] < 2] == first and len(again) == 6
    rows = [json.loads(x) for x in (tmp_path / "s" / "episodes.jsonl").read_text().splitlines()
            if x.startswith("{") and x.endswith("}")]
    assert len(rows) == 3 + 3  # three kept, the torn one and two new ones ran
    with pytest.raises(BtSeekError, match="holds a different sweep"):
        run_sweep(TREE, tmp_path / "s", parse_grid(["obst_threshold=0.5"]), 1, 1, 0, FAST)


def test_report_table_and_files(tmp_path):
    run_sweep(TREE, tmp_path / "r", parse_grid([]), 4, 1, 0, FAST)
    table = write_report(tmp_path / "r")
    assert "(defaults)" in table and "| 4 |" in table
    assert (tmp_path / "r" / "report.md").read_text().count("|") > 10
    assert (tmp_path / "r" / "report.png").read_bytes()[:4] == b"\x89PNG"


def test_wilson_interval():
    assert wilson(0, 10)[0] == 0.0 and wilson(10, 10)[1] == 1.0
    lo, hi = wilson(27, 30)
    assert 0.73 < lo < 0.75 and 0.96 < hi < 0.98


def test_bad_grids_fail_before_any_episode(tmp_path):
    with pytest.raises(BtSeekError, match="did you mean 'fwd_velocity'"):
        check_cells(TREE, parse_grid(["fwd_velocty=0.1"]), [])
    with pytest.raises(BtSeekError, match="must be a finite number"):
        check_cells(TREE, parse_grid(["fwd_velocity=0.1,fast"]), [])
    with pytest.raises(BtSeekError, match="expected key=value"):
        parse_grid(["fwd_velocity"])
    r = bt_seek("sweep", "trees/heat.yaml", "--grid", "run_tme=1,2", "--out", str(tmp_path / "bad"))
    assert r.returncode == 2 and "did you mean 'run_time'" in r.stderr
    assert not (tmp_path / "bad").exists()


def test_scenario_files_replace_the_tree_files_scenario(tmp_path):
    from conftest import ROOT

    tf = load_tree_file(TREE, scenario="clutter-10")
    assert tf.scenario["arena"] == [10.0, 10.0] and tf.scenario["random_obstacles"]["cover"] == 0.1
    tf = load_tree_file(str(TREES / "paper-sim.yaml"), scenario=ROOT / "scenarios" / "paper-sim.yaml")
    assert tf.world.options["sensor_noise"] == 0.0 and tf.world.options["physics_hz"] == 100
    with pytest.raises(BtSeekError, match="unknown scenario 'clutter-50'; did you mean 'clutter-5'"):
        load_tree_file(TREE, scenario="clutter-50")
    bad = tmp_path / "bad.yaml"
    bad.write_text("scenario: {arena: [3, 3]}\nworlds: {}\n")
    with pytest.raises(BtSeekError, match="unknown key 'worlds'"):
        load_tree_file(TREE, scenario=bad)


def test_obstacle_cover_sets_the_count():
    import math

    from bt_seek.run.runner import make_sensor, make_world
    from bt_seek.contracts.registry import registry

    tf = load_tree_file(TREE, scenario="clutter-15", seed=3)
    world = make_world(tf, registry(), make_sensor(tf, registry()))
    cover = sum(math.pi * o.r ** 2 for o in world.sc.obstacles) / 100.0
    assert 0.10 < cover < 0.20 and len(world.sc.obstacles) > 40


def test_sweep_cli_with_a_scenario(tmp_path):
    r = bt_seek("sweep", "trees/heat.yaml", "--scenario", "heat-flight", "--episodes", "2", "--workers", "1",
                "--set", "run.max_time=60", "--out", str(tmp_path / "s"), "-q")
    assert r.returncode == 0, r.stderr
    assert "scenario" in (tmp_path / "s" / "report.md").read_text()
    r = bt_seek("sweep", "trees/heat.yaml", "--scenario", "moon", "--out", str(tmp_path / "m"))
    assert r.returncode == 2 and "unknown scenario 'moon'" in r.stderr and not (tmp_path / "m").exists()


def test_shortest_path_straight_and_around_a_wall():
    from bt_seek.metrics import shortest_path_length

    scene = {"arena": [4, 4], "start": [0.5, 2.0], "source": [3.5, 2.0], "success_radius": 0.5, "obstacles": [],
             "drone_radius": 0.056}
    assert shortest_path_length(scene) == pytest.approx(2.5, abs=0.06)
    scene["obstacles"] = [{"box": [2.0, 2.0, 0.2, 3.0]}]
    around = shortest_path_length(scene)
    assert 3.7 < around < 4.3  # over the end of the wall at y = 3.5 (+ the drone's radius)
    scene["obstacles"] = [{"box": [2.0, 2.0, 0.2, 4.0]}]
    assert shortest_path_length(scene) is None  # walled off


def test_report_has_t_over_t_star_and_spl(tmp_path):
    rows = run_sweep(TREE, tmp_path / "t", parse_grid([]), 2, 1, 0, FAST)
    assert all(r["t_star_s"] and r["shortest_path_m"] <= r["path_length_m"] + 0.2 for r in rows)
    assert "T/T* median | SPL" in write_report(tmp_path / "t")


def test_baselines_bracket_the_strategy():
    from bt_seek.run.runner import Runner

    def found(tree, seeds=range(4)):
        return [Runner(load_tree_file(str(TREES / tree), seed=s, overrides=["run.max_time=200"])).run().summary
                for s in seeds]

    oracle = found("baselines/heat-oracle.yaml")
    walk = found("baselines/heat-random-walk.yaml")
    assert sum(s["found"] for s in oracle) >= 3
    times = sorted(s["declared_time_s"] for s in oracle if s["found"])
    assert times[len(times) // 2] < 120
    assert sum(s["found"] for s in walk) <= 2


def test_the_oracle_fails_clearly_without_ground_truth(harness_factory):
    from bt_seek_behaviours.baselines import OracleTurn
    from bt_seek import Status

    h = harness_factory(OracleTurn("oracle"))  # the fake world reports no ground truth
    assert h.tick() == Status.FAILURE and "no ground truth" in h.root.feedback_message


def test_first_seed_runs_named_seeds_the_same_in_every_cell(tmp_path):
    cells = parse_grid(["fwd_velocity=0.2,0.3"])
    rows = run_sweep(TREE, tmp_path / "s", cells, 3, 1, 0, ["run.max_time=20"], first_seed=10000)
    assert sorted((r["cell"], r["seed"]) for r in rows) == [(c, 10000 + k) for c in (0, 1) for k in range(3)]
    assert episode_seed(0, 1, 2, 10000) == 10002
    write_report(tmp_path / "s")
    report = (tmp_path / "s" / "report.md").read_text()
    assert "run seeds 10000-10002 in every cell" in report
    with pytest.raises(BtSeekError):  # resuming with other seeds is refused, not mixed
        run_sweep(TREE, tmp_path / "s", cells, 3, 1, 0, ["run.max_time=20"], first_seed=20000)


def test_the_cli_takes_first_seed(tmp_path):
    out = tmp_path / "s"
    r = bt_seek("sweep", TREE, "--episodes", "2", "--first-seed", "500", "--set", "run.max_time=15",
                "--workers", "1", "-q", "--out", str(out))
    assert r.returncode == 0, r.stderr
    seeds = sorted(json.loads(line)["seed"] for line in (out / "episodes.jsonl").read_text().splitlines())
    assert seeds == [500, 501]


def test_median_and_mean_intervals():
    from bt_seek.sweep.statistics import mean_ci, median_ci

    values = [float(v) for v in range(1, 202)]  # median 101
    m, lo, hi = median_ci(values)
    assert m == 101 and lo < 101 < hi and hi - lo < 40
    m, lo, hi = mean_ci(values)
    assert m == 101 and lo < 101 < hi and mean_ci(values) == (m, lo, hi)  # seeded
    assert all(math.isnan(x) for x in median_ci([]) + mean_ci([]))


def test_a_sweep_does_not_resume_over_an_edited_tree_file(tmp_path):
    tree = tmp_path / "heat.yaml"
    tree.write_text(open(TREE).read())
    run_sweep(str(tree), tmp_path / "s", parse_grid([]), 1, 1, 0, FAST)
    tree.write_text(tree.read_text().replace("run_time: 1.0", "run_time: 1.5"))
    with pytest.raises(BtSeekError, match="tree file has changed"):
        run_sweep(str(tree), tmp_path / "s", parse_grid([]), 2, 1, 0, FAST)
    assert len((tmp_path / "s" / "episodes.jsonl").read_text().splitlines()) == 1  # nothing mixed in


def test_a_worker_reads_each_cells_tree_file_once_and_episodes_differ_only_in_the_seed(tmp_path, monkeypatch):
    from bt_seek.sweep import execution
    from bt_seek.sweep.grid import Cell

    tree = str(TREES / "heat.yaml")
    reads = []
    real = execution.load_tree_file
    monkeypatch.setattr(execution, "load_tree_file", lambda *a, **kw: reads.append(a) or real(*a, **kw))
    execution._parsed.cache_clear()
    cell = Cell(0, (("fwd_velocity", 0.2),))
    episodes = [execution.episode_tree(tree, cell, seed, ["run.max_time=30"]) for seed in (7, 8, 7)]
    assert len(reads) == 1  # one read and check for three episodes
    for tf, seed in zip(episodes, (7, 8, 7)):
        fresh = load_tree_file(tree, overrides=cell.overrides(["run.max_time=30"]), seed=seed)
        assert tf.run == fresh.run and tf.overrides == fresh.overrides and tf.scenario.to_plain() == fresh.scenario.to_plain()
    # an edited file is read again (a Ray worker outlives its sweep)
    edited = tmp_path / "heat.yaml"
    edited.write_text((TREES / "heat.yaml").read_text())
    execution.episode_tree(str(edited), cell, 1, [])
    edited.write_text((TREES / "heat.yaml").read_text().replace("fwd_velocity: 0.3", "fwd_velocity: 0.25"))
    assert execution.episode_tree(str(edited), cell, 1, []).parameters["fwd_velocity"] == 0.25 and len(reads) == 3
    # and an episode run from the cached file is the episode run from a fresh read
    a = execution.run_episode(tree, cell, 0, 3, ["run.max_time=30"])
    execution._parsed.cache_clear()
    b = execution.run_episode(tree, cell, 0, 3, ["run.max_time=30"])
    assert a == b


def test_a_batch_sweep_says_its_progress_from_the_ticks_while_its_chunks_run(tmp_path, monkeypatch):
    """The batch engine's episodes come back a chunk at a time: progress is said from the episode-ticks stepped, not
    as a burst of one episode each when a chunk is in (issue 40: it began at 'ETA 5467 s')."""
    from bt_seek.cli.commands import _eta_line
    from bt_seek.sweep import execution

    monkeypatch.setattr(execution, "PROGRESS_EVERY_S", 0.01)  # said many times however fast the machine
    calls = []
    rows = run_sweep(str(TREES / "heat.yaml"), tmp_path / "s", parse_grid([]), 120, 1, 0, [],
                     lambda *a: calls.append(a), engine="batch")
    assert len(rows) == 120
    during = [c for c in calls if len(c) == 4 and c[0] < 120]
    assert all(0 <= c[3] < 1 for c in during) and any(c[3] > 0.1 for c in during), calls  # while the chunk ran
    shares = [c[3] for c in during]
    assert shares == sorted(shares)
    assert {c[0] for c in calls if c[0] > 0} == {120}  # the chunk's rows said together, never 1, 2, 3, ... of 120
    assert _eta_line(0, 400, 2.0, 0.1) == "0/400 episodes, 10% of the ticks, ETA 18 s"
    assert _eta_line(200, 400, 10.0, None) == "200/400 episodes, 20.0/s, ETA 10 s"
    assert _eta_line(0, 400, 0.0, None) is None


def test_a_swarms_spl_is_its_finders():
    """SPL of a swarm episode: the drone that declared first, over its own shortest path (the team's summed path
    over drone 0's shortest would punish every drone that searched)."""
    from bt_seek.sweep.statistics import spl_values

    def member(k, path, shortest, t):
        return {"drone": k, "path_length_m": path, "shortest_path_m": shortest, "declared_time_s": t}

    one = {"found": True, "collisions": 0, "path_length_m": 4.0, "shortest_path_m": 2.0}
    team = {**one, "path_length_m": 30.0, "team": [member(0, 10.0, 2.0, None), member(1, 6.0, 3.0, 20.0),
                                                   member(2, 14.0, 4.0, 25.0)]}
    tie = {**team, "team": [member(0, 10.0, 2.0, 20.0), member(1, 6.0, 3.0, 20.0)]}
    failed = {**team, "found": False}
    nobody = {**team, "found": False, "team": [member(0, 10.0, 2.0, None), member(1, 6.0, 3.0, None)]}
    assert spl_values([one, team, tie, failed, nobody]) == [0.5, 0.5, 0.2, 0.0, 0.0]
