"""The CRTP peer and the Groot2 server as network services: malformed datagrams counted, absurd setpoints and
parameter writes refused or clamped, memory bounded, one client at a time, a flood of connections harmless,
and real cflib writing every parameter at hostile values."""

from __future__ import annotations

import math
import struct
import subprocess
import sys
import time

import pytest

from bt_seek import SimClock
from bt_seek_crazyflie import crtp
from bt_seek_crazyflie.peer import KEEP_SETPOINTS, MAX_HEIGHT, MAX_VELOCITY, peer_for_tree
from conftest import ROOT, TREES
from helpers import bt_seek

HEAT = str(TREES / "heat.yaml")
CONFIG = '<BtSeekConfig><sensor type="heat"/><world type="sim"/></BtSeekConfig>'


# -- 7. the CRTP peer as a network service --------------------------------------------------------------

CLIENT = ("127.0.0.1", 40000)
OTHER = ("127.0.0.1", 40001)


@pytest.fixture
def peer():
    clock = SimClock()
    p = peer_for_tree(HEAT, seed=5, port=0, clock=clock)
    p.test_clock = clock
    yield p
    p.close()


def hover(vx: float = 0.0, vy: float = 0.0, yaw: float = 0.0, z: float = 0.3) -> bytes:
    return bytes([crtp.header(crtp.COMMANDER_GENERIC, 0), crtp.SP_HOVER]) + struct.pack("<ffff", vx, vy, yaw, z)


def fly(peer, packets, seconds: float = 1.0, addr=CLIENT) -> None:
    clock = peer.test_clock
    for _ in range(round(seconds / 0.01)):
        for data in packets:
            peer.handle(data, addr)
        clock.wait_until(clock.now() + 0.01)
        peer.step(clock.now())


@pytest.mark.parametrize("data", [
    bytes([crtp.header(crtp.LINKCTRL, crtp.LINK_ECHO)]) + b"x" * 31,
    bytes([crtp.header(crtp.PARAM, crtp.PARAM_MISC), crtp.MISC_SETBYNAME]) + b"kalman",
    bytes([crtp.header(crtp.PARAM, crtp.PARAM_MISC), crtp.MISC_SETBYNAME]) + b"\xff\xfe\x00x\x00\x01",
    bytes([crtp.header(crtp.PARAM, crtp.PARAM_MISC), crtp.MISC_SETBYNAME]) + b"a" * 14 + b"\x00" + b"b" * 14 + b"\x00",
    bytes([crtp.header(crtp.LOGGING, 1), crtp.LOG_CREATE_V2]),
    bytes([crtp.header(crtp.PARAM, crtp.PARAM_WRITE)]) + b"\x00",
    bytes([0x3C]) + b"\x00" * 40,
    hover(vx=math.nan),
    hover(z=math.inf),
])
def test_a_malformed_datagram_is_counted_not_fatal(peer, data):
    peer.handle(data, CLIENT)
    assert sum(peer.bad_packets.values()) == 1, peer.bad_packets
    peer.handle(data, CLIENT)
    assert sum(peer.bad_packets.values()) == 2
    assert sum(1 for e in peer.events if e.kind == "bad packet") == 1  # logged once per kind
    fly(peer, [hover(vx=0.2)], 1.0)
    assert peer.take_offs == 1 and not peer.crashed  # the drone still flies


def test_absurd_setpoints_are_clamped_and_the_step_stays_bounded(peer):
    fly(peer, [hover(z=0.3)], 1.0)
    t0 = time.process_time()
    fly(peer, [hover(vx=1e30, vy=-100.0, yaw=1e9, z=1e6)], 0.5)
    assert time.process_time() - t0 < 5
    sp = peer.setpoints[-1]
    assert (sp.vx, sp.vy, sp.z) == (MAX_VELOCITY, -MAX_VELOCITY, MAX_HEIGHT)


def test_one_client_at_a_time(peer):
    fly(peer, [hover(vx=0.1)], 1.0)
    fly(peer, [b"\x30\x00"], 0.5, addr=OTHER)  # another socket's stream while the client flies
    assert peer.client == CLIENT and peer.refused_packets == 50
    assert sum(1 for e in peer.events if e.kind == "refused") == 1
    fly(peer, [hover(vx=0.1)], 0.2)
    clock = peer.test_clock
    clock.wait_until(clock.now() + 3.0)  # the client goes quiet for longer than CLIENT_IDLE_S
    peer.handle(hover(), OTHER)
    assert peer.client == OTHER


def test_memory_is_bounded_whatever_is_sent(peer):
    fly(peer, [hover(vx=0.1)] * 3, 1.0)
    for _ in range(KEEP_SETPOINTS + 5000):
        peer.handle(hover(vx=0.1), CLIENT)
    for i in range(20000):
        peer.handle(bytes([0x30 | (i % 4), i % 256, 7]), CLIENT)
    assert len(peer.setpoints) == KEEP_SETPOINTS and peer.setpoints_total > KEEP_SETPOINTS
    assert len(peer.events) < 300 and len(peer.bad_packets) <= 257
    report = peer.report()
    assert report["setpoints"] == peer.setpoints_total and report["setpoints_kept"] == KEEP_SETPOINTS


# -- 1. the CRTP peer's parameter space ----------------------------------------------------------------------------

def _peer():
    from bt_seek import SimClock
    from bt_seek_crazyflie.peer import peer_for_tree

    clock = SimClock()
    p = peer_for_tree(HEAT, seed=5, port=0, clock=clock)
    p.test_clock = clock
    return p


def _setpoints() -> list[bytes]:
    """One setpoint of every type the peer takes, each a plausible one."""
    import struct

    from bt_seek_crazyflie import crtp

    h = crtp.header(crtp.COMMANDER_GENERIC, 0)
    return [bytes([h, crtp.SP_HOVER]) + struct.pack("<ffff", 0.2, 0.1, 10.0, 0.3),
            bytes([h, crtp.SP_VELOCITY_WORLD]) + struct.pack("<ffff", 0.1, 0.0, 0.0, 0.0),
            bytes([h, crtp.SP_ZDISTANCE]) + struct.pack("<ffff", 0.0, 0.0, 0.0, 0.3),
            bytes([h, crtp.SP_POSITION]) + struct.pack("<ffff", 0.5, 0.5, 0.3, 0.0),
            bytes([h, crtp.SP_STOP])]


def _values(ctype: str, limits):
    """A parameter's hostile values: its bounds and just beyond, NaN, the infinities, the extremes of its C type."""
    import struct

    if ctype == "float":
        near = [] if limits is None else [limits[0], limits[1], limits[0] - 1e-3, limits[1] + 1e-3]
        return near + [0.0, -1.0, 1e30, -1e30, float("nan"), float("inf"), float("-inf"), 3.4e38, -3.4e38, 1e-45]
    fmt = {"uint8_t": "B", "uint16_t": "H", "uint32_t": "I", "int8_t": "b", "int16_t": "h", "int32_t": "i"}[ctype]
    bits = struct.calcsize(fmt) * 8
    lo, hi = (0, 2 ** bits - 1) if fmt.isupper() else (-(2 ** (bits - 1)), 2 ** (bits - 1) - 1)
    near = [] if limits is None else [int(limits[0]), int(limits[1]), int(limits[0]) - 1, int(limits[1]) + 1]
    return [v for v in near + [lo, hi, 0, 1] if lo <= v <= hi]


@pytest.mark.slow
def test_every_writable_parameter_at_its_bounds_nan_inf_and_extremes_then_every_setpoint_keeps_the_peer_bounded():
    import struct
    import tracemalloc

    from bt_seek_crazyflie import crtp

    peer = _peer()
    clock = peer.test_clock
    echo = bytes([crtp.header(crtp.LINKCTRL, crtp.LINK_ECHO)]) + b"ping"
    answered: list[bytes] = []
    sent = peer._send

    def capture(port, channel, payload):
        answered.append(bytes([port, channel]) + bytes(payload))
        return sent(port, channel, payload)

    peer._send = capture
    writable = [(i, p) for i, p in enumerate(peer._params) if not p.read_only]
    cases, worst, slowest = 0, 0.0, 0.0
    from bt_seek_crazyflie.peer import KEEP_SETPOINTS
    from bt_seek_crazyflie.peer.common import KEEP_EVENTS

    hover = _setpoints()[0]
    tracemalloc.start()  # before the fill, so what replaces the kept setpoints and events is counted both ways
    for _k in range(KEEP_SETPOINTS):  # fill what the peer keeps to its bounds first: from there memory is flat
        peer.handle(hover, CLIENT_ADDR)
    kalman = next(i for i, q in writable if q.full == "stabilizer.estimator")
    for _k in range(KEEP_EVENTS):
        peer.handle(bytes([crtp.header(crtp.PARAM, crtp.PARAM_WRITE), kalman & 0xFF, kalman >> 8, 2]), CLIENT_ADDR)
    base = None
    for round_ in range(2):  # the second round: memory must be where the first left it
        for index, p in writable:
            fmt = crtp.PARAM_TYPES[p.ctype][1]
            for value in _values(p.ctype, p.limits):
                before = p.value
                packet = bytes([crtp.header(crtp.PARAM, crtp.PARAM_WRITE), index & 0xFF, index >> 8]) + struct.pack(fmt, value)
                answered.clear()
                t1 = time.process_time()
                peer.handle(packet, CLIENT_ADDR)
                slowest = max(slowest, time.process_time() - t1)
                assert len(answered) == 1 and answered[0][2:4] == packet[1:3], (p.full, value)  # answered, always
                sent_value = struct.unpack(fmt, struct.pack(fmt, value))[0]  # what the packet carried (float32)
                ok = math.isfinite(sent_value) and (p.limits is None or p.limits[0] <= sent_value <= p.limits[1])
                assert p.value == (sent_value if ok else before), (p.full, value, p.value)
                for sp in _setpoints():
                    t0 = time.process_time()
                    for _ in range(5):
                        peer.handle(sp, CLIENT_ADDR)
                        clock.wait_until(clock.now() + 0.01)
                        peer.step(clock.now())
                    answered.clear()
                    t1 = time.process_time()
                    peer.handle(echo, CLIENT_ADDR)
                    slowest = max(slowest, time.process_time() - t1)
                    worst = max(worst, time.process_time() - t0)
                    assert answered, (p.full, value)  # the link still answers
                    cases += 1
                p.value = before
        size = tracemalloc.get_traced_memory()[0]
        if round_ == 0:
            base = size
    tracemalloc.stop()
    assert cases > 1000, cases
    assert worst < 0.5, worst  # five physics steps and an echo, each case (generous for a loaded machine)
    assert slowest < 0.05, slowest  # every packet answered within 50 ms of the peer's own time
    assert size < base + 500_000, (base, size)  # flat: the kept setpoints and events are bounded
    assert len(peer.setpoints) == KEEP_SETPOINTS and len(peer.events) <= KEEP_EVENTS + 10
    pose = peer.world.pose()
    assert all(map(math.isfinite, (pose.x, pose.y, pose.z, pose.yaw)))


CLIENT_ADDR = ("127.0.0.1", 40000)


def test_a_speed_limit_out_of_range_is_refused_and_the_drone_still_flies():
    import struct

    from bt_seek_crazyflie import crtp

    peer = _peer()
    clock = peer.test_clock
    index = next(i for i, p in enumerate(peer._params) if p.full == "posCtlPid.xVelMax")
    peer.handle(bytes([crtp.header(crtp.PARAM, crtp.PARAM_WRITE), index, 0]) + struct.pack("<f", -1e30), CLIENT_ADDR)
    assert peer.param("posCtlPid.xVelMax") == 1.0
    assert any(e.kind == "param refused" and "posCtlPid.xVelMax" in e.detail for e in peer.events)
    sps = _setpoints()
    t0 = time.process_time()
    for _ in range(300):  # 3 s: take off, then the position setpoint
        peer.handle(sps[0] if clock.now() < 1.5 else sps[3], CLIENT_ADDR)
        clock.wait_until(clock.now() + 0.01)
        peer.step(clock.now())
    assert time.process_time() - t0 < 20
    assert peer.take_offs == 1 and not peer.crashed


@pytest.mark.realtime
@pytest.mark.slow
def test_cflib_writing_an_absurd_speed_limit_does_not_lock_up_the_peer_and_the_heat_tree_flies_after():
    pytest.importorskip("cflib")
    import cflib.crtp

    from helpers import Peer, connect, crazyflie_tree, wait_for
    from bt_seek.run.runner import Runner

    cflib.crtp.init_drivers()
    peer = Peer()
    try:
        with connect(peer.uri) as scf:
            scf.wait_for_params()
            cf = scf.cf
            cf.param.set_value("posCtlPid.xVelMax", "-1e30")  # the reproduction
            assert wait_for(lambda: any(e.kind == "param refused" for e in peer.peer.events))
            assert peer.peer.param("posCtlPid.xVelMax") == 1.0
            t0 = time.monotonic()
            for _ in range(20):
                cf.commander.send_hover_setpoint(0.0, 0.0, 0.0, 0.3)
                time.sleep(0.05)
            cf.commander.send_position_setpoint(0.2, 0.0, 0.3, 0.0)
            time.sleep(0.3)
            cf.commander.send_stop_setpoint()
            assert time.monotonic() - t0 < 10
        summary = Runner(crazyflie_tree(peer.uri, extra=["run.max_time=6"])).run(catch_sigint=False).summary
        assert summary["ticks"] > 30 and summary["landed"], summary
    finally:
        peer.close()


# -- 3. a flood of Groot2 connections ------------------------------------------------------------------------------

def test_a_flood_of_groot2_connections_leaves_the_run_and_its_result_unchanged(tmp_path):
    """The issue's case: ``ulimit -n 1024`` and 1200 connections to the monitor's two ports while the run goes."""
    pytest.importorskip("zmq")
    import resource
    import socket

    from helpers import free_ports

    port = free_ports()
    soft, hard = resource.getrlimit(resource.RLIMIT_NOFILE)
    if soft < 4096:
        resource.setrlimit(resource.RLIMIT_NOFILE, (min(4096, hard), hard))
    tree = str(TREES / "paper-heat.yaml")  # 100 Hz: a few seconds of wall time to flood
    out = tmp_path / "watched"
    cmd = f"ulimit -n 1024; exec {sys.executable} -m bt_seek run {tree} --groot2 {port} --out {out} --no-rrd"
    p = subprocess.Popen(["bash", "-c", cmd], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    socks = []
    try:
        deadline = time.monotonic() + 60
        while not (out / "trajectory.csv").exists() and time.monotonic() < deadline:
            time.sleep(0.02)  # the run has begun
        while len(socks) < 1200 and p.poll() is None:
            s = socket.socket()
            s.settimeout(0.5)
            try:
                s.connect(("127.0.0.1", port + len(socks) % 2))
                socks.append(s)
            except OSError:
                s.close()
        flooded = p.poll() is None
        stdout, stderr = p.communicate(timeout=300)
    finally:
        for s in socks:
            s.close()
    assert flooded and len(socks) == 1200, len(socks)  # more connections than the run has files, while it ran
    assert p.returncode == 0 and "Traceback" not in stderr and "Too many open files" not in stderr, stderr
    plain = bt_seek("run", tree, "--out", str(tmp_path / "alone"), "--no-rrd")
    assert plain.returncode == 0 and stdout.replace(str(out), "X") == plain.stdout.replace(str(tmp_path / "alone"), "X")
    assert {"summary.json", "summary.png"} <= {f.name for f in out.iterdir()}


# -- cflib writing every parameter -------------------------------------------------------------------------------

@pytest.mark.realtime
@pytest.mark.slow
def test_cflib_writes_every_parameter_at_hostile_values_each_answered_and_the_heat_tree_flies_after():
    pytest.importorskip("cflib")
    import threading

    import cflib.crtp

    from helpers import Peer, connect, crazyflie_tree, wait_for
    from bt_seek.run.runner import Runner

    cflib.crtp.init_drivers()
    peer = Peer()
    latencies: list[float] = []
    try:
        with connect(peer.uri) as scf:
            scf.wait_for_params()
            cf = scf.cf
            writable = [p for p in peer.peer._params if not p.read_only]
            for p in writable:
                original = p.value
                got = threading.Event()
                cf.param.add_update_callback(group=p.group, name=p.name, cb=lambda name, value, got=got: got.set())
                if p.ctype == "float":
                    values = ["nan", "inf", "-inf", "1e30", "-1e30", "-1"]
                    if p.limits is not None:
                        values += [repr(p.limits[0]), repr(p.limits[1]), repr(p.limits[1] * 2 + 1)]
                else:
                    bits = {"uint8_t": 8, "uint16_t": 16, "uint32_t": 32}[p.ctype]
                    values = ["0", str(2 ** bits - 1)]
                for v in values:
                    got.clear()
                    t0 = time.monotonic()
                    cf.param.set_value(p.full, v)
                    assert got.wait(2.0), (p.full, v)  # answered
                    latencies.append(time.monotonic() - t0)
                    for _ in range(3):  # and setpoints of every kind after each
                        cf.commander.send_hover_setpoint(0.0, 0.0, 0.0, 0.3)
                        cf.commander.send_velocity_world_setpoint(0.1, 0.0, 0.0, 0.0)
                        cf.commander.send_position_setpoint(0.2, 0.0, 0.3, 0.0)
                        cf.commander.send_zdistance_setpoint(0.0, 0.0, 0.0, 0.3)
                got.clear()
                cf.param.set_value(p.full, repr(original) if p.ctype == "float" else str(int(original)))
                assert got.wait(2.0) and wait_for(lambda p=p, o=original: abs(p.value - o) <= 1e-6 * max(1.0, abs(o))), p.full
            cf.commander.send_stop_setpoint()
        latencies.sort()
        assert len(latencies) > 150
        assert latencies[len(latencies) // 2] < 0.05, latencies[len(latencies) // 2]  # the median within 50 ms
        summary = Runner(crazyflie_tree(peer.uri, extra=["run.max_time=6"])).run(catch_sigint=False).summary
        assert summary["ticks"] > 30 and summary["landed"], summary
    finally:
        peer.close()
