"""The Crazyflie world, flown with the real cflib against the CRTP peer on loopback (udp://127.0.0.1)."""

from __future__ import annotations

import csv
import json
import math
import re
import os
import signal
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

if not os.environ.get("CI"):  # under CI a missing cflib is a failure, not a skip
    pytest.importorskip("cflib")
import cflib.crtp  # noqa: E402
from cflib.crazyflie import Crazyflie  # noqa: E402
from cflib.crazyflie.log import LogConfig  # noqa: E402
from cflib.crazyflie.syncLogger import SyncLogger  # noqa: E402
from cflib.positioning.motion_commander import MotionCommander  # noqa: E402
from cflib.utils.multiranger import Multiranger  # noqa: E402

from bt_seek import BtSeekError, WallClock, load_tree_file  # noqa: E402
from bt_seek.contracts.registry import Registry  # noqa: E402
from bt_seek.run.runner import Runner, RunFault  # noqa: E402
from bt_seek_crazyflie import crtp  # noqa: E402
from bt_seek_crazyflie.peer import Faults, peer_for_tree  # noqa: E402
from helpers import Explodes, Peer, connect, crazyflie_tree, wait_for  # noqa: E402  (Explodes: "boom" at tick 30)

ROOT = Path(__file__).resolve().parents[1]
HEAT = ROOT / "trees" / "heat.yaml"
BT_SEEK = [sys.executable, "-m", "bt_seek.cli"]


@pytest.fixture(scope="module", autouse=True)
def drivers():
    cflib.crtp.init_drivers()


@pytest.fixture
def peer():
    p = Peer()
    yield p
    p.close()


# -- cflib's ordinary API against the peer ---------------------------------------------------------

def test_cflib_connects_reads_decks_and_parameters(peer):
    with connect(peer.uri) as scf:
        scf.wait_for_params()
        cf = scf.cf
        assert cf.platform.get_protocol_version() == 12
        assert cf.param.get_value("deck.bcFlow2") == "1"
        assert cf.param.get_value("deck.bcMultiranger") == "1"
        assert cf.param.get_value("deck.bcHDC2010") == "1"
        assert cf.log.toc.get_element_by_complete_name("HDC2010.temp").ctype == "float"
        # write a parameter and see the peer's value change and cflib's copy follow
        got = threading.Event()
        cf.param.add_update_callback(group="stabilizer", name="estimator", cb=lambda name, value: got.set())
        cf.param.set_value("stabilizer.estimator", 3)
        assert got.wait(2)
        assert cf.param.get_value("stabilizer.estimator") == "3"
        assert next(p for p in peer.peer._params if p.full == "stabilizer.estimator").value == 3
        with pytest.raises(AttributeError, match="read-only"):
            cf.param.set_value("deck.bcFlow2", 0)
        assert cf.supervisor.can_fly and not cf.supervisor.is_flying


@pytest.mark.slow
def test_the_firmwares_pid_cpu_and_kalman_tables_answer_as_on_a_drone(peer):
    # what cflib's parameter and estimator examples read: the PID gains at the firmware's defaults, the
    # CPU's flash size and id, and the Kalman variances that cflib's reset_estimator() waits on
    from cflib.utils.reset_estimator import reset_estimator

    with connect(peer.uri) as scf:
        scf.wait_for_params()
        cf = scf.cf
        assert cf.param.get_value("pid_attitude.roll_kp") == "6.0"
        assert cf.param.get_value("pid_rate.yaw_ki") == "16.700000762939453"  # a C float, as cflib reads it
        assert cf.param.get_value("cpu.flash") == "1024"
        assert cf.param.toc.get_element_by_complete_name("cpu.id0").access == 1  # read-only
        got = threading.Event()
        cf.param.add_update_callback(group="pid_attitude", name="pitch_kd", cb=lambda name, value: got.set())
        cf.param.set_value("pid_attitude.pitch_kd", 0.5)
        assert got.wait(2) and cf.param.get_value("pid_attitude.pitch_kd") == "0.5"
        assert cf.param.get_value("posCtlPid.xKp") == "2.0" and cf.param.get_value("velCtlPid.vzKi") == "15.0"
        assert cf.param.get_value("posCtlPid.thrustBase") == "36000"
        assert cf.param.toc.get_element_by_complete_name("posCtlPid.thrustBase").ctype == "uint16_t"
        assert cf.param.get_value("hlCommander.vtoff") == "0.5" and cf.param.get_value("motion.disable") == "0"
        logged = {f"{g}.{n}" for g, names in cf.log.toc.toc.items() for n in names}
        assert {"kalman.varPX", "kalman.stateX", "stabilizer.thrust", "motor.m1", "motor.m4", "stateEstimate.roll",
                "controller.cmd_thrust", "controller.actuatorThrust", "motion.squal", "motion.deltaX"} <= logged
        assert cf.log.toc.get_element_by_complete_name("motion.deltaX").ctype == "int16_t"
        t0 = time.monotonic()
        reset_estimator(scf)  # resets, then waits until ten samples of varPX/PY/PZ agree within 0.001
        assert time.monotonic() - t0 < 30
        assert any("estimator reset" in (e.kind, e.detail) for e in peer.peer.events)


def test_the_next_cflib_client_is_served_at_once_after_the_last_one_closed(peer):
    # cflib's udp:// driver says nothing when it closes, and never resends: a second script started
    # within the 2 s idle time had its first packet refused and waited forever
    for _ in range(3):
        cf = Crazyflie(rw_cache=None)
        connected = threading.Event()
        cf.fully_connected.add_callback(lambda uri, connected=connected: connected.set())
        cf.open_link(peer.uri)
        try:
            assert connected.wait(15), "the peer did not serve the new client"
            assert cf.param.get_value("cpu.flash") == "1024"
        finally:
            cf.close_link()
    assert sum(e.kind == "client" for e in peer.peer.events) == 3


@pytest.mark.realtime
def test_sync_logger_streams_the_state_ranges_and_sensor_at_their_period(peer):
    conf = LogConfig("test", 50)
    for v in ("stateEstimate.x", "stateEstimate.yaw", "range.front", "HDC2010.temp", "pm.vbat"):
        conf.add_variable(v)
    with connect(peer.uri) as scf, SyncLogger(scf, conf) as logger:
        entries = []
        for ts, data, _ in logger:
            entries.append((ts, data))
            if len(entries) == 6:
                break
    steps = sorted(b[0] - a[0] for a, b in zip(entries, entries[1:]))
    # the drone's own clock, in ms: a 50 ms period; a loaded machine delays single packets, not the schedule
    assert 40 <= steps[len(steps) // 2] <= 80 and all(s >= 10 for s in steps), steps
    data = entries[-1][1]
    assert 10 < data["HDC2010.temp"] < 60 and 3.5 < data["pm.vbat"] < 4.3
    assert 0 < data["range.front"] <= 8191


def test_a_log_block_that_does_not_fit_is_refused_as_by_the_firmware(peer):
    with connect(peer.uri) as scf:
        conf = LogConfig("too big", 100)
        for v in ("x", "y", "z", "yaw"):
            conf.add_variable(f"stateEstimate.{v}", "float")
        for v in ("roll", "pitch", "yaw"):
            conf.add_variable(f"stabilizer.{v}", "float")
        with pytest.raises(AttributeError, match="too large"):  # cflib checks 26 bytes itself
            scf.cf.log.add_config(conf)
        with pytest.raises(KeyError):
            bad = LogConfig("unknown", 100)
            bad.add_variable("nope.nothing")
            scf.cf.log.add_config(bad)


@pytest.mark.realtime
@pytest.mark.slow
def test_motion_commander_and_multiranger_fly_the_simulated_drone(peer):
    world = peer.peer.world
    start = world.ground_truth()
    with connect(peer.uri) as scf:
        scf.wait_for_params()
        with Multiranger(scf) as ranger, MotionCommander(scf, default_height=0.3) as mc:
            assert wait_for(lambda: abs(world.pose().z - 0.3) < 0.05 and not world.landed)
            mc.turn_left(90)
            turned = world.ground_truth()
            ranger_front = ranger.front
            mc.forward(0.2, velocity=0.2)
            moved = world.ground_truth()
        assert wait_for(lambda: world.landed)
    import math
    dyaw = math.atan2(math.sin(turned.yaw - start.yaw), math.cos(turned.yaw - start.yaw))
    assert abs(math.degrees(dyaw) - 90) < 8  # turn_left is counter-clockwise
    assert ranger_front is None or 0 < ranger_front < 8
    travelled = math.hypot(moved.x - turned.x, moved.y - turned.y)
    assert 0.12 < travelled < 0.3 or moved.collisions > 0
    kinds = [s.kind for s in peer.peer.setpoints]
    assert "hover" in kinds and kinds[-2:] == ["stop", "notify_stop"] or kinds[-3:-1] == ["stop", "notify_stop"]
    assert peer.peer.take_offs == 1 and not peer.peer.crashed


@pytest.mark.realtime
def test_the_high_level_commander_takes_off_goes_to_and_lands(peer):
    import math

    world = peer.peer.world
    with connect(peer.uri) as scf:
        scf.wait_for_params()
        hlc, sup = scf.cf.high_level_commander, scf.cf.supervisor
        assert sup.is_auto_armed and sup.is_armed and sup.can_fly and not sup.can_be_armed
        start = world.ground_truth()
        hlc.takeoff(0.5, 1.5)
        assert wait_for(lambda: abs(world.pose().z - 0.5) < 0.03, timeout=8)
        assert sup.is_flying and sup.hl_control_active
        hlc.go_to(0.4, 0.0, 0.0, 0.0, 2.0, relative=True)  # 0.4 m forward, as the estimator's x points
        assert wait_for(lambda: math.hypot(world.ground_truth().x - start.x, world.ground_truth().y - start.y) > 0.38,
                        timeout=8)
        time.sleep(0.5)  # the path is over: the drone holds the goal
        held = world.ground_truth()
        hlc.land(0.0, 1.5)
        assert wait_for(lambda: world.landed, timeout=8)
    moved = math.hypot(held.x - start.x, held.y - start.y)
    assert 0.35 < moved < 0.45 or held.collisions > 0, moved
    heading = math.atan2(held.y - start.y, held.x - start.x)
    assert abs(math.atan2(math.sin(heading - start.yaw), math.cos(heading - start.yaw))) < 0.15  # straight ahead
    assert peer.peer.take_offs == 1 and not peer.peer.crashed
    assert peer.peer.hl_commands == {"takeoff": 1, "go_to": 1, "land": 1}
    said = [e.detail for e in peer.peer.events if e.kind == "high-level"]
    assert said[0].startswith("takeoff to 0.50 m") and said[-1] == "on the ground: idle", said


@pytest.mark.realtime
@pytest.mark.slow
def test_position_setpoints_fly_to_the_point_as_the_firmwares_position_controller(peer):
    import math

    world = peer.peer.world
    with connect(peer.uri) as scf:
        scf.wait_for_params()
        cf = scf.cf
        cf.supervisor.send_arming_request(True)  # already armed (auto arming): no change, no error
        for _ in range(10):  # take off with velocity-world setpoints, as cflib's autonomous example does
            cf.commander.send_velocity_world_setpoint(0, 0, 0.4, 0)
            time.sleep(0.1)
        start = world.ground_truth()
        for target in ((0.3, 0.0, 0.4, 0.0), (0.3, 0.3, 0.5, 90.0)):
            for _ in range(25):
                cf.commander.send_position_setpoint(*target)
                time.sleep(0.1)
            x, y, z, yaw = peer.peer._estimate()
            assert math.hypot(x - target[0], y - target[1]) < 0.05 and abs(z - target[2]) < 0.03, (x, y, z)
            assert abs(yaw - target[3]) < 5, yaw
        for _ in range(15):
            cf.commander.send_position_setpoint(0.3, 0.3, 0.0, 90.0)  # below 3 cm: lands where it is
            time.sleep(0.1)
        cf.commander.send_stop_setpoint()
        cf.commander.send_notify_setpoint_stop()
        assert wait_for(lambda: world.landed)
    assert peer.peer.take_offs == 1 and not peer.peer.crashed and peer.peer.bad_packets == {}
    assert "position" in {sp.kind for sp in peer.peer.setpoints} and world.ground_truth().collisions == start.collisions


@pytest.mark.realtime
def test_a_script_that_quits_in_the_air_drops_the_drone_and_the_next_one_recovers_it(peer):
    """cflib's close_link() sends a zero-thrust setpoint: a real Crazyflie left flying by a script that
    quits stops its motors and falls. So does the peer; the next script recovers it and flies."""
    world = peer.peer.world
    with connect(peer.uri) as scf:  # takes off with the high-level commander and quits without landing
        scf.wait_for_params()
        scf.cf.high_level_commander.takeoff(0.4, 1.0)
        assert wait_for(lambda: abs(world.pose().z - 0.4) < 0.03, timeout=8)
    assert wait_for(lambda: peer.peer.crashed)
    assert [e.detail for e in peer.peer.events if e.kind == "crash"][0].startswith("motors stopped at 0.")
    time.sleep(2.2)  # the next script is served once the first has been quiet for 2 s
    with connect(peer.uri) as scf:
        scf.wait_for_params()
        sup = scf.cf.supervisor
        assert sup.is_crashed and sup.is_locked and not sup.can_fly
        sup.send_crash_recovery_request()
        assert wait_for(lambda: not peer.peer.crashed)
        sup._last_fetch_time = 0  # cflib caches the bitfield briefly
        assert sup.can_fly
        scf.cf.high_level_commander.takeoff(0.3, 1.0)
        assert wait_for(lambda: abs(world.pose().z - 0.3) < 0.03, timeout=8)
        scf.cf.high_level_commander.land(0.0, 1.0)
        assert wait_for(lambda: world.landed, timeout=8)
    assert peer.peer.take_offs == 2 and not peer.peer.crashed
    assert len([e for e in peer.peer.events if e.kind == "client"]) == 2


def test_a_trajectory_upload_is_said_once_not_dropped(peer):
    """Uploaded trajectories are not simulated: the peer says so once per kind and counts the rest."""
    said = []
    peer.peer.warn = said.append
    with connect(peer.uri) as scf:
        scf.wait_for_params()
        for _ in range(3):
            scf.cf.high_level_commander.start_trajectory(1)
        kind = "port 8 channel 0: high-level start_trajectory (not simulated)"
        assert wait_for(lambda: peer.peer.bad_packets.get(kind, 0) == 3)
    lines = [line for line in said if "start_trajectory" in line]
    assert len(lines) == 1 and lines[0].startswith(f"cfsim: not served: {kind} (high-level commander): 8c0d") \
        and lines[0].endswith("(further ones are counted)"), said
    assert peer.peer.take_offs == 0


def test_the_supervisor_arms_as_the_firmware_does_when_arming_is_required():
    p = Peer(require_arming=True)
    said = []
    p.peer.warn = said.append
    try:
        world = p.peer.world
        with connect(p.uri) as scf:
            scf.wait_for_params()
            sup, hlc = scf.cf.supervisor, scf.cf.high_level_commander
            assert sup.can_be_armed and not sup.is_armed and not sup.can_fly and not sup.is_auto_armed
            hlc.takeoff(0.4, 1.0)  # not armed: the motors stay off, and the peer says why
            assert wait_for(lambda: any("not armed" in line for line in said))
            assert world.landed and p.peer.take_offs == 0
            sup.send_arming_request(True)
            assert wait_for(lambda: p.peer.armed)
            sup._last_fetch_time = 0  # cflib caches the bitfield briefly
            assert sup.is_armed and sup.can_fly and not sup.can_be_armed
            hlc.takeoff(0.4, 1.0)
            assert wait_for(lambda: abs(world.pose().z - 0.4) < 0.03, timeout=8)
            sup.send_arming_request(False)  # disarming in the air stops the motors: a fall from 0.4 m
            assert wait_for(lambda: p.peer.crashed)
            sup._last_fetch_time = 0
            assert sup.is_crashed and sup.is_locked and not sup.can_fly
    finally:
        p.close()
    assert p.peer.take_offs == 1


def test_low_level_setpoints_have_priority_over_the_high_level_commander(peer):
    said = []
    peer.peer.warn = said.append
    with connect(peer.uri) as scf:
        scf.wait_for_params()
        cf = scf.cf
        for _ in range(5):
            cf.commander.send_hover_setpoint(0, 0, 0, 0.3)
            time.sleep(0.05)
        cf.high_level_commander.go_to(1, 0, 0.3, 0, 2.0, relative=True)  # ignored: the hover stream has it
        assert wait_for(lambda: any("low-level setpoints have the commander" in line for line in said))
        cf.commander.send_notify_setpoint_stop()
        cf.high_level_commander.land(0.0, 1.0)  # refused, as by the firmware: its planner is idle
        assert wait_for(lambda: any("land while not flying a plan" in line for line in said))
        cf.high_level_commander.takeoff(0.3, 0.5)  # an idle planner takes off from where the drone is
        cf.high_level_commander.land(0.0, 1.0)
        assert wait_for(lambda: peer.peer.world.landed, timeout=8)
    assert peer.peer.take_offs == 1 and not peer.peer.crashed


def test_the_deck_memory_lists_the_decks_and_reads_through_cflibs_memory_api(peer):
    from cflib.crazyflie.mem import MemoryElement

    with connect(peer.uri) as scf:
        mems = scf.cf.mem.get_mems(MemoryElement.TYPE_DECK_MEMORY)
        assert len(mems) == 1 and len(scf.cf.mem.mems) == 1
        done = threading.Event()
        mems[0].query_decks(lambda decks: done.set())
        assert done.wait(5)
        decks = mems[0].deck_memories
        assert [d.name for d in decks.values()] == ["bcFlow2", "bcMultiranger", peer.peer.binding.deck.split(".")[1]]
        assert all(d.is_valid and d.is_started and d.supports_read and not d.supports_write for d in decks.values())
        assert decks[1].read_sync(0, 30) == b"bt-seek cfsim simulates five r"
        assert decks[0].read_sync(0, 10) == b"bt-seek cf"
        failed = threading.Event()
        decks[0].read(0, 10_000, lambda addr, data: None, lambda addr: failed.set())  # past its end
        assert failed.wait(5)
        assert "memory write" not in str(peer.peer.bad_packets)
        with pytest.raises(Exception, match="does not support write"):  # cflib reads the flags, as on a drone
            decks[0].write(0, b"\x01", lambda addr: None)
        import struct

        from cflib.crtp.crtpstack import CRTPPacket, CRTPPort
        pk = CRTPPacket()
        pk.set_header(CRTPPort.MEM, 2)  # a raw write to the command section: refused, with an error status
        pk.data = struct.pack("<BI", 0, 0x1000) + b"\x01"
        scf.cf.send_packet(pk)
        assert wait_for(lambda: any("memory write" in k for k in peer.peer.bad_packets))


def test_udp_scan_finds_a_peer_in_cflibs_port_range():
    for port in range(19850, 19860):
        try:
            p = peer_for_tree(HEAT, seed=0, port=port)
            break
        except Exception:  # noqa: BLE001 - the port is taken by something else
            continue
    else:
        pytest.skip("every port cflib scans is taken")
    t = threading.Thread(target=p.serve, kwargs={"duration": 10}, daemon=True)
    t.start()
    try:
        found = [uri for uri, _ in cflib.crtp.scan_interfaces() if uri.startswith("udp://")]
        assert f"udp://127.0.0.1:{port}" in found
    finally:
        p.stop()
        t.join(5)


# -- the firmware's setpoint timeouts ------------------------------------------------------------

@pytest.mark.realtime
def test_the_peer_levels_and_cuts_without_setpoints_from_real_cflib(peer):
    # the exact 500 ms and 2 s are checked on a simulated clock (test_peer_clock.py); this is the same
    # behaviour with real cflib and real time, with bounds a loaded machine cannot break
    p = peer.peer
    with connect(peer.uri) as scf:
        cf = scf.cf
        cf.commander.send_hover_setpoint(0, 0, 0, 0.3)  # one stray packet does not take off
        time.sleep(0.7)
        assert p.world.landed and p.take_offs == 0
        for _ in range(30):  # a stream does
            cf.commander.send_hover_setpoint(0.2, 0, 0, 0.3)
            time.sleep(0.05)
        assert wait_for(lambda: p.take_offs == 1 and not p.world.landed)
        last = p.setpoints[-1].t
        assert wait_for(lambda: p.crashed, timeout=8.0)  # then silence
        level = next(e for e in p.events if e.kind == "watchdog")
        cut = next(e for e in p.events if e.kind == "crash")
        assert 0.5 <= level.t - last < 1.5 and 2.0 <= cut.t - last < 3.5  # never early
        for _ in range(10):  # a crashed drone stays down until a recovery request
            cf.commander.send_hover_setpoint(0, 0, 0, 0.3)
            time.sleep(0.05)
        assert p.take_offs == 1 and cf.supervisor.is_crashed


# -- the world: connecting, and refusing ------------------------------------------------------

def test_the_pose_is_in_the_estimators_frame_unless_the_take_off_pose_is_given():
    from bt_seek import Pose
    from bt_seek_crazyflie.world import CrazyflieWorld, _starts

    tf = crazyflie_tree("udp://127.0.0.1:9")
    world = CrazyflieWorld.__new__(CrazyflieWorld)  # the frame's arithmetic alone: no link
    world._pose, world._start = Pose(1.0, 0.5, 0.3, 0.2), None
    assert world.pose() == Pose(1.0, 0.5, 0.3, 0.2)
    world._start = _starts({**tf.world.options, "starts": None, "start_x": 2.0, "start_y": 3.0, "start_yaw": 90.0}, 1)[0]
    p = world.pose()  # turned a quarter counter-clockwise, then moved to the take-off point
    assert (p.x, p.y, p.z) == pytest.approx((1.5, 4.0, 0.3)) and p.yaw == pytest.approx(0.2 + math.pi / 2)
    with pytest.raises(BtSeekError, match="world.start_x and world.start_y go together"):
        Runner(crazyflie_tree("udp://127.0.0.1:9", extra=["world.start_x=1.0"]))


def test_with_the_take_off_pose_cfsim_prints_the_pose_is_the_simulations_own(tmp_path):
    """The simulation's tick 0 is in the arena's frame; through cfsim, given the take-off pose cfsim prints, so is
    the crazyflie world's (issue 40, defect 2: it was 0, 0, yaw 0)."""
    sim = Runner(load_tree_file(HEAT, seed=5, overrides=["run.max_time=4"]), keep_trajectory=True).run(catch_sigint=False)
    proc = subprocess.Popen([*BT_SEEK, "cfsim", str(HEAT), "--port", "0", "--seed", "5", "--once"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    try:
        line, start = proc.stdout.readline(), proc.stdout.readline()
        sets = re.findall(r"--set (world\.start_\w+=\S+)", start)
        assert start.startswith("cfsim: the drone stands at (") and len(sets) == 3, start
        tf = load_tree_file(HEAT, world="crazyflie", seed=5,
                            overrides=[f"world.uri={line.split()[2]}", "run.max_time=4", *sets])
        result = Runner(tf, keep_trajectory=True).run(catch_sigint=False)
    finally:
        try:
            proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:  # a failed run: the peer must not outlive the test
            proc.kill()
            proc.communicate()
    assert result.summary["pose_frame"] == "arena" and sim.summary["pose_frame"] == "arena"
    a, b = sim.trajectory[0], result.trajectory[0]
    assert math.hypot(a["x"] - b["x"], a["y"] - b["y"]) < 0.01 and abs(a["yaw"] - b["yaw"]) < 0.01, (a, b)


def test_a_silent_peer_times_out_instead_of_waiting_forever():
    quiet = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    quiet.bind(("127.0.0.1", 0))
    try:
        t0 = time.monotonic()
        with pytest.raises(BtSeekError, match="cannot connect: no answer within 2 s"):
            Runner(crazyflie_tree(f"udp://127.0.0.1:{quiet.getsockname()[1]}"))
        assert time.monotonic() - t0 < 10  # bounded (2 s and the teardown), not forever
    finally:
        quiet.close()


def closed_udp_port():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def test_nobody_listening_fails_at_once():
    port = closed_udp_port()
    t0 = time.monotonic()
    with pytest.raises(BtSeekError, match="cannot connect"):
        Runner(crazyflie_tree(f"udp://127.0.0.1:{port}"))
    assert time.monotonic() - t0 < 1.9  # at once: refused, not the 2 s connect timeout


def test_an_unreachable_drone_is_one_line_and_exit_2_on_the_cli(tmp_path):
    port = closed_udp_port()
    r = subprocess.run([*BT_SEEK, "run", str(HEAT), "--world", "crazyflie", "--uri", f"udp://127.0.0.1:{port}",
                        "--out", str(tmp_path / "rec")], capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert r.returncode == 2, r.stderr
    assert r.stderr.startswith(f"bt-seek: error: crazyflie udp://127.0.0.1:{port}: cannot connect: ")
    assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "rec").exists()


def test_a_missing_deck_refuses_take_off_with_the_decks_name():
    p = Peer(faults=Faults(missing_decks=("deck.bcFlow2",)))
    try:
        with pytest.raises(BtSeekError, match=r"^crazyflie udp://127\.0\.0\.1:\d+: refusing to take off: "
                                              r"not attached: Flow deck v2 \(deck.bcFlow2\)"):
            Runner(crazyflie_tree(p.uri))
        assert p.peer.take_offs == 0
    finally:
        p.close()


@pytest.mark.parametrize("arm", [True, False], ids=["arms", "does-not-arm"])
def test_the_world_arms_a_drone_that_must_be_armed(arm):
    p = Peer(require_arming=True)
    try:
        runner = Runner(crazyflie_tree(p.uri, extra=["run.max_time=4", f"world.arm={str(arm).lower()}"]))
        assert wait_for(lambda: p.peer.armed == arm, timeout=3) or not arm
        runner.run(catch_sigint=False)
        assert p.peer.take_offs == (1 if arm else 0)
        assert any("not armed" in k for k in p.peer.bad_packets) != arm
    finally:
        p.close()


def test_a_missing_sensor_deck_is_named_too():
    p = Peer(faults=Faults(missing_decks=("deck.bcHDC2010",)))
    try:
        with pytest.raises(BtSeekError, match=r"heat sensor deck \(deck.bcHDC2010\)"):
            Runner(crazyflie_tree(p.uri))
    finally:
        p.close()


# -- fail-safes: every way a flight can go wrong ends in stop and land ----------------------------

def fly_until_fault(tmp_path, faults, extra=(), reg=None, tree=HEAT):
    p = Peer(tree=tree, faults=faults)
    try:
        tf = crazyflie_tree(p.uri, tree=tree, extra=["run.max_time=30", "world.link_timeout=0.5", *extra])
        runner = Runner(tf, reg=reg, record_dir=tmp_path / "rec")
        t0 = time.monotonic()
        error = None
        try:
            runner.run(catch_sigint=False)
        except (RunFault, RuntimeError, BtSeekError) as exc:
            error = exc
        took = time.monotonic() - t0
    finally:
        p.close()
    return p.peer, error, took


def landing_after(peer, t_fault, within=1.0):
    """The peer saw a stop (zero-velocity hover) and a descent to a stop setpoint within ``within`` s."""
    after = [s for s in peer.setpoints if s.t >= t_fault]
    hovers = [s for s in after if s.kind == "hover"]
    first_stop = next(s for s in hovers if s.vx == 0 and s.vy == 0 and s.yaw_rate == 0)
    assert first_stop.t - t_fault <= within, f"first stop {first_stop.t - t_fault:.2f} s after the fault"
    descent = [s.z for s in hovers if s.t >= first_stop.t]
    assert descent[-1] < 0.05 and all(b <= a + 1e-6 for a, b in zip(descent, descent[1:]))
    assert any(s.kind == "stop" for s in after if s.t >= first_stop.t)
    return first_stop.t - t_fault


def fault_time(peer, detail):
    return next(e.t for e in peer.events if e.kind == "fault" and e.detail == detail)


@pytest.mark.slow
def test_link_loss_stops_and_lands(tmp_path):
    peer, error, _ = fly_until_fault(tmp_path, Faults(silent_after=3.0))
    assert isinstance(error, RunFault) and "link to udp://127.0.0.1" in str(error) and "no log data" in str(error)
    # the peer went quiet but still listens: it sees the stop within a second, then the descent
    landing_after(peer, fault_time(peer, "silent"), within=1.0)
    summary = json.loads((tmp_path / "rec" / "summary.json").read_text())
    assert summary["outcome"] == "fault" and "lost" in summary["fault"]


def test_a_peer_that_dies_ends_the_run_cleanly(tmp_path):
    peer, error, took = fly_until_fault(tmp_path, Faults(die_after=3.0))
    assert isinstance(error, RunFault) and "lost" in str(error)
    assert took < 3.0 + 6.0  # take-off, 3 s, detection; no hang
    assert (tmp_path / "rec" / "summary.json").exists()


def test_stale_sensor_data_stops_and_lands(tmp_path):
    peer, error, _ = fly_until_fault(tmp_path, Faults(sensor_stall_after=3.0), extra=["world.sensor_timeout=0.6"])
    assert isinstance(error, RunFault) and "stale sensor: no HDC2010.temp reading" in str(error)
    landing_after(peer, fault_time(peer, "sensor deck stalled"), within=1.0)
    assert not peer.crashed and peer.world.landed


def test_a_low_battery_stops_and_lands(tmp_path):
    peer, error, _ = fly_until_fault(tmp_path, Faults(low_battery_after=3.0))
    assert isinstance(error, RunFault)
    assert re.fullmatch(r"battery low: [23]\.\d\d V < 3\.10 V \(world\.min_vbat\)", str(error)), str(error)
    landing_after(peer, fault_time(peer, "battery low"), within=1.0)
    assert not peer.crashed and peer.world.landed


@pytest.mark.slow
def test_a_lossy_slow_link_still_flies_and_lands(tmp_path):
    """20 % of packets lost each way and 30 ms added each way: no fault, the tree flies on."""
    p = Peer(faults=Faults(loss=0.2, latency_ms=30.0))
    try:
        # 60 ms a round trip: the tables of contents (about 90 entries, one round trip each) take seconds
        tf = crazyflie_tree(p.uri, extra=["run.max_time=10", "world.connect_timeout=20"])
        result = Runner(tf, record_dir=tmp_path / "rec").run(catch_sigint=False)
    finally:
        p.close()
    peer = p.peer
    assert result.summary["outcome"] in ("timeout", "declared") and result.summary["fault"] is None
    assert peer.dropped > 100 and peer.take_offs == 1 and peer.world.landed and not peer.crashed
    assert not any(e.kind == "watchdog" for e in peer.events)  # setpoints kept coming in time


def test_an_exception_in_a_behaviour_stops_and_lands(tmp_path):
    tree = tmp_path / "explodes.yaml"
    tree.write_text("sensor: heat\nworld: sim\nscenario: {arena: [3, 3], start: [1, 1], source: [2, 2]}\n"
                    "tree:\n  Sequence:\n    memory: true\n    children: [TakeOff, Explodes]\n")
    reg = Registry()
    reg.add("behaviour", "Explodes", Explodes)
    peer, error, _ = fly_until_fault(tmp_path, Faults(), reg=reg, tree=tree)
    assert isinstance(error, BtSeekError) and "raised RuntimeError in update() at " in str(error)
    hovers = [s for s in peer.setpoints if s.kind == "hover"]
    raised_at = hovers[-1].t  # the landing is the last thing the peer hears
    assert [s.kind for s in peer.setpoints][-3:-1] == ["stop", "notify_stop"] or peer.setpoints[-2].kind == "stop"
    assert hovers[-1].z < 0.05 and peer.world.landed and not peer.crashed and raised_at > 0


def _serve(tmp_path, *args):
    proc = subprocess.Popen([*BT_SEEK, "cfsim", str(HEAT), "--port", "0", "--out", str(tmp_path / "peer"), *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    line = proc.stdout.readline()
    assert line.startswith("cfsim: serving udp://127.0.0.1:"), line + proc.stderr.read()
    return proc, line.split()[2]


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_ctrl_c_and_sigterm_stop_and_land(tmp_path, sig):
    peer, uri = _serve(tmp_path, "--seed", "5")
    try:
        run = subprocess.Popen([*BT_SEEK, "run", str(HEAT), "--seed", "5", "--world", "crazyflie", "--uri", uri,
                                "--out", str(tmp_path / "rec"), "-q", "--no-rrd"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and not (tmp_path / "rec" / "flight" / "action.csv").exists():
            time.sleep(0.1)
        time.sleep(4.0)  # flying by now
        run.send_signal(sig)
        out, err = run.communicate(timeout=15)
        assert run.returncode == 130, err
        assert "stopping and landing" in err and "interrupted" in err
    finally:
        peer.send_signal(signal.SIGTERM)
        peer.communicate(timeout=10)
    report = json.loads((tmp_path / "peer" / "peer.json").read_text())
    assert report["take_offs"] == 1 and report["landed"] and not report["crashed"]
    rows = list(csv.DictReader((tmp_path / "peer" / "setpoints.csv").open()))
    assert [r["kind"] for r in rows if r["kind"] != "rpyt"][-2:] == ["stop", "notify_stop"]
    summary = json.loads((tmp_path / "rec" / "summary.json").read_text())
    assert summary["outcome"] == "interrupted"


# -- the main job on the (simulated) drone -----------------------------------------------------------

def _fly_heat_through_cfsim(tmp_path, *run_args):
    """trees/heat.yaml through the cfsim command and the real cflib, in real time; returns the run's
    stdout, the peer's report and the record folder."""
    peer, uri = _serve(tmp_path, "--seed", "5", "--once")
    try:
        run = subprocess.run([*BT_SEEK, "run", str(HEAT), "--seed", "5", "--world", "crazyflie", "--uri", uri,
                              "--out", str(tmp_path / "rec"), "-q", "--no-rrd", *run_args],
                             capture_output=True, text=True, cwd=ROOT, timeout=300)
        assert run.returncode == 0, run.stderr
    finally:
        peer.communicate(timeout=30)
    report = json.loads((tmp_path / "peer" / "peer.json").read_text())
    assert report["take_offs"] == 1 and report["landed"] and not report["crashed"] and report["collisions"] == 0
    return run.stdout, report, tmp_path / "rec"


@pytest.mark.slow
def test_the_heat_tree_seeks_through_cflib_and_lands(tmp_path):
    """The simulation's own tree file, seeking for 28 s through cflib and the peer.

    The flight runs on the wall clock, so its course depends on the machine's timing: whether it
    finds the fire in the time is not asserted here (the next test holds the declaration to it);
    how it flies, lands and is recorded is."""
    out, report, rec = _fly_heat_through_cfsim(tmp_path, "--max-time", "28")
    summary = json.loads((rec / "summary.json").read_text())
    assert summary["world"] == "crazyflie" and summary["outcome"] in ("declared", "timeout"), out
    # the flight is recorded in the authors' layout
    flight = rec / "flight"
    pos = (flight / "pos.csv").read_text().splitlines()
    assert len(pos) > 100 * 15 and len(pos[0].split(",")) == 4
    assert len((flight / "range.csv").read_text().splitlines()[0].split(",")) == 5
    temps = (flight / "temp.csv").read_text().splitlines()
    seconds = (int(temps[-1].split(",")[0]) - int(temps[0].split(",")[0])) / 1000
    assert 4.5 <= (len(temps) - 1) / seconds <= 5.5  # the HDC2010 at 5 Hz
    assert 80 <= (len(pos) - 1) / seconds <= 105  # the state estimate at 100 Hz
    codes = {line.split(",")[1].strip() for line in (flight / "action.csv").read_text().splitlines()}
    assert {"1", "2"} <= codes <= {"1", "2", "3", "4"}  # runs and tumbles (4: a declaration, bt-seek's)
    assert ("4" in codes) == (summary["outcome"] == "declared")
    decisions = [row["decision"] for row in csv.DictReader((rec / "trajectory.csv").open()) if row["decision"]]
    assert len(decisions) >= 6 and set(decisions) <= {"run", "tumble", "avoid"}


def test_a_declaration_through_cflib_lands_where_the_peer_says(tmp_path):
    """stop_rise=0 makes the tree's first check succeed right after take-off: the declaration is
    certain whatever the machine's timing, so its path through cflib is held to every step."""
    out, report, rec = _fly_heat_through_cfsim(tmp_path, "--max-time", "60", "--set", "stop_rise=0")
    assert out.startswith("declared the source after"), out  # far from the fire: a false declaration
    summary = json.loads((rec / "summary.json").read_text())
    assert summary["outcome"] == "declared" and summary["landed"] and summary["sim_time_s"] < 20
    assert report["flight_time_s"] < 20  # the peer saw the landing that followed, not a timeout's
    codes = [line.split(",")[1].strip() for line in (rec / "flight" / "action.csv").read_text().splitlines()]
    assert codes[-1] == "4"


def test_a_sensor_without_a_crazyflie_binding_is_refused_before_connecting(tmp_path):
    from bt_seek_sensors.heat import Heat

    class SimOnlyHeat(Heat):
        bindings = {"sim": "sim_binding"}  # as a sensor that has only a simulation binding

    reg = Registry()
    reg.add("sensor", "heat", SimOnlyHeat)
    with pytest.raises(Exception, match="cannot be used in a 'crazyflie' world"):
        Runner(crazyflie_tree("udp://127.0.0.1:9"), reg=reg)


@pytest.mark.parametrize("args, message", [
    (["--no-deck", "deck.bcFlow"], "--no-deck deck.bcFlow: this drone has no such deck; did you mean 'deck.bcFlow2'?"),
    (["--set", "scenario.arena=[1]"], "--set: 'scenario.arena' must be a list of 2 numbers (m), not [1]"),
    (["--loss", "1.5"], "Invalid value for '--loss'"),
    (["--speed", "0"], "Invalid value for '--speed': 0.0 is not in the range 0.1<=x<=10.0."),
], ids=["unknown deck", "bad scenario", "loss out of range", "speed out of range"])
def test_cfsim_refuses_bad_input_in_one_line(tmp_path, args, message):
    r = subprocess.run([*BT_SEEK, "cfsim", str(HEAT), "--port", "0", "--duration", "1", *args],
                       capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert r.returncode == 2 and message in r.stderr, r.stderr
    assert "Traceback" not in r.stderr


def test_cfsim_speed_runs_the_drones_clock_faster_than_real_time(tmp_path):
    """--speed 4: the peer's 8 s (--duration is on its clock) pass in about 2 real seconds, and it says so."""
    t0 = time.monotonic()
    proc = subprocess.run([*BT_SEEK, "cfsim", str(HEAT), "--port", "0", "--out", str(tmp_path / "peer"), "--speed", "4",
                           "--duration", "8"], capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert ", at 4x real time" in proc.stdout.splitlines()[0]
    assert time.monotonic() - t0 < 7.5  # at 1x the 8 s alone would take 8; a loaded machine adds start-up, not 4x
    assert json.loads((tmp_path / "peer" / "peer.json").read_text())["take_offs"] == 0


def test_a_wall_clock_at_a_rate_counts_that_many_seconds_a_second():
    from bt_seek import WallClock

    fast = WallClock(rate=5)
    assert fast.real_seconds(10.0) == 2.0 and fast.rate == 5.0
    t0 = time.monotonic()
    fast.wait_until(0.5)  # 0.1 real seconds
    assert fast.now() >= 0.5 and time.monotonic() - t0 < 0.5 + 0.4
    for bad in (0, -1, 1000, float("nan"), "2"):
        with pytest.raises(ValueError, match="WallClock rate must be a number from 0.01 to 100"):
            WallClock(rate=bad)


def test_cfsim_on_a_port_in_use_says_so(tmp_path):
    taken = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    taken.bind(("127.0.0.1", 0))
    try:
        port = taken.getsockname()[1]
        r = subprocess.run([*BT_SEEK, "cfsim", str(HEAT), "--port", str(port)], capture_output=True, text=True,
                           cwd=ROOT, timeout=60)
    finally:
        taken.close()
    assert r.returncode == 2 and f"cannot serve on 127.0.0.1:{port}: Address already in use" in r.stderr


# -- the root's end is the mission's end, on the drone too -------------------------------------------

def test_a_tree_whose_root_succeeds_lands_the_drone_through_the_peer(tmp_path):
    tree = tmp_path / "short.yaml"
    tree.write_text(HEAT.read_text().split("\nparameters:")[0]
                    + "\ntree:\n  Sequence: {name: mission, memory: true, children: [TakeOff, Run]}\n")
    p = Peer(tree=tree)
    try:
        runner = Runner(crazyflie_tree(p.uri, tree=tree, extra=["run.max_time=60"]), record_dir=tmp_path / "rec")
        summary = runner.run(catch_sigint=False).summary
        assert wait_for(lambda: p.peer.world.landed)
    finally:
        p.close()
    assert summary["outcome"] == "tree_success" and summary["root_status"] == "SUCCESS" and summary["landed"]
    assert summary["sim_time_s"] < 20  # it ends after the run, not at max_time
    peer = p.peer
    assert peer.take_offs == 1 and not peer.crashed and peer.world.landed
    # the stop comes at once after the run: a zero-velocity hover, then a descent to a stop setpoint
    run_end = max(s.t for s in peer.setpoints if s.kind == "hover" and s.vx > 0)
    landing_after(peer, run_end, within=0.5)


def test_check_world_holds_the_crazyflie_world_to_the_contract_against_the_peer():
    from bt_seek import check_world
    from bt_seek.run.runner import make_world

    p = Peer()
    try:
        report = check_world(lambda: make_world(crazyflie_tree(p.uri)), name="crazyflie", deterministic=False,
                             seconds=4.0)
    finally:
        p.close()
    assert report.ok, report.problems
    assert any(c.startswith("flight states: landed -> climbing -> flying -> landing -> landed") for c in report.checked)


@pytest.mark.slow
def test_the_paper_heat_tree_flies_through_the_peer_and_logs_its_decisions(tmp_path):
    tree = ROOT / "trees" / "paper-heat.yaml"
    p = Peer(tree=tree)
    try:
        tf = crazyflie_tree(p.uri, tree=tree, extra=["run.max_time=12"])
        summary = Runner(tf, record_dir=tmp_path / "rec").run(catch_sigint=False).summary
        assert wait_for(lambda: p.peer.world.landed)
    finally:
        p.close()
    assert summary["outcome"] == "timeout" and p.peer.take_offs == 1 and not p.peer.crashed
    codes = [line.split(",")[1].strip() for line in (tmp_path / "rec" / "flight" / "action.csv").read_text().splitlines()]
    assert len(codes) >= 1 and set(codes) <= {"1", "2", "3"}
    # the flight log's action.csv has a line per change of action, so back-to-back tumbles (the warm
    # sensor cooling after take-off makes the script tumble for its first seconds) share one line;
    # the record's trajectory has every decision
    decisions = [row["decision"] for row in csv.DictReader((tmp_path / "rec" / "trajectory.csv").open()) if row["decision"]]
    assert len(decisions) >= 2 and set(decisions) <= {"run", "tumble", "avoid"}


# -- the tree on board (cfsim --onboard) ------------------------------------------------------------------

ONBOARD_TREE = ROOT / "trees" / "heat-tuned.yaml"
#: a scenario (and seed) whose on-board flight declares 0.1 m from the fire about 19 s after btseek.run is set,
#: whenever the script sets it (measured for starts 0.05-8 s after the peer began: 18.9-19.9 s)
ONBOARD_SETS = ["scenario.start_distance=[1.1,1.2]", "scenario.random_obstacles.count=0"]
ONBOARD_SEED = 19


@pytest.mark.realtime
@pytest.mark.slow
def test_a_cflib_script_that_only_sets_btseek_run_sees_the_onboard_tree_find_the_fire_and_land(tmp_path):
    # the script measures no time: the drone's clock runs at 4x real time (cfsim --speed 4), the 19 s flight in 5 s
    p = Peer(ONBOARD_TREE, seed=ONBOARD_SEED, onboard=True, overrides=ONBOARD_SETS, clock=WallClock(rate=4))
    try:
        r = subprocess.run([sys.executable, str(ROOT / "examples" / "onboard_flight.py"), p.uri, "--timeout", "150"],
                           capture_output=True, text=True, timeout=200)
        assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
        assert "the run is over: declared" in r.stdout
        assert wait_for(lambda: p.peer.world.landed, 10)
    finally:
        p.close()
    report = p.peer.report()
    run = report["onboard"]["runs"][0]
    assert run["end"] == "declared" and run["decisions"] > 3
    assert report["distance_to_source_m"] <= report["success_radius_m"] and report["landed"] and not report["crashed"]
    # nothing came over the link once btseek.run was set, until the run was over: every setpoint is the app's own
    # (cflib's close_link sends one stop setpoint, after the run)
    assert run["link_setpoints_after"] == 0 and report["onboard"]["link_setpoints_ignored"] == 0
    during = [sp for sp in p.peer.setpoints if run["t_run"] <= sp.t <= run["t_end"]]
    assert len(during) > 100 and {sp.kind for sp in during} <= {"onboard", "onboard_stop"}
    assert not [sp for sp in p.peer.setpoints if sp.t < run["t_run"]]
    p.peer.write_record(tmp_path)
    assert json.loads((tmp_path / "peer.json").read_text())["onboard"]["runs"][0]["end"] == "declared"


def test_onboard_setpoints_from_the_link_are_ignored_while_the_app_flies():
    from bt_seek import SimClock

    clock = SimClock()
    peer = peer_for_tree(ONBOARD_TREE, seed=ONBOARD_SEED, port=0, clock=clock, onboard=True, overrides=ONBOARD_SETS)
    try:
        run = peer._param_by_name["btseek.run"]
        peer._write_param(run, 1)
        for _ in range(600):  # 3 s: taking off
            clock.advance_ns(5_000_000)
            peer.step(clock.now())
        assert peer.onboard.phase_name == "running" and not peer.world.landed
        peer.handle(bytes([crtp.header(crtp.COMMANDER_GENERIC, 0)]) + bytes([crtp.SP_HOVER]) +
                    struct.pack("<ffff", 1.0, 0.0, 0.0, 0.3), ("127.0.0.1", 40000))
        assert peer.report()["onboard"]["link_setpoints_ignored"] == 1
        peer._write_param(run, 0)  # btseek.run = 0: the app lands
        for _ in range(1000):
            clock.advance_ns(5_000_000)
            peer.step(clock.now())
        assert peer.onboard.end_name == "stopped" and peer.world.landed
    finally:
        peer.close()


@pytest.mark.realtime
@pytest.mark.slow
def test_the_crazyflie_world_onboard_starts_the_tree_on_the_drone_and_records_its_flight(tmp_path):
    p = Peer(ONBOARD_TREE, seed=ONBOARD_SEED, onboard=True, overrides=ONBOARD_SETS)
    try:
        tf = load_tree_file(ONBOARD_TREE, world="crazyflie", overrides=[f"world.uri={p.uri}", "world.onboard=true"])
        result = Runner(tf, record_dir=tmp_path / "rec").run(catch_sigint=False)
        assert wait_for(lambda: p.peer.world.landed, 10)
    finally:
        p.close()
    s = result.summary
    assert s["engine"] == "onboard" and s["outcome"] == "declared" and s["landed"]
    assert s["decisions"].get("declare") == 1 and sum(s["decisions"].values()) >= 4 and s["action_time_s"]["settle"] > 0
    rows = list(csv.DictReader((tmp_path / "rec" / "trajectory.csv").open()))
    assert len(rows) == s["ticks"] and {r["action"] for r in rows} >= {"takeoff", "run", "settle", "declare"}
    report = p.peer.report()
    run = report["onboard"]["runs"][0]
    assert run["end"] == "declared" and run["link_setpoints_after"] == 0
    assert report["distance_to_source_m"] <= report["success_radius_m"]
    during = [sp for sp in p.peer.setpoints if run["t_run"] <= sp.t <= run["t_end"]]
    assert {sp.kind for sp in during} <= {"onboard", "onboard_stop"}  # the host sent no setpoint


def test_world_onboard_refuses_a_drone_without_the_app(peer):
    tf = load_tree_file(HEAT, world="crazyflie", overrides=[f"world.uri={peer.uri}", "world.onboard=true"])
    with pytest.raises(BtSeekError, match=r"runs no bt-seek app \(no parameter btseek\.run\)"):
        Runner(tf)
