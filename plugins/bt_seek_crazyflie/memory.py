"""The Crazyflie's memory subsystem (CRTP port 4) as cfsim serves it: one deck memory listing the decks.

The firmware lists its memories on the info channel (how many; then each one's id, type and size)
and serves reads and writes of each by address. cfsim has one: the deck memory (type 0x19,
deck_memory.c), whose info section (version 3, then a 32-byte record per deck memory: flags, the
required firmware's hash and length, the base address and the deck's name) lists the Flow deck,
the Multiranger and the sensor deck. Each deck's memory holds a short text saying what cfsim
simulates for it; it can be read, not written (a write is refused with an error status, as a deck
without a writable memory refuses it).
"""

from __future__ import annotations

import struct

TYPE_DECK_MEMORY = 0x19
VERSION = 3
MAX_DECK_MEMORIES = 8  # 4 decks, 2 memories each: the info section's fixed size
INFO_SIZE = 1 + MAX_DECK_MEMORIES * 0x20
DECK_BASE = 0x10000000  # deck i's memory starts at (i + 1) * DECK_BASE
IS_VALID, IS_STARTED, SUPPORTS_READ = 1, 2, 4
MAX_READ = 24  # bytes per read reply (cflib asks for at most this much)
STATUS_OK, STATUS_EIO = 0, 5


class DeckMemory:
    """The deck memory of a drone with ``decks`` (names as the deck parameters: ``bcFlow2``, ...), each with
    ``contents`` (its bytes)."""

    def __init__(self, decks: dict[str, bytes]) -> None:
        if len(decks) > MAX_DECK_MEMORIES:
            raise ValueError(f"at most {MAX_DECK_MEMORIES} deck memories")
        self.decks = dict(decks)
        info = bytearray([VERSION])
        for i, name in enumerate(self.decks):
            info += struct.pack("<BBLLL18s", IS_VALID | IS_STARTED | SUPPORTS_READ, 0, 0, 0, (i + 1) * DECK_BASE,
                                name.encode()[:17])
        info += bytes(INFO_SIZE - len(info))
        self.info = bytes(info)
        self.size = (len(self.decks) + 1) * DECK_BASE

    def read(self, address: int, length: int) -> bytes | None:
        """``length`` bytes from ``address`` (the info section, or a deck's memory); None if out of range."""
        if not 0 < length <= MAX_READ:
            return None
        if address + length <= INFO_SIZE:
            return self.info[address:address + length]
        index, offset = divmod(address, DECK_BASE)
        names = list(self.decks)
        if not 1 <= index <= len(names):
            return None
        data = self.decks[names[index - 1]]
        if offset + length > len(data):
            return None
        return data[offset:offset + length]
