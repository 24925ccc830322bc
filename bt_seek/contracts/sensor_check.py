"""Conformance checks that hold any sensor plugin to the Sensor contract.

In the spirit of Gymnasium's ``check_env``: a plugin author runs ``check_sensor(MySensor)``
(or ``bt-seek check-sensor NAME``) and gets every way the plugin breaks the contract at once,
each in a sentence that says what to change. bt-seek runs the same checks on its own sensors.

What is checked:

- the declaration: a subclass of :class:`~bt_seek.Sensor` with units, a positive finite
  rate, a one-line description and :class:`~bt_seek.Param` options with unique names and
  defaults that pass their own checks;
- bad options are refused with a :class:`~bt_seek.BtSeekError` (never another exception),
  both by the declaration (wrong type, out of range) and by the constructor;
- the simulation binding: a :class:`~bt_seek.FieldModel` whose readings are finite floats,
  the same for the same seed, sampled at the declared rate for a minute (and at least 1,500 readings),
  at the source, near it and far away, held still and along flown paths; the noiseless field is
  finite and stronger at the source than far from it (the gradient source seeking climbs).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..section import Section
from ..errors import BtSeekError
from ..params import Param
from .sensor import FieldModel, Probe, Sensor, reading_problem

SOURCE = (0.0, 0.0, 0.0)
NEAR, FAR = 0.1, 1000.0


@dataclass
class SensorReport:
    """The outcome of :func:`check_sensor`: ``problems`` empty means the plugin conforms."""

    sensor: str
    problems: list[str] = field(default_factory=list)
    checked: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True when nothing was found."""
        return not self.problems

    def raise_for_problems(self) -> None:
        """Raise a :class:`BtSeekError` listing every problem, if there is one."""
        if self.problems:
            raise BtSeekError(f"sensor {self.sensor} breaks the contract: " + "; ".join(self.problems))


def _probe(t: float, d: float) -> Probe:
    return Probe(t, d, 0.0, 0.3, SOURCE, lambda a, b: True)


def _defaults(params: tuple[Param, ...], options: dict[str, Any] | None) -> dict[str, Any]:
    values = {p.name: p.default for p in params}
    values.update(options or {})
    return values


def _generator(seed: int, place: int) -> np.random.Generator:
    """The generator a place's readings are drawn from: its own stream of ``seed``, so that seven places are seven
    samples of the sensor's noise, not one sample seven times."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([seed, place]) if place else seed))


def _readings(model: FieldModel, seed: int, d: float, period: float, n: int, place: int = 0) -> list[Any]:
    model.reset(_generator(seed, place), _probe(0.0, d))
    return [model.sample(_probe(k * period, d)) for k in range(1, n + 1)]


def check_declaration(cls: Any, report: SensorReport) -> bool:
    """The class, its units, rate, description and parameter declarations. False: nothing more can be checked."""
    bad = report.problems.append
    if not (isinstance(cls, type) and issubclass(cls, Sensor)):
        bad("it is not a subclass of bt_seek.Sensor")
        return False
    if not isinstance(cls.units, str) or not cls.units:
        bad("'units' must name the signal's units (for example 'ppm')")
    rate = cls.rate_hz
    if not isinstance(rate, (int, float)) or not math.isfinite(rate) or rate <= 0:
        bad(f"'rate_hz' must be a positive finite number of readings per second, not {rate!r}")
        return False
    if not (cls.description or (cls.__doc__ or "").strip()):
        bad("it needs a one-line 'description' (or a docstring) for bt-seek list")
    params = tuple(cls.params)
    names = [getattr(p, "name", None) for p in params]
    if not all(isinstance(p, Param) for p in params):
        bad("every entry of 'params' must be a bt_seek.Param")
        return False
    if len(set(names)) != len(names):
        bad(f"parameter names repeat: {sorted(n for n in names if names.count(n) > 1)}")
    for p in params:
        if p.default is not None:
            try:
                p.coerce(p.default)
            except BtSeekError as exc:
                bad(f"the default of '{p.name}' fails its own declaration ({exc.message})")
    report.checked.append("declaration")
    return True


def _wrong_values(p: Param) -> list[Any]:
    wrong: list[Any] = ["not-a-value"] if p.type is not str else [12345]
    if p.min is not None:
        wrong.append(p.min - 1.0 if p.type is float else int(p.min) - 1)
    if p.max is not None:
        wrong.append(p.max + 1.0 if p.type is float else int(p.max) + 1)
    return wrong


def check_option_refusal(cls: Any, report: SensorReport) -> None:
    """Values of the wrong type or out of range are refused by the declaration with a BtSeekError."""
    params = tuple(cls.params)
    for p in params:
        for value in _wrong_values(p):
            section = Section({p.name: value}, file="check", line=1, key_lines={p.name: 1}, where="sensor")
            try:
                section.read(params)
                report.problems.append(f"'{p.name}' = {value!r} was accepted; declare its type/range so it is refused")
            except BtSeekError:
                pass
            except Exception as exc:  # noqa: BLE001 - reporting what a plugin raises is the point
                report.problems.append(f"'{p.name}' = {value!r} raised {type(exc).__name__} instead of a clear "
                                       "BtSeekError")


def build_from_defaults(cls: Any, options: dict[str, Any] | None, report: SensorReport) -> Sensor | None:
    """The sensor built from its defaults (and ``options``), or None with the reason reported."""
    try:
        return cls(_defaults(tuple(cls.params), options))
    except BtSeekError as exc:
        report.problems.append(f"the options given are refused: {exc.message}" if options else
                               f"it cannot be built from its defaults ({exc.message}); pass the required options")
    except Exception as exc:  # noqa: BLE001
        report.problems.append(f"building it from its defaults raised {type(exc).__name__}: {exc}")
    return None


#: The bands of distance the moving probes fly in (m), and the speeds they fly at (m/s): the trees' speeds.
BANDS = {"near": (0.05, 0.5), "mid-range": (1.0, 3.0), "far": (20.0, 50.0)}
SPEEDS = (0.1, 0.2, 0.3)
PATH_SECONDS = 60.0
#: At least this many readings in each place held still and on each path, however slow the sensor: seven places
#: of 1,500 catch a reading that goes bad once in 500 but for one chance in 10^9 (a minute at 1 Hz is 60 readings,
#: and seven minutes missed such a fault two times in five).
MIN_READINGS = 1500


def probe_path(seed: int, band: str, seconds: float, period: float) -> list[Probe]:
    """A seeded random path inside a band of distance from the source, at a flight speed, one probe per reading."""
    rng = np.random.Generator(np.random.PCG64(seed))
    lo, hi = BANDS[band]
    speed = SPEEDS[int(rng.integers(len(SPEEDS)))]
    r, a = rng.uniform(lo, hi), rng.uniform(-math.pi, math.pi)
    x, y, heading = r * math.cos(a), r * math.sin(a), rng.uniform(-math.pi, math.pi)
    out = []
    for k in range(1, int(seconds / period) + 1):
        if rng.random() < period / 2.0:  # a new heading every 2 s on average, as run-and-tumble turns
            heading = rng.uniform(-math.pi, math.pi)
        nx, ny = x + speed * period * math.cos(heading), y + speed * period * math.sin(heading)
        if not lo <= math.hypot(nx, ny) <= hi:  # turn back into the band
            heading += math.pi
            nx, ny = x, y
        x, y = nx, ny
        out.append(Probe(k * period, x, y, 0.3, SOURCE, lambda a, b: True))
    return out


def _fly(model: FieldModel, seed: int, probes: list[Probe], place: int = 0) -> list[Any]:
    model.reset(_generator(seed, place), probes[0])
    return [model.sample(p) for p in probes]


class _ShiftedWallClock:
    """While active, every wall clock of the process reads an hour later and jumps a second at each
    reading: a field that reads the wall clock, or a lag timed by it, then gives other readings."""

    NAMES = ("time", "monotonic", "perf_counter", "process_time")

    def __enter__(self) -> None:
        import itertools
        import time

        self._saved = {n: getattr(time, n) for n in self.NAMES} | {f"{n}_ns": getattr(time, f"{n}_ns")
                                                                    for n in self.NAMES}
        jumps = itertools.count(1)
        for n in self.NAMES:
            real = self._saved[n]
            setattr(time, n, lambda real=real: real() + 3600.0 + next(jumps))
            real_ns = self._saved[f"{n}_ns"]
            setattr(time, f"{n}_ns", lambda real_ns=real_ns: real_ns() + (3600 + next(jumps)) * 1_000_000_000)

    def __exit__(self, *exc: Any) -> None:
        import time

        for n, f in self._saved.items():
            setattr(time, n, f)


def _same(a: list[Any], b: list[Any]) -> bool:
    """Equal reading for reading, NaN equal to NaN (a NaN is reported as a NaN, not as a difference)."""
    return len(a) == len(b) and all(x == y or (isinstance(x, float) and isinstance(y, float) and math.isnan(x)
                                               and math.isnan(y)) for x, y in zip(a, b))


def _undeclared(exc: BaseException, cls: Any) -> str | None:
    """The option an exception shows the sensor reading without declaring it, if that is what happened."""
    if isinstance(exc, KeyError) and exc.args and isinstance(exc.args[0], str):
        if exc.args[0] not in {p.name for p in cls.params}:
            return exc.args[0]
    return None


def check_option_extremes(cls: Any, options: dict[str, Any] | None, report: SensorReport) -> None:
    """Every option at its declared minimum, maximum and a middle value builds a sensor whose binding
    samples a short flight near the source, or is refused with a BtSeekError."""
    params = tuple(cls.params)
    for p in params:
        values = [v for v in (p.min, p.max) if v is not None and math.isfinite(v)]
        if len(values) == 2:
            values.append((values[0] + values[1]) / 2)
        for value in values:
            try:
                sensor = cls(_defaults(params, {**(options or {}), p.name: p.type(value)}))
                if "sim" in sensor.bindings:
                    _fly(sensor.binding("sim"), 0, probe_path(0, "near", 20.0, 1.0 / sensor.rate_hz))
            except BtSeekError:
                pass
            except Exception as exc:  # noqa: BLE001
                key = _undeclared(exc, cls)
                if key is not None:
                    report.problems.append(f"it reads option '{key}', which its params do not declare: "
                                           f"add Param('{key}', ...) to params")
                else:
                    report.problems.append(
                        f"'{p.name}' = {value!r} is allowed by its declaration but makes the sensor raise "
                        f"{type(exc).__name__}: {exc}; narrow the range (min/max) or raise BtSeekError")
    report.checked.append("options across their ranges")


def _sim_model(sensor: Sensor, report: SensorReport) -> FieldModel | None:
    """The sensor's simulation binding, or None with what is wrong with it reported."""
    try:
        model = sensor.binding("sim")
    except Exception as exc:  # noqa: BLE001
        report.problems.append(f"sim_binding() raised {type(exc).__name__}: {exc}")
        return None
    if not isinstance(model, FieldModel):
        report.problems.append(f"sim_binding() must return a bt_seek.FieldModel, not {type(model).__name__}")
        return None
    return model


def _judge(values: list[Any], again: list[Any], sensor: Sensor, where: str, report: SensorReport, seed: int,
           probes: list[Probe] | None, moved: str, fix: str) -> None:
    """The verdict on one run of readings and its repeat: numbers, finite (unless dropped), the same again.
    ``where`` says where they were taken; with ``probes``, the first odd reading's place is named too."""
    kinds = {type(v).__name__ for v in values if reading_problem(v) is not None}
    if kinds:
        report.problems.append(f"readings must be numbers; got {', '.join(sorted(kinds))} {where}")
        return
    odd = [(i, v) for i, v in enumerate(values) if not math.isfinite(v)]
    if odd and not sensor.may_drop_readings:
        i, v = odd[0]
        at = (f" (the first {math.hypot(probes[i].x, probes[i].y):.2f} m from the source, t = {probes[i].t:.1f} s)"
              if probes is not None else "")
        report.problems.append(f"{len(odd)} of {len(values)} readings {where} are {'NaN' if math.isnan(v) else v}{at}: "
                               "return a finite number, or declare may_drop_readings = True if the sensor really "
                               "drops samples")
    if not _same(values, again):
        first = next(i for i, (x, y) in enumerate(zip(values, again)) if not _same([x], [y]))
        when = f" (first at t = {probes[first].t:.1f} s)" if probes is not None else ""
        report.problems.append(f"readings {where} differ between two runs with seed {seed}{moved}{when}: {fix}")


def check_paths(sensor: Sensor, seed: int, report: SensorReport) -> FieldModel | None:
    """A minute of readings (at least :data:`MIN_READINGS`) along seeded paths near, mid-range and far, at flight
    speeds: numbers, finite
    (unless the sensor may drop readings), and the same for the same seed with the wall clock moved."""
    bad = report.problems.append
    model = _sim_model(sensor, report)
    if model is None:
        return None
    period = 1.0 / sensor.rate_hz
    for k, band in enumerate(BANDS):
        probes = probe_path(seed + k, band, max(PATH_SECONDS, MIN_READINGS * period), period)
        try:
            values = _fly(sensor.binding("sim"), seed, probes, 10 + k)
            with _ShiftedWallClock():
                again = _fly(sensor.binding("sim"), seed, probes, 10 + k)
        except Exception as exc:  # noqa: BLE001
            key = _undeclared(exc, type(sensor))
            if key is not None:
                bad(f"it reads option '{key}', which its params do not declare: add Param('{key}', ...) to params")
            else:
                bad(f"flying the {band} path ({BANDS[band][0]:g}-{BANDS[band][1]:g} m) raised "
                    f"{type(exc).__name__}: {exc}")
            continue
        where = f"on the {band} path"
        _judge(values, again, sensor, where, report, seed, probes, " when the wall clock has moved",
               "take time from probe.t, never the wall clock, and all randomness from the generator passed to reset()")
    report.checked.append("paths near, mid-range and far")
    return model


def check_expected_vs_noiseless(sensor: Sensor, report: SensorReport) -> None:
    """``expected()`` is the steady noiseless reading: the mean of the last 20 s of noiseless readings
    held still for two minutes, near and mid-range, within a factor of two (or a tenth of the field's span)."""
    period = 1.0 / sensor.rate_hz
    model = sensor.binding("sim")
    span = abs(float(model.expected(NEAR, 0.0, 0.3, SOURCE)) - float(model.expected(FAR, 0.0, 0.3, SOURCE)))
    for d in (0.3, 2.0):
        model = sensor.binding("sim")
        model.noise_scale = 0.0
        probes = [Probe(k * period, d, 0.0, 0.3, SOURCE, lambda a, b: True) for k in range(1, int(120 / period) + 1)]
        try:
            values = [v for v in _fly(model, 0, probes)[-max(1, int(20 / period)):] if math.isfinite(v)]
            exp = float(model.expected(d, 0.0, 0.3, SOURCE))
        except Exception as exc:  # noqa: BLE001
            report.problems.append(f"the noiseless check {d:g} m from the source raised {type(exc).__name__}: {exc}")
            return
        if not values:
            continue
        mean = sum(values) / len(values)
        off = abs(mean - exp) > 0.1 * span and (exp == 0 or mean == 0 or not 0.5 <= mean / exp <= 2.0)
        if off:
            report.problems.append(
                f"expected() gives {exp:g} {sensor.units} {d:g} m from the source, but the noiseless sample() settles "
                f"at {mean:g}: expected() must return the steady noiseless reading (noise_scale = 0, held still)")
    report.checked.append("expected() against the noiseless readings")


def check_sim_readings(sensor: Sensor, seed: int, report: SensorReport) -> FieldModel | None:
    """A minute of readings (at least :data:`MIN_READINGS`) held still at the source, near it, at 2 m and 1 km:
    numbers, finite, seeded."""
    bad = report.problems.append
    model = _sim_model(sensor, report)
    if model is None:
        return None
    rate = sensor.rate_hz
    period, n = 1.0 / rate, max(MIN_READINGS, int(60.0 * rate))
    for place, d in enumerate((0.0, NEAR, 2.0, FAR)):
        try:
            values = _readings(sensor.binding("sim"), seed, d, period, n, place)
            again = _readings(sensor.binding("sim"), seed, d, period, n, place)
        except Exception as exc:  # noqa: BLE001
            key = _undeclared(exc, type(sensor))
            bad(f"it reads option '{key}', which its params do not declare: add Param('{key}', ...) to params"
                if key is not None else
                f"sampling {d:g} m from the source at {rate:g} Hz raised {type(exc).__name__}: {exc}")
            continue
        _judge(values, again, sensor, f"{d:g} m from the source", report, seed, None, "",
               "take all randomness from the generator passed to reset()")
    return model


def check_expected(model: FieldModel, units: str, report: SensorReport) -> None:
    """The noiseless field is finite, and stronger at the source than far from it."""
    try:
        near = float(model.expected(NEAR, 0.0, 0.3, SOURCE))
        far = float(model.expected(FAR, 0.0, 0.3, SOURCE))
        if not (math.isfinite(near) and math.isfinite(far)):
            report.problems.append("expected() is not finite near the source or far from it")
        elif not near > far:
            report.problems.append(
                f"expected() is not stronger at the source ({near:g} {units}) than {FAR:g} m away ({far:g}): "
                "source seeking climbs the signal, so negate a signal that falls towards the source")
    except Exception as exc:  # noqa: BLE001
        report.problems.append(f"expected() raised {type(exc).__name__}: {exc}")


def check_sensor(cls: Any, options: dict[str, Any] | None = None, *, seed: int = 0,
                 name: str | None = None) -> SensorReport:
    """Check a sensor class against the contract; ``options`` fills any required parameters.

    Runs the ``check_*`` pieces of this module in order and reports every problem at once;
    each piece can be called alone with a :class:`SensorReport`.
    """
    report = SensorReport(name or getattr(cls, "__name__", repr(cls)))
    if not check_declaration(cls, report):
        return report
    check_option_refusal(cls, report)
    sensor = build_from_defaults(cls, options, report)
    if sensor is None:
        return report
    check_option_extremes(cls, options, report)
    if "crazyflie" in sensor.bindings:
        _check_log_binding(sensor, report.problems.append)
        report.checked.append("crazyflie binding")
    if "sim" not in sensor.bindings:
        report.checked.append("no sim binding (checked nothing more)")
        return report
    model = check_sim_readings(sensor, seed, report)
    if model is not None:
        check_expected(model, cls.units, report)
        check_paths(sensor, seed, report)
        check_expected_vs_noiseless(sensor, report)
        report.checked.append("sim binding")
    return report


LOG_CTYPES = ("uint8_t", "uint16_t", "uint32_t", "int8_t", "int16_t", "int32_t", "float", "FP16")


def _check_log_binding(sensor: Any, bad: Any) -> None:
    """A LogBinding that a Crazyflie's log table can hold: ``group.name`` fitting one TOC packet, a log type."""
    import re

    from .sensor import LogBinding

    try:
        b = sensor.binding("crazyflie")
    except Exception as exc:  # noqa: BLE001
        bad(f"crazyflie_binding() raised {type(exc).__name__}: {exc}")
        return
    if not isinstance(b, LogBinding):
        bad(f"crazyflie_binding() must return a bt_seek.LogBinding, not {type(b).__name__}")
        return
    if not re.fullmatch(r"[A-Za-z_]\w*\.[A-Za-z_]\w*", b.variable or ""):
        bad(f"crazyflie_binding(): the log variable {b.variable!r} must be 'group.name'")
    elif len(b.variable) > 25:  # a TOC entry is one 30-byte packet: 4 bytes of header, two NULs
        bad(f"crazyflie_binding(): {b.variable!r} is too long for the firmware's log table (25 characters)")
    if b.ctype not in LOG_CTYPES:
        bad(f"crazyflie_binding(): log type {b.ctype!r} is not one of {', '.join(LOG_CTYPES)}")
    if b.deck is not None and not re.fullmatch(r"deck\.bc\w+", b.deck):
        bad(f"crazyflie_binding(): the deck parameter {b.deck!r} must look like 'deck.bcName'")
    if not re.fullmatch(r"[A-Za-z0-9_-]+", b.csv or ""):
        bad(f"crazyflie_binding(): the flight-log name {b.csv!r} must be a plain file name stem")
    if not (isinstance(b.scale, (int, float)) and math.isfinite(b.scale) and b.scale != 0):
        bad(f"crazyflie_binding(): scale {b.scale!r} must be a finite, non-zero number")
