"""Behaviours of the strategies beyond the paper (docs/strategies.md): return-to-best and the heading probe.

They sense only what the drone can: the filtered signal, the pose estimate (odometry) and the clock.
Each has a batch form (``batch.py``) that mirrors it line for line; its C is derived from this Python (docs/onboard.md):
the fit's numpy too (its arrays declared in ``arrays``, its sums in ``doubles``).
"""

from __future__ import annotations

import math

import numpy as np

from bt_seek import Param, SeekBehaviour, Status

from ._angles import wrap
from .motion import FWD_VELOCITY, TURN_GAIN, TURN_RATE, _Turning

ARRIVE_RADIUS = Param("arrive_radius", float, 0.1, unit="m", min=0.01, max=50.0,
                      description="a return to a remembered point ends this close to it")
#: The speed a limit on a return is computed with when fwd_velocity is 0 (m/s).
MIN_SPEED = 1e-3


def return_limit(dist: float, speed: float) -> float:
    """How long a return of ``dist`` metres at ``speed`` may take before it gives up (s): twice its time, plus 1 s."""
    return dist / max(speed, MIN_SPEED) * 2.0 + 1.0


def toward(dx: float, dy: float, yaw: float, speed: float) -> tuple[float, float]:
    """The body-frame velocity (forward, left) that moves ``speed`` m/s along the world-frame (dx, dy)."""
    dist = math.sqrt(dx * dx + dy * dy)
    ux, uy = dx / dist, dy / dist
    cy, sy = math.cos(yaw), math.sin(yaw)
    return speed * (ux * cy + uy * sy), speed * (uy * cy - ux * sy)


class SignalLost(SeekBehaviour):
    """Remember the best filtered signal and where it was; succeed when the signal has fallen ``lost_drop`` below it.

    Each tick it is evaluated, a filtered value above the best so far becomes the best, with the pose
    estimate where it was read (``best_signal``, ``best_x``, ``best_y``), and arms the rule. The rule
    fires once per best: :class:`ReturnToBest` disarms it, and only a new best arms it again, so a
    drone that flew back and finds nothing better searches from there instead of returning again.
    """

    params = (Param("lost_drop", float, 1.0, unit="signal units", min=0.0,
                    description="how far the filtered signal must fall below the best so far to count as lost"),)
    node_kind = "condition"
    reads = ("signal_filtered", "pose")
    writes = ("best_signal", "best_x", "best_y", "best_armed")
    description = "filtered signal < best so far - lost_drop, once per best (records the best and where)"

    def on_setup(self) -> None:
        """No best yet."""
        self.bb.best_signal = None
        self.bb.best_x = 0.0
        self.bb.best_y = 0.0
        self.bb.best_armed = False

    def update(self) -> Status:
        value = self.bb.signal_filtered
        if value is None:
            return Status.FAILURE
        best = self.bb.best_signal
        if best is None or value > best:
            pose = self.bb.pose
            self.bb.best_signal, self.bb.best_x, self.bb.best_y = value, pose.x, pose.y
            self.bb.best_armed = True
            return Status.FAILURE
        if self.bb.best_armed and value < best - self.p.lost_drop:
            self.feedback_message = f"{value:.4g} is {best - value:.3g} below the best"
            return Status.SUCCESS
        return Status.FAILURE


class _FlyTo(SeekBehaviour):
    """Flying straight to a point at ``fwd_velocity``, keeping the heading: what :class:`ReturnToBest` and a swarm's
    :class:`~bt_seek_behaviours.team.JoinTeamBest` share. The point is given as the offset (dx, dy) from the drone."""

    def start_flight(self, dx: float, dy: float) -> None:
        """Start a flight of the offset (dx, dy): it may take twice its time, plus 1 s."""
        self._limit = self.now() + return_limit(math.sqrt(dx * dx + dy * dy), self.p.fwd_velocity)

    def fly(self, dx: float, dy: float) -> Status:
        """One tick of the flight, the point now (dx, dy) away: SUCCESS, hovering, within ``arrive_radius`` or at the
        limit; else RUNNING, moving toward it."""
        if math.sqrt(dx * dx + dy * dy) <= self.p.arrive_radius or self.now() >= self._limit:
            self.command.stop()
            return Status.SUCCESS
        vx, vy = toward(dx, dy, self.bb.pose.yaw, self.p.fwd_velocity)
        self.command.set_velocity(vx, vy, 0.0)
        return Status.RUNNING


class ReturnToBest(_FlyTo):
    """Fly back by odometry to where the best signal was read, at ``fwd_velocity``, keeping the heading.

    It disarms :class:`SignalLost`'s rule, and succeeds, hovering, within ``arrive_radius`` of the
    remembered point, or after twice the time the return should take plus 1 s.
    """

    params = (FWD_VELOCITY, ARRIVE_RADIUS)
    reads = ("pose", "best_x", "best_y")
    writes = ("best_armed",)
    action = "return"
    action_colour = "#80b1d3"
    decision = "return"
    description = "fly back by odometry to where the best signal was read (best_x, best_y), then hover"

    def initialise(self) -> None:
        self.bb.best_armed = False
        pose = self.bb.pose
        self.start_flight(self.bb.best_x - pose.x, self.bb.best_y - pose.y)

    def update(self) -> Status:
        pose = self.bb.pose
        return self.fly(self.bb.best_x - pose.x, self.bb.best_y - pose.y)


class TurnBy(_Turning):
    """Turn by a fixed ``turn_angle`` (counter-clockwise positive), then head off forward: one leg of a probe."""

    params = (FWD_VELOCITY, TURN_RATE, TURN_GAIN,
              Param("turn_angle", float, 90.0, unit="deg", min=-360.0, max=360.0,
                    description="the angle turned (counter-clockwise positive)"))
    action = "probe"
    action_colour = "#b3de69"
    description = "turn turn_angle, then start forward"

    def initialise(self) -> None:
        self.start_turn(math.radians(self.p.turn_angle))

    def update(self) -> Status:
        return self.turn_then_go()


class _ProbeKeys(SeekBehaviour):
    """A behaviour that keeps a heading probe's samples on the blackboard: none when the tree starts."""

    def on_setup(self) -> None:
        """No samples yet."""
        self.bb.probe_best = None
        self.bb.probe_worst = None
        self.bb.probe_best_x = 0.0
        self.bb.probe_best_y = 0.0
        self.bb.probe_worst_x = 0.0
        self.bb.probe_worst_y = 0.0


class ProbeMark(_ProbeKeys):
    """Record one sample of a heading probe: the filtered signal here and the pose estimate; always succeeds.

    It keeps the best and the worst sample of the probe (``probe_best``/``probe_best_x``/``probe_best_y``
    and ``probe_worst``/``probe_worst_x``/``probe_worst_y``), which :class:`FaceProbeBest` reads and clears.
    """

    reads = ("signal_filtered", "pose")
    writes = ("probe_best", "probe_best_x", "probe_best_y", "probe_worst", "probe_worst_x", "probe_worst_y")
    action = "probe"
    action_colour = "#b3de69"
    description = "record the filtered signal and the pose here as a probe sample (the best and the worst kept)"

    def update(self) -> Status:
        value = self.bb.signal_filtered
        if value is not None:
            pose = self.bb.pose
            best, worst = self.bb.probe_best, self.bb.probe_worst
            if best is None or value > best:
                self.bb.probe_best, self.bb.probe_best_x, self.bb.probe_best_y = value, pose.x, pose.y
            if worst is None or value < worst:
                self.bb.probe_worst, self.bb.probe_worst_x, self.bb.probe_worst_y = value, pose.x, pose.y
        return Status.SUCCESS


class _Facing(_Turning):
    """A turn its ``initialise`` may find has no target (``_ok`` False, ``_why`` says what): then it fails."""

    _ok = False
    _why = "nothing to face"

    def update(self) -> Status:
        if not self._ok:
            self.feedback_message = self._why
            return Status.FAILURE
        return self.turn_then_go()


class FaceProbeBest(_Facing, _ProbeKeys):
    """Turn to face the best sample of the probe, then head off forward; the probe's samples are cleared.

    Where the best sample is here (within ``arrive_radius``), it faces away from the worst one. With
    no sample, or with both here, it fails, so the tree can fall back to a tumble.
    """

    params = (FWD_VELOCITY, TURN_RATE, TURN_GAIN, ARRIVE_RADIUS)
    reads = ("pose",)
    writes = ("probe_best", "probe_best_x", "probe_best_y", "probe_worst", "probe_worst_x", "probe_worst_y")
    action = "probe"
    action_colour = "#b3de69"
    decision = "probe"
    description = "turn to face the probe's best sample (or away from its worst), then start forward"
    _why = "no sample away from here"

    def initialise(self) -> None:
        pose = self.bb.pose
        self._ok = False
        if self.bb.probe_best is not None:
            dx, dy = self.bb.probe_best_x - pose.x, self.bb.probe_best_y - pose.y
            sign = 1.0
            if math.sqrt(dx * dx + dy * dy) <= self.p.arrive_radius:
                dx, dy = self.bb.probe_worst_x - pose.x, self.bb.probe_worst_y - pose.y
                sign = -1.0
            if math.sqrt(dx * dx + dy * dy) > self.p.arrive_radius:
                self._ok = True
                self.start_turn(wrap(math.atan2(sign * dy, sign * dx) - pose.yaw))
        self.bb.probe_best = None
        self.bb.probe_worst = None



#: The largest estimator grid (cells per side), so that its C state has a size fixed at export.
MAX_GRID_CELLS = 24
#: The most cells of the estimator's grid.
MAX_CELLS = MAX_GRID_CELLS * MAX_GRID_CELLS
#: A cell's shape varies less than this share of its mean square over the readings: they were read in one place.
DEGENERATE = 1e-9
#: The share of the readings' own spread a fit must explain for its estimate to be used.
EXPLAINED = 0.01
#: The nearest a cell counts as being to a reading (m): the path-loss model holds from 1 m out.
NEAR_M = 1.0


def grid_centre(k: np.ndarray, ox: float, oy: float, half: float, cells: int) -> tuple[np.ndarray, np.ndarray]:
    """The centre of cell ``k`` of a ``cells`` x ``cells`` grid of side ``2 half`` centred on (ox, oy), numbered row
    by row (y, then x)."""
    step = 2.0 * half / cells
    return ox + ((k % cells) + 0.5) * step - half, oy + ((k // cells) + 0.5) * step - half


def grid_centres(ox: float, oy: float, half: float, cells: int) -> tuple[np.ndarray, np.ndarray]:
    """The centres of a ``cells`` x ``cells`` grid of side ``2 half`` centred on (ox, oy), row by row (y, then x)."""
    return grid_centre(np.arange(cells * cells), ox, oy, half, cells)


def regressor(d: np.ndarray, model: str, length: float) -> np.ndarray:
    """The field shape a reading is regressed on, at distance ``d``: ``-log10(d)`` (path loss, from 1 m),
    ``exp(-d / length)`` (a decay), or ``1 / (d^2 + length^2)`` (a light at height ``length``: inverse square)."""
    if model == "log":
        return -np.log10(np.maximum(d, NEAR_M))
    if model == "inverse":
        return 1.0 / (d * d + length * length)
    return np.exp(-d / length)


def fit_error(n: int, sr: float, srr: float, sg: np.ndarray, sgg: np.ndarray, srg: np.ndarray,
              slope: float = 0.0) -> np.ndarray:
    """Each cell's squared error of the least-squares line reading = a + b x shape.

    With ``slope`` 0, b is fitted and must be positive: a cell whose best slope is not (the readings do not
    rise towards it) gets the readings' own spread. With ``slope`` > 0, b is that and only a is fitted.
    """
    vr = srr - sr * sr / n
    if slope > 0.0:
        se = sr - slope * sg
        return (srr - 2.0 * slope * srg + slope * slope * sgg) - se * se / n
    vg = sgg - sg * sg / n
    cov = srg - sr * sg / n
    good = (vg > DEGENERATE * sgg) & (cov > 0.0)  # readings from (nearly) one place fit no line
    return np.where(good, vr - cov * cov / np.where(good, vg, 1.0), vr)


class FitSource(SeekBehaviour):
    """Estimate where the source is from the readings along the path: a least-squares fit of the field's shape.

    Each new reading, with the pose estimate where it was read, is added to a fit for every cell of a grid
    (``grid_cells`` per side, ``2 grid_half`` metres wide, centred where the first reading was taken): the
    reading regressed on the field's shape at the distance from that cell, ``-log10(d)`` for a
    log-distance path loss (``fit_model: log``, BLE RSSI), ``exp(-d / fit_length)`` (``fit_model:
    exp``, heat) or ``1 / (d^2 + fit_length^2)`` (``fit_model: inverse``, a light ``fit_length`` above).
    The offset (the transmit power, the day's air) is always fitted; the coefficient too, unless
    ``fit_slope`` gives it from the sensor's model. The cell with the least squared error, among those
    the readings rise towards, is the estimate (``estimate_x``, ``estimate_y``), used once
    ``min_samples`` readings are in and the fit explains at least 1 % of their spread
    (``estimate_ok``). This is the maximum-likelihood source under Gaussian noise with a flat prior on
    the grid. It always succeeds: put it first in a reactive
    ``Sequence`` so it sees every reading.
    """

    params = (Param("fit_model", str, "log", choices=("log", "exp", "inverse"),
                    description="the field's shape: log-distance path loss (BLE), an exponential decay (heat), "
                                "or the inverse square of a light above the sensor's plane"),
              Param("fit_length", float, 0.5, unit="m", min=0.01, max=100.0,
                    description="the decay length (fit_model exp), or the light's height (fit_model inverse)"),
              Param("fit_slope", float, 0.0, unit="signal units", min=0.0, max=1e6,
                    description="the shape's coefficient, where the sensor's model gives it (BLE: 10 n, the "
                                "path-loss exponent); 0: fitted too"),
              Param("grid_half", float, 25.0, unit="m", min=0.1, max=500.0,
                    description="half the width of the square of candidate source positions"),
              Param("grid_cells", int, 24, min=2, max=MAX_GRID_CELLS, description="candidate positions per side"),
              Param("min_samples", int, 10, min=3, max=100000,
                    description="readings needed before the estimate is used"))
    reads = ("signal", "signal_seq", "pose")
    writes = ("estimate_x", "estimate_y", "estimate_ok")
    description = "fit the field's shape to the readings along the path; the best-fitting grid cell is the estimate"
    # each cell's sums of the shape, its square and the reading times it (the cells' centres are computed, not kept)
    arrays = {"_sg": MAX_CELLS, "_sgg": MAX_CELLS, "_srg": MAX_CELLS}
    doubles = ("_sr", "_srr", "_sg", "_sgg", "_srg")  # sums of squares, differenced: in double on the drone too

    def on_setup(self) -> None:
        """No estimate yet."""
        self.bb.estimate_x = 0.0
        self.bb.estimate_y = 0.0
        self.bb.estimate_ok = False
        self._seen = -1
        self._ox = 0.0
        self._oy = 0.0
        self._n = 0
        self._sr = 0.0
        self._srr = 0.0
        self._sg = np.zeros(self.p.grid_cells * self.p.grid_cells)
        self._sgg = np.zeros(self.p.grid_cells * self.p.grid_cells)
        self._srg = np.zeros(self.p.grid_cells * self.p.grid_cells)

    def update(self) -> Status:
        seq = self.bb.signal_seq
        if seq == self._seen:
            return Status.SUCCESS
        self._seen = seq
        value = self.bb.signal
        if value is None:
            return Status.SUCCESS
        pose = self.bb.pose
        if self._n == 0:  # the grid centred where the first reading is
            self._ox, self._oy = pose.x, pose.y
        self._add(value, pose.x, pose.y)
        if self._n >= self.p.min_samples:
            self._fit()
        return Status.SUCCESS

    def _add(self, value: float, x: float, y: float) -> None:
        """A reading read at (x, y) into every cell's sums."""
        self._n += 1
        self._sr += value
        self._srr += value * value
        cx, cy = grid_centre(np.arange(self.p.grid_cells * self.p.grid_cells), self._ox, self._oy, self.p.grid_half,
                             self.p.grid_cells)
        d = np.sqrt((cx - x) ** 2 + (cy - y) ** 2)
        g = regressor(d, self.p.fit_model, self.p.fit_length)
        self._sg += g
        self._sgg += g * g
        self._srg += value * g

    def _fit(self) -> None:
        """The estimate: the cell of least squared error, and whether the fit explains enough."""
        err = fit_error(self._n, self._sr, self._srr, self._sg, self._sgg, self._srg, self.p.fit_slope)
        k = int(np.argmin(err))
        least = float(np.min(err))
        self.bb.estimate_x, self.bb.estimate_y = grid_centre(k, self._ox, self._oy, self.p.grid_half,
                                                             self.p.grid_cells)
        self.bb.estimate_ok = bool(least < (1.0 - EXPLAINED) * (self._srr - self._sr * self._sr / self._n))
        self.feedback_message = f"estimate ({self.bb.estimate_x:.1f}, {self.bb.estimate_y:.1f}) m"


class FaceEstimate(_Facing):
    """Turn to face the estimated source (:class:`FitSource`), then head off forward.

    It fails while there is no estimate, or within ``arrive_radius`` of it, so the tree can fall back to
    its own search there.
    """

    params = (FWD_VELOCITY, TURN_RATE, TURN_GAIN, ARRIVE_RADIUS)
    reads = ("pose", "estimate_x", "estimate_y", "estimate_ok")
    action = "estimate"
    action_colour = "#fb8072"
    decision = "estimate"
    description = "turn to face the estimated source (estimate_x, estimate_y), then start forward"
    _why = "no estimate away from here"

    def initialise(self) -> None:
        pose = self.bb.pose
        dx, dy = self.bb.estimate_x - pose.x, self.bb.estimate_y - pose.y
        self._ok = bool(self.bb.estimate_ok) and math.sqrt(dx * dx + dy * dy) > self.p.arrive_radius
        if self._ok:
            self.start_turn(wrap(math.atan2(dy, dx) - pose.yaw))
