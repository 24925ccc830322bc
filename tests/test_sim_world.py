"""The pymunk world's geometry: range beams against hand-computed distances, collisions, motion."""

from __future__ import annotations

import math

import pytest

from bt_seek import BtSeekError, Param
from bt_seek.section import to_section
from bt_seek_sensors.heat import Heat
from bt_seek_sim.world import SimWorld
from bt_seek_sim import scenario as scen


def defaults(params: tuple[Param, ...], **over) -> dict:
    values = {p.name: p.default for p in params}
    values.update(over)
    return values


def make_world(scenario: dict, seed: int = 0, **options) -> SimWorld:
    sensor = Heat(defaults(Heat.params))
    opts = defaults(SimWorld.params, **{"range_noise": 0.0, **options})
    return SimWorld(options=opts, scenario=to_section(scenario, "test.yaml", 1, "scenario"), sensor=sensor,
                    seed=seed)


ARENA = {"arena": [4.0, 3.0], "source": [3.5, 1.5], "start": [1.0, 1.5], "start_yaw": 0.0}


def fly(world: SimWorld) -> None:
    world.take_off(0.3, 1.0)
    t = world.clock.now()
    while not world.flying:
        t += 0.1
        world.advance(t)


@pytest.mark.parametrize("fov", [0.0, 27.0])
def test_ranges_match_hand_computed_distances(fov):
    # a disc of radius 0.25 centred 1.5 m ahead: its surface is 1.25 m ahead of the drone's centre
    w = make_world({**ARENA, "obstacles": [{"disc": [2.5, 1.5, 0.25]}], "ceiling": 2.0}, beam_fov=fov)
    r = w.ranges()
    assert r["front"] == pytest.approx(1.25, abs=1e-6)
    assert r["back"] == pytest.approx(1.0, abs=1e-6)   # wall at x = 0
    assert r["left"] == pytest.approx(1.5, abs=1e-6)   # wall at y = 3
    assert r["right"] == pytest.approx(1.5, abs=1e-6)  # wall at y = 0
    assert r["up"] == pytest.approx(2.0)  # on the ground, ceiling at 2 m


def test_ranges_turn_with_the_drone_and_read_none_beyond_range():
    w = make_world({"arena": [12.0, 3.0], "source": [10.0, 1.5], "start": [1.0, 1.0], "start_yaw": 90.0},
                   beam_fov=0.0)
    r = w.ranges()
    # facing +y: front is the wall at y = 3 (2 m), left is the wall at x = 0 (1 m), right is 11 m: out of range
    assert r["front"] == pytest.approx(2.0, abs=1e-6)
    assert r["back"] == pytest.approx(1.0, abs=1e-6)
    assert r["left"] == pytest.approx(1.0, abs=1e-6)
    assert r["right"] is None
    assert r["up"] is None  # no ceiling


def test_field_of_view_sees_an_obstacle_off_the_beam_axis():
    # a small disc 0.4 m ahead and 0.08 m to the side: a single ray misses it, the 27 deg cone does not
    scenario = {**ARENA, "obstacles": [{"disc": [1.4, 1.58, 0.03]}]}
    assert make_world(scenario, beam_fov=0.0).ranges()["front"] > 2.0
    assert make_world(scenario, beam_fov=27.0).ranges()["front"] == pytest.approx(0.39, abs=0.02)


def test_range_noise_is_seeded_and_grows_with_distance():
    import numpy as np

    # a disc 0.3 m ahead (surface), the back wall 1.0 m behind, the side walls 1.5 m away
    scenario = {**ARENA, "obstacles": [{"disc": [1.5, 1.5, 0.2]}]}
    a = make_world(scenario, seed=1, range_noise=1.0)
    b = make_world(scenario, seed=1, range_noise=1.0)
    fly(a), fly(b)
    assert a.ranges() == b.ranges()
    reads = {"front": [], "left": []}
    for _ in range(2000):
        a.advance(a.clock.now() + 0.1)
        for k in reads:
            reads[k].append(a.ranges()[k])
    front = np.array([r for r in reads["front"] if r is not None and r < 4.0])
    left = np.array([r for r in reads["left"] if r is not None and r < 4.0])
    def mad(x):
        return 1.4826 * np.median(np.abs(x - np.median(x)))
    assert np.median(front) == pytest.approx(0.3, abs=0.005)
    from bt_seek_sim.ranger import noise_sd

    assert mad(front) < mad(left)  # about 1 cm at 0.3 m, 14 cm at 1.5 m (the calibrated table)
    assert mad(front) == pytest.approx(noise_sd(0.3), rel=0.15)
    assert mad(left) == pytest.approx(noise_sd(1.5), rel=0.15)
    # dropouts and spurious far readings, about 1.6 % and 1.7 % of refreshes
    odd = sum(r is None or r >= 4.0 for r in reads["front"]) / 2000
    assert 0.015 < odd < 0.05


def test_velocity_tracks_the_setpoint_with_a_lag_not_a_jump():
    w = make_world(ARENA)
    fly(w)
    w.set_velocity(0.2, 0.0, 0.0)
    x0 = w.pose().x
    w.advance(w.clock.now() + 0.02)
    v1 = w.body.velocity.x
    assert 0.0 < v1 < 0.05  # one 20 ms step into a 0.3 s response
    w.advance(w.clock.now() + 3.0)
    assert w.body.velocity.x == pytest.approx(0.2, rel=1e-3)
    assert w.pose().x - x0 == pytest.approx(0.2 * 3.02 - 0.2 * 0.3, abs=0.01)


def test_body_frame_velocity_and_yaw_rate():
    w = make_world({**ARENA, "start": [2.0, 1.5], "start_yaw": 90.0})
    fly(w)
    w.set_velocity(0.0, 0.1, 0.0)  # "left" while facing +y is -x
    w.advance(w.clock.now() + 5.0)
    assert w.pose().x < 1.6 and abs(w.pose().y - 1.5) < 1e-6
    w.set_velocity(0.0, 0.0, math.radians(45))
    w.advance(w.clock.now() + 2.0)
    # 45 deg/s for 2 s through a 0.05 s first-order lag: 45 * (2 - 0.05) = 87.75 deg, from 90 deg
    assert math.degrees(w.pose().yaw) == pytest.approx(90.0 + 87.75, abs=0.5)


def test_no_horizontal_motion_on_the_ground():
    w = make_world(ARENA)
    w.set_velocity(0.5, 0.0, 1.0)
    w.advance(2.0)
    assert (w.pose().x, w.pose().y) == (1.0, 1.5) and w.landed and not w.flying


def test_take_off_and_land_take_time():
    w = make_world(ARENA)
    w.take_off(0.3, 0.3)
    w.advance(0.5)
    assert not w.flying and 0.1 < w.pose().z < 0.2
    w.advance(1.1)
    assert w.flying and w.pose().z == pytest.approx(0.3)
    w.land(0.3)
    assert not w.flying and not w.landed
    w.advance(2.2)
    assert w.landed and w.pose().z == 0.0


def test_a_collision_is_detected_counted_and_never_passed_through():
    w = make_world({**ARENA, "obstacles": [{"disc": [2.0, 1.5, 0.2]}]})
    fly(w)
    w.set_velocity(0.5, 0.0, 0.0)  # straight at the obstacle, and keep pushing
    closest = math.inf
    for _ in range(100):
        w.advance(w.clock.now() + 0.1)
        gt = w.ground_truth()
        closest = min(closest, math.hypot(gt.x - 2.0, gt.y - 1.5))
    gt = w.ground_truth()
    assert gt.collisions == 1 and gt.in_collision
    # contact starts at most max_step_distance deep, and the solver pushes the drone back out
    assert closest >= 0.2 + w.radius - w.options["max_step_distance"]
    assert math.hypot(gt.x - 2.0, gt.y - 1.5) >= 0.2 + w.radius - 0.001  # pushing on: under 1 mm
    w.set_velocity(-0.5, 0.0, 0.0)
    w.advance(w.clock.now() + 1.0)
    assert not w.ground_truth().in_collision
    w.set_velocity(0.5, 0.0, 0.0)
    w.advance(w.clock.now() + 3.0)
    assert w.ground_truth().collisions == 2  # every contact counts


def test_walls_are_solid_at_speed():
    w = make_world({**ARENA, "start_yaw": 180.0})
    fly(w)
    w.set_velocity(3.0, 0.0, 0.0)
    w.advance(w.clock.now() + 5.0)
    gt = w.ground_truth()
    assert gt.collisions == 1 and gt.x >= w.radius - w.options["max_step_distance"]


def test_random_scenarios_are_seeded_and_keep_their_keep_outs():
    section = to_section({"arena": [6.0, 6.0], "source": [3.0, 3.0], "start_distance": [2.0, 2.5],
                          "random_obstacles": {"count": 6, "size": [0.1, 0.3], "clearance": 0.6, "gap": 0.4}},
                         "t.yaml", 1, "scenario")
    a = scen.parse(section, 7, 0.056)
    assert a == scen.parse(section, 7, 0.056)
    assert a != scen.parse(section, 8, 0.056)
    assert len(a.obstacles) == 6
    assert 2.0 <= math.dist(a.start, a.source) <= 2.5
    for o in a.obstacles:
        assert o.clearance(*a.source) >= 0.6 and o.clearance(*a.start) >= 0.6
        assert min(o.x - o.r, o.y - o.r, 6 - o.x - o.r, 6 - o.y - o.r) >= 0.4


def test_impossible_scenarios_are_refused_clearly():
    with pytest.raises(BtSeekError, match="could not lay out the random obstacles"):
        make_world({"arena": [2.0, 2.0], "random_obstacles": {"count": 50, "size": [0.3, 0.4]}})
    with pytest.raises(BtSeekError, match="inside an obstacle"):
        make_world({**ARENA, "obstacles": [{"disc": [1.0, 1.5, 0.3]}]})
    with pytest.raises(BtSeekError, match="an obstacle is"):
        make_world({**ARENA, "obstacles": [{"circle": [1.0, 1.5, 0.3]}]})
    with pytest.raises(BtSeekError) as info:
        make_world({**ARENA, "arena": [4.0, -1.0]})
    assert info.value.file == "test.yaml"


def test_obstacles_cast_shadows_for_line_of_sight_queries():
    w = make_world({**ARENA, "obstacles": [{"box": [2.5, 1.5, 0.4, 0.4]}]})
    assert not w.line_of_sight((1.0, 1.5), (3.5, 1.5))
    assert w.line_of_sight((1.0, 0.5), (3.5, 0.5))


def test_sensor_samples_arrive_at_the_sensor_rate():
    w = make_world(ARENA)
    seen = []
    for k in range(1, 41):
        w.advance(k * 0.05)
        s = w.signal()
        if not seen or s.seq != seen[-1].seq:
            seen.append(s)
    times = [s.t for s in seen]
    assert times[:4] == pytest.approx([0.0, 0.2, 0.4, 0.6])  # 5 Hz
    assert [s.seq for s in seen] == list(range(len(seen)))


# -- the battery ------------------------------------------------------------------------------------

def test_the_battery_lands_the_drone_when_its_budget_is_spent():
    w = make_world(ARENA, battery=5.0, battery_land_velocity=0.5)
    assert w.landing_reason() is None
    fly(w)
    w.set_velocity(0.2, 0.0, 0.0)
    w.advance(4.9)
    assert w.flying and w.landing_reason() is None
    w.advance(5.05)
    assert w.state.name == "LANDING" and w.landing_reason() == "battery"
    x = w.pose().x
    w.set_velocity(1.0, 0.0, 0.0)  # ignored from here
    w.advance(6.0)
    assert w.landed and w.pose().x == pytest.approx(x, abs=0.1)  # it coasts to a stop (velocity_tau)
    w.take_off(0.3, 1.0)  # an empty battery does not take off again
    w.advance(7.0)
    assert w.landed
    assert w.report() == {"battery_s": 5.0, "flight_time_s": pytest.approx(5.0 + 0.3 / 0.5, abs=0.05),
                          "battery_out": True}  # the budget, then the descent from 0.3 m at 0.5 m/s


def test_battery_zero_means_no_limit():
    w = make_world(ARENA, battery=0.0)
    fly(w)
    w.advance(1000.0)
    assert w.flying and w.landing_reason() is None


def test_a_run_that_spends_its_battery_ends_with_outcome_battery(tmp_path):
    from bt_seek.run.runner import Runner
    from bt_seek.tree.treefile import load_tree_file

    from conftest import TREES

    tf = load_tree_file(TREES / "paper-heat.yaml", seed=2, overrides=["world.battery=30"])
    s = Runner(tf, record_dir=tmp_path / "r").run().summary
    assert s["outcome"] == "battery" and not s["found"] and s["landed"]
    assert 30.0 <= s["sim_time_s"] <= 33.0
    assert s["world_report"]["battery_out"] is True


# -- the heat field's day: the air and the take-off warmth, drawn per episode -------------------------

def test_each_episode_draws_its_air_and_take_off_warmth_from_its_seed():
    def first_reading(seed: int, **opts) -> tuple[float, float]:
        sensor = Heat(defaults(Heat.params, **opts))
        w = SimWorld(options=defaults(SimWorld.params, range_noise=0.0, sensor_noise=0.0),
                     scenario=to_section(ARENA, "test.yaml", 1, "scenario"), sensor=sensor, seed=seed)
        return w.signal().value, w.model.ambient

    a, b = first_reading(1), first_reading(1)
    assert a == b  # seeded
    days = {first_reading(s)[1] for s in range(20)}
    assert len(days) == 20 and min(days) >= 8.0 and max(days) <= 14.0  # 11 +- 3 C
    warm = [first_reading(s)[0] - first_reading(s)[1] for s in range(20)]
    field_at_start = 13.0 * math.exp(-2.5 / 0.5)
    assert all(1.2 - 0.01 <= w - field_at_start <= 4.8 + 0.01 for w in warm)  # 3.0 +- 1.8 C
    flat = first_reading(3, ambient_spread=0.0, start_excess=0.0, start_excess_spread=0.0)
    assert flat[1] == 11.0 and flat[0] == pytest.approx(11.0 + field_at_start, abs=0.003)


def test_the_take_off_warmth_cools_through_the_sensor_lag():
    sensor = Heat(defaults(Heat.params, ambient_spread=0.0, start_excess=4.0, start_excess_spread=0.0))
    w = SimWorld(options=defaults(SimWorld.params, range_noise=0.0, sensor_noise=0.0),
                 scenario=to_section(ARENA, "test.yaml", 1, "scenario"), sensor=sensor, seed=0)
    base = 11.0 + 13.0 * math.exp(-2.5 / 0.5)
    w.advance(3.8)  # one time constant, hovering on the spot
    assert w.signal().value - base == pytest.approx(4.0 * math.exp(-1.0), abs=0.05)


# -- the analytic beams against pymunk's own segment queries -------------------------------------------

def _pymunk_first_hit(world: SimWorld, a, b):
    import pymunk

    hit = world.space.segment_query_first(a, b, 0.0, pymunk.ShapeFilter(mask=0b10))  # obstacles and walls
    return None if hit is None else hit.alpha


@pytest.mark.parametrize("seed", range(4))
def test_analytic_beams_agree_with_pymunk_on_random_segments(seed):
    """raycast.Scene is what the beams and lines of sight use; pymunk's segment query on the same
    shapes is the reference: the same hit or miss, at the same place to 1e-12 m, for segments that
    start anywhere (inside obstacles and walls too) and point anywhere, discs and boxes both."""
    import random

    scenario = {"arena": [4.0, 3.0], "source": [3.5, 1.5], "start": [0.5, 0.5],
                "obstacles": [{"disc": [2.0, 1.5, 0.3]}, {"box": [1.0, 2.2, 0.5, 0.3]}, {"disc": [3.0, 0.6, 0.15]}],
                "random_obstacles": {"count": 6, "size": [0.05, 0.3], "clearance": 0.3, "gap": 0.1}}
    world = make_world(scenario, seed=seed)
    rng = random.Random(seed)
    hits = misses = 0
    for _ in range(3000):
        x, y = rng.uniform(-0.5, 4.5), rng.uniform(-0.5, 3.5)
        angle, length = rng.uniform(-math.pi, math.pi), rng.choice([0.2, 1.0, 4.0, 10.0])
        b = (x + length * math.cos(angle), y + length * math.sin(angle))
        if rng.random() < 0.05:  # axis-parallel segments: the slab test's zero-direction branches
            b = (x + length, y) if rng.random() < 0.5 else (x, y - length)
        want, got = _pymunk_first_hit(world, (x, y), b), world.scene.first_hit(x, y, *b)
        assert (want is None) == (got is None), ((x, y), b, want, got)
        if want is not None:
            hits += 1
            assert abs(want - got) * length < 1e-12, ((x, y), b, want, got)
        else:
            misses += 1
    assert hits > 1000 and misses > 100  # both kinds were tried


@pytest.mark.parametrize("seed", range(4))
def test_the_batch_cast_is_the_reference_cast_to_the_last_bit(seed):
    """raycast.first_hits (many segments at once, numpy; the batch engine's form) gives each segment exactly
    the t of Scene.first_hit, NaN for a miss: random segments from anywhere (inside shapes and walls, outside
    the arena), axis-parallel ones, and zero-length ones."""
    import numpy as np

    from bt_seek_sim.raycast import first_hits

    scenario = {"arena": [4.0, 3.0], "source": [3.5, 1.5], "start": [0.5, 0.5],
                "obstacles": [{"disc": [2.0, 1.5, 0.3]}, {"box": [1.0, 2.2, 0.5, 0.3]}, {"disc": [3.0, 0.6, 0.15]}],
                "random_obstacles": {"count": 6, "size": [0.05, 0.3], "clearance": 0.3, "gap": 0.1}}
    scene = make_world(scenario, seed=seed).scene
    rng = np.random.default_rng(seed)
    n = 5000
    ax, ay = rng.uniform(-0.5, 4.5, n), rng.uniform(-0.5, 3.5, n)
    angle, length = rng.uniform(-math.pi, math.pi, n), rng.choice([0.0, 0.2, 1.0, 4.0, 10.0], n)
    bx, by = ax + length * np.cos(angle), ay + length * np.sin(angle)
    flat = rng.random(n) < 0.1  # axis-parallel: the slab test's zero-direction branches
    bx[flat], by[flat] = ax[flat] + length[flat], ay[flat]
    up = rng.random(n) < 0.1
    bx[up], by[up] = ax[up], ay[up] - length[up]
    got = first_hits(scene, ax, ay, bx, by)
    want = np.array([np.nan if (t := scene.first_hit(*v)) is None else t for v in zip(ax, ay, bx, by)])
    assert np.array_equal(np.isnan(got), np.isnan(want))
    assert np.array_equal(got[~np.isnan(got)], want[~np.isnan(want)])  # bit for bit, not to a tolerance
    assert 1000 < np.count_nonzero(~np.isnan(got)) < n - 100 and np.count_nonzero(got == 0.0) > 50


def test_a_segment_that_starts_inside_a_shape_hits_it_at_once():
    world = make_world({**ARENA, "obstacles": [{"disc": [2.0, 1.5, 0.3]}, {"box": [3.0, 0.5, 0.4, 0.4]}]})
    for a in [(2.0, 1.5), (2.1, 1.6), (3.0, 0.5), (4.5, 1.0), (-0.2, 1.0)]:  # disc, box, walls
        assert world.scene.first_hit(*a, a[0] + 0.05, a[1]) == 0.0 == _pymunk_first_hit(world, a, (a[0] + 0.05, a[1]))
    assert world.scene.first_hit(1.0, 1.0, 1.2, 1.0) is None  # in free air, a short segment meets nothing
