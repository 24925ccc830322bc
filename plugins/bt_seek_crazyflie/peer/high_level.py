"""The high-level commander (CRTP port 8): take-off, land, go-to and stop, flown as the firmware
plans them."""

from __future__ import annotations

import math

from .. import highlevel
from .common import MAX_VELOCITY, MAX_YAW_RATE, PacketRefused, flight_height


class HighLevelService:
    """The high-level commander (CRTP port 8): take-off, land, go-to and stop, flown as the firmware plans them. A
    mixin of :class:`~bt_seek_crazyflie.peer.CrazyfliePeer`: its methods share the peer's state."""

    def _high_level(self, channel: int, payload: bytes, now: float) -> None:
        try:
            c = highlevel.decode(payload)
        except highlevel.Refused as why:
            raise PacketRefused(str(why)) from None
        self.hl_commands[c.kind] = self.hl_commands.get(c.kind, 0) + 1
        if c.kind == "set_group_mask":  # the same setting as the parameter hlCommander.groupmask
            self._param_by_name["hlCommander.groupmask"].value = c.group_mask
            return
        if not highlevel.in_group(c.group_mask, int(self.param("hlCommander.groupmask")) & 0xFF):
            return  # addressed to other drones
        if self.crashed:
            raise PacketRefused(f"high-level {c.kind} while crashed (recover first)")
        if c.kind == "stop":
            self._plan = None
            self.event(now, "high-level", "stop: motors off")
            if not self.world.landed:
                self._motors_off(now)
            return
        if not self.armed:
            raise PacketRefused(f"high-level {c.kind} while the supervisor is not armed (arm first)")
        if self._low_level_active(now):
            raise PacketRefused(f"high-level {c.kind} while low-level setpoints have the commander "
                           "(send notify_setpoint_stop first)")
        getattr(self, f"_hl_{c.kind}")(c, now)

    def _goal(self, now: float) -> tuple[float, float, float, float]:
        """Where the commander is headed: the current plan's point, or where the drone is (yaw in radians)."""
        if self._plan is not None:
            return self._plan.at(now)[0]  # type: ignore[return-value]
        x, y, z, yaw = self._estimate()
        return (x, y, z, math.radians(yaw))

    def _hl_takeoff(self, c: highlevel.Command, now: float) -> None:
        if self._plan is not None and not self.world.landed:
            raise PacketRefused("high-level takeoff while a plan is flying (the firmware takes off only when idle)")
        x, y, z, yaw = self._goal(now)
        height = flight_height(c.z)
        self._plan = highlevel.Plan("takeoff", now, c.duration, (x, y, z, yaw),
                                    (x, y, height, yaw if c.current_yaw else c.yaw))
        if self.world.landed:
            self._take_off(now, height, max(height - z, 0.01) / c.duration)
        else:
            self._climb(height, c.duration)
        self.event(now, "high-level", f"takeoff to {height:.2f} m in {c.duration:g} s")

    def _hl_land(self, c: highlevel.Command, now: float) -> None:
        if self._plan is None or self.world.landed:
            raise PacketRefused("high-level land while not flying a plan (the firmware lands only from a plan)")
        x, y, z, yaw = self._goal(now)
        height = flight_height(c.z)
        self._plan = highlevel.Plan("land", now, c.duration, (x, y, z, yaw),
                                    (x, y, height, yaw if c.current_yaw else c.yaw))
        self._climb(height, c.duration, land=height < 0.03)
        self.event(now, "high-level", f"land to {height:.2f} m in {c.duration:g} s")

    def _hl_go_to(self, c: highlevel.Command, now: float) -> None:
        if self._plan is None or self.world.landed:
            raise PacketRefused("high-level go_to while not flying a plan (take off first)")
        start = self._goal(now)
        goal = (c.x, c.y, c.z, c.yaw)
        if c.relative:
            goal = tuple(a + b for a, b in zip(start, goal))  # type: ignore[assignment]
        height = flight_height(goal[2])
        goal = (goal[0], goal[1], height, goal[3])
        self._plan = highlevel.Plan("go_to", now, c.duration, start, goal)
        if abs(height - self._z_target) > 0.002:
            self._climb(height, c.duration)
        self.event(now, "high-level", f"go_to ({goal[0]:.2f}, {goal[1]:.2f}, {height:.2f}) m in {c.duration:g} s")

    def _climb(self, height: float, duration: float, land: bool = False) -> None:
        """Change height to ``height`` in ``duration`` s (``land``: down onto the ground)."""
        rate = max(abs(height - self.world.pose().z), 0.01) / duration
        if land:
            self.world.land(rate)
        else:
            self.world.take_off(height, rate)
        self._z_target = height

    def _fly_plan(self, now: float) -> None:
        """Steer the simulated drone along the high-level commander's plan; a landing plan ends on the ground."""
        plan = self._plan
        if plan is None or self.crashed or self._plan_on_the_ground(now):
            return
        if plan.kind == "land" and plan.goal[2] < 0.03:
            return  # straight down, at the current x-y
        vx, vy, yaw_rate = highlevel.follow(plan, now, self._estimate(), MAX_VELOCITY, MAX_YAW_RATE)
        self.world.set_velocity(vx, vy, math.radians(yaw_rate))

    def _plan_on_the_ground(self, now: float) -> bool:
        """End a plan whose landing is done (or whose take-off never left the ground): the commander is idle."""
        plan = self._plan
        if plan is None or not self.world.landed:
            return False
        if plan.kind == "land" or now > plan.t0 + 1.0:
            self._plan = None
            self.event(now, "high-level", "on the ground: idle")
        return True

    def _motors_off(self, now: float) -> None:
        if self.world.pose().z > 0.1:
            self._crash(now, f"motors stopped at {self.world.pose().z:.2f} m")
        else:
            self.world.land(5.0)
            self.event(now, "motors off", "on the ground")
