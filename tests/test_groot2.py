"""Live monitoring through the Groot2 protocol (bt-seek run --groot2), watched by a real client of it.

The client is btview's Groot2Client (PyPI ``btview``, a terminal monitor for BehaviorTree.CPP's
Groot2Publisher), so these tests check bt-seek's server against someone else's reading of the
protocol, not against bt-seek's own.
"""

from __future__ import annotations

import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import py_trees
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bt_seek.tree.builder import build_tree
from bt_seek.run.groot2 import Groot2Server, statuses, tree_xml
from bt_seek.contracts.registry import registry
from bt_seek.run.runner import Runner
from bt_seek.tree.treefile import load_tree_file

from conftest import TREES
from helpers import free_ports

btview_client = pytest.importorskip("btview.client")
from btview.protocol.groot2 import ProtocolError  # noqa: E402
from btview.recording import ReplaySource  # noqa: E402


def heat(max_time: float = 60.0):
    return load_tree_file(TREES / "heat.yaml", overrides=[f"run.max_time={max_time}"], seed=5)


def test_a_run_watched_live_by_btview_and_its_trajectory_unchanged():
    port = free_ports()
    server = Groot2Server(port, wait=30.0)
    seen: dict = {"polls": 0, "statuses": set()}

    def watch() -> None:
        client = btview_client.Groot2Client("127.0.0.1", port, timeout_ms=5000)
        deadline = time.monotonic() + 30
        while True:  # the run may not have started: the server says so until it has
            try:
                seen["tree"] = client.fetch_tree()
                seen["xml"] = client.fetch_tree_xml()
                break
            except ProtocolError:
                assert time.monotonic() < deadline
                time.sleep(0.01)
        seen["blackboard"] = client.fetch_blackboard()
        try:
            while True:
                result = client.poll()
                seen["polls"] += 1
                seen["statuses"] |= {(uid, state.raw) for uid, state in result.statuses.items()}
        except btview_client.ConnectionError_:
            pass  # the run ended and the server went away
        finally:
            client.close()

    watcher = threading.Thread(target=watch)
    watcher.start()
    watched = Runner(heat(), keep_trajectory=True, observers=[server]).run()
    watcher.join(timeout=60)
    assert not watcher.is_alive()

    built = build_tree(heat(), registry()).root
    nodes = [n.name for n in _preorder(built)]
    tree = seen["tree"]
    assert tree.size == len(nodes)
    assert [tree.by_uid[uid].name for uid in range(1, len(nodes) + 1)] == nodes
    assert 'main_tree_to_execute="heat"' in seen["xml"] and '_uid="1"' in seen["xml"]
    assert seen["blackboard"]["parameters"]["stop_rise"] == 5.0 and seen["blackboard"]["parameters"]["window"] == 30
    assert seen["polls"] >= 1 and server.requests >= 3
    uid = {name: i for i, name in enumerate(nodes, start=1)}
    raw = seen["statuses"]
    assert (uid["TakeOff"], 2) in raw or (uid["TakeOff"], 12) in raw  # took off: success, then idle after success
    assert any(s == 1 for _, s in raw)  # something was running

    alone = Runner(heat(), keep_trajectory=True).run()
    assert len(alone.trajectory) > 500 and watched.trajectory == alone.trajectory  # the server never steers the run
    assert watched.summary["ticks"] == alone.summary["ticks"]


def _preorder(node):
    yield node
    for child in node.children:
        yield from _preorder(child)


def test_statuses_follow_btcpps_idle_after_convention():
    a = py_trees.behaviours.Success(name="a")
    root = py_trees.composites.Sequence(name="s", memory=False, children=[a])
    xml, nodes = tree_xml(root, "t")
    assert [n.name for n in nodes] == ["s", "a"] and '<Success name="a"' not in xml and "AlwaysSuccess" in xml
    last = [0, 0]
    assert statuses(nodes, last) == [(1, 0), (2, 0)]
    root.tick_once()
    assert statuses(nodes, last) == [(1, 2), (2, 2)]
    root.stop(py_trees.common.Status.INVALID)
    assert statuses(nodes, last) == [(1, 12), (2, 12)]


def test_the_server_answers_every_request_type_and_refuses_bad_ones():
    server = Groot2Server(free_ports())
    try:
        header = struct.pack("<BBI", 2, ord("S"), 7)
        assert server.answer([header]) == [b"error", b"the run has not started yet"]
        root = py_trees.composites.Sequence(name="s", memory=False, children=[py_trees.behaviours.Success(name="a")])
        server._xml, server.nodes = tree_xml(root, "t")
        server._last = [0, 0]
        server._status = server._pack()
        ok = server.answer([header])
        assert ok[0][:6] == header and len(ok[0]) == 22 and ok[1] == b"\x01\x00\x00\x02\x00\x00"
        assert server.answer([struct.pack("<BBI", 2, ord("T"), 9)])[1].startswith(b"<root")
        assert server.answer([b"short"]) == [b"error", b"wrong request header"]
        assert b"protocol 3 is not supported" in server.answer([struct.pack("<BBI", 3, ord("S"), 1)])[1]
        assert server.answer([struct.pack("<BBI", 2, ord("I"), 1), b"{}"])[0] == b"error"
        assert server.answer([struct.pack("<BBI", 2, ord("?"), 1)]) == [b"error", b"Request not recognized"]
        assert server.answer([header] * 5) == [b"error", b"request too large"]
        assert server.answer([header, b"x" * 5000]) == [b"error", b"request too large"]
        assert server.answer([]) == [b"error", b"request too large"]
    finally:
        server.close()


@settings(max_examples=300, deadline=None)
@given(st.lists(st.binary(max_size=40), min_size=0, max_size=6))
def test_any_request_gets_a_reply_and_never_an_exception(frames):
    reply = _FUZZ_SERVER.answer(frames)
    assert isinstance(reply, list) and reply and all(isinstance(f, bytes) for f in reply)


class _Unbound(Groot2Server):
    def _listen(self) -> None:  # the fuzz test needs the parser only, not sockets
        pass


_FUZZ_SERVER = _Unbound()
_FUZZ_SERVER._xml = "<root/>"


def test_garbage_on_the_socket_leaves_the_server_serving():
    import zmq

    port = free_ports()
    server = Groot2Server(port)
    ctx = zmq.Context()
    try:
        root = py_trees.composites.Sequence(name="s", memory=False, children=[py_trees.behaviours.Success(name="a")])
        server._xml, server.nodes = tree_xml(root, "t")
        for junk in ([b""], [b"\xff" * 6], [b"abc", b"def"], [b"\x02T\x00\x00\x00\x00", b"x" * 100]):
            req = ctx.socket(zmq.REQ)
            req.setsockopt(zmq.RCVTIMEO, 5000)
            req.setsockopt(zmq.LINGER, 0)
            req.connect(f"tcp://127.0.0.1:{port}")
            req.send_multipart(junk)
            assert req.recv_multipart()  # an answer, error or not
            req.close()
        raw = socket.create_connection(("127.0.0.1", port), timeout=5)  # not even ZMTP
        raw.sendall(b"GET / HTTP/1.0\r\n\r\n" + b"\x00" * 10000)
        raw.close()
        client = btview_client.Groot2Client("127.0.0.1", port, timeout_ms=5000)
        assert client.fetch_tree().size == 2
        client.close()
    finally:
        server.close()
        ctx.destroy(linger=0)


def test_it_listens_on_loopback_only_by_default():
    port = free_ports()
    server = Groot2Server(port)
    try:
        listening = set()
        for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            if state == "0A":  # LISTEN
                addr, p = local.split(":")
                listening.add((addr, int(p, 16)))
        assert ("0100007F", port) in listening and ("0100007F", port + 1) in listening
        assert ("00000000", port) not in listening
    finally:
        server.close()


def test_cli_groot2_port_in_use_is_one_line_and_exit_2(tmp_path):
    port = free_ports()
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", port))
        taken.listen()
        r = subprocess.run([sys.executable, "-m", "bt_seek", "run", str(TREES / "heat.yaml"), "--groot2", str(port),
                            "--no-record", "--max-time", "5"], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert f"--groot2 {port}: cannot listen on 127.0.0.1:{port}" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = subprocess.run([sys.executable, "-m", "bt_seek", "run", str(TREES / "heat.yaml"), "--btview-log", "--no-record"],
                       capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 2 and "--btview-log writes into the run record" in r.stderr


def test_btview_replays_the_status_log_and_the_log_is_a_function_of_the_run(tmp_path):
    for out in ("a", "b"):
        r = subprocess.run([sys.executable, "-m", "bt_seek", "run", str(TREES / "heat.yaml"), "--seed", "5",
                            "--max-time", "30", "--out", out, "--btview-log", "--no-rrd", "-q"],
                           capture_output=True, text=True, timeout=300, cwd=tmp_path)
        assert r.returncode == 0, r.stderr
    log = tmp_path / "a" / "tree.btv.jsonl"
    assert log.read_bytes() == (tmp_path / "b" / "tree.btv.jsonl").read_bytes()
    replay = ReplaySource(str(log))
    tree = replay.fetch_tree()
    assert tree.size == len(list(_preorder(build_tree(heat(30), registry()).root)))
    assert replay.frame_count >= 3 and 25.0 <= replay.duration <= 30.5
