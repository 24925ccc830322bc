"""Fuzz tests, one per surface: whatever comes in, a BtSeekError or a result, never anything else.

Surfaces: the tree readers (YAML, XML, includes, SubTrees, ``--set``), the scenario, the sweep
folder, and the CRTP peer (datagrams from hypothesis, then a real cflib client still flies).
Each example is bounded in time as well: a hostile input must fail quickly, not merely fail.
"""

from __future__ import annotations

import json
import math
import struct
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bt_seek import BtSeekError, SimClock
from bt_seek.contracts.registry import registry
from bt_seek.tree.validate import validate_file
from conftest import TREES

FUZZ = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                         HealthCheck.too_slow], derandomize=True)
SHIPPED = sorted(TREES.glob("*.yaml")) + sorted(TREES.glob("*.xml")) + [Path(__file__).parent / "data" / "every-node.yaml"]
TOKENS = ["<", ">", "/>", "</", '"', "'", "{", "}", "[", "]", ":", "-", "&a ", "*a", "<<: ", "\n", "  ", "\t",
          "<SubTree ID=\"X\"/>", "<include path=\"x.xml\"/>", "_autoremap=\"true\"", "{fwd_velocity}", "!!python/none",
          "\x00", "\udcff", "1e309", "nan", "-1", "9" * 30, "Sequence", "children", "name", "type",
          "- SubTree: {id: Leg}\n", "ports: {speed: '{time}'}", "{speed}", "id: Turn", "autoremap: 3", "subtrees:\n"]


def mutate(text: str, data: st.DataObject) -> str:
    for _ in range(data.draw(st.integers(1, 6))):
        i = data.draw(st.integers(0, len(text)))
        j = min(len(text), i + data.draw(st.integers(0, 40)))
        new = data.draw(st.one_of(st.sampled_from(TOKENS), st.text(max_size=12)))
        text = text[:i] + new + text[j:]
    return text


def check_file(path: Path) -> None:
    t0 = time.process_time()
    try:
        problems = validate_file(path, registry())
    except BtSeekError:
        problems = []
    assert all(isinstance(p, BtSeekError) for p in problems)
    if not problems:  # a valid tree exports both ways, or says why not
        from bt_seek.tree.export import to_xml, to_yaml
        from bt_seek.tree.treefile import read_document

        try:
            to_xml(read_document(path), registry())
            to_yaml(read_document(path))
        except BtSeekError:
            pass
    assert time.process_time() - t0 < 10


@FUZZ
@given(data=st.data(), which=st.sampled_from(SHIPPED))
def test_fuzz_tree_readers(tmp_path, data, which):
    text = mutate(which.read_text(), data)
    f = tmp_path / f"t{which.suffix}"
    f.write_text(text, encoding="utf-8", errors="surrogateescape")
    check_file(f)


@FUZZ
@given(data=st.data())
def test_fuzz_xml_includes_and_subtrees(tmp_path, data):
    base = (TREES / "heat.xml").read_text()
    sub = '<root BTCPP_format="4"><BehaviorTree ID="X"><Sequence><SubTree ID="X"/></Sequence></BehaviorTree></root>'
    (tmp_path / "x.xml").write_text(mutate(sub, data), encoding="utf-8", errors="surrogateescape")
    main = base.replace("</root>", '<include path="x.xml"/></root>', 1)
    (tmp_path / "main.xml").write_text(mutate(main, data), encoding="utf-8", errors="surrogateescape")
    check_file(tmp_path / "main.xml")


@FUZZ
@given(key=st.sampled_from(["fwd_velocity", "window", "scenario.arena", "scenario.source", "world.range_max",
                            "sensor.tau", "run.tick_hz", "run.seed", "scenario.random_obstacles", "nope", "a.b.c",
                            "scenario.obstacles"]),
       value=st.one_of(st.text(max_size=60), st.sampled_from(["[1, 2]", "{count: 5}", "[" * 200, "&a [*a]",
                                                                "1e400", "-0", "[1e9, 1e9]", "{size: 0}", "null"])))
def test_fuzz_set_overrides(key, value):
    from bt_seek.tree.builder import build_tree
    from bt_seek.run.runner import make_sensor, make_world
    from bt_seek.tree.treefile import load_tree_file

    t0 = time.process_time()
    try:
        tf = load_tree_file(TREES / "heat.yaml", overrides=[f"{key}={value}"])
        build_tree(tf, registry())
        make_world(tf, registry(), make_sensor(tf, registry())).close()
    except BtSeekError:
        pass
    assert time.process_time() - t0 < 10


NUMBER = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6),
                   st.sampled_from([0, 0.001, 4.0, 100.0, 100.1, 1e9]))
SCENARIO = st.fixed_dictionaries({}, optional={
    "arena": st.lists(NUMBER, min_size=0, max_size=3),
    "source": st.lists(NUMBER, min_size=2, max_size=2),
    "start_distance": st.one_of(NUMBER, st.lists(NUMBER, min_size=2, max_size=2)),
    "success_radius": NUMBER,
    "obstacles": st.lists(st.one_of(st.fixed_dictionaries({"disc": st.lists(NUMBER, min_size=3, max_size=3)}),
                                    st.fixed_dictionaries({"box": st.lists(NUMBER, min_size=4, max_size=4)})),
                          max_size=5),
    "random_obstacles": st.fixed_dictionaries({}, optional={
        "count": st.integers(-5, 3000), "cover": NUMBER, "size": st.one_of(NUMBER, st.lists(NUMBER, min_size=2,
                                                                                             max_size=2)),
        "gap": NUMBER, "clearance": NUMBER, "passage": NUMBER, "shape": st.sampled_from(["disc", "box", "x"]),
        "placement": st.sampled_from(["uniform", "path"])}),
})


@settings(FUZZ, max_examples=200)
@given(scenario=SCENARIO, seed=st.integers(0, 2**32))
def test_fuzz_scenario(scenario, seed):
    from bt_seek.run.runner import make_sensor, make_world
    from bt_seek.tree.treefile import load_tree_file

    sets = [f"scenario.{k}={json.dumps(v)}" for k, v in scenario.items()]
    t0 = time.process_time()
    try:
        tf = load_tree_file(TREES / "heat.yaml", overrides=sets, seed=seed)
        make_world(tf, registry(), make_sensor(tf, registry())).close()
    except BtSeekError:
        pass
    assert time.process_time() - t0 < 30  # the layout work budget: a few seconds


@pytest.fixture(scope="module")
def sweep_folder(tmp_path_factory):
    from bt_seek.sweep import parse_grid, run_sweep

    out = tmp_path_factory.mktemp("sweep") / "s"
    run_sweep(str(TREES / "heat.yaml"), out, parse_grid([]), 2, 1, 0, ["run.max_time=5"])
    return out


@settings(FUZZ, max_examples=60)
@given(lines=st.lists(st.one_of(st.binary(max_size=80), st.sampled_from([b"null", b"{}", b"[]", b'{"cell": -1}',
                                                                          b'{"cell": 0, "episode": 0}'])),
                      max_size=6), config=st.one_of(st.none(), st.binary(max_size=60)))
def test_fuzz_sweep_folder(tmp_path, sweep_folder, lines, config):
    import shutil

    from bt_seek.sweep import write_report

    out = tmp_path / "s"
    shutil.rmtree(out, ignore_errors=True)
    shutil.copytree(sweep_folder, out)
    with (out / "episodes.jsonl").open("ab") as f:
        f.write(b"\n".join(lines))
    if config is not None:
        (out / "sweep.json").write_bytes(config)
    try:
        write_report(out)
    except BtSeekError:
        pass


# -- the CRTP peer --------------------------------------------------------------------------------------

def _datagram(port: int, channel: int, body: bytes) -> bytes:
    return bytes([(port << 4) | 0x0C | channel]) + body


FLOATS = st.floats(allow_nan=True, allow_infinity=True, width=32)
DATAGRAM = st.one_of(
    st.binary(max_size=64),
    st.builds(_datagram, st.integers(0, 15), st.integers(0, 3), st.binary(max_size=31)),
    st.builds(lambda *v: _datagram(7, 0, bytes([7]) + struct.pack("<ffff", *v)), FLOATS, FLOATS, FLOATS, FLOATS),
    st.builds(lambda b: _datagram(2, 3, bytes([0]) + b), st.binary(max_size=30)),
    # the high-level commander: take-off, land and go-to with any floats and flags, and any command byte
    st.builds(lambda c, m, h, y, f, d: _datagram(8, 0, struct.pack("<BBffBf", c, m, h, y, f, d)),
              st.sampled_from([7, 8]), st.integers(0, 255), FLOATS, FLOATS, st.integers(0, 255), FLOATS),
    st.builds(lambda m, r, *v: _datagram(8, 0, struct.pack("<BBBBfffff", 12, m, r, 0, *v)), st.integers(0, 255),
              st.integers(0, 255), FLOATS, FLOATS, FLOATS, FLOATS, FLOATS),
    st.builds(lambda c, b: _datagram(8, 0, bytes([c]) + b), st.integers(0, 255), st.binary(max_size=29)),
    # memory reads at any address and length, and the info requests
    st.builds(lambda i, a, n: _datagram(4, 1, struct.pack("<BIB", i, a, n)), st.integers(0, 255),
              st.integers(0, 2**32 - 1), st.integers(0, 255)),
    st.builds(lambda c, i: _datagram(4, 0, bytes([c, i])), st.integers(0, 3), st.integers(0, 255)),
)


@settings(FUZZ, max_examples=300)
@given(datagrams=st.lists(DATAGRAM, max_size=30))
def test_fuzz_crtp_datagrams(datagrams):
    from bt_seek_crazyflie.peer import peer_for_tree

    clock = SimClock()
    peer = peer_for_tree(TREES / "heat.yaml", seed=1, port=0, clock=clock)
    try:
        t0 = time.process_time()
        for d in datagrams:
            peer.handle(d, ("127.0.0.1", 40000))
            clock.wait_until(clock.now() + 0.01)
            peer.step(clock.now())
        assert time.process_time() - t0 < 10
        p = peer.world.pose()
        assert all(math.isfinite(v) for v in (p.x, p.y, p.z, p.yaw))
        json.dumps(peer.report())
    finally:
        peer.close()


@pytest.mark.slow
def test_after_a_datagram_flood_real_cflib_still_connects_and_flies():
    pytest.importorskip("cflib")
    import random
    import socket
    import threading

    import cflib.crtp
    from cflib.crazyflie import Crazyflie
    from cflib.crazyflie.syncCrazyflie import SyncCrazyflie
    from cflib.positioning.motion_commander import MotionCommander

    from bt_seek_crazyflie.peer import peer_for_tree

    peer = peer_for_tree(TREES / "heat.yaml", seed=5, port=0)
    thread = threading.Thread(target=peer.serve, kwargs={"duration": 120}, daemon=True)
    thread.start()
    try:
        rng = random.Random(7)
        flood = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sent = 0
        while sent < 20000:
            d = bytes(rng.getrandbits(8) for _ in range(rng.randint(0, 40)))
            if d and (d[0] >> 4) in (3, 7, 9) and d != b"\xff":
                continue  # no commander or supervisor packets: a random one may fly or stop the drone (fuzzed above)
            flood.sendto(d, ("127.0.0.1", peer.port))
            sent += 1
            i = sent
            if i % 500 == 0:
                time.sleep(0.01)  # let the peer drain its socket buffer
        time.sleep(2.5)  # the flooding socket goes quiet: the peer is free for the next client
        flood.close()
        cflib.crtp.init_drivers()
        with SyncCrazyflie(f"udp://127.0.0.1:{peer.port}", cf=Crazyflie(rw_cache=None)) as scf:
            scf.wait_for_params()
            with MotionCommander(scf, default_height=0.3) as mc:
                mc.forward(0.2, velocity=0.2)
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline and not peer.world.landed:
            time.sleep(0.05)
        assert peer.take_offs == 1 and peer.world.landed and not peer.crashed
        assert sum(peer.bad_packets.values()) > 1000
    finally:
        peer.stop()
        thread.join(5)


_APP: list = []


def _app():
    """One on-board app (the tree's C and the flight around it), built once for the fuzzing below."""
    if not _APP:
        from bt_seek import load_tree_file, onboard_flight

        _APP.append(onboard_flight(load_tree_file(TREES / "heat-tuned.yaml")))
    return _APP[0]


@settings(FUZZ, max_examples=300)
@given(packets=st.lists(st.one_of(
    st.binary(max_size=60),  # anything the radio could bring
    st.builds(lambda v, s, c, i, x: bytes([v, s, c, i]) + struct.pack("<f", x), st.integers(0, 255),
              st.integers(0, 255), st.integers(0, 255), st.integers(0, 255),
              st.floats(allow_nan=True, allow_infinity=True, width=32))), max_size=40))
def test_fuzz_p2p_packets_to_the_onboard_app(packets):
    """A swarm's peer-to-peer packets, as the app's P2P callback hands them over (cfsim --drones N --onboard, the
    firmware's radio): only a teammate's declaration (version 1, another sender, count 1, index 255, any float)
    ends the run; everything else is counted, and the app flies on."""
    app = _app()
    app.set(drone=3)
    app.start(7, 0)
    app.board.run, app.board.vbat, app.board.reading_new = 1, 4.0, 1
    heard = ignored = 0
    for now, p in enumerate(packets, 1):
        is_declaration = len(p) == 8 and p[0] == 1 and p[1] != 3 and p[2] == 1 and p[3] == 255
        assert app.hear(p) == is_declaration
        heard += is_declaration
        ignored += not is_declaration
        app.step(now * 100)
        assert app.end_name == ("team_declared" if heard else "none")
    assert (app.get("heard"), app.get("ignored")) == (heard, ignored)  # counted since the run started
