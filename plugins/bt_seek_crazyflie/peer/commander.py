"""The commander (CRTP ports 3 and 7): low-level setpoints, the position controller, and take-off
by a setpoint stream."""

from __future__ import annotations

import math
import struct

from .. import crtp, highlevel
from .common import (
    CLIMB_RATE,
    MAX_VELOCITY,
    MAX_YAW_RATE,
    SETPOINT_CUT_S,
    SETPOINT_LEVEL_S,
    YAW_GAIN,
    PacketRefused,
    Setpoint,
    clamp,
    finite,
    flight_height,
)


class CommanderService:
    """The commander (CRTP ports 3 and 7): low-level setpoints, the position controller, and take-off by a setpoint
    stream. A mixin of :class:`~bt_seek_crazyflie.peer.CrazyfliePeer`: its methods share the peer's state."""

    def _low_level_active(self, now: float) -> bool:
        """Whether low-level setpoints have the commander (the firmware gives them priority over the high-level
        commander until they stop for 2 s or the client sends notify_setpoint_stop)."""
        return self._last_sp is not None and not self._stopped_motors and now - self._last_sp.t < SETPOINT_CUT_S

    def _commander_rpyt(self, channel: int, payload: bytes, now: float) -> None:
        roll, pitch, yawrate, thrust = struct.unpack("<fffH", payload[:14])
        finite(roll, pitch, yawrate)
        self._setpoint(Setpoint(now, "rpyt", 0.0, 0.0, clamp(yawrate, MAX_YAW_RATE), 0.0), thrust=thrust)

    def _commander_generic(self, channel: int, payload: bytes, now: float) -> None:
        if channel == 1:  # meta commands
            if payload[0] == crtp.META_NOTIFY_SETPOINT_STOP:
                self._record_sp(Setpoint(now, "notify_stop"))
                self._stopped_motors = True  # hands over to the high-level commander: no watchdog
            return
        kind = payload[0]
        if kind == crtp.SP_STOP:
            self._setpoint(Setpoint(now, "stop"))
        elif kind == crtp.SP_HOVER:
            vx, vy, yawrate, z = finite(*struct.unpack("<ffff", payload[1:17]))
            self._setpoint(Setpoint(now, "hover", clamp(vx, MAX_VELOCITY), clamp(vy, MAX_VELOCITY),
                                    clamp(yawrate, MAX_YAW_RATE), flight_height(z)))
        elif kind == crtp.SP_VELOCITY_WORLD:
            vx, vy, vz, yawrate = finite(*struct.unpack("<ffff", payload[1:17]))
            vx, vy, vz, yawrate = (clamp(vx, MAX_VELOCITY), clamp(vy, MAX_VELOCITY), clamp(vz, MAX_VELOCITY),
                                   clamp(yawrate, MAX_YAW_RATE))
            bx, by = highlevel.to_body(vx, vy, math.radians(self._estimate()[3]))
            z = flight_height(self.world.pose().z + vz * 0.1)
            self._setpoint(Setpoint(now, "velocity_world", bx, by, yawrate, z))
        elif kind == crtp.SP_POSITION:
            x, y, z, yaw = finite(*struct.unpack("<ffff", payload[1:17]))
            self._position_target = (x, y, flight_height(z), yaw)
            bx, by, yaw_rate = self._towards(self._position_target)
            self._setpoint(Setpoint(now, "position", bx, by, yaw_rate, self._position_target[2]))
        else:  # a setpoint type the simulation does not fly: counted, not kept
            raise PacketRefused(f"setpoint type {kind} (not simulated)")

    def _towards(self, target: tuple[float, float, float, float]) -> tuple[float, float, float]:
        """Body-frame velocity and yaw rate (deg/s) toward a position setpoint (x, y, z, yaw in degrees, the
        estimator's frame), as the firmware's position controller steers: proportional (``posCtlPid.xKp``, ``yKp``),
        at most ``posCtlPid.xVelMax`` (1 m/s)."""
        ex, ey, _, eyaw = self._estimate()
        wx, wy = highlevel.clamp_speed(
            self.param("posCtlPid.xKp") * (target[0] - ex), self.param("posCtlPid.yKp") * (target[1] - ey),
            min(self.param("posCtlPid.xVelMax"), self.param("posCtlPid.yVelMax"), MAX_VELOCITY))
        turn = math.degrees(highlevel.wrap(math.radians(target[3] - eyaw)))
        return (*highlevel.to_body(wx, wy, math.radians(eyaw)), clamp(YAW_GAIN * turn, MAX_YAW_RATE))

    def _fly_position(self, now: float) -> None:
        """Between position setpoints, keep steering toward the last one (the firmware's controller runs at 500 Hz)."""
        sp = self._last_sp
        if sp is None or sp.kind != "position" or self._levelled or self.crashed or self.world.landed:
            return
        bx, by, yaw_rate = self._towards(self._position_target)
        self.world.set_velocity(bx, by, math.radians(yaw_rate))

    def _record_sp(self, sp: Setpoint) -> None:
        self.setpoints.append(sp)
        self.setpoints_total += 1

    def _setpoint(self, sp: Setpoint, thrust: int | None = None) -> None:
        if self._link_setpoint_while_onboard(sp):  # the on-board app has the commander
            return
        prev = self._last_sp
        fresh = prev is not None and sp.t - prev.t < SETPOINT_LEVEL_S
        self._sp_stream = self._sp_stream + 1 if fresh else 1
        self._last_sp = sp
        self._levelled = False
        self._record_sp(sp)
        w = self.world
        if self.crashed:
            return
        if self._plan is not None:
            self._plan = None  # low-level setpoints take the commander from the high-level one
            self.event(sp.t, "high-level", "overridden by low-level setpoints")
        if not self.armed and sp.kind not in ("stop", "rpyt"):
            raise PacketRefused("a setpoint while the supervisor is not armed (the motors stay off; arm first)")
        if sp.kind == "rpyt":
            if thrust == 0 and not w.landed:  # motors off in the air
                self._motors_off(sp.t)
            return
        if sp.kind == "stop":
            if not w.landed:
                self._motors_off(sp.t)
            return
        self._stopped_motors = False
        if w.landed:
            if sp.z > 0.05 and self._sp_stream >= 2:
                self._take_off(sp.t, sp.z, CLIMB_RATE)
                w.set_velocity(sp.vx, sp.vy, math.radians(sp.yaw_rate))
            return
        if sp.z < 0.03:
            if self._z_target >= 0.03:
                w.land(CLIMB_RATE)
                self.event(sp.t, "landing")
            self._z_target = sp.z
            return
        if abs(sp.z - self._z_target) > 0.002:
            w.take_off(sp.z, CLIMB_RATE)  # follow the commanded height
            self._z_target = sp.z
        w.set_velocity(sp.vx, sp.vy, math.radians(sp.yaw_rate))

    def _take_off(self, now: float, z: float, rate: float) -> None:
        self.world.take_off(z, rate)
        self._z_target = z
        self.take_offs += 1
        if self.first_take_off is None:
            self.first_take_off = now
        self.event(now, "take-off", f"to {z:.2f} m")
