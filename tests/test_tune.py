"""bt-seek tune: Optuna over seeded episodes, a resumable study, the best values scored on held-out seeds."""

from __future__ import annotations

import math
import os
import signal
import subprocess
import time

import pytest

from bt_seek import BtSeekError
from bt_seek.sweep import tune as t
from conftest import ROOT, bt_seek_cmd

# Optuna is in the test extra: under CI its absence is a failure, not a skip
optuna = __import__("optuna") if os.environ.get("CI") else pytest.importorskip("optuna")

HEAT = str(ROOT / "trees" / "heat.yaml")
#: small, quick trials: six episodes of at most 60 s, one rung
QUICK = ["--episodes", "6", "--rungs", "1", "--pruner", "none", "--workers", "1", "--set", "run.max_time=60"]


def _tune(tmp_path, *args, timeout=600):
    return subprocess.run([*bt_seek_cmd(), "tune", HEAT, "--space", "fwd_velocity=0.15..0.45", "--space", "window",
                           "--study", str(tmp_path / "s.db"), *QUICK, *args],
                          capture_output=True, text=True, timeout=timeout, cwd=tmp_path)


def _trials(path):
    study = optuna.load_study(study_name="bt-seek-tune", storage=f"sqlite:///{path}")
    return [tr for tr in study.trials if tr.state.is_finished()]


@pytest.mark.slow
def test_a_tune_writes_the_best_values_as_params_and_scores_them_on_held_out_seeds(tmp_path):
    r = _tune(tmp_path, "--trials", "3", "--holdout-episodes", "6")
    assert r.returncode == 0, r.stderr
    assert "trial 0 (1/3): fwd_velocity=0.3, window=30" in r.stderr  # trial 0: the tree as written
    assert "tuning seeds 0-5 (the search saw them): success" in r.stdout
    assert "tune: trials of 6 episodes on the batch engine" in r.stderr  # the engine is said, as sweep says it
    if "best: trial 0 " in r.stdout:  # the tree as written is best: its held-out episodes run once, one line
        assert "held-out seeds 10000-10005 (never seen): the best is the tree as written: success" in r.stdout
        assert "tuned:" not in r.stdout
    else:
        assert "held-out seeds 10000-10005 (never seen), tuned:" in r.stdout
        assert "held-out seeds 10000-10005 (never seen), tree as written:" in r.stdout
    best = tmp_path / "s-best.yaml"
    text = best.read_text()
    assert "fwd_velocity:" in text and "window:" in text
    trials = _trials(tmp_path / "s.db")
    assert len(trials) == 3 and trials[0].params == {"fwd_velocity": 0.3, "window": 30}
    assert all(0.15 <= tr.params["fwd_velocity"] <= 0.45 and 1 <= tr.params["window"] <= 100_000 for tr in trials)
    # the params file is one that run takes
    run = subprocess.run([*bt_seek_cmd(), "run", HEAT, "--params", str(best), "--no-record", "-q",
                          "--set", "run.max_time=5"], capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr


class FakeEvaluator:
    """Episodes whose success rises with fwd_velocity (an episode of seed s finds the source when its own
    threshold, spread over 0-1 by the seed, is below (fwd_velocity - 0.1) / 0.4): a landscape the pruner sees."""

    def run(self, overrides, seeds, worlds=None):
        speed = float(next(o for o in overrides if o.startswith("fwd_velocity=")).split("=")[1])
        return [{"found": (s * 37 % 100) / 100 < (speed - 0.1) / 0.4, "collisions": 0, "declared_time_s": 50.0,
                 "path_length_m": 2.0, "shortest_path_m": 1.0, "episode": s} for s in seeds]


def test_the_pruner_stops_clearly_worse_trials_after_their_first_rung(tmp_path):
    study = t.Study(HEAT, [t.Dimension("fwd_velocity", 0.1, 0.5)], t.parse_objective("success"), episodes=30,
                    first_seed=0, extra=[], rungs=3)
    opt = t.open_study(tmp_path / "s.db", study, "tpe", "median", seed=1)
    lines = []
    t.run_trials(opt, study, FakeEvaluator(), 14, lambda tr: lines.append(t.trial_line(tr, opt, study, 14)))
    trials = t.finished(opt)
    pruned = [tr for tr in trials if tr.state == optuna.trial.TrialState.PRUNED]
    assert pruned, "a trial scoring 0 after its first rung, below the median, is stopped"
    for tr in pruned:
        assert tr.user_attrs["metrics"]["episodes"] in (10, 20)
        assert lines[tr.number].startswith(f"trial {tr.number} (") and "pruned after" in lines[tr.number]
    for tr in trials:
        if tr.state == optuna.trial.TrialState.COMPLETE:
            assert tr.user_attrs["metrics"]["episodes"] == 30
    slowest_kept = min(tr.params["fwd_velocity"] for tr in trials if tr.state == optuna.trial.TrialState.COMPLETE)
    assert max(tr.params["fwd_velocity"] for tr in pruned) < max(tr.params["fwd_velocity"] for tr in trials)
    assert opt.best_trial.params["fwd_velocity"] > 0.4 and slowest_kept < opt.best_trial.params["fwd_velocity"]
    assert len(lines) == 14 and all("best so far" in line for line in lines)


@pytest.mark.slow
def test_a_study_resumes_where_it_stopped_and_refuses_other_settings(tmp_path):
    assert _tune(tmp_path, "--trials", "2", "--holdout-episodes", "0").returncode == 0
    again = _tune(tmp_path, "--trials", "4", "--holdout-episodes", "0")
    assert again.returncode == 0, again.stderr
    assert "resuming" in again.stderr and "2 finished trials" in again.stderr
    trials = _trials(tmp_path / "s.db")
    assert len(trials) == 4
    assert len({(tr.params["fwd_velocity"], tr.params["window"]) for tr in trials}) == 4  # no proposal repeated
    other = _tune(tmp_path, "--trials", "5", "--holdout-episodes", "0", "--objective", "spl")
    assert other.returncode == 2 and "was begun with other settings (objective" in other.stderr
    assert len(other.stderr.strip().splitlines()) == 1


def test_ctrl_c_keeps_every_finished_trial_and_the_same_command_resumes(tmp_path):
    cmd = [*bt_seek_cmd(), "tune", HEAT, "--space", "fwd_velocity=0.15..0.45", "--study", str(tmp_path / "s.db"),
           *QUICK, "--trials", "50", "--holdout-episodes", "0"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    assert proc.stderr is not None
    seen = []
    deadline = time.monotonic() + 300
    for line in proc.stderr:  # wait for the first finished trial
        seen.append(line)
        if line.startswith("trial 0 (1/50)") or time.monotonic() > deadline:
            break
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, "".join(seen) + err
    assert "finished trials are kept in" in err
    kept = len(_trials(tmp_path / "s.db"))
    assert kept >= 1
    resumed = subprocess.run(cmd[:-4] + ["--trials", str(kept + 1), "--holdout-episodes", "0"], capture_output=True,
                             text=True, timeout=600, cwd=tmp_path)
    assert resumed.returncode == 0, resumed.stderr
    assert len(_trials(tmp_path / "s.db")) == kept + 1


@pytest.mark.parametrize("args, says", [
    (["--space", "speed=0.1..0.2"], "'speed' is not a parameter of"),
    (["--space", "fwd_velocity=0.5..0.1"], "the low bound must be below the high one"),
    (["--space", "fwd_velocity=a..b"], "expected fwd_velocity=LOW..HIGH"),
    (["--space", "fwd_velocity=0..10"], "the bounds 0..10 go outside fwd_velocity's own range, 0..5"),
    (["--space", "window=1.5..3"], "whole-number bounds"),
    (["--space", "fwd_velocity=0.1..0.2", "--space", "fwd_velocity=0.2..0.3"], "is given twice"),
    (["--space", "fwd_velocity=0..1:log"], "a log scale needs a positive low bound"),
    (["--space", "fwd_velocity=0.1..1e400"], "the bound inf is not a finite number"),
    (["--space", "sensor.no_such=1..2"], "no_such"),
    ([], "give at least one --space"),
    (["--space", "fwd_velocity", "--objective", "speed"], "unknown objective 'speed'"),
    (["--space", "fwd_velocity", "--objective", "success=-1"], "weights are positive numbers"),
    (["--space", "fwd_velocity", "--episodes", "20", "--holdout-first-seed", "10"], "overlap the tuning seeds"),
])
def test_bad_tune_options_are_one_line_errors_with_exit_status_2(tmp_path, args, says):
    r = subprocess.run([*bt_seek_cmd(), "tune", HEAT, "--study", str(tmp_path / "s.db"), *args],
                       capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert says in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (tmp_path / "s.db").exists()  # nothing was begun


@pytest.mark.slow
def test_robust_tuning_spreads_every_trial_over_the_worlds_and_reports_each(tmp_path):
    r = _tune(tmp_path, "--trials", "2", "--holdout-episodes", "4", "--vary", "sensor.length=0.3..0.68:2")
    assert r.returncode == 0, r.stderr
    for world in ("sensor.length=0.3", "sensor.length=0.68"):
        assert f"    {world}: tuned success" in r.stdout and f"    {world}: as written success" in r.stdout
    # held-out seeds 10000-10003: two in each world, the same ones for the tuned values and the tree as written
    assert r.stdout.count("success 1/2") + r.stdout.count("success 0/2") + r.stdout.count("success 2/2") == 4
    other = _tune(tmp_path, "--trials", "3", "--holdout-episodes", "0", "--vary", "sensor.length=0.3,0.5")
    assert other.returncode == 2 and "(worlds:" in other.stderr


def test_the_worlds_of_vary_are_a_product_of_evenly_spaced_or_listed_values():
    worlds = t.parse_worlds(["sensor.length=0.3..0.7:3", "sensor.tau=2,5"], HEAT, [])
    assert worlds == [(("sensor.length", 0.3), ("sensor.tau", 2)), (("sensor.length", 0.3), ("sensor.tau", 5)),
                      (("sensor.length", 0.5), ("sensor.tau", 2)), (("sensor.length", 0.5), ("sensor.tau", 5)),
                      (("sensor.length", 0.7), ("sensor.tau", 2)), (("sensor.length", 0.7), ("sensor.tau", 5))]
    assert t.parse_worlds([], HEAT, []) == [()]
    for bad, says in [("sensor.length=0.7..0.3:3", "LOW below HIGH"), ("sensor.length=0.3..0.7:1", "N of 2 or more"),
                      ("sensor.length=-1,2", "below its minimum"), ("sensor.nope=1,2", "unknown key 'sensor.nope'"),
                      ("sensor.length", "expected key=value1,value2")]:
        with pytest.raises(BtSeekError) as err:
            t.parse_worlds([bad], HEAT, [])
        assert says in str(err.value) and "--vary" in str(err.value), str(err.value)


@pytest.mark.slow
def test_a_study_on_a_local_ray_is_the_study_on_the_process_pool(tmp_path):
    """The same seeds give the same trials whichever backend runs them (Ray on 127.0.0.1, as sweep's)."""
    local, ray = tmp_path / "local", tmp_path / "ray"
    local.mkdir(), ray.mkdir()
    a = _tune(local, "--trials", "2", "--holdout-episodes", "0")
    b = _tune(ray, "--trials", "2", "--holdout-episodes", "0", "--backend", "ray")
    assert a.returncode == 0 and b.returncode == 0, b.stderr
    def values(folder):  # the file but the line that names where it is
        return [line for line in (folder / "s-best.yaml").read_text().splitlines() if not line.startswith("# use it")]

    assert values(local) == values(ray)
    assert [tr.values for tr in _trials(local / "s.db")] == [tr.values for tr in _trials(ray / "s.db")]
    wrong = _tune(tmp_path, "--trials", "1", "--address", "127.0.0.1:1")
    assert wrong.returncode == 2 and "--address needs --backend ray" in wrong.stderr


def test_a_study_file_that_is_not_a_study_is_refused(tmp_path):
    (tmp_path / "s.db").write_text("not a database")
    r = _tune(tmp_path, "--trials", "1")
    assert r.returncode == 2 and "cannot open it as an Optuna study" in r.stderr
    assert (tmp_path / "s.db").read_text() == "not a database"


def test_a_space_file_gives_the_same_space_as_the_options(tmp_path):
    f = tmp_path / "space.yaml"
    f.write_text("fwd_velocity: [0.15, 0.45]\nwindow: {low: 5, high: 60}\nrun_time:\n")
    items = t.read_space_file(f)
    assert t.parse_space(items, HEAT, []) == [t.Dimension("fwd_velocity", 0.15, 0.45), t.Dimension("window", 5, 60, True),
                                               t.Dimension("run_time", 0.0, 600.0)]
    f.write_text("fwd_velocity: 0.3\n")
    with pytest.raises(BtSeekError) as err:
        t.read_space_file(f)
    assert err.value.file == str(f) and err.value.line == 1


def test_the_objectives_score_what_they_say():
    def row(found, time, path, shortest=1.0, collisions=0):
        return {"found": found, "collisions": collisions, "declared_time_s": time, "path_length_m": path,
                "shortest_path_m": shortest}

    rows = [row(True, 60.0, 2.0), row(True, 100.0, 4.0), row(False, None, 9.0), row(True, 80.0, 1.0, collisions=1)]
    m = t.metrics(rows, battery=360.0)
    assert m["found"] == 2 and m["success"] == 0.5 and m["episodes"] == 4
    assert m["spl"] == pytest.approx((0.5 + 0.25) / 4)  # a collision is not a success
    assert m["time"] == pytest.approx((100.0 + 360.0) / 2)  # failures count as the battery's length
    assert t.parse_objective("success").score(m) == 0.5
    assert t.parse_objective("time").direction == "minimize" and t.parse_objective("time").score(m) == m["time"]
    mix = t.parse_objective("success=1,spl=2,time=0.5")
    assert mix.direction == "maximize"
    assert mix.score(m) == pytest.approx(0.5 + 2 * m["spl"] - 0.5 * m["time"] / 360.0)
    lo, hi = m["success_ci"]
    assert lo < 0.5 < hi and not math.isnan(m["spl_ci"][0])


# -- a study is a file, read as any input (#36 W4, W5) --------------------------------------------------------------

def _good_metrics():
    return {"episodes": 6, "found": 6, "success": 1.0, "success_ci": [0.6, 1.0], "spl": 0.5, "spl_ci": [0.4, 0.6],
            "time": 50.0, "time_ci": [40.0, 60.0], "battery": 360.0}


def _tamper(path, fn):
    study = optuna.load_study(study_name="bt-seek-tune", storage=f"sqlite:///{path}")
    fn(study)


def test_a_studys_trials_are_checked_before_one_is_taken_as_best(tmp_path):
    r = _tune(tmp_path, "--trials", "2", "--holdout-episodes", "0")
    assert r.returncode == 0, r.stderr
    dists = {"fwd_velocity": optuna.distributions.FloatDistribution(0.15, 0.45),
             "window": optuna.distributions.IntDistribution(1, 100_000)}

    def plant(study):
        # a complete trial with no metrics, and one whose values lie outside the space, both scoring best
        study.add_trial(optuna.trial.create_trial(params={"fwd_velocity": 0.3, "window": 30}, distributions=dists,
                                                  value=99.0))
        study.add_trial(optuna.trial.create_trial(
            params={"fwd_velocity": 0.3, "window": 30}, value=98.0, user_attrs={"metrics": {"found": 6, "episodes": 6}},
            distributions=dists))
        study.add_trial(optuna.trial.create_trial(
            params={"fwd_velocity": 8.0, "window": 30}, value=97.0, user_attrs={"metrics": _good_metrics()},
            distributions={"fwd_velocity": optuna.distributions.FloatDistribution(0.0, 9.0),
                           "window": optuna.distributions.IntDistribution(1, 100_000)}))

    _tamper(tmp_path / "s.db", plant)
    r = _tune(tmp_path, "--trials", "2", "--holdout-episodes", "0")
    assert r.returncode == 0 and "internal error" not in r.stderr, r.stderr
    assert "trial 2 is left out: it has no metrics of bt-seek's" in r.stderr
    assert "trial 3 is left out: it has no metrics of bt-seek's" in r.stderr  # some, but not all
    assert "trial 4 is left out: its fwd_velocity=8.0 lies outside the space" in r.stderr
    best = (tmp_path / "s-best.yaml").read_text()
    assert "fwd_velocity: 8.0" not in best and ("trial 0 " in best or "trial 1 " in best), best


def test_a_study_whose_settings_are_not_bt_seeks_is_refused(tmp_path):
    assert _tune(tmp_path, "--trials", "1", "--holdout-episodes", "0").returncode == 0
    _tamper(tmp_path / "s.db", lambda study: study.set_user_attr("bt_seek", 5))
    r = _tune(tmp_path, "--trials", "1", "--holdout-episodes", "0")
    assert r.returncode == 2 and "its 'bt_seek' settings are a int, not what bt-seek writes" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_a_second_tuner_on_the_same_study_is_refused(tmp_path):
    import fcntl

    fd = os.open(tmp_path / "s.db.lock", os.O_RDWR | os.O_CREAT, 0o600)
    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)  # as a running tuner holds it
    try:
        r = _tune(tmp_path, "--trials", "1", "--holdout-episodes", "0")
    finally:
        os.close(fd)
    assert r.returncode == 2 and "another bt-seek tune is running this study" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "s-best.yaml").exists()


def test_engine_batch_c_is_the_batch_engine_and_gives_its_scores(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    batch = _tune(a, "--trials", "2", "--holdout-episodes", "0")
    in_c = _tune(b, "--trials", "2", "--holdout-episodes", "0", "--engine", "batch-c")
    assert batch.returncode == 0 and in_c.returncode == 0, batch.stderr + in_c.stderr
    assert "tune: trials of 6 episodes on the batch engine (1 workers)" in in_c.stderr, in_c.stderr  # 0.3's name
    assert [t.values for t in _trials(a / "s.db")] == [t.values for t in _trials(b / "s.db")]  # the same scores
