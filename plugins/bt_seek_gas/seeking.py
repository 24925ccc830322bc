"""Plume-seeking behaviours: cast-and-surge and the plume's declaration rule, written once in Python (their C and
their batch form are derived from this source: docs/onboard.md "A behaviour's C").

Cast-and-surge is the moth's strategy (Kennedy 1983, "Zigzagging and casting as a programmed response to
wind-borne odour"): on a hit, surge upwind; when the plume is lost for a while, cast crosswind in legs that grow,
until it is found again. The wind's direction is known (a parameter the tree shares with the gas sensor): the
Crazyflie carries no wind sensor.
"""

from __future__ import annotations

import math

from bt_seek import Param, SeekBehaviour, Status

#: What the behaviour is doing: surging upwind, or casting crosswind.
SURGE = 0
CAST = 1

WIND_DIR = Param("wind_dir", float, 0.0, unit="deg", min=-360.0, max=360.0,
                 description="where the wind blows toward, counter-clockwise from +x (the gas sensor's wind_dir)")
HIT_LEVEL = Param("hit_level", float, 0.3, unit="signal units", min=0.0, max=1e6,
                  description="a reading this far above the flight's lowest filtered reading is a hit")


def hit(value: float, low: float, level: float) -> bool:
    """A reading is a hit when it stands ``level`` above the flight's lowest filtered reading."""
    return value - low > level


class CastAndSurge(SeekBehaviour):
    """Surge upwind after a hit (a reading ``rise_level`` above the moving average: a burst's onset, after the bout
    detection of Schmuker et al. 2016, which the SNAV flew) for ``surge_time``; then cast crosswind in legs of
    ``cast_leg`` metres, each ``cast_growth`` longer than the last (at most ``max_leg``), drifting ``cast_drift``
    m/s downwind, until the next hit. With ``search: spiral`` the lost plume is searched for on an outward spiral
    about where it was lost instead (spiral-surge: Hayes, Martinoli and Goodman 2002).

    Where the reading stands ``approach_level`` above the flight's lowest filtered reading the source is near, and
    the surge slows to ``approach_speed``: the sensor lags, and a drone at full speed flies past the leak before
    its reading has risen. It keeps running: put it last in a reactive selector, after the declaration and the
    avoidance, which pre-empt it. The heading is held in the pose's frame (the drone strafes; it does not turn),
    so an avoidance's turn does not change where the search goes; ``wind_dir`` is in that frame too (on the drone:
    its frame at take-off, x along its heading then). Each hit is counted in ``hits`` and its time kept in
    ``last_hit_t``.

    Started again after a pre-emption (an avoidance), it starts a new first leg; with ``on_blocked: turn`` a cast
    goes back the way it came instead, its leg as long: the way was blocked, and a leg started again toward a wall
    ends only at the battery.
    """

    params = (WIND_DIR,
              Param("rise_level", float, 0.2, unit="signal units", min=0.0, max=1e6,
                    description="a reading this far above the moving average (the window's) is a hit: a burst's "
                                "onset, which the sensor's fast response shows and its slow recovery does not"),
              Param("surge_speed", float, 0.3, unit="m/s", min=0.0, max=3.0, description="the upwind surge's speed"),
              Param("surge_time", float, 2.0, unit="s", min=0.0, max=60.0,
                    description="how long a surge lasts after the last hit"),
              Param("approach_level", float, 2.0, unit="signal units", min=0.0, max=1e6,
                    description="above the flight's lowest filtered reading by this, the source is near: surge slowly"),
              Param("approach_speed", float, 0.1, unit="m/s", min=0.0, max=3.0,
                    description="the surge's speed near the source (the sensor lags: a fast drone flies past it)"),
              Param("cast_speed", float, 0.3, unit="m/s", min=0.0, max=3.0, description="the crosswind cast's speed"),
              Param("cast_leg", float, 0.6, unit="m", min=0.05, max=20.0, description="the first cast leg's length"),
              Param("cast_growth", float, 0.5, min=0.0, max=10.0,
                    description="how much longer each cast leg is than the one before (a share)"),
              Param("max_leg", float, 4.0, unit="m", min=0.05, max=50.0, description="the longest cast leg"),
              Param("cast_drift", float, 0.1, unit="m/s", min=-1.0, max=1.0,
                    description="downwind drift while casting (negative: upwind)"),
              Param("search", str, "cast", choices=("cast", "spiral"),
                    description="how a lost plume is searched for: crosswind casts, or an outward spiral about "
                                "where it was lost (spiral-surge)"),
              Param("spiral_gap", float, 1.0, unit="m", min=0.1, max=10.0,
                    description="the spiral's distance between turns"),
              Param("on_blocked", str, "keep", choices=("keep", "turn"),
                    description="a cast leg an avoidance cut short: start it again the same way (keep), or go "
                                "back the other way, the leg as long (turn: a wall or an obstacle is there)"))
    reads = ("signal", "signal_seq", "signal_filtered", "signal_filtered_min", "pose")
    writes = ("hits", "last_hit_t")
    action = "cast-and-surge"
    action_colour = "#8dd3c7"
    description = "surge upwind after a hit; cast crosswind in growing legs when the plume is lost"

    def on_setup(self) -> None:
        """No hit yet."""
        self.bb.hits = 0
        self.bb.last_hit_t = -1.0e9
        self._seen = -1
        self._mode = CAST
        self._side = 1.0
        self._leg = 0.0
        self._leg_x = 0.0
        self._leg_y = 0.0
        self._starts = 0

    def initialise(self) -> None:
        pose = self.bb.pose
        self._starts += 1
        if self._starts > 1 and self._mode == CAST and self.p.search == "cast" and self.p.on_blocked == "turn":
            self._side = -self._side  # back from the wall or the obstacle the avoidance met, the leg as long
            self._start_leg(pose.x, pose.y, self._leg)
        else:
            self._start_leg(pose.x, pose.y, self.p.cast_leg)

    def _start_leg(self, x: float, y: float, length: float) -> None:
        self._leg_x = x
        self._leg_y = y
        self._leg = min(length, self.p.max_leg)

    def _spiral_heading(self, x: float, y: float, upwind: float) -> float:
        """The heading along an Archimedean spiral (turns ``spiral_gap`` apart) about where the plume was lost: out
        by the gap over 2 pi per turn, around at the rest, turning to the side last cast; out upwind at its centre."""
        dx = x - self._leg_x
        dy = y - self._leg_y
        rho = math.sqrt(dx * dx + dy * dy)
        if rho < 1e-6:
            return upwind
        a = self.p.spiral_gap / (2.0 * math.pi)
        phi = math.atan2(dy, dx)
        return phi + self._side * math.atan2(rho, a)  # a radial part a, a tangential part rho

    def update(self) -> Status:
        pose = self.bb.pose
        now = self.now()
        seq = self.bb.signal_seq
        if seq != self._seen:
            self._seen = seq
            value = self.bb.signal
            mean = self.bb.signal_filtered
            if value is not None and mean is not None and hit(value, mean, self.p.rise_level):
                self.bb.hits = self.bb.hits + 1
                self.bb.last_hit_t = now
                self._mode = SURGE
        upwind = math.radians(self.p.wind_dir) + math.pi
        if self._mode == SURGE and now - self.bb.last_hit_t > self.p.surge_time:
            self._mode = CAST  # the plume is lost: cast, the first leg to the side not cast last
            self._side = -self._side
            self._start_leg(pose.x, pose.y, self.p.cast_leg)  # (a spiral's centre: where the plume was lost)
        if self._mode == SURGE:
            heading = upwind
            speed = self.p.surge_speed
            value = self.bb.signal
            low = self.bb.signal_filtered_min
            if value is not None and low is not None and hit(value, low, self.p.approach_level):
                speed = min(speed, self.p.approach_speed)
            self.feedback_message = "surge"
        elif self.p.search == "spiral":
            heading = self._spiral_heading(pose.x, pose.y, upwind)
            speed = self.p.cast_speed
            self.feedback_message = "spiral"
        else:
            dx = pose.x - self._leg_x
            dy = pose.y - self._leg_y
            if math.sqrt(dx * dx + dy * dy) >= self._leg:
                self._side = -self._side
                self._start_leg(pose.x, pose.y, self._leg * (1.0 + self.p.cast_growth))
            heading = upwind + self._side * 0.5 * math.pi
            speed = self.p.cast_speed
            self.feedback_message = f"cast {self._leg:.1f} m"
        # the crosswind cast drifts downwind; the velocity in the body frame that moves the drone along heading
        wx = speed * math.cos(heading)
        wy = speed * math.sin(heading)
        if self._mode == CAST and self.p.search == "cast":
            wx -= self.p.cast_drift * math.cos(upwind)
            wy -= self.p.cast_drift * math.sin(upwind)
        c = math.cos(pose.yaw)
        s = math.sin(pose.yaw)
        self.command.set_velocity(c * wx + s * wy, -s * wx + c * wy, 0.0)
        return Status.RUNNING


class PlumeSourceNear(SeekBehaviour):
    """Succeed when the plume's readings say the source is here: at least ``near_hits`` of the last ``near_window``
    readings stand ``near_level`` above the flight's lowest filtered reading, and the latest is at least
    ``near_peak`` of the highest of them.

    Near a leak the gas is seldom absent and strong; a metre or two downwind it comes in bursts. A rule on the
    share of strong readings over a window, not on a mean, is not fooled by one long burst (a mean over a burst
    is high wherever the burst was met) and waits out the gaps between bursts near the source. The peak rule is
    for the sensor's slow recovery: a drone that flew on past the leak still reads it strongly for seconds, but
    falling; at the leak the reading is at its height. The readings are kept in a ring of the last
    ``near_window`` (at most 200).
    """

    params = (Param("near_level", float, 2.0, unit="signal units", min=0.0, max=1e6,
                    description="a reading this far above the flight's lowest filtered reading is strong"),
              Param("near_window", int, 30, min=1, max=200, description="the readings the share is taken over"),
              Param("near_hits", int, 24, min=1, max=200,
                    description="strong readings among the last near_window that declare the source near"),
              Param("near_peak", float, 0.9, min=0.0, max=1.0,
                    description="the latest reading above the lowest, as a share of the window's highest, at least"))
    reads = ("signal", "signal_seq", "signal_filtered_min")
    node_kind = "condition"
    description = "near_hits of the last near_window readings near_level above the lowest, the latest near its peak"
    arrays = {"_ring": 200, "_vals": 200}

    def on_setup(self) -> None:
        """No reading yet."""
        self._seen = -1
        self._ring = [0.0] * 200
        self._vals = [0.0] * 200
        self._head = 0
        self._count = 0
        self._strong = 0
        self._last = 0.0

    def update(self) -> Status:
        seq = self.bb.signal_seq
        low = self.bb.signal_filtered_min
        value = self.bb.signal
        if seq != self._seen and value is not None:  # a dropped reading is none (as the C counts readings)
            self._seen = seq
            now_strong = 0.0
            if value is not None and low is not None and hit(value, low, self.p.near_level):
                now_strong = 1.0
            w = self.p.near_window
            if self._count == w:  # the ring is full: the oldest reading leaves it
                old = self._ring[self._head]
                self._strong -= int(old)
            else:
                self._count += 1
            self._ring[self._head] = now_strong
            self._vals[self._head] = value
            self._last = value
            self._strong += int(now_strong)
            self._head = (self._head + 1) % w
        self.feedback_message = f"{self._strong} of {self._count} strong"
        if self._count < self.p.near_window or self._strong < self.p.near_hits or low is None:
            return Status.FAILURE
        top = -math.inf
        for k in range(200):
            if k < self._count:
                top = max(top, self._vals[k])
        return Status.SUCCESS if self._last - low >= self.p.near_peak * (top - low) else Status.FAILURE


#: The most cells Infotaxis' posterior holds (its RAM on the drone: this many floats).
MAX_CELLS = 400
#: A hit is never certain, so a miss never rules a cell out.
P_TOP = 0.99


def hit_probability(down: float, across: float, p_bg: float, p_max: float, length: float, width: float,
                    spread: float) -> float:
    """The chance of a hit in one observation ``down`` metres downwind of a source and ``across`` beside its line:
    a plume that fades with distance and widens as it goes (bench/plume_hits.py fits it to the gas sensor's); upwind
    of the source, only its own cloud, ``width`` about it."""
    if down <= 0.0:
        return min(P_TOP, p_bg + p_max * math.exp(-(down * down + across * across) / (2.0 * width * width)))
    sigma = width + spread * down
    return min(P_TOP, p_bg + p_max * math.exp(-down / length) * math.exp(-across * across / (2.0 * sigma * sigma)))


def outcome_chance(p_hit: float, p_strong: float, outcome: int) -> float:
    """The chance of a miss (0), a hit short of strong (1) or a strong hit (2), from the chances of a hit and of a
    strong one; never quite 0, so no observation rules a cell out for good."""
    if outcome == 0:
        return 1.0 - p_hit
    if outcome == 1:
        return max(p_hit - p_strong, 1e-6)
    return max(p_strong, 1e-6)


class Infotaxis(SeekBehaviour):
    """Move where the next observation is expected to say most about where the source is (Vergassola, Villermaux
    and Shraiman, Nature 445, 2007).

    A posterior over the source's position is kept on a grid over the room (``grid_min_x`` to ``grid_max_x``,
    ``grid_min_y`` to ``grid_max_y``; ``cells_x`` x ``cells_y`` cells, at most 400), uniform at first. Each leg is one observation: the drone moves
    ``step_m`` upwind, downwind or to either side at ``speed``, and the strongest reading on the leg is the
    observation: a strong hit (``strong_level`` above the flight's lowest filtered reading), a hit (``hit_level``
    above it) or a miss, their likelihoods from :func:`hit_probability` (a hit's and a strong hit's, each with its
    own length and width) where the leg ends, to the power ``evidence`` (a tempered update: the legs'
    observations are correlated, the plume meandering for seconds). Bayes' rule updates the posterior; then, of the four next
    legs, the one with the least expected entropy after its observation is taken, a leg that ends on the source
    (the posterior's mass within ``declare_radius`` of its end) counting as no entropy left, and a leg that
    would leave the grid not taken. The posterior's
    mass within ``declare_radius`` of the drone is written to ``near_mass`` (:class:`SourceLikely` declares on
    it). It keeps running: put it last in a reactive selector.
    """

    params = (WIND_DIR, HIT_LEVEL,
              Param("grid_min_x", float, 0.0, unit="m", min=-1000.0, max=1000.0,
                    description="the grid's lower-left corner: where the source may be (the room)"),
              Param("grid_min_y", float, 0.0, unit="m", min=-1000.0, max=1000.0, description="... its y"),
              Param("grid_max_x", float, 10.0, unit="m", min=-1000.0, max=1000.0, description="its upper-right corner"),
              Param("grid_max_y", float, 6.0, unit="m", min=-1000.0, max=1000.0, description="... its y"),
              Param("cells_x", int, 20, min=2, max=40, description="cells along x"),
              Param("cells_y", int, 12, min=2, max=40, description="cells along y (at most 400 in all)"),
              Param("step_m", float, 0.5, unit="m", min=0.05, max=5.0, description="one leg's length"),
              Param("speed", float, 0.3, unit="m/s", min=0.01, max=3.0, description="the legs' speed"),
              Param("p_bg", float, 0.05, min=0.0, max=0.5, description="the chance of a hit anywhere (false hits)"),
              Param("p_max", float, 1.0, min=0.0, max=1.0, description="the chance of a hit at the source"),
              Param("hit_length", float, 8.0, unit="m", min=0.1, max=100.0,
                    description="how far downwind the chance of a hit falls by 1/e"),
              Param("hit_width", float, 0.3, unit="m", min=0.01, max=10.0, description="the plume's half width at the source"),
              Param("hit_spread", float, 0.15, min=0.0, max=2.0, description="its widening per metre downwind"),
              Param("strong_level", float, 1.5, unit="signal units", min=0.0, max=1e6,
                    description="a reading this far above the flight's lowest filtered reading is a strong hit"),
              Param("strong_length", float, 1.5, unit="m", min=0.1, max=100.0,
                    description="how far downwind the chance of a strong hit falls by 1/e"),
              Param("strong_width", float, 0.3, unit="m", min=0.01, max=10.0,
                    description="the strong hits' half width at the source"),
              Param("evidence", float, 0.3, min=0.01, max=1.0,
                    description="the weight of one observation (its likelihood to this power): consecutive ones "
                                "are not independent, the plume's meander lasting seconds"),
              Param("declare_radius", float, 0.5, unit="m", min=0.05, max=5.0,
                    description="near_mass is the posterior's mass this close to the drone"))
    reads = ("signal", "signal_seq", "signal_filtered_min", "pose")
    writes = ("near_mass",)
    action = "infotaxis"
    action_colour = "#bebada"
    description = "move where the next hit or miss is expected to tell most about the source (a grid posterior)"
    arrays = {"_p": MAX_CELLS}
    doubles = ("_wx", "_wy")  # the upwind unit vector, worked out once: kept as the reference's double computes it

    def on_setup(self) -> None:
        """No grid yet: it is laid out at the first leg."""
        self.bb.near_mass = 0.0
        self._seen = -1
        self._ready = False
        self._p = [0.0] * MAX_CELLS
        self._outcome = 0
        self._tx = 0.0
        self._ty = 0.0
        self._end = 0.0
        self._wx = 0.0
        self._wy = 0.0

    def _cells(self) -> int:
        return min(MAX_CELLS, self.p.cells_x * self.p.cells_y)

    def picture(self):  # noqa: ANN201 - the contract's (values, extent) or None
        """The posterior over the source's place, as Rerun draws it under the drone (once the grid is laid out)."""
        if not self._ready or self.p.cells_x * self.p.cells_y > MAX_CELLS:
            return None
        import numpy as np

        nx, ny = self.p.cells_x, self.p.cells_y
        grid = np.asarray(self._p[: nx * ny], dtype=float).reshape(nx, ny).T  # cell k = i * cells_y + j: rows are y
        return grid, (self.p.grid_min_x, self.p.grid_max_x, self.p.grid_min_y, self.p.grid_max_y)

    def _cell_x(self, k: int) -> float:
        i = k // self.p.cells_y
        return self.p.grid_min_x + (i + 0.5) * (self.p.grid_max_x - self.p.grid_min_x) / self.p.cells_x

    def _cell_y(self, k: int) -> float:
        j = k % self.p.cells_y
        return self.p.grid_min_y + (j + 0.5) * (self.p.grid_max_y - self.p.grid_min_y) / self.p.cells_y

    def _inside(self, x: float, y: float) -> bool:
        return self.p.grid_min_x <= x <= self.p.grid_max_x and self.p.grid_min_y <= y <= self.p.grid_max_y

    def _ux(self) -> float:
        return self._wx  # upwind (worked out once, when the grid is laid out: a decision scores 4 x 400 cells)

    def _uy(self) -> float:
        return self._wy

    def _chances(self, k: int, x: float, y: float) -> tuple[float, float]:
        """The chances of a hit and of a strong hit at (x, y) were the source in cell ``k``."""
        dx = x - self._cell_x(k)
        dy = y - self._cell_y(k)
        down = -(dx * self._ux() + dy * self._uy())
        across = -dx * self._uy() + dy * self._ux()
        p_hit = hit_probability(down, across, self.p.p_bg, self.p.p_max, self.p.hit_length, self.p.hit_width,
                                self.p.hit_spread)
        p_strong = min(p_hit, hit_probability(down, across, 0.0, self.p.p_max, self.p.strong_length,
                                              self.p.strong_width, 0.0))
        return p_hit, p_strong

    def _likelihood(self, k: int, x: float, y: float, outcome: int) -> float:
        """The chance of ``outcome`` (0 a miss, 1 a hit, 2 a strong hit) at (x, y) were the source in cell ``k``."""
        p_hit, p_strong = self._chances(k, x, y)
        return outcome_chance(p_hit, p_strong, outcome)

    def _mass_near(self, x: float, y: float) -> float:
        n = self._cells()
        r = self.p.declare_radius
        mass = 0.0
        for k in range(MAX_CELLS):
            if k < n:
                dx = self._cell_x(k) - x
                dy = self._cell_y(k) - y
                if dx * dx + dy * dy <= r * r:
                    mass += self._p[k]
        return mass

    def _observe(self, x: float, y: float, outcome: int) -> None:
        """Bayes' rule: the posterior times the (tempered) likelihood of the leg's outcome, normalised."""
        n = self._cells()
        total = 0.0
        for k in range(MAX_CELLS):
            if k < n:
                value = self._p[k] * math.exp(self.p.evidence * math.log(self._likelihood(k, x, y, outcome)))
                self._p[k] = value
                total += value
        for k in range(MAX_CELLS):
            if k < n:
                self._p[k] = self._p[k] / total if total > 0.0 else 1.0 / n

    def _expected_entropy(self, x: float, y: float) -> float:
        """The posterior's expected entropy after an observation at (x, y) (a miss, a hit or a strong hit); none
        where the source is found. One pass over the cells: each outcome's chance ``P(o) = sum(a)`` and its
        entropy after, ``log P(o) - sum(a log a) / P(o)``, weighed by its chance, where ``a`` is a cell's mass times
        the outcome's likelihood there."""
        n = self._cells()
        p0 = 0.0
        p1 = 0.0
        p2 = 0.0
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        for k in range(MAX_CELLS):
            if k < n:
                pk = self._p[k]
                p_hit, p_strong = self._chances(k, x, y)  # once a cell: the three outcomes share them
                a0 = pk * outcome_chance(p_hit, p_strong, 0)
                a1 = pk * outcome_chance(p_hit, p_strong, 1)
                a2 = pk * outcome_chance(p_hit, p_strong, 2)
                p0 += a0
                p1 += a1
                p2 += a2
                if a0 > 0.0:
                    s0 += a0 * math.log(a0)
                if a1 > 0.0:
                    s1 += a1 * math.log(a1)
                if a2 > 0.0:
                    s2 += a2 * math.log(a2)
        e = 0.0
        if p0 > 0.0:
            e += p0 * math.log(p0) - s0
        if p1 > 0.0:
            e += p1 * math.log(p1) - s1
        if p2 > 0.0:
            e += p2 * math.log(p2) - s2
        return (1.0 - self._mass_near(x, y)) * e

    def _next_leg(self, x: float, y: float) -> None:
        """The leg (upwind, to either side, downwind) with the least expected entropy; the first of equals."""
        best = math.inf
        bx = x
        by = y
        ux = self._ux()
        uy = self._uy()
        step = self.p.step_m
        for m in range(4):
            dx = ux if m == 0 else (-uy if m == 1 else (uy if m == 2 else -ux))
            dy = uy if m == 0 else (ux if m == 1 else (-ux if m == 2 else -uy))
            qx = x + step * dx
            qy = y + step * dy
            e = self._expected_entropy(qx, qy) if self._inside(qx, qy) else math.inf
            if e < best:
                best = e
                bx = qx
                by = qy
        self._tx = bx
        self._ty = by
        self._end = self.now() + 1.5 * step / self.p.speed + 1.0
        self._outcome = 0

    def initialise(self) -> None:
        pose = self.bb.pose
        if not self._ready:  # the prior: uniform over the grid
            self._ready = True
            self._wx = math.cos(math.radians(self.p.wind_dir) + math.pi)
            self._wy = math.sin(math.radians(self.p.wind_dir) + math.pi)
            n = self._cells()
            for k in range(MAX_CELLS):
                self._p[k] = 1.0 / n if k < n else 0.0
        self._next_leg(pose.x, pose.y)

    def update(self) -> Status:
        pose = self.bb.pose
        seq = self.bb.signal_seq
        if seq != self._seen:
            self._seen = seq
            value = self.bb.signal
            low = self.bb.signal_filtered_min
            if value is not None and low is not None and hit(value, low, self.p.strong_level):
                self._outcome = 2
            elif value is not None and low is not None and hit(value, low, self.p.hit_level):
                self._outcome = max(self._outcome, 1)
        dx = self._tx - pose.x
        dy = self._ty - pose.y
        if dx * dx + dy * dy < 0.0025 or self.now() >= self._end:  # the leg is done: its observation
            self._observe(pose.x, pose.y, self._outcome)
            self.bb.near_mass = self._mass_near(pose.x, pose.y)
            self._next_leg(pose.x, pose.y)
            dx = self._tx - pose.x
            dy = self._ty - pose.y
        d = math.sqrt(dx * dx + dy * dy)
        v = min(self.p.speed, 2.0 * d)  # slowing into the leg's end
        wx = v * dx / d if d > 0.0 else 0.0
        wy = v * dy / d if d > 0.0 else 0.0
        c = math.cos(pose.yaw)
        s = math.sin(pose.yaw)
        self.command.set_velocity(c * wx + s * wy, -s * wx + c * wy, 0.0)
        self.feedback_message = f"near mass {self.bb.near_mass:.2f}"
        return Status.RUNNING


class SourceLikely(SeekBehaviour):
    """Succeed when the posterior's mass near the drone (``near_mass``, :class:`Infotaxis`) is at least
    ``declare_mass``: the declaration an intermittent plume suits, the belief that the source is here rather than a
    threshold on a reading."""

    params = (Param("declare_mass", float, 0.5, min=0.0, max=1.0,
                    description="the posterior's mass near the drone that declares the source"),)
    reads = ("near_mass",)
    node_kind = "condition"
    description = "the posterior's mass within declare_radius of the drone >= declare_mass"

    def update(self) -> Status:
        mass = self.bb.near_mass
        if mass is None:
            return Status.FAILURE
        return Status.SUCCESS if mass >= self.p.declare_mass else Status.FAILURE
