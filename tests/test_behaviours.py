"""Behaviours against a fake world on the simulated clock: timing, decisions, pre-emption."""

from __future__ import annotations

import math

import py_trees
import pytest

from bt_seek import FlightState, Status
from bt_seek_behaviours.conditions import ObstacleNear, SignalAbove, SignalImproved, SignalRisen
from bt_seek_behaviours.flight import SourceDeclared, TakeOff
from bt_seek_behaviours.motion import AvoidObstacle, Run, Settle, Tumble
from bt_seek.tree.decorators import ClockTimeout

from conftest import FakeWorld


def ticks_until_done(h, limit=10_000, **kw):
    for n in range(1, limit):
        status = h.tick(**kw)
        if status != Status.RUNNING:
            return n, status
    raise AssertionError("never finished")


def test_run_lasts_run_time_on_the_injected_clock(harness_factory):
    h = harness_factory(Run("run", fwd_velocity=0.2, run_time=1.0))
    n, status = ticks_until_done(h)
    assert status == Status.SUCCESS
    # ticks at t = 0.0 .. 1.0 s: the tick at t = 1.0 s is the one that sees the time is up
    assert n == 11
    assert h.world.clock.now() == pytest.approx(1.1)
    assert h.world.cmd == (0.2, 0.0, 0.0)  # still moving forward afterwards
    assert h.world.x == pytest.approx(0.2 * 1.1)


def test_run_time_scales_with_the_parameter(harness_factory):
    h = harness_factory(Run("run", fwd_velocity=0.1, run_time=2.5))
    n, _ = ticks_until_done(h)
    assert n == 26


def test_settle_hovers_for_settle_time(harness_factory):
    h = harness_factory(Settle("settle", settle_time=3.0))
    h.world.cmd = (0.2, 0.0, 0.0)
    n, status = ticks_until_done(h)
    assert status == Status.SUCCESS and n == 31
    assert h.world.cmd == (0.0, 0.0, 0.0)


def test_tumble_turns_its_random_angle_then_heads_forward(harness_factory):
    h = harness_factory(Tumble("tumble", fwd_velocity=0.1, turn_rate=90.0, max_angle=180.0), seed=3)
    tumble = h.root
    h.tick()
    wanted = float(tumble.feedback_message.split()[1])  # "turn +123 deg"
    _, status = ticks_until_done(h)
    assert status == Status.SUCCESS
    assert math.degrees(h.world.yaw) == pytest.approx(wanted, abs=1.5)
    assert h.world.cmd == (0.1, 0.0, 0.0)


def test_tumble_angles_are_uniform_left_and_right_and_seeded():
    def draw(seed, n=400):
        from conftest import Harness

        t = Tumble("tumble", max_angle=180.0)
        h = Harness(t, seed=seed)
        h.board.write(h.perceiver.sense(h.world, 0.0))  # the pose a turn starts from
        out = []
        for _ in range(n):
            t.initialise()
            out.append(float(t.feedback_message.split()[1]))
        h.close()
        return out

    a = draw(1)
    assert a == draw(1)  # same seed, same angles
    assert a != draw(2)
    assert all(-180 <= x <= 180 for x in a)
    left = sum(x > 0 for x in a) / len(a)
    assert 0.4 < left < 0.6
    mags = sorted(abs(x) for x in a)
    assert 80 < mags[len(mags) // 2] < 100  # median of U(0, 180)
    assert max(mags) > 160 and min(mags) < 20


@pytest.mark.parametrize("beam,away,turn_sign", [
    ("left", (0.0, -1.0), -1.0),   # obstacle on the left: strafe right, turn right
    ("right", (0.0, 1.0), 1.0),
    ("front", (-1.0, 0.0), None),
    ("back", (1.0, 0.0), None),
])
def test_avoid_strafes_away_from_the_nearest_beam_for_ao_time_then_turns(harness_factory, beam, away, turn_sign):
    world = FakeWorld()
    world.range_values.update({"front": 2.0, "back": 2.0, "left": 1.5, "right": 1.0, beam: 0.2})
    h = harness_factory(AvoidObstacle("avoid", fwd_velocity=0.2, ao_time=2.0, ao_angle=20.0,
                                      obst_threshold=0.5, turn_rate=90.0), world=world)
    strafe_ticks = 0
    for _ in range(20):
        h.tick()
        if world.cmd[2] == 0.0:
            strafe_ticks += 1
            assert world.cmd[:2] == pytest.approx((away[0] * 0.2, away[1] * 0.2))
    assert strafe_ticks == 20  # 2 s at 10 Hz
    _, status = ticks_until_done(h)
    assert status == Status.SUCCESS
    # front/back obstacles: turn towards the side with more room (left reads 1.5 > right 1.0)
    expected = 20.0 * (turn_sign if turn_sign is not None else 1.0)
    assert math.degrees(world.yaw) == pytest.approx(expected, abs=1.5)
    assert world.cmd == (0.2, 0.0, 0.0)


def test_obstacle_near_reads_the_horizontal_beams_only(harness_factory):
    world = FakeWorld()
    h = harness_factory(ObstacleNear("near", obst_threshold=0.5), world=world)
    assert h.tick() == Status.FAILURE  # all None: nothing in range
    world.range_values["up"] = 0.1
    assert h.tick() == Status.FAILURE
    world.range_values["right"] = 0.49
    assert h.tick() == Status.SUCCESS
    world.range_values["right"] = 0.5
    assert h.tick() == Status.FAILURE


def test_signal_improved_compares_with_the_previous_decision(harness_factory):
    h = harness_factory(SignalImproved("better"))
    assert h.tick(filtered=10.0) == Status.SUCCESS  # first decision: nothing to compare, run
    assert h.get("signal_prev") == 10.0
    assert h.tick(filtered=10.0) == Status.FAILURE  # equal is not better
    assert h.tick(filtered=10.5) == Status.SUCCESS
    assert h.tick(filtered=10.2) == Status.FAILURE
    assert h.get("signal_prev") == 10.2


def test_signal_improving_counts_the_improving_decisions_in_a_row(harness_factory):
    from bt_seek_behaviours.conditions import SignalImproving

    h = harness_factory(SignalImproving("improving"))
    assert h.get("improving_streak") == 0
    streaks = []
    for v in (10.0, 10.5, 11.0, 10.8, 11.5, 12.0):
        h.tick(filtered=v)
        streaks.append(h.get("improving_streak"))
    assert streaks == [1, 2, 3, 0, 1, 2]
    assert h.get("signal_prev") == 12.0


def test_an_adaptive_run_lasts_longer_the_longer_the_signal_has_kept_improving(harness_factory):
    from bt_seek_behaviours.motion import AdaptiveRun

    def duration(streak, **params):
        run = AdaptiveRun("run", fwd_velocity=0.3, run_time=1.0, **params)
        h = harness_factory(run)
        h.set("improving_streak", streak)
        ticks = 0
        while h.tick() == Status.RUNNING:
            ticks += 1
        return ticks + 1  # the tick that succeeded

    # ticks at t = 0 .. T: the one at t = T sees the time is up (as Run's: 11 ticks for 1 s)
    assert duration(1) == 11  # after one improving decision: run_time
    assert duration(3) == 21  # two earlier ones: 1 + 0.5 x 2 = twice as long
    assert duration(9, max_run_time=2.5) == 26  # capped
    assert duration(5, run_gain=0.0) == 11  # run_gain 0: a plain Run


def test_signal_above_uses_the_filtered_signal(harness_factory):
    h = harness_factory(SignalAbove("above", stop_threshold=800.0))
    assert h.tick(filtered=None) == Status.FAILURE
    assert h.tick(filtered=799.9) == Status.FAILURE
    assert h.tick(filtered=800.0) == Status.SUCCESS


def test_signal_risen_measures_the_rise_from_the_lowest_reading_so_far(harness_factory):
    h = harness_factory(SignalRisen("risen", stop_rise=2.0))
    assert h.tick(filtered=None) == Status.FAILURE
    # a sensor that leaves the ground warm: the take-off reading is the highest, then it cools
    for v in (16.0, 14.0, 12.0, 11.0):
        assert h.tick(filtered=v) == Status.FAILURE
    assert h.tick(filtered=12.9) == Status.FAILURE   # +1.9 over the lowest, 11.0
    assert h.tick(filtered=13.0) == Status.SUCCESS   # +2.0
    assert h.tick(filtered=10.0) == Status.FAILURE   # a new lowest: the rise counts from it
    assert h.tick(filtered=11.9) == Status.FAILURE
    assert h.tick(filtered=12.0) == Status.SUCCESS


def test_signal_risen_from_the_start_compares_with_the_take_off_reading(harness_factory):
    h = harness_factory(SignalRisen("risen", stop_rise=2.0, baseline="start"))
    for v in (16.0, 12.0, 17.9):
        assert h.tick(filtered=v) == Status.FAILURE  # the cooling does not move the baseline
    assert h.tick(filtered=18.0) == Status.SUCCESS


def test_signal_risen_refuses_an_unknown_baseline(harness_factory):
    from bt_seek import BtSeekError

    with pytest.raises((BtSeekError, ValueError), match="baseline"):
        SignalRisen("risen", stop_rise=2.0, baseline="median")


def test_source_declared_reports_stops_and_lands(harness_factory):
    h = harness_factory(SourceDeclared("declare"))
    h.world.cmd = (0.2, 0.0, 0.0)
    assert h.tick() == Status.RUNNING
    assert h.context.events and h.context.events[0][1] == "declared"
    assert h.get("declared") is True
    kinds = [c[1] for c in h.world.commands]
    assert kinds == ["velocity", "land"] and h.world.commands[0][2] == (0.0, 0.0, 0.0)
    assert h.tick() == Status.SUCCESS


def test_take_off_is_idempotent_once_flying(harness_factory):
    world = FakeWorld()
    world.mode = FlightState.LANDED
    h = harness_factory(TakeOff("takeoff", height=0.3), world=world)
    assert h.tick() == Status.RUNNING
    assert world.commands[0][1:] == ("take_off", 0.3)
    assert h.tick() == Status.SUCCESS
    assert h.tick() == Status.SUCCESS
    assert len(world.commands) == 1


def _seek_tree(run_time=5.0):
    """A reactive selector: obstacle avoidance above a long run, as in the shipped trees."""
    avoid = py_trees.composites.Sequence("avoid", memory=True, children=[
        ObstacleNear("near", obst_threshold=0.5),
        AvoidObstacle("avoid!", fwd_velocity=0.2, ao_time=1.0, ao_angle=20.0, obst_threshold=0.5)])
    run = Run("run", fwd_velocity=0.2, run_time=run_time)
    return py_trees.composites.Selector("root", memory=False, children=[avoid, run]), run


def test_an_obstacle_pre_empts_a_run_on_the_next_tick(harness_factory):
    root, run = _seek_tree()
    h = harness_factory(root)
    for _ in range(10):
        h.tick()
    assert run.status == Status.RUNNING  # 1 s into a 5 s run
    h.world.range_values["front"] = 0.3
    h.tick()
    assert run.status == Status.INVALID  # stopped before its run_time
    assert h.world.cmd == (-0.2, 0.0, 0.0)  # strafing back
    # the avoid branch (memory) finishes its ao_time even once the obstacle is out of range
    h.world.range_values["front"] = 1.0
    for _ in range(5):
        h.tick()
        assert h.world.cmd[0] == pytest.approx(-0.2)


def test_run_is_not_pre_empted_without_an_obstacle(harness_factory):
    root, run = _seek_tree(run_time=2.0)
    h = harness_factory(root)
    statuses = [h.tick() for _ in range(21)]
    assert statuses[:20] == [Status.RUNNING] * 20 and statuses[20] == Status.SUCCESS


def test_clock_timeout_fails_a_child_that_runs_too_long(harness_factory):
    child = Run("run", fwd_velocity=0.1, run_time=10.0)
    h = harness_factory(ClockTimeout("timeout", child=child, duration=1.5))
    n, status = ticks_until_done(h)
    assert status == Status.FAILURE and n == 16
    assert child.status == Status.INVALID


def test_clock_timeout_passes_a_quick_child_through(harness_factory):
    h = harness_factory(ClockTimeout("timeout", child=Run("run", run_time=0.5), duration=1.5))
    _, status = ticks_until_done(h)
    assert status == Status.SUCCESS
