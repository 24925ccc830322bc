"""The log service (CRTP port 5): the log table of contents, log blocks and their periods."""

from __future__ import annotations

import math

from bt_seek import RANGE_DIRECTIONS

from .. import crtp
from .common import EMPTY_VBAT, FULL_VBAT, HOVER_THRUST, RANGE_NONE_MM


class LogService:
    """The log service (CRTP port 5): the log table of contents, log blocks and their periods. A mixin of
    :class:`~bt_seek_crazyflie.peer.CrazyfliePeer`: its methods share the peer's state."""

    def _make_log_table(self) -> list[crtp.LogVar]:
        w = self.world

        def est(i: int):
            return lambda: self._estimate()[i]

        def rng(d: str):
            def read() -> float:
                r = w.ranges().get(d)
                return RANGE_NONE_MM if r is None else min(r * 1000.0, 65535)
            return read

        def signal() -> float:
            s = w.signal()
            if s is None:
                return math.nan
            return s.value / self.binding.scale

        v = [
            crtp.LogVar("stateEstimate", "x", "float", est(0)),
            crtp.LogVar("stateEstimate", "y", "float", est(1)),
            crtp.LogVar("stateEstimate", "z", "float", est(2)),
            crtp.LogVar("stateEstimate", "yaw", "float", est(3)),
            crtp.LogVar("stabilizer", "roll", "float", lambda: 0.0),
            crtp.LogVar("stabilizer", "pitch", "float", lambda: 0.0),
            crtp.LogVar("stabilizer", "yaw", "float", est(3)),
            crtp.LogVar("pm", "vbat", "float", lambda: self.vbat),
            crtp.LogVar("pm", "batteryLevel", "uint8_t",
                        lambda: 100 * (self.vbat - EMPTY_VBAT) / (FULL_VBAT - EMPTY_VBAT)),
            crtp.LogVar("pm", "state", "int8_t", lambda: 3 if self.vbat < 3.2 else 0),
            *(crtp.LogVar("range", d, "uint16_t", rng(d)) for d in RANGE_DIRECTIONS),
            crtp.LogVar("range", "zrange", "uint16_t", lambda: self.world.pose().z * 1000.0),
            crtp.LogVar("supervisor", "info", "uint16_t", lambda: self.supervisor_bits()),
            crtp.LogVar("stabilizer", "thrust", "float", lambda: 0.0 if self.world.landed else HOVER_THRUST),
            crtp.LogVar("stateEstimate", "roll", "float", lambda: 0.0),  # the simulated drone flies level
            crtp.LogVar("stateEstimate", "pitch", "float", lambda: 0.0),
            # the motors' PWM (motors.c): the hover thrust on each while flying
            *(crtp.LogVar("motor", f"m{i}", "uint16_t", self._thrust) for i in range(1, 5)),
            # the PID controller's commands (controller_pid.c): level flight at the hover thrust
            crtp.LogVar("controller", "cmd_thrust", "float", self._thrust),
            *(crtp.LogVar("controller", n, "float", lambda: 0.0)
              for n in ("cmd_roll", "cmd_pitch", "cmd_yaw", "r_roll", "r_pitch", "r_yaw", "roll", "pitch")),
            crtp.LogVar("controller", "accelz", "float", lambda: 1.0),
            crtp.LogVar("controller", "actuatorThrust", "float", self._thrust),
            crtp.LogVar("controller", "yaw", "float", est(3)),
            # the Flow deck's sensor (flowdeck_v1v2.c): motion seen while airborne; the raw flow is not simulated
            crtp.LogVar("motion", "motion", "uint8_t", lambda: 0 if self.world.landed else 0xB0),
            crtp.LogVar("motion", "deltaX", "int16_t", lambda: 0.0),
            crtp.LogVar("motion", "deltaY", "int16_t", lambda: 0.0),
            crtp.LogVar("motion", "shutter", "uint16_t", lambda: 1000.0),
            crtp.LogVar("motion", "squal", "uint8_t", lambda: 0 if self.world.landed else 100),
            crtp.LogVar("motion", "outlierCount", "uint8_t", lambda: 0.0),
            crtp.LogVar("motion", "std", "float", lambda: 2.0),
            # the Kalman estimator's group (estimator_kalman.c): the state is the estimate above; the
            # variances fall after a reset as the Flow deck's do, so cflib's reset_estimator() returns
            crtp.LogVar("kalman", "stateX", "float", est(0)),
            crtp.LogVar("kalman", "stateY", "float", est(1)),
            crtp.LogVar("kalman", "stateZ", "float", est(2)),
            *(crtp.LogVar("kalman", f"var{v}", "float", self._variance) for v in ("X", "Y", "Z", "PX", "PY", "PZ")),
            crtp.LogVar("kalman", "q0", "float", lambda: math.cos(math.radians(self._estimate()[3]) / 2)),
            crtp.LogVar("kalman", "q3", "float", lambda: math.sin(math.radians(self._estimate()[3]) / 2)),
        ]
        group, name = self.binding.variable.split(".", 1)
        v.append(crtp.LogVar(group, name, self.binding.ctype, signal))
        return v

    def _logging(self, channel: int, payload: bytes, now: float) -> None:
        if channel == 0:
            self._toc(crtp.LOGGING, self._log_vars, payload, lambda e: crtp.LOG_TYPES[e.ctype][0])
            return
        if channel != 1:
            return
        cmd = payload[0]
        if cmd == crtp.LOG_RESET:
            self._blocks.clear()
            self._send(crtp.LOGGING, 1, bytes([cmd, 0, 0]))
            return
        ident = payload[1]
        block = self._blocks.get(ident)
        if cmd == crtp.LOG_CREATE_V2:
            err = (crtp.EEXIST if block is not None else crtp.ENOMEM if len(self._blocks) >= crtp.LOG_MAX_BLOCKS
                   else self._add_to_block(crtp.LogBlock(ident), payload[2:]))
        elif cmd in (crtp.LOG_APPEND_V2, crtp.LOG_START, crtp.LOG_STOP, crtp.LOG_DELETE) and block is None:
            err = crtp.ENOENT
        elif cmd == crtp.LOG_APPEND_V2:
            err = self._add_to_block(block, payload[2:])
        elif cmd == crtp.LOG_START:
            block.period_ms, block.started, block.next_due = max(1, payload[2]) * 10, True, now
            err = 0
        elif cmd == crtp.LOG_STOP:
            block.started = False
            err = 0
        elif cmd == crtp.LOG_DELETE:
            del self._blocks[ident]
            err = 0
        else:  # the v1 commands (255-entry tables) are not served: this peer speaks protocol 12
            err = crtp.ENOEXEC
        self._send(crtp.LOGGING, 1, bytes([cmd, ident, err]))

    def _add_to_block(self, block: crtp.LogBlock, body: bytes) -> int:
        """Append (type, variable id) triples to ``block``; the firmware's errno, 0 when it fits."""
        items = list(block.items)
        for i in range(0, len(body) - 2, 3):
            fetch, var_id = body[i] & 0x0F, body[i + 1] | (body[i + 2] << 8)
            if var_id >= len(self._log_vars) or fetch not in crtp.LOG_TYPE_BY_ID:
                return crtp.ENOENT
            items.append((fetch, self._log_vars[var_id]))
        if crtp.block_size(items) > crtp.LOG_MAX_DATA:
            return crtp.E2BIG
        block.items = items
        self._blocks[block.ident] = block
        return 0

    def _send_block(self, block: crtp.LogBlock, now: float) -> None:
        if self._sensor_stalled and any(v.full == self.binding.variable for _, v in block.items):
            return
        ms = int(now * 1000) & 0xFFFFFF
        body = bytearray([block.ident, ms & 0xFF, (ms >> 8) & 0xFF, (ms >> 16) & 0xFF])
        for fetch, var in block.items:
            body += crtp.pack_value(crtp.LOG_TYPE_BY_ID[fetch][1], var.read())
        self._send(crtp.LOGGING, 2, bytes(body))
