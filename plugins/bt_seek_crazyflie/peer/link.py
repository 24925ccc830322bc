"""The link: the socket, the packet loop, CRTP's link, console and platform services, and the tables of contents."""

from __future__ import annotations

import heapq
import select
import struct
from typing import Any

from .. import crtp
from .common import CLIENT_IDLE_S, MAX_DATAGRAM, PHYSICS_PERIOD, PORT_NAMES, WARN_KINDS, PacketRefused, PeerEvent


class LinkService:
    """The link: the socket, the packet loop, CRTP's link, console and platform services, and the tables of
    contents. A mixin of :class:`~bt_seek_crazyflie.peer.CrazyfliePeer`: its methods share the peer's state."""

    def serve(self, duration: float | None = None, once: bool = False, idle_exit: float = 2.0) -> None:
        """Serve until :meth:`stop`, ``duration`` seconds, or (``once``) until a client that has flown
        has landed (or crashed) and then sent nothing for ``idle_exit`` real seconds (``duration`` is on the peer's
        clock, which ``cfsim --speed`` makes run faster than real time)."""
        serve_peers([self], duration=duration, once=once, idle_exit=idle_exit)

    def _done(self, now: float, idle_exit: float) -> bool:
        """``--once``: a client has flown, the drone is down and the client has been quiet for ``idle_exit``."""
        return bool(self.take_offs) and (self.world.landed or self.crashed) and self.last_packet_in is not None \
            and now - self.last_packet_in > idle_exit * getattr(self.clock, "rate", 1.0)

    def _next_wake(self, now: float) -> float:
        wake = now + PHYSICS_PERIOD
        for b in self._blocks.values():
            if b.started:
                wake = min(wake, b.next_due)
        if self._out:
            wake = min(wake, self._out[0][0])
        if self._in:
            wake = min(wake, self._in[0][0])
        if self.onboard is not None and self._app_next is not None:
            wake = min(wake, self._app_next)
        return wake

    def step(self, now: float) -> None:
        """Advance the world to ``now``, apply firmware timeouts and faults, and send what is due."""
        self._faults(now)
        if self.dead:
            return
        while self._in and self._in[0][0] <= now:
            _, _, data, addr = heapq.heappop(self._in)
            self.handle(data, addr)
        self._watchdog(now)
        self._fly_plan(now)
        self._fly_position(now)
        if self.onboard is not None:
            self._onboard_step(now)
        if now > self._t_phys:
            self._advance_world(now)
            self._plan_on_the_ground(now)
        self._battery(now)
        for b in self._blocks.values():
            if b.started and now >= b.next_due:
                self._send_block(b, now)
                b.next_due = b.next_due + b.period_ms / 1000.0
                if b.next_due < now:
                    b.next_due = now + b.period_ms / 1000.0
        while self._out and self._out[0][0] <= now:
            _, _, data = heapq.heappop(self._out)
            self._transmit(data)

    def _advance_world(self, t: float) -> None:
        """The world's physics up to ``t``, counting the time in the air."""
        airborne = not self.world.landed
        self.world.advance(t)
        if airborne:
            self.flight_time += t - self._t_phys
        self._t_phys = t

    def _receive(self) -> None:
        for _ in range(256):  # then back to the physics and the log blocks, however fast datagrams come
            try:
                data, addr = self.sock.recvfrom(256)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:  # e.g. an ICMP error from a client that went away
                return
            if self._lossy():
                self.dropped += 1
                continue
            if self.faults.latency_ms:
                if len(self._in) >= 10_000:  # a flood under added latency: bounded like a full radio queue
                    self.dropped += 1
                    continue
                self._order += 1
                heapq.heappush(self._in, (self.clock.now() + self.faults.latency_ms / 1000.0, self._order, data, addr))
            else:
                self.handle(data, addr)

    def _lossy(self) -> bool:
        """Drop this packet? Only once the drone has taken off: cflib's udp driver never resends, so a
        table-of-contents packet lost while connecting stalls the connection for good (a real limit of
        cflib over UDP; over the radio, cflib resends)."""
        return bool(self.faults.loss) and self.first_take_off is not None and self.rng.random() < self.faults.loss

    def _send(self, port: int, channel: int, payload: bytes) -> None:
        if len(payload) > crtp.MAX_PAYLOAD:  # only a malformed request can ask for this: not answered
            raise PacketRefused(f"the answer would be {len(payload)} bytes")
        data = bytes([crtp.header(port, channel)]) + payload
        if self.faults.latency_ms:
            self._order += 1
            heapq.heappush(self._out, (self.clock.now() + self.faults.latency_ms / 1000.0, self._order, data))
        else:
            self._transmit(data)

    def _transmit(self, data: bytes) -> None:
        if self.client is None or self.silent or self.dead:
            return
        if self._lossy():
            self.dropped += 1
            return
        try:
            self.sock.sendto(data, self.client)
            self.packets_out += 1
        except OSError:
            pass

    def event(self, t: float, kind: str, detail: str = "") -> None:
        """Note something that happened (the most recent :data:`KEEP_EVENTS` are kept)."""
        self.events.append(PeerEvent(t, kind, detail))
        self.events_total += 1

    def malformed(self, now: float, kind: str, data: bytes) -> None:
        """Count a packet that is not what the firmware would accept; the first of each kind is an event."""
        n = self.bad_packets.get(kind, 0)
        if n == 0 and len(self.bad_packets) < 256:
            self.event(now, "bad packet", f"{kind}: {data[:40].hex()} (further ones are counted)")
            if self.warn is not None and len(self.bad_packets) < WARN_KINDS:
                name = PORT_NAMES.get(crtp.split_header(data[0])[0], "") if data else ""
                self.warn(f"cfsim: not served: {kind}{f' ({name})' if name else ''}: {data[:16].hex()}"
                          + (" (further ones are counted)" if len(self.bad_packets) < WARN_KINDS - 1 else
                             " (further kinds are only counted: cfsim --out DIR keeps them in peer.json)"))
        if n or len(self.bad_packets) < 256:
            self.bad_packets[kind] = n + 1
        else:
            self.bad_packets["other"] = self.bad_packets.get("other", 0) + 1

    def handle(self, data: bytes, addr: Any) -> None:
        """Take one datagram from ``addr`` (as if it had just arrived), at the clock's time.

        One client at a time: the first address that sends a CRTP packet (not a scan's null probe) is
        the client until it has been silent for :data:`CLIENT_IDLE_S`; packets from other addresses
        are counted and dropped. A packet that cannot be parsed is counted (and logged once per kind),
        never fatal."""
        if not data:
            return
        now = self.clock.now()
        probe = data[0] == 0xFF and len(data) == 1  # null packet: a scan probe or a radio poll
        if self.client != addr:
            idle = self.last_packet_in is None or now - self.last_packet_in > CLIENT_IDLE_S
            if self.client is not None and not idle and self._opens_link(data) and self.world.landed:
                # a new cflib opening its link while the drone is on the ground: the previous client has
                # closed its (cflib's udp:// driver says nothing when it does, and never resends)
                self.event(now, "handover", f"{addr[0]}:{addr[1]} opened a link; {self.client[0]}:{self.client[1]} "
                                          "is no longer served")
                self.client, idle = None, True
            if self.client is not None and not idle:
                self.refused_packets += 1
                if self.refused_packets == 1:
                    self.event(now, "refused", f"{addr[0]}:{addr[1]} while {self.client[0]}:{self.client[1]} "
                                               "is connected (further ones are counted)")
                return
            if probe:
                self._answer_probe(addr)
                return
            self.client = addr
            self.event(now, "client", f"{addr[0]}:{addr[1]}")
        self.packets_in += 1
        self.last_packet_in = now
        if probe:
            self._answer_probe(addr)
            return
        if len(data) > MAX_DATAGRAM:
            self.malformed(now, f"datagram of {len(data)} bytes", data)
            return
        port, channel = crtp.split_header(data[0])
        payload = data[1:]
        handler = self._handlers.get(port)
        if handler is None:
            self.malformed(now, f"port {port}", data)
            return
        try:
            handler(channel, payload, now)
        except PacketRefused as why:
            self.malformed(now, f"port {port} channel {channel}: {why}", data)
        except (IndexError, struct.error, ValueError, UnicodeDecodeError, OverflowError, KeyError):
            self.malformed(now, f"port {port} channel {channel}: cannot parse", data)

    @staticmethod
    def _opens_link(data: bytes) -> bool:
        """Whether a datagram is what cflib sends first when it opens a link: the link-source request (cflib
        asks what is at the other end), or the platform's protocol version request."""
        if len(data) < 2:
            return False
        port, channel = crtp.split_header(data[0])
        return (port == crtp.LINKCTRL and channel == crtp.LINK_SOURCE) or (
            port == crtp.PLATFORM and channel == crtp.PLATFORM_VERSION and data[1] == crtp.VERSION_GET_PROTOCOL)

    def _answer_probe(self, addr: Any) -> None:
        if not (self.silent or self.dead):
            try:
                self.sock.sendto(b"\xff", addr)
            except OSError:
                pass

    def _linkctrl(self, channel: int, payload: bytes, now: float) -> None:
        if channel == crtp.LINK_ECHO:
            self._send(crtp.LINKCTRL, crtp.LINK_ECHO, payload[:crtp.MAX_PAYLOAD])
        elif channel == crtp.LINK_SOURCE:
            self._send(crtp.LINKCTRL, crtp.LINK_SOURCE, crtp.LINK_MAGIC)
            self._console(f"bt-seek cfsim: simulated Crazyflie 2.1, Flow + Multi-ranger + "
                          f"{self.binding.variable.split('.')[0]} decks, seed {self.seed}\n")

    def _console(self, text: str) -> None:
        raw = text.encode()
        for i in range(0, len(raw), crtp.MAX_PAYLOAD):
            self._send(crtp.CONSOLE, 0, raw[i:i + crtp.MAX_PAYLOAD])

    def _platform(self, channel: int, payload: bytes, now: float) -> None:
        if channel == crtp.PLATFORM_VERSION:
            if payload[0] == crtp.VERSION_GET_PROTOCOL:
                self._send(crtp.PLATFORM, crtp.PLATFORM_VERSION, bytes([crtp.VERSION_GET_PROTOCOL,
                                                                       crtp.PROTOCOL_VERSION]))
            elif payload[0] == crtp.VERSION_GET_FIRMWARE:
                self._send(crtp.PLATFORM, crtp.PLATFORM_VERSION, bytes([crtp.VERSION_GET_FIRMWARE]) + b"bt-seek-cfsim")

    def _toc(self, port: int, entries: list[Any], payload: bytes, type_id: Any) -> None:
        cmd = payload[0]
        if cmd == crtp.TOC_INFO_V2:
            self._send(port, 0, struct.pack("<BHIBB", cmd, len(entries), crtp.toc_crc(entries),
                                            crtp.LOG_MAX_BLOCKS, crtp.LOG_MAX_OPS))
        elif cmd == crtp.TOC_ITEM_V2:
            index = payload[1] | (payload[2] << 8)
            if index < len(entries):
                e = entries[index]
                self._send(port, 0, struct.pack("<BHB", cmd, index, type_id(e)) + crtp.toc_name(e.group, e.name))


def serve_peers(peers: list[Any], duration: float | None = None, once: bool = False, idle_exit: float = 2.0) -> None:
    """Serve several peers on one clock (one drone, or a swarm's, ``cfsim --drones N``) in one loop: each steps
    at the same instant, then the loop waits for the first socket with a datagram or the first peer's next
    deadline. Ends when any peer is stopped, every peer has died, at ``duration``, or (``once``) when every peer
    is done."""
    clock = peers[0].clock
    rate = getattr(clock, "rate", 1.0)
    try:
        while not any(p.stopped for p in peers):
            now = clock.now()
            if duration is not None and now >= duration:
                break
            if once and all(p._done(now, idle_exit) for p in peers):
                break
            for p in peers:
                p.step(now)
            live = [p for p in peers if not p.dead]  # a swarm's drone that died leaves the others flying
            if not live:
                break
            wake = min(p._next_wake(now) for p in live)
            timeout = max(0.0, wake - clock.now()) / rate  # in real seconds
            try:
                ready, _, _ = select.select([p.sock for p in live], [], [], timeout)
            except (OSError, ValueError):  # a socket closed under us
                break
            for p in live:
                if p.sock in ready:
                    p._receive()
    finally:
        for p in peers:
            p.close()
