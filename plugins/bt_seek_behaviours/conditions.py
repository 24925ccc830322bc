"""The conditions a run-and-tumble tree chooses with."""

from __future__ import annotations

from bt_seek import HORIZONTAL_BEAMS, Param, SeekBehaviour, Status

OBST_THRESHOLD = Param("obst_threshold", float, 0.5, unit="m", min=0.0, max=4.0,
                       description="an obstacle closer than this on any horizontal beam triggers avoidance")
STOP_THRESHOLD = Param("stop_threshold", float, None, unit="signal units",
                       description="the filtered signal at which the source is declared")


def nearest_beam(ranges: dict[str, float | None]) -> tuple[str | None, float]:
    """The horizontal beam with the shortest reading, and that reading."""
    best, dist = None, float("inf")
    for d in HORIZONTAL_BEAMS:
        r = ranges.get(d)
        if r is not None and r < dist:
            best, dist = d, r
    return best, dist


class ObstacleNear(SeekBehaviour):
    """Succeed when a horizontal range beam reads under ``obst_threshold``."""

    params = (OBST_THRESHOLD,)
    node_kind = "condition"
    reads = ("ranges",)
    description = "min(horizontal ranges) < obst_threshold"

    def beam_threshold(self) -> float:
        """Beams under ``obst_threshold`` count as obstacles."""
        return self.p.obst_threshold

    def update(self) -> Status:
        beam, dist = nearest_beam(self.bb.ranges)
        if beam is not None and dist < self.p.obst_threshold:
            self.feedback_message = f"{beam} {dist:.2f} m"
            return Status.SUCCESS
        return Status.FAILURE


class SignalAbove(SeekBehaviour):
    """Succeed when the filtered signal has reached ``stop_threshold``."""

    params = (STOP_THRESHOLD,)
    node_kind = "condition"
    reads = ("signal_filtered",)
    description = "filtered signal >= stop_threshold"

    def update(self) -> Status:
        value = self.bb.signal_filtered
        return Status.SUCCESS if value is not None and value >= self.p.stop_threshold else Status.FAILURE


class SignalRisen(SeekBehaviour):
    """Succeed when the filtered signal has risen ``stop_rise`` above a baseline the drone measured itself.

    A rule that holds on any day: an absolute threshold is only right for the air (or the
    ambient light) of the day it was chosen on. ``baseline: minimum`` (the default) compares with
    the lowest filtered value seen so far in this run, which is robust to a sensor that leaves
    the ground warm and cools in the downwash (in four of the five logged heat flights the
    take-off reading is the highest of the flight); ``baseline: start`` compares with the first
    filtered value, the reading at take-off.
    """

    params = (Param("stop_rise", float, None, unit="signal units", min=0.0,
                    description="how far the filtered signal must rise above the baseline to declare the source"),
              Param("baseline", str, "minimum", choices=("minimum", "start"),
                    description="what the rise is measured from: the lowest filtered value so far, or the first"))
    node_kind = "condition"
    reads = ("signal_filtered", "signal_filtered_min", "signal_filtered_first")
    description = "filtered signal >= baseline (lowest so far, or first) + stop_rise"

    def update(self) -> Status:
        # the runner's perception keeps the baseline over every reading, so the rule is the same
        # whether this node is ticked every tick or only when the tree reaches it
        value = self.bb.signal_filtered
        base = self.bb.signal_filtered_min if self.p.baseline == "minimum" else self.bb.signal_filtered_first
        if value is None or base is None:
            return Status.FAILURE
        self.feedback_message = f"{value - base:+.3g} over {base:.4g}"
        return Status.SUCCESS if value >= base + self.p.stop_rise else Status.FAILURE


class SignalImproved(SeekBehaviour):
    """Succeed when the filtered signal beats its value at the previous decision.

    This is the run-or-tumble decision of Algorithm 1 (``signal strength >
    prev strength``). Each evaluation is a decision: the current filtered
    value becomes ``signal_prev`` for the next one. The first decision has
    nothing to compare with and succeeds, so the robot runs to get a baseline.
    """

    params = (Param("margin", float, 0.0, unit="signal units", min=0.0,
                    description="how much the signal must beat the previous value by"),)
    node_kind = "condition"
    reads = ("signal_filtered",)
    writes = ("signal_prev",)
    description = "filtered signal > signal at the previous decision (+ margin); records the new value"

    def update(self) -> Status:
        value = self.bb.signal_filtered
        prev = self.bb.signal_prev
        self.bb.signal_prev = value
        if value is None:
            return Status.FAILURE
        if prev is None or value > prev + self.p.margin:
            return Status.SUCCESS
        return Status.FAILURE


class SignalImproving(SignalImproved):
    """:class:`SignalImproved`, counting its streak: ``improving_streak`` is how many decisions in a row
    have found the signal improved (0 after one that did not). Adaptive runs read it (``AdaptiveRun``),
    so that a drone that keeps climbing the gradient tumbles less often, as E. coli does."""

    reads = ("signal_filtered",)
    writes = ("signal_prev", "improving_streak")
    description = "as SignalImproved, and counts the improving decisions in a row (improving_streak)"

    def on_setup(self) -> None:
        """The streak starts at 0."""
        self.bb.improving_streak = 0

    def update(self) -> Status:
        status = super().update()
        self.bb.improving_streak = self.bb.improving_streak + 1 if status == Status.SUCCESS else 0
        return status

