"""The parameter service (CRTP port 2): the parameter table, reads and writes (each within the
firmware's own range), and the state estimate the parameters reset."""

from __future__ import annotations

import math
import struct

from .. import crtp
from .common import (HOVER_THRUST, PID_DEFAULTS, POSITION_CONTROLLER, VARIANCE_RESET, VARIANCE_SETTLED, VARIANCE_TAU_S,
                     PacketRefused, param_limits)


class ParamService:
    """The parameter service (CRTP port 2): the parameter table, reads and writes (each within the firmware's own
    range), and the state estimate the parameters reset. A mixin of
    :class:`~bt_seek_crazyflie.peer.CrazyfliePeer`: its methods share the peer's state."""

    def _make_param_table(self) -> list[crtp.ParamVar]:
        p = [crtp.ParamVar(*d.split(".", 1), "uint8_t", 0 if d in self.faults.missing_decks else 1, read_only=True)
             for d in self.decks]
        p += [
            crtp.ParamVar("kalman", "resetEstimation", "uint8_t", 0, on_write=self._on_reset_estimation),
            crtp.ParamVar("stabilizer", "estimator", "uint8_t", 2),
            crtp.ParamVar("stabilizer", "controller", "uint8_t", 1),
            crtp.ParamVar("commander", "enHighLevel", "uint8_t", 0),
            crtp.ParamVar("motorPowerSet", "enable", "uint8_t", 0),
            crtp.ParamVar("cfsim", "seed", "uint32_t", self.seed & 0xFFFFFFFF, read_only=True),
            # the CPU group (platform.c): flash size in kB and the unique id, read-only
            crtp.ParamVar("cpu", "flash", "uint16_t", 1024, read_only=True),
            *(crtp.ParamVar("cpu", f"id{i}", "uint32_t", (self.seed * 2654435761 + i) & 0xFFFFFFFF, read_only=True)
              for i in range(3)),
        ]
        # the attitude and rate PID gains (attitude_pid_controller.c), at the firmware's defaults; the
        # simulated drone's response does not depend on them
        for group, gains in PID_DEFAULTS.items():
            p += [crtp.ParamVar(group, f"{axis}_{k}", "float", value)
                  for axis, row in gains.items() for k, value in zip(("kp", "ki", "kd", "kff"), row)]
        for group, entries in POSITION_CONTROLLER.items():
            p += [crtp.ParamVar(group, name, ctype, value) for name, (ctype, value) in entries.items()]
        # the high-level commander's (crtp_commander_high_level.c): default take-off and landing speeds, and the
        # group mask that set_group_mask sets too; the Flow deck's switch for the estimator
        p += [crtp.ParamVar("hlCommander", "vtoff", "float", 0.5), crtp.ParamVar("hlCommander", "vland", "float", 0.5),
              crtp.ParamVar("hlCommander", "groupmask", "uint8_t", 0),
              crtp.ParamVar("motion", "disable", "uint8_t", 0),
              # the LED ring's bit mask (led.c): which LEDs a client forces on; a swarm's light check sets it
              crtp.ParamVar("led", "bitmask", "uint8_t", 0)]
        for var in p:
            var.limits = param_limits(var.full)
        return p

    def _thrust(self) -> float:
        return 0.0 if self.world.landed or self.crashed else HOVER_THRUST

    def param(self, name: str) -> float:
        """The current value of the parameter ``group.name`` (as a client last set it)."""
        return self._param_by_name[name].value

    def _variance(self) -> float:
        """A position variance of the estimator: large after a reset, settled within about 1.5 s."""
        return VARIANCE_SETTLED + VARIANCE_RESET * math.exp(-(self.clock.now() - self._reset_at) / VARIANCE_TAU_S)

    def _on_reset_estimation(self, value: float) -> None:
        if value:
            self._reset_at = self.clock.now()
            self._reset_origin()
            self.event(self.clock.now(), "estimator reset")

    def _reset_origin(self) -> None:
        truth = self.world.ground_truth()
        if truth is not None:
            self._origin = (truth.x, truth.y, truth.yaw)
        else:
            p = self.world.pose()
            self._origin = (p.x, p.y, p.yaw)

    def _estimate(self) -> tuple[float, float, float, float]:
        """The flow deck's estimate: position and heading from where the estimator was last reset."""
        p = self.world.pose()
        x0, y0, yaw0 = self._origin
        c, s = math.cos(-yaw0), math.sin(-yaw0)
        dx, dy = p.x - x0, p.y - y0
        yaw = math.degrees(math.atan2(math.sin(p.yaw - yaw0), math.cos(p.yaw - yaw0)))
        return (c * dx - s * dy, s * dx + c * dy, p.z, yaw)

    def _param(self, channel: int, payload: bytes, now: float) -> None:
        if channel == crtp.PARAM_TOC:
            self._toc(crtp.PARAM, self._params, payload,
                      lambda e: crtp.PARAM_TYPES[e.ctype][0] | (crtp.PARAM_READ_ONLY if e.read_only else 0))
            return
        if channel == crtp.PARAM_MISC:
            if payload[0] == crtp.MISC_SETBYNAME:
                parts = payload[1:].split(b"\x00", 2)
                if len(parts) != 3:
                    raise PacketRefused("set-by-name without group and name")
                group, name, rest = parts
                target = next((p for p in self._params if p.group == group.decode("ascii")
                               and p.name == name.decode("ascii")), None)
                err = crtp.ENOENT if target is None else (crtp.EEXIST if target.read_only else 0)
                if target is not None and not target.read_only:
                    fmt = crtp.PARAM_TYPES[target.ctype][1]
                    if len(rest) < 1 + struct.calcsize(fmt):
                        raise PacketRefused(f"set-by-name {target.full} without its value")
                    if not self._write_param(target, struct.unpack(fmt, rest[1:1 + struct.calcsize(fmt)])[0]):
                        err = crtp.EINVAL
                self._send(crtp.PARAM, crtp.PARAM_MISC, payload[:1] + group + b"\x00" + name + b"\x00" + bytes([err]))
            return
        index = payload[0] | (payload[1] << 8)
        if index >= len(self._params):
            if channel == crtp.PARAM_READ:
                self._send(crtp.PARAM, crtp.PARAM_READ, payload[:2] + bytes([crtp.ENOENT]))
            return
        p = self._params[index]
        fmt = crtp.PARAM_TYPES[p.ctype][1]
        if channel == crtp.PARAM_READ:
            self._send(crtp.PARAM, crtp.PARAM_READ, payload[:2] + b"\x00" + crtp.pack_value(fmt, p.value))
        elif channel == crtp.PARAM_WRITE:
            if len(payload) < 2 + struct.calcsize(fmt):
                raise PacketRefused(f"write of {p.full} without its value")
            if not p.read_only:
                self._write_param(p, struct.unpack(fmt, payload[2:2 + struct.calcsize(fmt)])[0])
            self._send(crtp.PARAM, crtp.PARAM_WRITE, payload[:2] + crtp.pack_value(fmt, p.value))  # the value it holds

    def _write_param(self, p: crtp.ParamVar, value: float) -> bool:
        """Set ``p`` to ``value`` if it is a finite number within the parameter's range; else keep it (an event
        says so) and return False. Either way the write is answered, with the value the parameter holds."""
        if (isinstance(value, float) and not math.isfinite(value)) or (
                p.limits is not None and not p.limits[0] <= value <= p.limits[1]):
            span = f"{p.limits[0]:g}..{p.limits[1]:g}" if p.limits is not None else "finite numbers"
            self.event(self.clock.now(), "param refused", f"{p.full}={value:g} (its range: {span})")
            return False
        p.value = value
        self.event(self.clock.now(), "param", f"{p.full}={value}")
        if p.on_write is not None:
            p.on_write(value)
        return True
