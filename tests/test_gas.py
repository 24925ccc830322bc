"""The gas sensor (plugins/bt_seek_gas/gas.py): a MOX sensor in the filament plume, in the sim world and the batch
world alike; the plume scenarios; and the plume behaviours (plugins/bt_seek_gas/seeking.py) on every engine."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from bt_seek import BtSeekError, Probe, load_tree_file
from bt_seek.contracts.registry import registry
from bt_seek.contracts.sensor_check import _defaults, check_sensor
from bt_seek_gas.gas import Gas, steady_concentration
from conftest import ROOT

TREES = ROOT / "trees"


def _gas(**options):
    return Gas(_defaults(Gas.params, options))


def _probe(t, x, y, source=(0.0, 0.0, 0.0)):
    return Probe(t, x, y, 0.3, source, lambda a, b: True)


def _fly(model, seed, points, period=0.1, source=(0.0, 0.0, 0.0)):
    model.reset(np.random.default_rng(seed), _probe(0.0, *points[0], source))
    return [model.read(_probe((k + 1) * period, x, y, source)) for k, (x, y) in enumerate(points)]


def test_check_sensor_gas_conforms():
    report = check_sensor(registry().load("sensor", "gas"), name="gas")
    assert report.ok, report.problems


def test_an_episodes_readings_are_the_same_alone_and_in_a_batch():
    sensor = _gas()
    points = [(1.0 + 0.02 * k, 0.3 * math.sin(0.05 * k)) for k in range(150)]
    alone = _fly(sensor.binding("sim"), 7, points)
    batch = sensor.binding("sim").batch(3)
    sources = np.array([[0.0, 0.0, 0.0], [0.5, -1.0, 0.0], [0.0, 0.0, 0.0]])
    rngs = [np.random.default_rng(s) for s in (3, 7, 9)]
    xs = np.array([points[0][0], points[0][0] + 0.5, 2.0])
    ys = np.array([points[0][1], points[0][1] - 1.0, 0.0])
    batch.reset(rngs, 0.0, xs, ys, np.full(3, 0.3), sources)
    got = []
    for k, (x, y) in enumerate(points):
        v = batch.sample((k + 1) * 0.1, np.array([x, x + 0.5, 2.0]), np.array([y, y - 1.0, 0.0]), np.full(3, 0.3),
                         sources)
        got.append(float(v[1]))
    assert got == alone  # episode 7, its source moved with it, reads the same in a batch of three
    assert max(alone) > 0.5  # a metre downwind, in the plume


def test_the_sensor_rises_fast_and_recovers_slowly():
    """Noiseless: step into the plume's centre line and out of it, upwind; the time to 63 % is tau_rise going in
    and tau_decay coming out."""
    sensor = _gas(tau_rise=0.5, tau_decay=4.0)
    model = sensor.binding("sim")
    model.noise_scale = 0.0
    inside, outside = (1.0, 0.0), (-1.0, 0.0)
    readings = _fly(model, 0, [outside] * 50 + [inside] * 200 + [outside] * 300)
    top = float(np.mean(readings[230:250]))
    assert top == pytest.approx(model.expected(1.0, 0.0, 0.3, (0.0, 0.0, 0.0)), rel=0.25)
    rise = next(k for k, v in enumerate(readings[50:]) if v >= 0.632 * top) * 0.1
    fall = next(k for k, v in enumerate(readings[250:]) if v <= 0.368 * top) * 0.1
    assert 0.3 <= rise <= 0.8 and 3.5 <= fall <= 4.6, (rise, fall)
    assert readings[-1] < 0.02 * top  # recovered: no gas upwind of the leak


def test_the_wind_direction_turns_the_plume():
    north = _gas(wind_dir=90.0, noise_gain=0.0, mixing=0.0)
    m = north.binding("sim")
    assert m.expected(0.0, 2.0, 0.3, (0.0, 0.0, 0.0)) > 1.0
    assert m.expected(2.0, 0.0, 0.3, (0.0, 0.0, 0.0)) == pytest.approx(0.0, abs=1e-9)
    assert m.expected(0.0, -2.0, 0.3, (0.0, 0.0, 0.0)) == 0.0  # upwind
    there = np.mean(_fly(north.binding("sim"), 1, [(0.0, 2.0)] * 300)[100:])
    aside = np.mean(_fly(north.binding("sim"), 1, [(2.0, 0.0)] * 300)[100:])
    assert there > 0.5 and aside < 0.1, (there, aside)


def test_the_steady_plume_is_a_line_of_puffs():
    o = _defaults(Gas.params, {})
    on_axis = steady_concentration(o, 2.0, 0.0)
    age = 2.0 / o["wind_speed"]
    r_sq = o["puff_init_rad"] ** 2 + o["puff_spread_rate"] * age
    assert on_axis == pytest.approx(o["release_rate"] / o["wind_speed"] * o["puff_amount"] / (2 * math.pi * r_sq))
    assert steady_concentration(o, 2.0, math.sqrt(r_sq)) == pytest.approx(on_axis * math.exp(-0.5))
    assert steady_concentration(o, -0.1, 0.0) == 0.0


@pytest.mark.parametrize("options, named", [
    (dict(diffusivity=0.05), "diffusivity"),  # the wind's update would blow up: refused, not run
    (dict(noise_gain=5.0), "noise_gain"),
    (dict(wind_speed=math.nan), "wind_speed"),
    (dict(tau_rise=0.0), "tau_rise"),
])
def test_settings_the_plume_cannot_run_are_refused_in_one_line(options, named):
    with pytest.raises(BtSeekError, match=named) as err:
        _gas(**options).binding("sim")
    assert "\n" not in str(err.value)


def test_a_plume_scenario_starts_downwind_and_sets_the_sensors_wind(tmp_path):
    from bt_seek.tree.factory import make_world

    tf = load_tree_file(TREES / "plume-cast.yaml", scenario="plume-clutter")
    assert tf.sensor.options["wind_speed"] == 0.5 and tf.sensor.options["half_width_m"] == 3.0
    for seed in range(12):
        w = make_world(load_tree_file(TREES / "plume-cast.yaml", seed=seed), registry())
        sc = w.sc
        dx, dy = sc.start[0] - sc.source[0], sc.start[1] - sc.source[1]
        assert 2.0 - 1e-9 <= math.hypot(dx, dy) <= 5.0 + 1e-9
        assert abs(math.degrees(math.atan2(dy, dx))) <= 20.0 + 1e-9  # downwind of the leak
    bad = tmp_path / "s.yaml"
    bad.write_text("scenario:\n  arena: [10, 6]\n  start_distance: 2\n  start_bearing: [30, 10]\n")
    with pytest.raises(BtSeekError, match="start_bearing"):
        make_world(load_tree_file(TREES / "plume-cast.yaml", scenario=str(bad)), registry())


@pytest.mark.parametrize("name", ["plume-tumble", "plume-cast", "plume-infotaxis"])
def test_a_scenarios_wind_sets_the_parameter_the_sensor_and_the_behaviours_share(tmp_path, name):
    """The tree's sensor reads ``wind_dir: "{wind_dir}"``: a scenario's ``sensor: {wind_dir: 90}`` sets that
    parameter, so the casts turn with the plume, and a tree whose only reader is the sensor still loads."""
    turned = tmp_path / "turned.yaml"
    turned.write_text("scenario:\n  arena: [6.0, 10.0]\n  source: [3.0, 1.5]\nsensor:\n  wind_dir: 90.0\n")
    tf = load_tree_file(TREES / f"{name}.yaml", scenario=str(turned))
    assert tf.sensor.options["wind_dir"] == 90.0
    assert tf.parameters["wind_dir"] == 90.0
    assert load_tree_file(TREES / f"{name}.yaml", scenario=str(turned), overrides=["wind_dir=45"]).sensor.options[
        "wind_dir"] == 45.0  # --set still wins
    load_tree_file(TREES / f"{name}.yaml", scenario="plume-clutter")  # loads: the scenario sets wind_dir too


def test_a_scenario_files_sensor_options_must_be_the_trees_sensors(tmp_path):
    bad = tmp_path / "s.yaml"
    bad.write_text("scenario:\n  arena: [4, 4]\nsensor:\n  wind_speed: 0.5\n")
    from bt_seek.tree.factory import make_sensor

    with pytest.raises(BtSeekError) as err:
        make_sensor(load_tree_file(TREES / "heat.yaml", scenario=str(bad)), registry())
    assert "wind_speed" in str(err.value) and "\n" not in str(err.value)
    assert str(bad) in str(err.value) and ":4" in str(err.value)  # the scenario file's line


@pytest.mark.parametrize("name", ["plume-cast", "plume-tumble"])
def test_the_plume_trees_batch_episodes_are_the_reference_runners(name):
    from bt_seek.engines.batch import run_batch
    from bt_seek.run.runner import Runner

    tf = load_tree_file(TREES / f"{name}.yaml", overrides=["run.max_time=60", "world.range_noise=0"])
    seeds = list(range(10000, 10004))
    rows = run_batch(tf, seeds)
    assert all(r["path_length_m"] > 1.0 for r in rows)  # they flew
    keys = ("outcome", "found", "declared_time_s", "sim_time_s", "ticks", "collisions", "decisions", "action_time_s")
    compared = 0
    for seed, row in zip(seeds, rows):  # the batch ticks the tree's C; with the beams' noise off, the reference's
        ref = Runner(dataclasses.replace(tf, run={**tf.run, "seed": seed})).run(catch_sigint=False).summary
        if ref["collisions"]:
            continue  # contacts are where the engines differ (pymunk's solver against a projection)
        assert {k: row[k] for k in keys} == {k: ref[k] for k in keys}, seed
        compared += 1
    assert compared >= 2


@pytest.mark.parametrize("name, tree", [("CastAndSurge", None), ("CastAndSurge", "plume-spiral"),
                                        ("CastAndSurge", "plume-cast-tuned"), ("PlumeSourceNear", "plume-infotaxis-confirm"),
                                        ("PlumeSourceNear", None), ("Infotaxis", None), ("SourceLikely", None)])
def test_the_plume_behaviours_derived_c_agrees_with_their_reference(name, tree):
    """Written only in Python: check-behaviour holds the derived C to the py_trees reference tick by tick."""
    from bt_seek.run.behaviour_check import SCRIPTS, check_behaviour

    report = check_behaviour(name, TREES / f"{tree}.yaml" if tree else None, seeds=(3,),
                             scripts={k: n for k, n in SCRIPTS.items() if k != "long"})
    assert report.ok, report.problems
    assert report.forms == ["reference", "C"], report.checked


def test_a_negative_first_value_in_on_setup_reaches_the_c():
    """``self.bb.key = -1.0e9`` in on_setup (CastAndSurge's last_hit_t) is a first number, negated."""
    from bt_seek.engines.c.derive import derived_form

    form = derived_form(registry().load("behaviour", "CastAndSurge"))
    assert ("last_hit_t", "double", "(-1000000000.0)") in form.keys


def test_the_tuned_cast_and_surge_tree_finds_the_leak_on_its_seeds():
    """A regression guard on ten seeds of the reference engine (8 of 10 found when it was tuned; the rates over 200
    held-out seeds are docs/results.md's plume table)."""
    from bt_seek.run.runner import Runner

    summaries = [Runner(load_tree_file(TREES / "plume-cast-tuned.yaml", seed=seed), record_dir=None).run().summary
                 for seed in range(10)]
    assert sum(s["found"] for s in summaries) >= 9  # 10 of 10 with on_blocked: turn
    assert sum(s["false_declaration"] for s in summaries) <= 1
    assert all(s["collisions"] == 0 for s in summaries)


def test_a_cast_leg_cut_short_at_a_wall_turns_back_instead_of_pinning_the_drone_there():
    """Seeds 1 and 9 of the tuned cast with ``on_blocked: keep`` (the behaviour's default, as before): each cast leg
    the avoidance cut short starts again toward the same wall, and the drone spends minutes there until the battery
    ends the flight. With ``turn`` (the shipped trees') the leg goes back the other way, and it finds the leak."""
    from bt_seek.run.runner import Runner

    for seed in (1, 9):
        runs = {b: Runner(load_tree_file(TREES / "plume-cast-tuned.yaml", seed=seed, overrides=[f"on_blocked={b}"]),
                          record_dir=None).run().summary for b in ("keep", "turn")}
        assert runs["keep"]["outcome"] == "battery" and runs["keep"]["action_time_s"]["avoid"] > 60.0
        assert runs["keep"]["final_distance_m"] > 2.5  # at a side wall, 3 m from the leak's line
        assert runs["turn"]["found"] and runs["turn"]["action_time_s"].get("avoid", 0.0) < 30.0


def test_an_obstacle_holds_the_puffs_back_and_shadows_the_plume_downwind():
    """A disc 1 m downwind of the leak: no puff ever enters it, and behind it the plume's time-mean falls, while
    beside the plume it is as before."""
    from bt_seek_gas.gas import from_plume_frame

    disc = (2.5, 3.0, 0.35)

    def obstacle_at(x, y):
        return (x - disc[0]) ** 2 + (y - disc[1]) ** 2 < disc[2] ** 2

    probe = Probe(0.0, 6.0, 3.0, 0.3, (1.5, 3.0, 0.0), lambda p, q: True)
    means = {}
    for blocked in (False, True):
        m = _gas().binding("sim")
        m.noise_scale = 1.0
        m.obstacle_at = obstacle_at if blocked else None
        m.reset(np.random.default_rng(5), probe)
        behind, inside = [], 0
        for _ in range(1200):
            m.sample(probe)
            plume = m._m.plume
            wx, wy = from_plume_frame(plume.x[0], plume.y[0], 0.0)
            inside += int(np.sum(plume.alive[0] & obstacle_at(wx + 1.5, wy + 3.0)))
            behind.append(float(plume.concentration(np.array([1.6]), np.array([0.0]), 0.0)[0]))  # 0.6 m behind it
        means[blocked] = float(np.mean(behind))
        if blocked:
            assert inside == 0
    assert means[True] < 0.6 * means[False], means


def test_a_cluttered_plume_episode_is_the_same_alone_and_in_a_batch():
    """The sim world and the batch world block the puffs with the same obstacles, the same arithmetic: the
    reference runner's episode and the batch engine's, on plume-clutter, agree."""
    import dataclasses

    from bt_seek.engines.batch import run_batch
    from bt_seek.run.runner import Runner

    tf = load_tree_file(TREES / "plume-cast.yaml", overrides=["run.max_time=60", "world.range_noise=0"],
                        scenario=str(ROOT / "scenarios" / "plume-clutter.yaml"))
    seeds = [10000, 10001, 10002]
    rows = run_batch(tf, seeds, tree="c")
    for seed, row in zip(seeds, rows):
        ref = Runner(dataclasses.replace(tf, run={**tf.run, "seed": seed})).run(catch_sigint=False).summary
        if ref["collisions"]:
            continue
        assert (row["outcome"], row["ticks"], row["decisions"]) == (ref["outcome"], ref["ticks"], ref["decisions"])
        assert row["path_length_m"] == pytest.approx(ref["path_length_m"], abs=1e-6)


def test_a_model_without_a_batch_form_gets_its_own_episodes_obstacles_as_the_batch_drops_episodes():
    """PerEpisodeField hands each reference model its episode's obstacles, by its row as finished rows drop:
    the gas model run so reads what its own batch form reads."""
    from bt_seek.engines.batch import PerEpisodeField

    discs = np.array([[2.5, 3.0, 0.35], [2.0, 2.8, 0.3], [3.0, 3.3, 0.4]])
    state = {"rows": np.arange(3)}

    def obstacle_at(x, y, rows=None):
        d = discs[state["rows"]] if rows is None else discs[state["rows"][np.asarray(rows)]]
        return (x - d[:, 0:1]) ** 2 + (y - d[:, 1:2]) ** 2 < d[:, 2:3] ** 2

    sensor = _gas()
    per = PerEpisodeField([sensor.binding("sim") for _ in range(3)])
    own = sensor.binding("sim").batch(3)
    src = np.array([[1.5, 3.0, 0.0]] * 3)
    xs, ys = np.array([4.0, 3.5, 3.0]), np.array([3.0, 2.9, 3.2])
    for f in (per, own):
        f.obstacle_at = obstacle_at
    state["rows"] = np.arange(3)
    per.reset([np.random.default_rng(s) for s in (1, 2, 3)], 0.0, xs, ys, np.full(3, 0.3), src)
    own.reset([np.random.default_rng(s) for s in (1, 2, 3)], 0.0, xs, ys, np.full(3, 0.3), src)
    for k in range(60):
        if k == 20:  # episode 0 ends
            keep = np.array([1, 2])
            state["rows"] = state["rows"][keep]
            per.compact(keep)
            own.compact(keep)
            xs, ys, src = xs[keep], ys[keep], src[keep]
        a = per.sample(0.1 * (k + 1), xs, ys, np.full(len(xs), 0.3), src)
        b = own.sample(0.1 * (k + 1), xs, ys, np.full(len(xs), 0.3), src)
        assert list(a) == list(b), k


def test_a_dropped_reading_is_no_reading_to_the_declaration_rule_in_python_as_in_c():
    """PlumeSourceNear counts readings as the C does, a dropped one (None) not at all; it counted it as a weak
    reading, and its C parted from it on the 'random' and 'missing' inputs (seed 17), where readings drop."""
    from bt_seek.run.behaviour_check import SCRIPTS, check_behaviour

    report = check_behaviour("PlumeSourceNear", TREES / "plume-cast-tuned.yaml", seeds=(17,),
                             scripts={k: n for k, n in SCRIPTS.items() if k in ("random", "missing")})
    assert report.ok, report.problems
