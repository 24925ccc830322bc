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
