"""The memory service (CRTP port 4): the deck memory cflib reads to find the decks."""

from __future__ import annotations

import struct

from .. import crtp, memory
from .common import PacketRefused


class MemoryService:
    """The memory service (CRTP port 4): the deck memory cflib reads to find the decks. A mixin of
    :class:`~bt_seek_crazyflie.peer.CrazyfliePeer`: its methods share the peer's state."""

    def _make_deck_memory(self) -> memory.DeckMemory:
        what = {"deck.bcFlow2": "position, heading and height (stateEstimate, kalman, range.zrange)",
                "deck.bcMultiranger": "five range beams (range.front, back, left, right, up)"}
        rate = f"{self.sensor_rate_hz:g} Hz"
        return memory.DeckMemory({
            name.split(".", 1)[1]: f"bt-seek cfsim simulates {what.get(name, f'{self.binding.variable} at {rate}')}"
            .encode() for name in self.decks if name not in self.faults.missing_decks})

    def _mem(self, channel: int, payload: bytes, now: float) -> None:
        """The memory port: one memory, the deck memory (see :mod:`.memory`); its reads, and refused writes."""
        mem = self._deck_memory
        if channel == crtp.MEM_INFO:
            if payload[0] == crtp.MEM_INFO_NUMBER:
                self._send(crtp.MEM, crtp.MEM_INFO, bytes([crtp.MEM_INFO_NUMBER, 1]))
            elif payload[0] == crtp.MEM_INFO_DETAILS:
                if payload[1] != 0:
                    raise PacketRefused(f"details of memory {payload[1]} (there is one, id 0)")
                self._send(crtp.MEM, crtp.MEM_INFO, bytes([crtp.MEM_INFO_DETAILS, 0, memory.TYPE_DECK_MEMORY])
                           + struct.pack("<I", mem.size) + bytes(8))
            else:
                raise PacketRefused(f"memory info command {payload[0]}")
        elif channel == crtp.MEM_READ:
            mem_id, address, length = struct.unpack("<BIB", payload[:6])
            data = mem.read(address, length) if mem_id == 0 else None
            status = memory.STATUS_OK if data is not None else memory.STATUS_EIO
            self._send(crtp.MEM, crtp.MEM_READ, bytes([mem_id]) + struct.pack("<IB", address, status) + (data or b""))
        elif channel == crtp.MEM_WRITE:
            mem_id, address = struct.unpack("<BI", payload[:5])
            self._send(crtp.MEM, crtp.MEM_WRITE, bytes([mem_id]) + struct.pack("<IB", address, memory.STATUS_EIO))
            raise PacketRefused("a memory write (the simulated decks' memories are read-only)")
        else:
            raise PacketRefused(f"memory channel {channel}")
