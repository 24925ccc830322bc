"""A radio between drones, as the Crazyflie's peer-to-peer packets are: broadcast, at most 60 bytes, no guarantee.

The firmware's P2P API (``radiolinkSendP2PPacketBroadcast`` and ``p2pRegisterCB`` in
``src/hal/interface/radiolink.h``) sends a packet of at most ``P2P_MAX_DATA_SIZE`` = 60 bytes to every drone on the
channel that hears it, with no acknowledgement and no retry. :class:`Radio` models one episode's channel: each
packet a drone sends reaches each other drone within ``range_m`` after ``latency_s``, unless it is lost (each
receiver apart, with probability ``loss``); a drone that sends more than ``budget_hz`` packets a second has the rest
dropped (a token bucket as deep as one second of its budget). Its draws come from its own stream, a fixed number a
packet, so a run stays a function of its tree, its world config and its seed.

:func:`encode` and :func:`decode` pack the values a behaviour shares (``shares = ("best_signal", ...)``) into a
packet: a version byte, the sender, a count, then per value its key's index and a float32. :func:`packet_size`
says how large a set of shares is before anything flies, so a tree whose shares do not fit is refused at load.

The runner (:class:`bt_seek.Runner`) flies a swarm's radio: each tick, every drone's shares go out in one packet, and
what arrived is each drone's ``team`` perception. Nothing in a single-drone run calls it.
"""

from __future__ import annotations

import math
import struct
from collections import deque
from dataclasses import dataclass

import numpy as np

from .errors import BtSeekError
from .params import Param

#: The most bytes a peer-to-peer packet carries: the firmware's ``P2P_MAX_DATA_SIZE``.
P2P_MAX_PAYLOAD = 60
#: A packet's header: a version byte, the sender, the number of values.
HEADER = struct.Struct("<BBB")
#: One shared value: its key's index in the shares, and the value as a float32 (what the drone keeps).
VALUE = struct.Struct("<Bf")
VERSION = 1
#: The most drones one channel holds (a sender is one byte, and 255 is kept for none).
MAX_DRONES = 255

PARAMS = (
    Param("range_m", float, 20.0, unit="m", min=0.0, max=1000.0,
          description="a packet reaches the drones this close to its sender (Crazyradio 2.4 GHz indoors: tens of m)"),
    Param("loss", float, 0.0, min=0.0, max=1.0, description="the chance a packet is lost, for each receiver apart"),
    Param("latency_s", float, 0.005, unit="s", min=0.0, max=10.0, description="from sending to arrival"),
    Param("budget_hz", float, 20.0, unit="Hz", min=0.1, max=1000.0,
          description="the packets a second a drone may send; over it, they are dropped"),
)


#: The radio's settings, as a scenario's ``radio:`` section declares them (``bt_seek.RADIO_PARAMS``).
RADIO_PARAMS = PARAMS


@dataclass(frozen=True)
class RadioSettings:
    """The channel's settings (a scenario's ``radio:`` section, read by :meth:`parse`)."""

    range_m: float = 20.0
    loss: float = 0.0
    latency_s: float = 0.005
    budget_hz: float = 20.0

    @classmethod
    def parse(cls, section: object) -> RadioSettings:
        """The settings of a :class:`bt_seek.Section`: an unknown key or a bad value is refused at its line, with
        the valid keys or the value's range."""
        from .section import Section

        if section is None:
            return cls()
        if not isinstance(section, Section):
            raise BtSeekError(f"'radio' must be a mapping of {', '.join(p.name for p in PARAMS)}")
        return cls(**section.read(PARAMS))


@dataclass(frozen=True)
class Packet:
    """A packet as a drone receives it: who sent it, when, when it arrived, and its bytes."""

    sender: int
    receiver: int
    sent_t: float
    arrival_t: float
    payload: bytes


#: What became of a packet at one receiver (or at its sender, for ``over_budget``), as ``radio.csv`` records it.
DELIVERED, LOST, OUT_OF_RANGE, OVER_BUDGET = "delivered", "lost", "out_of_range", "over_budget"


class Radio:
    """One episode's channel between ``n`` drones.

    Args:
        settings: range, loss, latency and budget.
        n: the drones on the channel (1 to :data:`MAX_DRONES`).
        rng: the radio's own stream (one uniform per drone per packet sent, whether or not it is heard).
        log_limit: the most outcomes :attr:`log` holds before :meth:`take_log` must empty it; beyond it the oldest
            are dropped and counted in :attr:`log_dropped` (memory stays bounded however long the run).
    """

    def __init__(self, settings: RadioSettings, n: int, rng: np.random.Generator, log_limit: int = 100_000) -> None:
        if not 1 <= n <= MAX_DRONES:
            raise BtSeekError(f"a radio channel holds 1 to {MAX_DRONES} drones, not {n}")
        self.s, self.n, self.rng = settings, n, rng
        self.tokens = np.full(n, max(1.0, settings.budget_hz))
        self.last_t = np.zeros(n)
        self.in_flight: list[tuple[float, int, int, Packet]] = []  # (arrival, order, receiver, packet), sorted
        self._order = 0
        self.log: deque[tuple[float, int, int, str, int]] = deque(maxlen=log_limit)
        self.log_dropped = 0
        self.sent = np.zeros(n, dtype=np.int64)
        self.dropped = np.zeros(n, dtype=np.int64)

    def send(self, t: float, sender: int, payload: bytes, positions: np.ndarray) -> bool:
        """Broadcast ``payload`` from drone ``sender`` at time ``t``; ``positions`` (n x 2) are where the drones are.
        Returns whether it went on air (False: over the sender's budget, and dropped)."""
        if not 0 <= sender < self.n:
            raise BtSeekError(f"no drone {sender} on a channel of {self.n}")
        if len(payload) > P2P_MAX_PAYLOAD:
            raise BtSeekError(f"a packet of {len(payload)} bytes: the peer-to-peer radio carries at most "
                              f"{P2P_MAX_PAYLOAD} (P2P_MAX_DATA_SIZE)")
        s = self.s
        depth = max(1.0, s.budget_hz)
        self.tokens[sender] = min(depth, self.tokens[sender] + (t - self.last_t[sender]) * s.budget_hz)
        self.last_t[sender] = t
        draws = self.rng.random(self.n)  # one a drone, heard or not: the stream does not depend on where they are
        if self.tokens[sender] < 1.0:
            self.dropped[sender] += 1
            self._record(t, sender, sender, OVER_BUDGET, len(payload))
            return False
        self.tokens[sender] -= 1.0
        self.sent[sender] += 1
        pos = np.asarray(positions, dtype=float).reshape(self.n, 2)
        d = np.hypot(pos[:, 0] - pos[sender, 0], pos[:, 1] - pos[sender, 1])
        arrival = t + s.latency_s
        for j in range(self.n):
            if j == sender:
                continue
            if not d[j] <= s.range_m:
                self._record(t, sender, j, OUT_OF_RANGE, len(payload))
            elif draws[j] < s.loss:
                self._record(t, sender, j, LOST, len(payload))
            else:
                self._order += 1
                self.in_flight.append((arrival, self._order, j, Packet(sender, j, t, arrival, bytes(payload))))
                self._record(t, sender, j, DELIVERED, len(payload))
        self.in_flight.sort(key=lambda item: (item[0], item[1]))
        return True

    def receive(self, t: float) -> list[Packet]:
        """The packets that have arrived by time ``t`` (each once), in order of arrival and of sending."""
        k = 0
        while k < len(self.in_flight) and self.in_flight[k][0] <= t:
            k += 1
        due, self.in_flight = self.in_flight[:k], self.in_flight[k:]
        return [p for _, _, _, p in due]

    def _record(self, t: float, sender: int, receiver: int, outcome: str, size: int) -> None:
        if len(self.log) == self.log.maxlen:
            self.log_dropped += 1
        self.log.append((t, sender, receiver, outcome, size))

    def take_log(self) -> list[tuple[float, int, int, str, int]]:
        """The outcomes recorded since the last call, oldest first: (sent_t, sender, receiver, outcome, bytes)."""
        out = list(self.log)
        self.log.clear()
        return out


#: The most drones whose packets a behaviour reads (``SeekBehaviour.heard``, ``for k in range(TEAM_MAX)``): the C's
#: team arrays hold this many (``BT_SEEK_TEAM_MAX``). A drone numbered this or above still flies and hears; no tree
#: hears it.
TEAM_MAX = 16


def tree_shares(nodes: object) -> tuple[str, ...]:
    """The keys a tree's behaviours share (``shares``), in the order its packets number them: leaf by leaf, left to
    right, each key once. ``nodes``: the tree's nodes in any order in which its leaves come left to right
    (``root.iterate()``, or a compiled program's nodes' sources)."""
    out: list[str] = []
    for node in nodes:  # type: ignore[attr-defined]
        for key in getattr(type(node), "shares", ()):
            if key not in out:
                out.append(key)
    return tuple(out)


def packet_size(shares: tuple[str, ...] | list[str]) -> int:
    """The bytes a packet of these shared values takes."""
    return HEADER.size + VALUE.size * len(shares)


def check_shares(shares: tuple[str, ...] | list[str], where: str = "shares") -> None:
    """Refuse a set of shared values that cannot fly: more than a packet holds, a repeated or empty name."""
    if len(set(shares)) != len(shares):
        raise BtSeekError(f"{where}: a value shared twice ({', '.join(sorted(k for k in shares if shares.count(k) > 1))})")
    if any(not isinstance(k, str) or not k for k in shares):
        raise BtSeekError(f"{where}: each shared value is a blackboard key's name")
    size = packet_size(shares)
    if size > P2P_MAX_PAYLOAD:
        most = (P2P_MAX_PAYLOAD - HEADER.size) // VALUE.size
        raise BtSeekError(f"{where}: {len(shares)} values make a packet of {size} bytes, over the radio's "
                          f"{P2P_MAX_PAYLOAD} (at most {most} values a packet)")


def encode(sender: int, shares: tuple[str, ...] | list[str], values: dict[str, float | None]) -> bytes:
    """A packet of drone ``sender``'s shared values (those not None and finite; a float32 each)."""
    items = [(i, float(values[k])) for i, k in enumerate(shares)
             if values.get(k) is not None and math.isfinite(float(values[k]))]
    out = HEADER.pack(VERSION, sender, len(items)) + b"".join(VALUE.pack(i, v) for i, v in items)
    if len(out) > P2P_MAX_PAYLOAD:
        raise BtSeekError(f"a packet of {len(out)} bytes, over the radio's {P2P_MAX_PAYLOAD}")
    return out


def decode(payload: bytes, shares: tuple[str, ...] | list[str]) -> tuple[int, dict[str, float]] | None:
    """The sender and the values of a packet, or None for one that is not a well-formed packet of these shares
    (another version, a short or long packet, an index out of range, a value that is not finite)."""
    if len(payload) < HEADER.size or len(payload) > P2P_MAX_PAYLOAD:
        return None
    version, sender, count = HEADER.unpack_from(payload)
    if version != VERSION or len(payload) != HEADER.size + count * VALUE.size:
        return None
    values: dict[str, float] = {}
    for k in range(count):
        i, v = VALUE.unpack_from(payload, HEADER.size + k * VALUE.size)
        if i >= len(shares) or not math.isfinite(v) or shares[i] in values:
            return None
        values[shares[i]] = v
    return sender, values
