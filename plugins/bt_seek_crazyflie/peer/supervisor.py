"""The supervisor (CRTP port 9), the firmware's watchdog, the battery, the injected faults and
crashes."""

from __future__ import annotations

import struct

from .. import crtp
from .common import EMPTY_VBAT, FULL_VBAT, SETPOINT_CUT_S, SETPOINT_LEVEL_S


class SupervisorService:
    """The supervisor (CRTP port 9), the firmware's watchdog, the battery, the injected faults and crashes. A mixin
    of :class:`~bt_seek_crazyflie.peer.CrazyfliePeer`: its methods share the peer's state."""

    def supervisor_bits(self) -> int:
        """The supervisor's state bitfield as the firmware reports it (supervisor.c's info field): can be armed
        (pre-flight checks passed, not armed), armed, auto arming, can fly, flying, locked and crashed, and the
        high-level commander's three bits (in control, its path finished, disabled by low-level setpoints)."""
        flying = not self.world.landed and not self.crashed
        bits = 0 if self.require_arming else 1 << crtp.BIT_AUTO_ARMED
        if self.armed:
            bits |= 1 << crtp.BIT_IS_ARMED
        elif not self.crashed:
            bits |= 1 << crtp.BIT_CAN_BE_ARMED
        if self.armed and not self.crashed:
            bits |= 1 << crtp.BIT_CAN_FLY
        if flying:
            bits |= 1 << crtp.BIT_IS_FLYING
        if self.crashed:
            bits |= (1 << crtp.BIT_IS_CRASHED) | (1 << crtp.BIT_IS_LOCKED)
        now = self.clock.now()
        if self._plan is not None and flying:
            bits |= 1 << crtp.BIT_HL_CONTROL_ACTIVE
        if self._plan is None or self._plan.finished(now):
            bits |= 1 << crtp.BIT_HL_TRAJ_FINISHED
        if self._low_level_active(now):
            bits |= 1 << crtp.BIT_HL_CONTROL_DISABLED
        return bits

    def _supervisor(self, channel: int, payload: bytes, now: float) -> None:
        cmd = payload[0]
        if channel == crtp.SUP_INFO and cmd == crtp.SUP_GET_STATE:
            self._send(crtp.SUPERVISOR, crtp.SUP_INFO, bytes([0x80 | cmd]) + struct.pack("<H", self.supervisor_bits()))
        elif channel == crtp.SUP_COMMAND:
            if cmd == crtp.SUP_ARM:
                self._arm(bool(payload[1]), now)
                self._send(crtp.SUPERVISOR, crtp.SUP_COMMAND, bytes([0x80 | cmd, 1, int(self.armed)]))
            elif cmd == crtp.SUP_RECOVER:
                ok = self.crashed and self.world.landed
                if ok:
                    self.crashed = False
                    self.event(now, "recovered")
                self._send(crtp.SUPERVISOR, crtp.SUP_COMMAND, bytes([0x80 | cmd, 1, int(not self.crashed)]))
            elif cmd == crtp.SUP_EMERGENCY_STOP:
                if not self.world.landed:
                    self._crash(now, "emergency stop")

    def _arm(self, arm: bool, now: float) -> None:
        """An arming request, as the supervisor takes it: with auto arming a disarmed drone arms itself again at
        once; disarming in the air stops the motors."""
        if arm == self.armed or self.crashed:
            return
        if not arm and not self.world.landed:
            self._plan = None
            self._motors_off(now)
        self.armed = arm or not self.require_arming
        self.event(now, "supervisor", ("armed" if arm else "disarmed")
                   + ("" if self.armed == arm else "; auto arming armed it again"))

    def _faults(self, now: float) -> None:
        f = self.faults
        if self.first_take_off is None:
            return
        since = now - self.first_take_off
        if f.silent_after is not None and since >= f.silent_after and not self.silent:
            self.silent = True
            self.event(now, "fault", "silent")
        if f.die_after is not None and since >= f.die_after and not self.dead:
            self.event(now, "fault", "died")
            self.dead = True
            self.sock.close()
        if f.low_battery_after is not None and since >= f.low_battery_after and not self._battery_failed:
            self._battery_failed = True
            self.event(now, "fault", "battery low")
        if f.sensor_stall_after is not None and since >= f.sensor_stall_after and not self._sensor_stalled:
            self._sensor_stalled = True
            self.event(now, "fault", "sensor deck stalled")

    def _battery(self, now: float) -> None:
        drain = (FULL_VBAT - EMPTY_VBAT) * self.flight_time / self.battery_life
        sag = 0.1 if not self.world.landed else 0.0  # voltage under load
        self.vbat = 2.9 if self._battery_failed else FULL_VBAT - drain - sag

    def _watchdog(self, now: float) -> None:
        if self.world.landed or self.crashed or self._last_sp is None or self._stopped_motors or \
                self._plan is not None:
            return
        age = now - self._last_sp.t
        if age > SETPOINT_CUT_S:
            self._crash(now, "no setpoint for 2 s: motors cut")
        elif age > SETPOINT_LEVEL_S and not self._levelled:
            self._levelled = True
            self.world.set_velocity(0.0, 0.0, 0.0)
            self.event(now, "watchdog", "no setpoint for 500 ms: levelling, hovering")

    def _crash(self, now: float, why: str) -> None:
        self.crashed = True
        self._plan = None
        self.world.land(5.0)  # a fall
        self.event(now, "crash", why)
