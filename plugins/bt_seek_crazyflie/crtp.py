"""The parts of CRTP (the Crazyflie's packet protocol) that the simulated peer serves.

One CRTP packet is a header byte (port in the high nibble, channel in the low two
bits, bits 2-3 set) and up to 30 bytes of payload; over cflib's ``udp://`` driver
each datagram carries exactly one packet. The numbers below are the firmware's
and cflib's (``cflib.crtp.crtpstack``, ``cflib.crazyflie.*``); this module only
names them.
"""

from __future__ import annotations

import math
import struct
import zlib
from dataclasses import dataclass, field
from typing import Any, Callable

MAX_PAYLOAD = 30

# ports
CONSOLE, PARAM, COMMANDER, MEM, LOGGING, LOCALIZATION, COMMANDER_GENERIC = 0x0, 0x2, 0x3, 0x4, 0x5, 0x6, 0x7
SETPOINT_HL, SUPERVISOR, PLATFORM, LINKCTRL = 0x8, 0x9, 0xD, 0xF

# table-of-contents commands (log and param ports, channel 0)
TOC_ITEM_V2, TOC_INFO_V2 = 2, 3

# log port, settings channel 1
LOG_CREATE, LOG_APPEND, LOG_DELETE, LOG_START, LOG_STOP, LOG_RESET, LOG_CREATE_V2, LOG_APPEND_V2 = range(8)
LOG_MAX_BLOCKS = 16
LOG_MAX_OPS = 128
LOG_MAX_DATA = 26  # payload after block id and 3-byte timestamp

# param port channels
PARAM_TOC, PARAM_READ, PARAM_WRITE, PARAM_MISC = 0, 1, 2, 3
MISC_SETBYNAME = 0

# commander generic, channel 0 setpoint types
SP_STOP, SP_POSITION, SP_VELOCITY_WORLD, SP_ZDISTANCE, SP_HOVER = 0, 7, 8, 9, 10
META_NOTIFY_SETPOINT_STOP = 0

# supervisor
SUP_INFO, SUP_COMMAND = 0, 1
SUP_GET_STATE = 0x0C
SUP_ARM, SUP_RECOVER, SUP_EMERGENCY_STOP = 0x01, 0x02, 0x03
(BIT_CAN_BE_ARMED, BIT_IS_ARMED, BIT_AUTO_ARMED, BIT_CAN_FLY, BIT_IS_FLYING, BIT_IS_TUMBLED, BIT_IS_LOCKED,
 BIT_IS_CRASHED, BIT_HL_CONTROL_ACTIVE, BIT_HL_TRAJ_FINISHED, BIT_HL_CONTROL_DISABLED) = range(11)

# platform and link control
PLATFORM_COMMAND, PLATFORM_VERSION = 0, 1
VERSION_GET_PROTOCOL, VERSION_GET_FIRMWARE = 0, 1
LINK_ECHO, LINK_SOURCE, LINK_SINK = 0, 1, 2
LINK_MAGIC = b"Bitcraze Crazyflie"
PROTOCOL_VERSION = 12  # the supervisor port exists from 12; the TOCs are v2 from 4

# memory
MEM_INFO, MEM_READ, MEM_WRITE = 0, 1, 2  # channels
MEM_INFO_NUMBER, MEM_INFO_DETAILS = 1, 2

# errno values the firmware answers with
ENOENT, ENOEXEC, ENOMEM, E2BIG, EEXIST, EINVAL = 2, 8, 12, 7, 17, 22

#: log variable types: C name -> (type id, struct format)
LOG_TYPES: dict[str, tuple[int, str]] = {
    "uint8_t": (1, "<B"), "uint16_t": (2, "<H"), "uint32_t": (3, "<L"), "int8_t": (4, "<b"),
    "int16_t": (5, "<h"), "int32_t": (6, "<i"), "float": (7, "<f"), "FP16": (8, "<e"),
}
LOG_TYPE_BY_ID = {tid: (name, fmt) for name, (tid, fmt) in LOG_TYPES.items()}
#: param types: C name -> (type id, struct format)
PARAM_TYPES: dict[str, tuple[int, str]] = {
    "int8_t": (0x00, "<b"), "int16_t": (0x01, "<h"), "int32_t": (0x02, "<i"), "float": (0x06, "<f"),
    "uint8_t": (0x08, "<B"), "uint16_t": (0x09, "<H"), "uint32_t": (0x0A, "<L"),
}
PARAM_READ_ONLY = 0x40


def header(port: int, channel: int) -> int:
    """The CRTP header byte of ``port`` and ``channel`` (the link bits set as cflib sends them)."""
    return ((port & 0x0F) << 4) | 0x0C | (channel & 0x03)


def split_header(h: int) -> tuple[int, int]:
    """(port, channel) of a CRTP header byte."""
    return (h >> 4) & 0x0F, h & 0x03


def pack_value(fmt: str, value: float) -> bytes:
    """``value`` in a C type: integers are rounded and clamped; NaN becomes the type's minimum."""
    if fmt in ("<f", "<e", "<d"):
        return struct.pack(fmt, float(value))
    size = struct.calcsize(fmt)
    signed = fmt[1].islower()
    lo, hi = (-(1 << (8 * size - 1)), (1 << (8 * size - 1)) - 1) if signed else (0, (1 << (8 * size)) - 1)
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return struct.pack(fmt, lo)
    return struct.pack(fmt, max(lo, min(hi, int(round(value)))))


@dataclass
class LogVar:
    """One entry of the log table: a name, a C type and where its value comes from."""

    group: str
    name: str
    ctype: str
    read: Callable[[], float]

    @property
    def full(self) -> str:
        """The variable's complete name, ``group.name``."""
        return f"{self.group}.{self.name}"


@dataclass
class ParamVar:
    """One entry of the parameter table."""

    group: str
    name: str
    ctype: str
    value: float
    read_only: bool = False
    on_write: Callable[[float], None] | None = None
    #: the values a write may set (inclusive); a write outside is refused and the value kept. ``None``: the
    #: C type's own range
    limits: tuple[float, float] | None = None

    @property
    def full(self) -> str:
        """The variable's complete name, ``group.name``."""
        return f"{self.group}.{self.name}"


def toc_crc(entries: list[Any]) -> int:
    """A checksum over names and types: cflib caches a TOC by it, so it must change when the table does."""
    text = ";".join(f"{e.group}.{e.name}:{e.ctype}" for e in entries)
    return zlib.crc32(text.encode()) & 0xFFFFFFFF


def toc_name(group: str, name: str) -> bytes:
    """A TOC entry's name as the firmware sends it: group and name, each NUL-terminated."""
    return group.encode("ascii") + b"\x00" + name.encode("ascii") + b"\x00"


@dataclass
class LogBlock:
    """A log block a client created: (fetch type id, variable) pairs, and its period once started."""

    ident: int
    items: list[tuple[int, LogVar]] = field(default_factory=list)
    period_ms: int = 0
    started: bool = False
    next_due: float = 0.0


def block_size(items: list[tuple[int, LogVar]]) -> int:
    """Bytes of log data a block's (fetch type id, variable) items take in one packet."""
    return sum(struct.calcsize(LOG_TYPE_BY_ID[t][1]) for t, _ in items)
