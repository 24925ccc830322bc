"""Live monitoring in Groot2 (and any client of its protocol, such as ``btview``): ``bt-seek run --groot2``.

BehaviorTree.CPP's ``Groot2Publisher`` speaks ZeroMQ: a REP socket (port P, 1667 by default) that
answers requests, and a PUB socket on P+1. :class:`Groot2Server` is an :class:`Observer` that
serves the same protocol (as BT.CPP 4.10 sends it: protocol 2, requests of 6 bytes -- protocol
u8, type u8, request id u32 -- and replies of that header plus a 16-byte tree UUID, then the
payload):

- ``T`` (full tree): the running tree as BT.CPP XML, every node with ``_uid`` and ``_fullpath``,
  and a TreeNodesModel of the nodes that are not BT.CPP's own;
- ``S`` (status): 3 bytes per node, uid u16 + status u8 (0 idle, 1 running, 2 success, 3 failure;
  10 + the last status for a node that went idle), as of the last tick;
- ``B`` (blackboard): the tree file's parameters and the run's seek values (signal, filtered,
  prev, action), as MessagePack when the ``msgpack`` package is there, else an error reply;
- anything else (breakpoints, hooks, recording): an error reply that names it; a request that is
  not a 6-byte header of protocol 2: an error reply. Requests are bounded (4 KiB a frame, 4 frames).

The server answers from a thread and never touches the run: the loop only swaps in a new status
buffer after each tick (a few bytes), so a run with no client costs what it did, and a run's
trajectory is the same with the server on. It binds 127.0.0.1 unless told otherwise.
``wait`` holds the first tick until a client has asked for the tree (or the wait runs out), so
that a simulated run, which is over in seconds, can be watched from its first tick.
"""

from __future__ import annotations

import os
import struct
import threading
import xml.etree.ElementTree as ET
from typing import Any

import py_trees

from ..errors import BtSeekError
from .observers import Observer, RunStart, TickView
from ..tree.btcpp import BTCPP_REGISTERED, shown_tag

PROTOCOL = 2
DEFAULT_PORT = 1667
_HEADER = struct.Struct("<BBI")  # protocol, request type, request id
MAX_FRAME = 4096
MAX_FRAMES = 4
#: The most clients served at once on each port; a connection beyond it is hung up as it is accepted, so
#: whoever connects, the run keeps its file descriptors (and its result).
MAX_CLIENTS = 16


def _hang_up(fd: int) -> None:
    """Shut down the TCP connection on ``fd`` (a descriptor libzmq owns) through a duplicate: the connection
    ends for both, and libzmq closes its descriptor itself when it sees it gone."""
    import socket

    try:
        dup = socket.socket(fileno=os.dup(fd))
    except OSError:
        return
    try:
        dup.shutdown(socket.SHUT_RDWR)
    except OSError:
        pass
    finally:
        dup.close()
_STATUS = {py_trees.common.Status.RUNNING: 1, py_trees.common.Status.SUCCESS: 2, py_trees.common.Status.FAILURE: 3}


def node_tag(node: py_trees.behaviour.Behaviour) -> str:
    """The BT.CPP element name a built node is shown under: a control node's export tag, a behaviour's name."""
    return shown_tag(node) or type(node).__name__


def _tree_id(name: str) -> str:
    """The tree's name as the ID a monitor shows (only letters, digits, _ and -)."""
    return "".join(c if c.isalnum() or c in "_-" else "_" for c in name) or "MainTree"


def _model_kind(node: py_trees.behaviour.Behaviour) -> str:
    if isinstance(node, py_trees.composites.Composite):
        return "Control"
    if isinstance(node, py_trees.decorators.Decorator):
        return "Decorator"
    return "Condition" if getattr(node, "node_kind", "action") == "condition" else "Action"


def tree_xml(root: py_trees.behaviour.Behaviour, tree_id: str) -> tuple[str, list[py_trees.behaviour.Behaviour]]:
    """The running tree as BT.CPP XML with ``_uid`` (from 1, depth first) and ``_fullpath`` on every
    node, and the nodes in uid order."""
    order: list[py_trees.behaviour.Behaviour] = []
    models: dict[str, str] = {}
    xml_root = ET.Element("root", {"BTCPP_format": "4", "main_tree_to_execute": tree_id})
    bt = ET.SubElement(xml_root, "BehaviorTree", {"ID": tree_id, "_fullpath": ""})

    def add(node: py_trees.behaviour.Behaviour, parent: ET.Element) -> None:
        order.append(node)
        tag = node_tag(node)
        if tag not in BTCPP_REGISTERED:
            models.setdefault(tag, _model_kind(node))
        el = ET.SubElement(parent, tag, {"name": node.name, "_uid": str(len(order)), "_fullpath": node.name})
        for child in node.children:
            add(child, el)

    add(root, bt)
    model = ET.SubElement(xml_root, "TreeNodesModel")
    for tag, kind in sorted(models.items()):
        ET.SubElement(model, kind, {"ID": tag})
    return ET.tostring(xml_root, encoding="unicode"), order


def statuses(nodes: list[py_trees.behaviour.Behaviour], last: list[int]) -> list[tuple[int, int]]:
    """(uid, status) of every node as Groot2 shows it: 0 idle, 1 running, 2 success, 3 failure, and
    10 + the last status for a node that went idle (BT.CPP's convention); ``last`` is updated."""
    out = []
    for uid, node in enumerate(nodes, start=1):
        status = _STATUS.get(node.status, 0)
        if status == 0 and last[uid - 1]:
            status = 10 + last[uid - 1]
        elif status:
            last[uid - 1] = status
        out.append((uid, status))
    return out


class StatusLog(Observer):
    """The run's node statuses as a file btview replays (``btview play FILE``): one JSON line with
    the tree's XML, then one line per tick at which a status changed, stamped with the run's time.

    Written whole at the end of the run (it is a function of the run: no wall-clock time in it)."""

    def __init__(self, path: Any) -> None:
        self.path = path
        self._lines: list[str] = []
        self._nodes: list[py_trees.behaviour.Behaviour] = []
        self._last: list[int] = []
        self._prev: list[tuple[int, int]] | None = None

    def on_start(self, start: RunStart) -> None:
        """The header: the tree as the Groot2 server serves it."""
        import json

        name = start.tree_file.name
        xml, self._nodes = tree_xml(start.root, _tree_id(name))
        self._last = [0] * len(self._nodes)
        self._lines = [json.dumps({"btview": "0.2.0", "kind": "header", "protocol": "v4", "endpoint": "bt-seek",
                                   "tree_name": name, "tree_xml": xml}, separators=(",", ":"))]

    def on_tick(self, view: TickView) -> None:
        """A frame, when a status changed (drone 0's tree, in a swarm)."""
        if view.drone:
            return
        now = statuses(self._nodes, self._last)
        if now != self._prev:
            self._lines.append(f'{{"t":{round(view.t, 4)!r},"s":[{",".join(f"[{u},{s}]" for u, s in now)}]}}')
            self._prev = now

    def on_end(self, summary: dict[str, Any]) -> None:
        """Write the file."""
        from pathlib import Path

        from .record import write_atomic

        if self._lines:
            write_atomic(Path(self.path), "\n".join(self._lines) + "\n")


class Groot2Server(Observer):
    """Serves the running tree to Groot2-protocol clients (see the module's description)."""

    def __init__(self, port: int = DEFAULT_PORT, bind: str = "127.0.0.1", wait: float = 0.0) -> None:
        if not 1 <= port <= 65534:
            raise BtSeekError(f"--groot2 {port}: a port from 1 to 65534 (the next one is the publisher's)")
        self.port, self.bind, self.wait = port, bind, wait
        self.uuid = os.urandom(16)
        self._status = b""
        self._last: list[int] = []
        self._xml = ""
        self._blackboard: dict[str, Any] = {}
        self._stop = threading.Event()
        self._asked_tree = threading.Event()
        self._thread: threading.Thread | None = None
        self.requests = 0  # answered so far (for the tests)
        self.refused = 0  # connections hung up past MAX_CLIENTS
        self.nodes: list[py_trees.behaviour.Behaviour] = []
        self._ctx: Any = None
        self._listen()

    def _listen(self) -> None:
        """Bind both sockets now, so that a port in use is an error before the run starts."""
        try:
            import zmq
        except ImportError:
            raise BtSeekError("--groot2 needs pyzmq: pip install 'bt-seek[groot2]'") from None
        self._ctx = zmq.Context()
        rep, pub = self._ctx.socket(zmq.REP), self._ctx.socket(zmq.PUB)
        for sock in (rep, pub):
            sock.setsockopt(zmq.LINGER, 0)
        rep.setsockopt(zmq.MAXMSGSIZE, MAX_FRAME * MAX_FRAMES)
        try:
            rep.bind(f"tcp://{self.bind}:{self.port}")
            pub.bind(f"tcp://{self.bind}:{self.port + 1}")
        except zmq.ZMQError as exc:
            self._ctx.destroy(linger=0)
            self._ctx = None
            raise BtSeekError(f"--groot2 {self.port}: cannot listen on {self.bind}:{self.port} and {self.port + 1} "
                              f"({exc.strerror}); choose another port") from None
        self._thread = threading.Thread(target=self._serve, args=(rep, pub), name="bt-seek groot2", daemon=True)
        self._thread.start()

    # -- the run's side ----------------------------------------------------------------------------
    def on_start(self, start: RunStart) -> None:
        """Serve this tree, and (with ``wait``) hold the run until a client has asked for it."""
        from ..section import plain

        xml, nodes = tree_xml(start.root, _tree_id(start.tree_file.name))
        self._last = [0] * len(nodes)
        self.nodes = nodes
        self._blackboard = {"parameters": plain(start.tree_file.parameters) or {}}
        self._status = self._pack()
        self._xml = xml
        if self.wait > 0:
            self._asked_tree.wait(self.wait)

    def on_tick(self, view: TickView) -> None:
        """Swap in the status buffer of this tick (the server thread reads whole buffers only); until a
        client has asked for the tree, nothing (a run nobody watches pays one flag test a tick). A swarm's: drone 0's."""
        if view.drone or not self._asked_tree.is_set():
            return
        self._status = self._pack()
        p = view.perception
        self._blackboard = {**self._blackboard, "tick": view.tick, "t": view.t, "action": view.action,
                            "signal": p.signal, "filtered": p.filtered, "prev": view.prev}

    def on_end(self, summary: dict[str, Any]) -> None:
        """Stop serving and release the ports."""
        self.close()

    def close(self) -> None:
        """Stop serving and release the ports (also for a server whose run never started)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        if self._ctx is not None:
            self._ctx.destroy(linger=0)
            self._ctx = None

    def _pack(self) -> bytes:
        return b"".join(struct.pack("<HB", uid, status) for uid, status in statuses(self.nodes, self._last))

    # -- the server thread -------------------------------------------------------------------------
    def _serve(self, rep: Any, pub: Any) -> None:
        import zmq

        events = zmq.EVENT_ACCEPTED | zmq.EVENT_DISCONNECTED | zmq.EVENT_CLOSED
        monitors = {rep.get_monitor_socket(events): set(), pub.get_monitor_socket(events): set()}
        poller = zmq.Poller()
        poller.register(rep, zmq.POLLIN)
        for mon in monitors:
            poller.register(mon, zmq.POLLIN)
        try:
            while not self._stop.is_set():
                ready = dict(poller.poll(50))
                for mon, open_fds in monitors.items():
                    if mon in ready:
                        self._watch(mon, open_fds)
                if rep not in ready:
                    continue
                try:
                    frames = rep.recv_multipart(zmq.NOBLOCK, copy=True)
                except zmq.ZMQError:
                    continue
                rep.send_multipart(self.answer(frames))
        finally:
            for sock in (rep, pub):
                sock.disable_monitor()
            for mon in monitors:
                mon.close(linger=0)
            rep.close(linger=0)
            pub.close(linger=0)

    def _watch(self, mon: Any, open_fds: set[int]) -> None:
        """Count one port's connections from its monitor's events, and drop each one past :data:`MAX_CLIENTS`
        the moment it is accepted: a flood of clients costs the run a bounded number of file descriptors."""
        import zmq

        while True:
            try:  # a monitor event: (uint16 event, int32 value) then the endpoint; parsed here, as zmq.utils.monitor
                frames = mon.recv_multipart(zmq.NOBLOCK)  # would import asyncio, opening files mid-flood
            except zmq.ZMQError:
                return
            if not frames or len(frames[0]) < 6:
                continue
            kind, fd = struct.unpack("=Hi", frames[0][:6])
            if kind == zmq.EVENT_ACCEPTED:
                if len(open_fds) >= MAX_CLIENTS:
                    _hang_up(fd)  # libzmq sees the peer gone and closes its own descriptor
                    self.refused += 1
                else:
                    open_fds.add(fd)
            else:
                open_fds.discard(fd)

    def answer(self, frames: list[bytes]) -> list[bytes]:
        """The reply to one request (multipart frames in, frames out); never raises on bad input."""
        if not frames or len(frames) > MAX_FRAMES or any(len(f) > MAX_FRAME for f in frames):
            return [b"error", b"request too large"]
        if len(frames[0]) != _HEADER.size:
            return [b"error", b"wrong request header"]
        protocol, kind, request_id = _HEADER.unpack(frames[0])
        if protocol != PROTOCOL:
            return [b"error", f"protocol {protocol} is not supported (this server speaks {PROTOCOL})".encode()]
        head = _HEADER.pack(PROTOCOL, kind, request_id) + self.uuid
        self.requests += 1
        if not self._xml:
            return [b"error", b"the run has not started yet"]
        if kind == ord("T"):
            self._asked_tree.set()
            return [head, self._xml.encode("utf-8")]
        if kind == ord("S"):
            return [head, self._status]
        if kind == ord("B"):
            try:
                import msgpack
            except ImportError:
                return [b"error", b"blackboard: install msgpack to have it served"]
            return [head, msgpack.packb(self._blackboard, use_bin_type=True)]
        names = {ord("I"): "hook insert", ord("R"): "hook remove", ord("U"): "breakpoint unlock",
                 ord("D"): "hooks dump", ord("A"): "remove all hooks", ord("X"): "disable all hooks",
                 ord("r"): "toggle recording", ord("t"): "get transitions"}
        if kind in names:
            return [b"error", f"{names[kind]}: bt-seek serves the tree, its status and the blackboard only".encode()]
        return [b"error", b"Request not recognized"]
