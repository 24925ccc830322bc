"""The CRTP peer's firmware behaviour on a simulated clock: exact, and blind to the machine's load.

The peer takes its clock by injection. Here it is a SimClock, and the test hands it datagrams
(``handle``) and lets time pass (``step``) itself, so the firmware's 500 ms and 2 s setpoint
timeouts are checked to the step, without cflib, threads or sleeping.
"""

from __future__ import annotations

import struct
from pathlib import Path

import pytest

from bt_seek import SimClock
from bt_seek_crazyflie import crtp
from bt_seek_crazyflie.peer import SETPOINT_CUT_S, SETPOINT_LEVEL_S, Faults, peer_for_tree

HEAT = Path(__file__).resolve().parents[1] / "trees" / "heat.yaml"
CLIENT = ("127.0.0.1", 40000)
STEP = 0.01


def hover(vx: float = 0.0, z: float = 0.3) -> bytes:
    return bytes([crtp.header(crtp.COMMANDER_GENERIC, 0), crtp.SP_HOVER]) + struct.pack("<ffff", vx, 0.0, 0.0, z)


class Drive:
    """A peer on a SimClock, with the time in integer steps of STEP seconds."""

    def __init__(self, **kw):
        self.clock = SimClock()
        self.peer = peer_for_tree(HEAT, seed=5, port=0, clock=self.clock, **kw)
        self.k = 0

    def send(self, data: bytes) -> None:
        self.peer.handle(data, CLIENT)

    def run(self, seconds: float, each=None) -> None:
        for _ in range(round(seconds / STEP)):
            if each is not None:
                each()
            self.k += 1
            self.clock.wait_until(self.k * STEP)
            self.peer.step(self.clock.now())

    def close(self):
        self.peer.close()


@pytest.fixture
def drive():
    d = Drive()
    yield d
    d.close()


def test_one_stray_setpoint_does_not_take_off_but_a_stream_does(drive):
    drive.send(hover())
    drive.run(0.7)
    assert drive.peer.world.landed and drive.peer.take_offs == 0
    drive.run(1.5, each=lambda: drive.send(hover(vx=0.2)))
    assert drive.peer.take_offs == 1 and not drive.peer.world.landed


def test_the_peer_levels_after_500_ms_and_cuts_after_2_s_exactly_on_its_clock(drive):
    drive.run(1.5, each=lambda: drive.send(hover(vx=0.2)))
    last = drive.peer.setpoints[-1].t
    drive.run(2.5)  # silence
    level = next(e for e in drive.peer.events if e.kind == "watchdog")
    cut = next(e for e in drive.peer.events if e.kind == "crash")
    assert SETPOINT_LEVEL_S < level.t - last <= SETPOINT_LEVEL_S + STEP + 1e-9
    assert SETPOINT_CUT_S < cut.t - last <= SETPOINT_CUT_S + STEP + 1e-9
    assert drive.peer.crashed
    drive.run(0.5, each=lambda: drive.send(hover()))  # a crashed drone stays down until a recovery request
    assert drive.peer.take_offs == 1 and drive.peer.crashed


def test_a_stop_setpoint_in_the_air_is_a_fall(drive):
    drive.run(1.5, each=lambda: drive.send(hover()))
    drive.send(bytes([crtp.header(crtp.COMMANDER_GENERIC, 0), crtp.SP_STOP]))
    assert drive.peer.crashed and any("motors stopped" in e.detail for e in drive.peer.events)


def test_injected_faults_start_on_the_peers_clock():
    d = Drive(faults=Faults(low_battery_after=1.0, sensor_stall_after=2.0))
    try:
        d.run(3.5, each=lambda: d.send(hover()))
        first = d.peer.first_take_off
        battery = next(e.t for e in d.peer.events if e.detail == "battery low")
        stall = next(e.t for e in d.peer.events if e.detail == "sensor deck stalled")
        assert 1.0 <= battery - first <= 1.0 + STEP + 1e-9 and 2.0 <= stall - first <= 2.0 + STEP + 1e-9
        assert d.peer.vbat == 2.9
    finally:
        d.close()


# -- the high-level commander, exactly on the clock ---------------------------------------------------

def hl(cmd: int, fmt: str, *values) -> bytes:
    return bytes([crtp.header(crtp.SETPOINT_HL, 0), cmd]) + struct.pack(fmt, *values)


def test_the_planned_path_starts_and_ends_at_rest():
    from bt_seek_crazyflie.highlevel import smooth

    assert smooth(0.0) == (0.0, 0.0, 0.0) and smooth(1.0) == (1.0, 0.0, 0.0)
    assert smooth(0.5)[0] == pytest.approx(0.5) and smooth(0.5)[1] == pytest.approx(2.1875)  # the fastest point
    steps = [smooth(k / 100)[0] for k in range(101)]
    assert all(b >= a for a, b in zip(steps, steps[1:]))  # never back, never beyond the goal
    h = 1e-6
    for tau in (0.1, 0.3, 0.7):  # the rates are the derivatives
        assert smooth(tau)[1] == pytest.approx((smooth(tau + h)[0] - smooth(tau - h)[0]) / (2 * h), rel=1e-5)
        assert smooth(tau)[2] == pytest.approx((smooth(tau + h)[1] - smooth(tau - h)[1]) / (2 * h), rel=1e-4)


@pytest.mark.parametrize("payload, why", [
    (bytes([7]) + struct.pack("<BffBf", 0, 0.5, 0.0, 0, 0.0), "duration of 0 s"),
    (bytes([7]) + struct.pack("<BffBf", 0, float("nan"), 0.0, 0, 2.0), "not finite"),
    (bytes([12]) + struct.pack("<BBBfffff", 0, 0, 0, 0, 0, 0.5, 0, 1e9), "duration of 1e+09 s"),
    (bytes([5, 0, 0, 0, 1]), "start_trajectory (not simulated)"),
    (bytes([11]) + bytes(23), "spiral (not simulated)"),
    (bytes([99]), "command 99 (unknown)"),
    (b"", "empty"),
])
def test_a_high_level_packet_the_firmware_would_refuse_is_refused_with_why(payload, why):
    from bt_seek_crazyflie.highlevel import Refused, decode

    with pytest.raises(Refused, match=why.replace("(", r"\(").replace(")", r"\)").replace("+", r"\+")):
        decode(payload)


def test_go_to_flies_the_planned_path_and_a_relative_one_adds_to_the_goal(drive):
    import math

    start = drive.peer.world.ground_truth()
    drive.send(hl(7, "<BffBf", 0, 0.5, 0.0, 0, 1.0))  # take off to 0.5 m in 1 s
    drive.run(1.5)
    assert drive.peer.world.pose().z == pytest.approx(0.5) and drive.peer.take_offs == 1
    drive.send(hl(12, "<BBBfffff", 0, 0, 0, 0.6, 0.0, 0.5, 0.0, 2.0))  # absolute: (0.6, 0) m in 2 s
    drive.run(1.0)
    half = drive.peer._estimate()
    assert 0.2 < half[0] < 0.4  # the path is symmetric in time: about half way at half time
    drive.run(2.0)
    x, y, z, yaw = drive.peer._estimate()
    assert (x, y, z) == pytest.approx((0.6, 0.0, 0.5), abs=0.01) and abs(yaw) < 1
    drive.send(hl(12, "<BBBfffff", 0, 1, 0, 0.0, 0.3, 0.0, math.pi / 2, 1.5))  # relative: 0.3 m left, a quarter turn
    drive.run(2.5)
    x, y, z, yaw = drive.peer._estimate()
    assert (x, y, z) == pytest.approx((0.6, 0.3, 0.5), abs=0.01) and yaw == pytest.approx(90.0, abs=1.5)
    drive.run(3.0)  # no watchdog under the high-level commander: it holds the goal
    assert not drive.peer.crashed and drive.peer._estimate()[:2] == pytest.approx((0.6, 0.3), abs=0.01)
    drive.send(hl(8, "<BffBf", 0, 0.0, 0.0, 1, 1.0))  # land, keeping the heading
    drive.run(1.5)
    assert drive.peer.world.landed and not drive.peer.crashed and drive.peer._plan is None
    moved = math.hypot(drive.peer.world.ground_truth().x - start.x, drive.peer.world.ground_truth().y - start.y)
    assert moved == pytest.approx(math.hypot(0.6, 0.3), abs=0.02)


def test_a_command_for_another_group_is_ignored_and_a_high_level_stop_in_the_air_is_a_fall(drive):
    drive.send(hl(0, "<B", 0b01))
    assert drive.peer.param("hlCommander.groupmask") == 0b01  # set_group_mask and the parameter are one setting
    drive.peer._write_param(drive.peer._param_by_name["hlCommander.groupmask"], 0b10)  # this drone is in group 2
    drive.send(hl(7, "<BffBf", 0b01, 0.5, 0.0, 0, 1.0))  # to group 1: not for it
    drive.run(1.0)
    assert drive.peer.world.landed and drive.peer.take_offs == 0
    drive.send(hl(7, "<BffBf", 0b10, 0.5, 0.0, 0, 1.0))
    drive.run(1.5)
    assert drive.peer.take_offs == 1 and not drive.peer.world.landed
    drive.send(hl(3, "<B", 0))  # stop, to all groups: the motors stop at 0.5 m
    drive.run(0.5)
    assert drive.peer.crashed and any(e.kind == "crash" for e in drive.peer.events)


def test_position_setpoints_follow_the_position_controllers_gain_and_speed_limit(drive):
    def position(x: float) -> bytes:
        return bytes([crtp.header(crtp.COMMANDER_GENERIC, 0), crtp.SP_POSITION]) + struct.pack("<ffff", x, 0, 0.4, 0)

    drive.run(1.0, each=lambda: drive.send(position(0.0)))  # take off where it is
    drive.run(0.5, each=lambda: drive.send(position(1.0)))
    at_default = drive.peer._estimate()[0]
    drive.run(3.0, each=lambda: drive.send(position(0.0)))  # back
    drive.peer._param_by_name["posCtlPid.xVelMax"].value = 0.2  # as cflib's param.set_value would
    drive.run(0.5, each=lambda: drive.send(position(1.0)))
    slowed = drive.peer._estimate()[0]
    assert 0.2 < at_default < 0.5 and 0.02 < slowed < 0.11, (at_default, slowed)
    assert drive.peer.param("posCtlPid.xKp") == 2.0
