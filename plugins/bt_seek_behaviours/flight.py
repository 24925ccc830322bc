"""Taking off and landing."""

from __future__ import annotations

from bt_seek import Param, SeekBehaviour, Status


class TakeOff(SeekBehaviour):
    """Climb to the flight height; succeed once there (at once if already flying)."""

    params = (
        Param("height", float, 0.3, unit="m", min=0.05, max=5.0, description="flight height (the paper flew at 0.3 m)"),
        Param("climb_velocity", float, 0.3, unit="m/s", min=0.01, max=2.0, description="climb speed"),
    )
    reads = ("flying", "landed")
    action = "takeoff"
    description = "take off to `height` and hover"

    def update(self) -> Status:
        if self.bb.flying:
            return Status.SUCCESS
        if self.bb.landed:
            self.command.take_off(self.p.height, self.p.climb_velocity)
        return Status.RUNNING


class Land(SeekBehaviour):
    """Descend and succeed once on the ground."""

    params = (Param("land_velocity", float, 0.2, unit="m/s", min=0.01, max=2.0, description="descent speed"),)
    reads = ("landed",)
    action = "land"
    description = "land where the drone is"

    def initialise(self) -> None:
        if not self.bb.landed:
            self.command.land(self.p.land_velocity)

    def update(self) -> Status:
        return Status.SUCCESS if self.bb.landed else Status.RUNNING


class SourceDeclared(SeekBehaviour):
    """Declare the source found here, stop, and land (Algorithm 1, line 23).

    The declaration is reported to the run (it ends the run once landed, and
    the metrics judge it against the true source); the behaviour stays
    RUNNING until the drone is on the ground.
    """

    params = (Param("land_velocity", float, 0.2, unit="m/s", min=0.01, max=2.0, description="descent speed"),)
    reads = ("landed",)
    writes = ("declared",)
    action = "declare"
    decision = "declare"
    description = "declare the source, stop and land"

    def initialise(self) -> None:
        self.bb.declared = True
        self.context.declare_source(self.name)
        self.command.stop()
        self.command.land(self.p.land_velocity)

    def update(self) -> Status:
        return Status.SUCCESS if self.bb.landed else Status.RUNNING
