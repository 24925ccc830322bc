"""The tree on board (``bt-seek cfsim TREE --onboard``): the simulated drone runs the tree's C as its app.

The app is :func:`bt_seek.onboard_flight`: the tree's C and the flight around it (``bt_seek_flight.c``),
the same files the Crazyflie app of ``bt-seek export --format crazyflie-app`` compiles into the firmware,
built for this machine. As the firmware app does, it:

- adds the parameter group ``btseek`` (``run``, ``seed``, the fail-safes' settings and the tree's
  parameters) and the log group ``btseek`` (``decision``, ``action``, ``status``, ``phase``, ``end``,
  ``ticks``, ``decisions``, ``signal``, ``filtered``) to the drone's tables, for cflib to set and watch;
- starts when ``btseek.run`` is set to 1, and ticks at the tree's rate on the drone's own values (the state
  estimate, the Multi-ranger in mm, the sensor deck's log variable, ``pm.vbat``), as its log variables give them;
- sends its setpoints itself, above the radio's priority: while it flies, setpoints from the link are
  ignored (and counted), as the firmware's commander ignores a lower priority.

Each tick is taken at its own time on the drone's clock, with the world advanced to that instant first, so
the flight does not depend on when the serve loop happens to wake.
"""

from __future__ import annotations

import math
from typing import Any

from bt_seek import RANGE_DIRECTIONS

from .. import crtp
from .common import RANGE_NONE_MM, Setpoint, flight_height

RUNNING_PHASES = (1, 2)  # BT_PHASE_RUNNING, BT_PHASE_LANDING


class OnboardService:
    """The on-board app. A mixin of :class:`~bt_seek_crazyflie.peer.CrazyfliePeer`: its methods share the peer's state.
    The peer sets ``self.onboard`` (a :class:`bt_seek.OnboardFlight`) or ``None``."""

    onboard: Any = None

    def _onboard_setup(self) -> None:
        self._app_run = 0
        self._app_seed = 0
        self._app_next: float | None = None
        self._app_last_reading = -1e9
        self._app_frozen: float | None = None  # the sensor variable's last value when the deck stalled
        self.onboard_runs: list[dict[str, Any]] = []
        self.link_setpoints_ignored = 0

    def _onboard_params(self) -> list[crtp.ParamVar]:
        app = self.onboard
        if app is None:
            return []

        def on_run(value: float) -> None:
            self._app_run = int(value)
            if self._app_run:
                self.event(self.clock.now(), "onboard", "btseek.run = 1")

        settings = app.settings
        return [crtp.ParamVar("btseek", "run", "uint8_t", 0, on_write=on_run),
                crtp.ParamVar("btseek", "seed", "uint32_t", 0),
                crtp.ParamVar("btseek", "drone", "uint8_t", getattr(self, "drone", 0)),
                *(crtp.ParamVar("btseek", k, "float", v) for k, v in settings.items()),
                *(crtp.ParamVar("btseek", k, "float", v) for k, v in sorted(app.params.items()))]

    def _onboard_logs(self) -> list[crtp.LogVar]:
        app = self.onboard
        if app is None:
            return []

        def field(name: str):
            return lambda: app.get(name)

        def pc(name: str):
            def read() -> float:
                v = getattr(app.perception(), name)
                return v if v == v else math.nan
            return read

        return [crtp.LogVar("btseek", "decision", "int16_t", field("decision")),
                crtp.LogVar("btseek", "action", "int16_t", field("action")),
                crtp.LogVar("btseek", "status", "int8_t", field("status")),
                crtp.LogVar("btseek", "phase", "uint8_t", field("phase")),
                crtp.LogVar("btseek", "end", "uint8_t", field("end")),
                crtp.LogVar("btseek", "ticks", "uint32_t", field("ticks")),
                crtp.LogVar("btseek", "decisions", "uint32_t", field("decisions")),
                crtp.LogVar("btseek", "signal", "float", pc("signal")),
                crtp.LogVar("btseek", "filtered", "float", pc("filtered"))]

    def _onboard_active(self) -> bool:
        return self.onboard is not None and self.onboard.get("phase") in RUNNING_PHASES

    def _onboard_step(self, now: float) -> None:
        """Take every app tick due by ``now``, each at its own instant."""
        app = self.onboard
        period = app.period_ms / 1000.0
        if self._app_next is None:
            self._app_next = math.ceil(now / period) * period
        while self._app_next <= now:
            t = self._app_next
            self._app_next = t + period
            if t > self._t_phys:  # the world at the tick's instant
                self._advance_world(t)
            self._onboard_tick(t)

    def _onboard_tick(self, t: float) -> None:
        app = self.onboard
        ms = int(round(t * 1000))
        phase = app.get("phase")
        if phase == 0 and self._app_run:
            params = {k: self.param(f"btseek.{k}") for k in app.params}
            s = {k: app.setting(k, self.param(f"btseek.{k}")) for k in ("sensor_timeout", "min_vbat", "land_velocity",
                                                                          "max_time")}
            app.set(sensor_timeout_ms=s["sensor_timeout"] * 1000, min_vbat=s["min_vbat"],
                    land_velocity=s["land_velocity"], max_time_ms=s["max_time"] * 1000,
                    drone=self.param("btseek.drone"))
            app.start(int(self.param("btseek.seed")), ms, params)
            self.onboard_runs.append({"t_run": t, "setpoints_before": self.setpoints_total,
                                      "link_setpoints_after": 0, "end": None, "t_end": None})
            self._app_last_reading = -1e9
            self.event(t, "onboard", f"the tree starts (seed {int(self.param('btseek.seed'))})")
        b = app.board
        b.run = self._app_run
        b.reading = self._app_reading()
        # a reading arrives once a sensor period unless the deck has stalled (the app judges silence by arrival)
        b.reading_new = int(not self._sensor_stalled
                            and t * 1000 - self._app_last_reading * 1000 >= app.sensor_period_ms - 1e-6)
        if b.reading_new:
            self._app_last_reading = t
        b.x, b.y, b.z, b.yaw_deg = self._estimate()
        ranges = self.world.ranges()
        for k, d in enumerate(RANGE_DIRECTIONS):
            r = ranges.get(d)
            b.range_mm[k] = RANGE_NONE_MM if r is None else int(min(r * 1000.0, 65535))
        b.vbat = self.vbat
        hub = getattr(self, "p2p", None)
        if hub is not None:  # what the teammates' apps broadcast and the radio brought, as the P2P callback would
            for payload in hub.arrived(self, t):
                app.hear(payload)
        before = app.get("phase")
        sp = app.step(ms)
        if hub is not None:
            told = app.tell()
            if told:
                hub.send(self, t, told)
        if sp.send and not self.crashed:
            self._setpoint(Setpoint(t, "onboard", sp.vx, sp.vy, sp.yaw_rate_deg, flight_height(sp.z)))
        if sp.motors_off:
            self._record_sp(Setpoint(t, "onboard_stop"))
            if not self.world.landed:
                self._motors_off(t)
            self._stopped_motors = True  # commanderRelaxPriority: the link may take over again
        after = app.get("phase")
        if before in RUNNING_PHASES and after not in RUNNING_PHASES and self.onboard_runs:
            run = self.onboard_runs[-1]
            run["end"], run["t_end"], run["ticks"] = app.end_name, t, app.get("ticks")
            run["decisions"] = app.get("decisions")
            self.event(t, "onboard", f"the run ends: {run['end']}")

    def _app_reading(self) -> float:
        """The sensor deck's log variable as the app reads it (frozen while the deck is stalled)."""
        s = self.world.signal()
        value = math.nan if s is None else s.value / self.binding.scale
        if self._sensor_stalled:
            if self._app_frozen is None:
                self._app_frozen = value
            return self._app_frozen
        self._app_frozen = None
        return value

    def _link_setpoint_while_onboard(self, sp: Setpoint) -> bool:
        """A setpoint from the link while the app flies: counted and recorded, not flown (the app's priority is
        higher). True when it was such a setpoint."""
        if sp.kind.startswith("onboard") or not self._onboard_active():
            return False
        self.link_setpoints_ignored += 1
        if self.onboard_runs:
            self.onboard_runs[-1]["link_setpoints_after"] += 1
        self._record_sp(sp)
        return True

    def onboard_report(self) -> dict[str, Any] | None:
        """What the app did: each run (when btseek.run started it, how it ended, and how many setpoints came over
        the link while it flew), for peer.json."""
        if self.onboard is None:
            return None
        return {"phase": self.onboard.phase_name, "end": self.onboard.end_name,
                "runs": list(self.onboard_runs), "link_setpoints_ignored": self.link_setpoints_ignored,
                "p2p": {"heard": self.onboard.get("heard"), "ignored": self.onboard.get("ignored"),
                        "told": self.onboard.get("told"), "shared_heard": self.onboard.get("shared_heard"),
                        "shared_told": self.onboard.get("shared_told")}}
