"""A swarm through cflib: ``cfsim --drones N`` serves N drones in one arena on N URIs, cflib's own ``Swarm``
flies them, and the crazyflie world with several URIs flies each drone's tree from this machine."""

from __future__ import annotations

import json
import math
import os
import re
import struct
import subprocess
import sys
import threading
from pathlib import Path

import pytest

if not os.environ.get("CI"):  # under CI a missing cflib is a failure, not a skip
    pytest.importorskip("cflib")

from bt_seek import BtSeekError, SimClock, load_tree_file  # noqa: E402
from bt_seek.run.runner import Runner, RunFault  # noqa: E402
from bt_seek_crazyflie import crtp  # noqa: E402
from bt_seek_crazyflie.peer.swarm import swarm_for_tree  # noqa: E402
from bt_seek_crazyflie.world import split_uris  # noqa: E402
from helpers import wait_for  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
HEAT = ROOT / "trees" / "heat.yaml"
SWARM = ROOT / "trees" / "swarm-heat.yaml"
BT_SEEK = [sys.executable, "-m", "bt_seek.cli"]


def _cfsim(tmp_path, tree, *args, drones=3, seed=3):
    """``cfsim --drones N`` in a subprocess: the process, the drones' URIs and the world.starts it printed."""
    proc = subprocess.Popen([*BT_SEEK, "cfsim", str(tree), "--drones", str(drones), "--port", "0", "--seed", str(seed),
                             "--once", "--out", str(tmp_path / "peer"), *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)
    serving, stands = proc.stdout.readline(), proc.stdout.readline()
    uris = re.findall(r"udp://127\.0\.0\.1:\d+", serving)
    assert len(uris) == drones and f"({drones} drones, " in serving, serving + proc.stderr.read()
    starts = json.loads(re.search(r"world\.starts=(\[.*\])'$", stands.strip()).group(1))
    assert len(starts) == drones
    return proc, uris, starts


def _hover(vx, vy, yaw_rate, z):
    return bytes([crtp.header(crtp.COMMANDER_GENERIC, 0), crtp.SP_HOVER]) + struct.pack("<ffff", vx, vy, yaw_rate, z)


@pytest.mark.slow
def test_cflibs_own_swarm_flies_three_drones_in_one_arena(tmp_path):
    """examples/swarm_hop.py is cflib's Swarm and MotionCommander and nothing of bt-seek's: each drone takes off,
    hops 0.2 m ahead and lands, at once; the peer's record has each drone's flight."""
    proc, uris, starts = _cfsim(tmp_path, HEAT)
    try:
        r = subprocess.run([sys.executable, str(ROOT / "examples" / "swarm_hop.py"), *uris], capture_output=True,
                           text=True, timeout=120)
        assert r.returncode == 0, r.stdout + r.stderr
    finally:
        out, err = proc.communicate(timeout=30)
    assert [line for line in out.splitlines() if line.startswith("cfsim: drone ")] == [
        line for line in out.splitlines() if re.match(r"cfsim: drone \d: done: 1 take-off\(s\), landed ", line)], out
    report = json.loads((tmp_path / "peer" / "peer.json").read_text())
    assert report["uris"] == uris and report["landed"] and not report["crashed"] and report["take_offs"] == 3
    for k, (d, (x0, y0, yaw)) in enumerate(zip(report["drones"], starts)):
        assert d["take_offs"] == 1 and d["landed"] and d["setpoints"] > 10, k
        hop = math.hypot(d["final"]["x"] - x0, d["final"]["y"] - y0)
        assert 0.12 < hop < 0.3, (k, hop)  # each drone moved in the one arena, its own hop
        ahead = math.atan2(d["final"]["y"] - y0, d["final"]["x"] - x0)
        assert abs((ahead - math.radians(yaw) + math.pi) % (2 * math.pi) - math.pi) < 0.35, k  # along its heading
        assert (tmp_path / "peer" / f"setpoints-{k}.csv").read_text().count("\n") == d["setpoints_kept"] + 1
    # each stood where cfsim said, and the record says it too, in the arena's frame
    assert len({(round(x, 2), round(y, 2)) for x, y, _ in starts}) == 3


@pytest.mark.slow
def test_each_drones_tree_flies_from_this_machine_and_every_drone_lands(tmp_path):
    """bt-seek run with three --uri: three trees on this machine, three cflib links (connected through cflib's
    Swarm), the runner's radio between the trees. stop_rise=0 declares at the first check after take-off, so
    the path through cflib is certain whatever the machine's timing."""
    proc, uris, starts = _cfsim(tmp_path, SWARM)
    try:
        run = subprocess.run([*BT_SEEK, "run", str(SWARM), "--seed", "3", "--world", "crazyflie",
                              *[a for u in uris for a in ("--uri", u)], "--set", f"world.starts={json.dumps(starts)}",
                              "--set", "stop_rise=0", "--max-time", "60", "--out", str(tmp_path / "rec"), "-q",
                              "--no-rrd"], capture_output=True, text=True, cwd=ROOT, timeout=200)
        assert run.returncode == 0, run.stdout + run.stderr
    finally:
        proc.communicate(timeout=30)
    assert run.stdout.startswith("declared the source after"), run.stdout
    summary = json.loads((tmp_path / "rec" / "summary.json").read_text())
    assert summary["world"] == "crazyflie" and summary["drones"] == 3 and summary["outcome"] == "declared"
    assert [m["drone"] for m in summary["team"]] == [0, 1, 2]
    assert all(m["end"] in ("declared", "team_declared") for m in summary["team"])
    report = json.loads((tmp_path / "peer" / "peer.json").read_text())
    assert all(d["take_offs"] == 1 and d["landed"] and not d["crashed"] for d in report["drones"])
    # every drone's flight in the authors' layout, and its declaration (action 4) last
    for k, name in enumerate(("flight", "flight-1", "flight-2")):
        codes = [line.split(",")[1].strip() for line in (tmp_path / "rec" / name / "action.csv").read_text().splitlines()]
        assert codes and codes[-1] == "4", (k, codes[-5:])
    # the poses are in the arena's frame (world.starts): each drone's first row is where cfsim put it
    team = (tmp_path / "rec" / "team.csv").read_text().splitlines()
    header = team[0].split(",")
    first = {}
    for row in team[1:]:
        cells = dict(zip(header, row.split(",")))
        first.setdefault(int(cells["drone"]), (float(cells["x"]), float(cells["y"])))
    for k, (x0, y0, _) in enumerate(starts):
        assert math.hypot(first[k][0] - x0, first[k][1] - y0) < 0.05, (k, first[k], (x0, y0))
    assert (tmp_path / "rec" / "radio.csv").read_text().count("\n") > 3  # the trees shared over the runner's radio


@pytest.mark.slow
def test_a_drone_whose_link_dies_ends_the_run_and_the_others_land(tmp_path):
    """The swarm's fault is the run's: the dead drone's URI is named, and every other drone lands, not cut."""
    swarm = swarm_for_tree(SWARM, 3, seed=3, port=0)
    thread = threading.Thread(target=swarm.serve, kwargs={"duration": 150}, daemon=True)
    thread.start()
    starts = [[g.x, g.y, math.degrees(g.yaw)] for g in (p.world.ground_truth() for p in swarm.peers)]
    victim = swarm.peers[1]

    def kill_when_flying():
        if wait_for(lambda: victim.take_offs and victim.world.pose().z > 0.25, 60):
            victim.dead = True
            victim.sock.close()

    killer = threading.Thread(target=kill_when_flying, daemon=True)
    killer.start()
    try:
        tf = load_tree_file(SWARM, world="crazyflie", seed=3, overrides=[
            f"world.uri={','.join(swarm.uris)}", f"world.starts={json.dumps(starts)}", "run.max_time=60"])
        with pytest.raises(RunFault) as err:
            Runner(tf, record_dir=tmp_path / "rec").run(catch_sigint=False)
        killer.join(5)
        assert swarm.uris[1] in str(err.value) and "lost" in str(err.value), str(err.value)
        assert wait_for(lambda: all(p.world.landed for p in swarm.peers if p is not victim), 15)
    finally:
        swarm.stop()
        thread.join(10)
    report = swarm.report()
    assert [d["crashed"] for d in report["drones"]] == [False, False, False]
    assert report["drones"][0]["landed"] and report["drones"][2]["landed"]
    assert json.loads((tmp_path / "rec" / "summary.json").read_text())["outcome"] == "fault"


ONBOARD_TREE = ROOT / "trees" / "heat-tuned.yaml"
#: three drones 1.1-1.2 m from the fire and no obstacles, seed 9: drone 1 declares about 12 s after btseek.run
ONBOARD_SETS = ["scenario.start_distance=[1.1,1.2]", "scenario.random_obstacles.count=0"]


@pytest.mark.realtime
@pytest.mark.slow
def test_cflibs_swarm_starts_three_trees_on_board_and_the_first_declaration_lands_the_team(tmp_path):
    """cfsim --drones 3 --onboard: each drone runs the tree's app. examples/swarm_onboard.py (cflib's Swarm) only
    sets btseek.drone, btseek.seed and btseek.run; the drone that declares tells the others over the peer-to-peer
    radio, and they land. The drones' clock runs at 4x real time; the script measures no time."""
    proc, uris, starts = _cfsim(tmp_path, ONBOARD_TREE, "--onboard", "--speed", "4",
                                *[a for s in ONBOARD_SETS for a in ("--set", s)], seed=9)
    try:
        r = subprocess.run([sys.executable, str(ROOT / "examples" / "swarm_onboard.py"), *uris, "--seed", "90",
                            "--timeout", "120"], capture_output=True, text=True, timeout=200)
        assert r.returncode == 0, r.stdout + r.stderr
    finally:
        proc.communicate(timeout=30)
    ends = [line.rsplit(": ", 1)[1] for line in r.stdout.splitlines() if "the run is over" in line]
    assert len(ends) == 3 and ends.count("declared") >= 1 and set(ends) <= {"declared", "team_declared"}, r.stdout
    report = json.loads((tmp_path / "peer" / "peer.json").read_text())
    assert report["landed"] and not report["crashed"]
    declarer = ends.index("declared")
    d = report["drones"][declarer]
    assert d["distance_to_source_m"] <= d["success_radius_m"]  # it found the fire
    for k, other in enumerate(report["drones"]):
        runs = other["onboard"]["runs"]
        assert len(runs) == 1 and runs[0]["link_setpoints_after"] == 0, k  # nothing but the app flew it
        if ends[k] == "team_declared":
            assert other["onboard"]["p2p"]["heard"] >= 1 and other["onboard"]["p2p"]["told"] == 0
    assert report["drones"][declarer]["onboard"]["p2p"]["told"] == 10
    # the peer's record of the packets between them: the declarer's, to each teammate
    rows = (tmp_path / "peer" / "p2p.csv").read_text().splitlines()
    assert rows[0] == "sent_t,sender,receiver,outcome,bytes,what"
    told = [row.split(",") for row in rows[1:]]
    assert {int(row[1]) for row in told} == {declarer} and {row[3] for row in told} == {"delivered"}
    assert {int(row[2]) for row in told} == {0, 1, 2} - {declarer} and all(row[5].startswith("declared at ") for row in told)


@pytest.mark.realtime
@pytest.mark.slow
def test_the_crazyflie_world_starts_every_drones_app_and_records_the_swarm_from_the_logs(tmp_path):
    """bt-seek run --world crazyflie with three URIs and world.onboard: the world starts each drone's app (btseek.drone
    K, the seed + K) and records each flight from the logs; the drone that declares lands the others over the
    apps' own radio, and the run ends declared."""
    from bt_seek import WallClock

    swarm = swarm_for_tree(ONBOARD_TREE, 3, seed=9, port=0, onboard=True, overrides=ONBOARD_SETS, clock=WallClock())
    thread = threading.Thread(target=swarm.serve, kwargs={"duration": 150}, daemon=True)
    thread.start()
    starts = [[g.x, g.y, math.degrees(g.yaw)] for g in (p.world.ground_truth() for p in swarm.peers)]
    try:
        tf = load_tree_file(ONBOARD_TREE, world="crazyflie", seed=90, overrides=[
            f"world.uri={','.join(swarm.uris)}", f"world.starts={json.dumps(starts)}", "world.onboard=true",
            "run.max_time=90"])
        result = Runner(tf, record_dir=tmp_path / "rec").run(catch_sigint=False)
        assert wait_for(lambda: all(p.world.landed for p in swarm.peers), 15)
    finally:
        swarm.stop()
        thread.join(10)
    s = result.summary
    assert s["outcome"] == "declared" and s["drones"] == 3, s["outcome"]
    ends = [m["end"] for m in s["team"]]
    assert ends.count("declared") == 1 and set(ends) == {"declared", "team_declared"}, ends
    report = swarm.report()
    apps = [d["onboard"]["runs"][0] for d in report["drones"]]
    assert [a["end"] for a in apps].count("declared") == 1 and all(a["link_setpoints_after"] == 0 for a in apps)
    assert [p.param("btseek.drone") for p in swarm.peers] == [0, 1, 2]
    assert [p.param("btseek.seed") for p in swarm.peers] == [90, 91, 92]
    for name in ("flight", "flight-1", "flight-2"):
        assert (tmp_path / "rec" / name / "pos.csv").read_text().count("\n") > 100, name


@pytest.mark.parametrize("loss, heard", [(0.0, True), (1.0, False)])
def test_on_board_a_teammates_declaration_lands_the_team_unless_the_radio_loses_it(loss, heard):
    """The same flight on the simulated clock, with the scenario's radio: lossless, the team lands when drone 1
    declares; with every packet lost, the others fly on (each until its own end)."""
    swarm = swarm_for_tree(ONBOARD_TREE, 3, seed=9, port=0, clock=SimClock(), onboard=True,
                           overrides=[*ONBOARD_SETS, f"scenario.radio.loss={loss}", "run.max_time=40"])
    try:
        report = swarm.fly_onboard(120, seeds=[90, 91, 92])
    finally:
        swarm.close()
    ends = [d["onboard"]["end"] for d in report["drones"]]
    assert ends[1] == "declared" and report["landed"], ends
    if heard:
        assert ends == ["team_declared", "declared", "team_declared"]
        assert report["p2p"]["outcomes"] == {"delivered": 20}
    else:
        assert "team_declared" not in ends and report["p2p"]["outcomes"] == {"lost": 20}
        assert all(d["onboard"]["p2p"]["heard"] == 0 for d in report["drones"])


def test_on_board_the_cooperative_trees_share_over_the_apps_radio_and_act_on_it():
    """swarm-heat on board, on the simulated clock: every app broadcasts its tree's shares each tick (bt_seek_share)
    and hears its teammates' (bt_seek_hear): the team perception is the apps' own radio. With the radio out of range
    the same drones hear nothing, and fly otherwise."""
    def fly(*more):
        swarm = swarm_for_tree(ROOT / "trees" / "swarm-heat.yaml", 3, seed=9, port=0, clock=SimClock(), onboard=True,
                               overrides=["scenario.start_distance=[1.5,2.5]", "scenario.random_obstacles.count=0",
                                          "run.max_time=90", *more])
        try:
            return swarm.fly_onboard(150, seeds=[90, 91, 92])
        finally:
            swarm.close()

    heard = fly()
    for d in heard["drones"]:
        p2p = d["onboard"]["p2p"]
        assert p2p["shared_told"] > 100 and p2p["shared_heard"] > 100, p2p
    assert {"declared", "team_declared"} >= {d["onboard"]["end"] for d in heard["drones"]}
    deaf = fly("scenario.radio.range_m=0")
    assert all(d["onboard"]["p2p"]["shared_heard"] == 0 for d in deaf["drones"])
    assert [d["onboard"]["runs"][0]["decisions"] for d in deaf["drones"]] != \
        [d["onboard"]["runs"][0]["decisions"] for d in heard["drones"]]


def test_the_apps_hear_a_teammates_shares_and_nothing_malformed():
    """bt_seek_flight_hear with a tree that shares (swarm-heat: best_rise, best_x, best_y): a teammate's share packet
    is kept (2); the drone's own, one with an index beyond the shares, a value twice, a NaN, a count that does not
    match its length and one over 60 bytes are ignored; what it tells is its own shares in the radio's format."""
    import struct as st

    from bt_seek import load_tree_file, onboard_flight
    from bt_seek.radio import decode, encode

    app = onboard_flight(load_tree_file(ROOT / "trees" / "swarm-heat.yaml"))
    shares = tuple(app.manifest["shares"])
    assert shares == ("best_rise", "best_x", "best_y")
    app.set(drone=2)
    app.start(1, 0)
    app.board.run, app.board.vbat, app.board.reading_new = 1, 4.0, 1
    app.step(100)
    good = encode(0, shares, {"best_rise": 5.0, "best_x": 1.0, "best_y": 1.0})
    bad = [encode(2, shares, {"best_rise": 5.0}), bytes([1, 0, 1, 3]) + st.pack("<f", 1.0),
           bytes([1, 0, 2, 0]) + st.pack("<f", 1.0) + bytes([0]) + st.pack("<f", 2.0),
           bytes([1, 0, 1, 0]) + st.pack("<f", float("nan")), good[:-1], good + b"\0",
           bytes([1, 0, 12]) + bytes(60), bytes([2]) + good[1:]]
    for packet in bad:
        assert app.hear(packet) == 0, packet
    assert app.get("ignored") == len(bad) and app.get("shared_heard") == 0
    assert app.hear(good) == 2 and app.get("shared_heard") == 1
    app.step(200)
    told = decode(app.tell(), shares)  # its own shares, as the reference's radio reads them
    assert told is not None and told[0] == 2 and set(told[1]) <= set(shares) and app.get("shared_told") == 1


def test_the_apps_hear_only_a_well_formed_teammates_declaration():
    """bt_seek_flight_hear: a declaration from another drone ends a running run; the drone's own, another version,
    a short or long packet, another index and garbage are counted and ignored."""
    import struct as st

    from bt_seek import load_tree_file, onboard_flight

    app = onboard_flight(load_tree_file(ONBOARD_TREE))
    app.set(drone=2)
    app.start(1, 0)
    app.board.run, app.board.vbat, app.board.reading_new = 1, 4.0, 1
    good = bytes([1, 0, 1, 255]) + st.pack("<f", 3.5)
    for bad in (bytes([1, 2, 1, 255]) + st.pack("<f", 3.5), bytes([2, 0, 1, 255]) + st.pack("<f", 3.5), good[:7],
                good + b"\0", bytes([1, 0, 1, 3]) + st.pack("<f", 3.5), b"", bytes(range(60))):
        assert not app.hear(bad)
    assert app.get("ignored") == 7 and app.get("heard") == 0
    app.step(100)
    assert app.end_name == "none"
    assert app.hear(good) and app.get("heard") == 1
    app.step(200)
    assert app.end_name == "team_declared" and app.tell() == b""  # a drone that did not declare tells nothing


def test_a_swarm_with_one_drone_unreachable_fails_in_one_line_and_leaves_the_others_untouched(tmp_path):
    """Two drones answer, the third URI has nobody behind it: the run is refused on one line naming that drone's URI
    (exit 2), no record is written, and no drone took off, though the two that answer were connected (in parallel,
    through cflib's Swarm)."""
    import socket

    swarm = swarm_for_tree(SWARM, 2, seed=3, port=0)
    thread = threading.Thread(target=swarm.serve, kwargs={"duration": 60}, daemon=True)
    thread.start()
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    dead = f"udp://127.0.0.1:{s.getsockname()[1]}"
    s.close()
    try:
        r = subprocess.run([*BT_SEEK, "run", str(SWARM), "--world", "crazyflie", "--uri", swarm.uris[0], "--uri",
                            swarm.uris[1], "--uri", dead, "--out", str(tmp_path / "rec")], capture_output=True,
                           text=True, cwd=ROOT, timeout=60)
        assert r.returncode == 2, r.stderr
        lines = r.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"bt-seek: error: crazyflie {dead}: cannot connect: "), lines
        assert not (tmp_path / "rec").exists()
        assert [p.take_offs for p in swarm.peers] == [0, 0]
        assert all(any(e.kind == "client" for e in p.events) for p in swarm.peers)
    finally:
        swarm.stop()
        thread.join(10)


def test_each_drone_serves_the_led_mask_a_swarms_light_check_sets():
    """cflib's swarm example starts with a light check (led.bitmask = 255, then 0) on every drone."""
    swarm = swarm_for_tree(HEAT, 2, seed=3, port=0, clock=SimClock())
    try:
        for p in swarm.peers:
            var = p._param_by_name["led.bitmask"]
            p._write_param(var, 255)
            assert p.param("led.bitmask") == 255
    finally:
        swarm.close()


def test_the_arena_steps_once_for_every_drone_and_each_peer_commands_its_own():
    """On the simulated clock: drone 1's peer takes its drone off and flies it; drone 0, on the ground, stays; the
    arena's time is the peers' time, not twice it."""
    clock = SimClock()
    swarm = swarm_for_tree(HEAT, 2, seed=3, port=0, clock=clock)
    try:
        p0, p1 = swarm.peers
        start0, start1 = p0.world.pose(), p1.world.pose()
        client = ("127.0.0.1", 40000)
        for i in range(400):  # 4 s: take off, then fly forward
            clock.advance_ns(10_000_000)
            if i % 10 == 0:
                p1.handle(_hover(0.2 if i > 200 else 0.0, 0.0, 0.0, 0.3), client)
            for p in swarm.peers:
                p.step(clock.now())
        assert swarm.world.clock.now() == pytest.approx(clock.now(), abs=0.006)
        assert p0.world.landed and p0.take_offs == 0 and (p0.world.pose().x, p0.world.pose().y) == (start0.x, start0.y)
        moved = math.hypot(p1.world.pose().x - start1.x, p1.world.pose().y - start1.y)
        assert p1.take_offs == 1 and not p1.world.landed and 0.2 < moved < 0.45, moved
        assert p1.world.pose().z == pytest.approx(0.3, abs=0.05)
    finally:
        swarm.close()


@pytest.mark.parametrize("uri, message", [
    ("udp://127.0.0.1:19850,udp://127.0.0.1:19850", "udp://127.0.0.1:19850 is given twice: two drones cannot share one URI"),
    ("udp://127.0.0.1:19850,", "an empty URI"),
    (",".join(f"udp://127.0.0.1:{19850 + k}" for k in range(17)), "17 URIs: a swarm flies at most 16 drones"),
], ids=["two drones on one URI", "empty", "too many"])
def test_the_swarms_uris_are_refused_in_one_line(uri, message):
    with pytest.raises(BtSeekError, match=re.escape(message)):
        split_uris(uri)


@pytest.mark.parametrize("args, message", [
    (["--uri", "udp://127.0.0.1:9", "--uri", "udp://127.0.0.1:9"],
     "world.uri: udp://127.0.0.1:9 is given twice: two drones cannot share one URI"),
    (["--uri", "udp://127.0.0.1:9", "--uri", "udp://127.0.0.1:10", "--set", "world.starts=[[0,0,0]]"],
     "world.starts must be 2 take-off pose(s)"),
    (["--uri", "udp://127.0.0.1:9", "--uri", "udp://127.0.0.1:10", "--set", "world.starts=[[0,0],[1,'a']]"],
     "world.starts must be 2 take-off pose(s)"),
    (["--uri", "udp://127.0.0.1:9", "--uri", "udp://127.0.0.1:10", "--set", "world.start_x=1", "--set",
      "world.start_y=1"], "world.start_x/start_y place one drone: a swarm's take-off poses are world.starts"),
], ids=["two drones on one URI", "starts too few", "starts not numbers", "start_x in a swarm"])
def test_a_swarm_run_with_bad_uris_or_starts_is_one_line_and_exit_2_before_connecting(args, message):
    r = subprocess.run([*BT_SEEK, "run", str(SWARM), "--world", "crazyflie", "--no-record", *args],
                       capture_output=True, text=True, cwd=ROOT, timeout=60)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and message in lines[0], r.stderr
    assert "swarm-heat.yaml" in lines[0] or "crazyflie udp://127.0.0.1:9" in lines[0], lines[0]  # where


@pytest.mark.parametrize("args, message", [
    (["--drones", "3", "--port", "65534"], "the drones' ports 65534-65536 go past 65535"),
    (["--drones", "17"], "Invalid value for '--drones': 17 is not in the range 1<=x<=16."),
    (["--drones", "12", "--set", "scenario.drone_spacing=1.0"], "cfsim --drones 12: 12 drones do not fit in the 3.6 x 2.2 m"),
], ids=["ports", "too many", "do not fit"])
def test_cfsim_refuses_a_swarm_it_cannot_serve_in_one_line(args, message):
    r = subprocess.run([*BT_SEEK, "cfsim", str(HEAT), "--duration", "1", *args], capture_output=True, text=True,
                       cwd=ROOT, timeout=60)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and message in lines[-1] and len([x for x in lines if "rror" in x]) == 1, r.stderr
