"""The Sensor contract: a named scalar signal with units, a rate and noise.

A sensor plugin declares what it measures once and gives one binding per kind
of world it supports, each a method marked with :func:`binding_for`: the ``sim``
binding returns a :class:`FieldModel` (the source's field plus the sensor's
dynamics and noise); a hardware world asks for its own kind (the ``crazyflie``
binding is a :class:`LogBinding`, the log variables of a deck driver). Each world
declares the kind it needs (:attr:`bt_seek.World.sensor_binding`). A new sensor is
a new plugin registered in ``bt_seek.sensors``; nothing in the core changes.
"""

from __future__ import annotations

import math
import numbers
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, TypeVar

import numpy as np

from ..errors import BtSeekError, ReadingError
from ..params import Param


_F = TypeVar("_F", bound=Callable[..., Any])
_BINDING_MARK = "__bt_seek_binding__"


def binding_for(kind: str) -> Callable[[_F], _F]:
    """Mark a :class:`Sensor` method as the sensor's binding for worlds of ``kind``.

    Example::

        class Co2(Sensor):
            @binding_for("sim")
            def sim_binding(self) -> Co2Model: ...

    The method takes no arguments and returns what that kind of world expects (``sim``: a
    :class:`FieldModel`; ``crazyflie``: a :class:`LogBinding`).
    """

    def mark(fn: _F) -> _F:
        setattr(fn, _BINDING_MARK, kind)
        return fn

    return mark


def reading_problem(value: Any) -> str | None:
    """What is wrong with ``value`` as one sensor reading, or ``None`` when it is a number (an int or a float,
    numpy's included; not a bool). Finite or not is judged apart (see :attr:`Sensor.may_drop_readings`). The one
    contract both ``check-sensor`` and a running world apply."""
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        return None
    shown = repr(value)
    if len(shown) > 40:
        shown = shown[:37] + "..."
    return f"gave a reading that is not a number ({shown}, a {type(value).__name__})"


def code_location(fn: Any) -> str | None:
    """``file:line`` of a function's definition, the file relative to the working folder when under it."""
    import inspect
    from pathlib import Path

    try:
        fn = inspect.unwrap(fn)
        path, line = Path(inspect.getsourcefile(fn) or ""), fn.__code__.co_firstlineno
    except (TypeError, AttributeError, OSError):
        return None
    return f"{shown_path(path)}:{line}"


def shown_path(path: Any) -> str:
    """A path as messages show it: relative to the working folder when it is under it."""
    from pathlib import Path

    path = Path(path)
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except (ValueError, OSError):
        return str(path)


def _warn_unmarked(cls: type, attr: str, kind: str, fn: Any) -> None:
    """The deprecation warning for a binding found by its name only (bt-seek 0.1's convention), pointing at it."""
    import warnings

    from ..errors import BtSeekDeprecationWarning

    code = getattr(fn, "__code__", None)
    message = (f"sensor {cls.__name__}: '{attr}' is a binding by its name only (the bt-seek 0.1 convention); mark it "
               f"@binding_for({kind!r}) (from bt_seek import binding_for): unmarked bindings are refused from bt-seek "
               "1.0 (docs/plugins.md, \"Compatibility\")")
    if code is None:
        warnings.warn(message, BtSeekDeprecationWarning, stacklevel=4)
    else:
        warnings.warn_explicit(message, BtSeekDeprecationWarning, code.co_filename, code.co_firstlineno,
                               module=cls.__module__)


@dataclass(frozen=True)
class Probe:
    """Where and when a simulated world asks a sensor for a reading.

    Attributes:
        t: simulated time (s).
        x, y, z: the sensor's position (m).
        source: the source's position (x, y, z) in metres.
        line_of_sight: ``line_of_sight(a, b)`` is False when an obstacle lies
            on the straight segment between points ``a`` and ``b`` (x, y).
    """

    t: float
    x: float
    y: float
    z: float
    source: tuple[float, float, float]
    line_of_sight: Callable[[tuple[float, float], tuple[float, float]], bool]


class FieldModel(ABC):
    """A sensor's simulation binding: the field, the sensor's dynamics and noise.

    Attributes:
        noise_scale: multiplies every noise term (0 gives the noiseless field
            through the sensor's dynamics); a world sets it from its options.
    """

    noise_scale: float = 1.0
    #: Set by a world with obstacles before :meth:`reset`: ``obstacle_at(x, y)`` says for each point (numpy arrays,
    #: in the world) whether it is inside an obstacle (not the arena's walls), for a field whose flow they block
    #: (a plume's puffs: ``bt_seek_gas``). ``None``: no obstacles, or a world that does not say.
    obstacle_at: Callable[[Any, Any], Any] | None = None
    #: Copied from the sensor's :attr:`Sensor.may_drop_readings` by :meth:`Sensor.binding`: a ``None``
    #: reading is then a dropped sample (read as NaN) rather than a fault.
    may_drop_readings: bool = False
    _failed: bool = False

    def read(self, probe: Probe) -> float:
        """One reading, judged by the contract ``check-sensor`` uses: what a world calls, never :meth:`sample`
        directly. A number comes back as a float (NaN and infinities too: perception drops them for a sensor
        that may drop readings, and stops the run otherwise).

        Once :meth:`sample` has raised or given a non-number, the model reads NaN (a dropped sample) for the
        rest of its episode: the run has ended as the sensor's error, and its world can still land the drone.

        Raises:
            ReadingError: :meth:`sample` gave something that is not a number (a string, even a numeric one,
                an array, a bool, or ``None`` from a sensor that does not declare ``may_drop_readings``).
        """
        if self._failed:
            return math.nan
        try:
            value = self.sample(probe)
        except Exception:
            self._failed = True
            raise
        if type(value) is float:  # noqa: E721 - the common case, decided at once
            return value
        problem = reading_problem(value)
        if problem is None:
            return float(value)
        if value is None and self.may_drop_readings:
            return math.nan
        self._failed = True
        raise ReadingError(f"{problem} at t = {probe.t:.2f} s", where=code_location(type(self).sample))

    def share(self, other: "FieldModel") -> None:
        """Give ``other``, a fresh model of the same sensor for another drone of the same episode (a swarm:
        ``scenario.drones``), what this model drew of the episode's environment, before the world resets it on
        that drone's own stream: the drones then sense one field, each with its own sensor (noise, lag, warmth).
        A heat model shares its day's air, a BLE model its room's shadowing. The default shares nothing, which is
        right for a model whose field has no random part (light) and makes each drone draw its own otherwise. A
        model whose environment cannot be shared yet raises :class:`bt_seek.BtSeekError` saying so."""

    @abstractmethod
    def reset(self, rng: np.random.Generator, probe: Probe) -> None:
        """Start a new episode; ``probe`` is the robot's starting place."""

    @abstractmethod
    def sample(self, probe: Probe) -> float:
        """One reading at ``probe``; called at the sensor's rate, in time order."""

    @abstractmethod
    def expected(self, x: float, y: float, z: float, source: tuple[float, float, float]) -> float:
        """The noiseless steady field at a point (for maps, baselines and checks)."""

    def mean_map(self, xs: Any, ys: Any, z: float, source: tuple[float, float, float]) -> Any:
        """The field's time-mean on the grid ``xs`` x ``ys`` (an H x W array; H = ``len(ys)``), where it is not
        :meth:`expected` (a plume's: its meander spreads the mean wider than the steady plume), or ``None`` (the
        default: pictures shade :meth:`expected`). Called once a picture; it must not draw from the episode's
        streams."""
        return None

    def overlay(self, points: bool = True) -> dict[str, Any]:
        """What this model shows over the map at this moment, for pictures: ``points``, a dict of name ->
        (positions N x 2 in the world, radii N) (a plume's puffs), asked for only when ``points`` is True; and
        ``hit``, whether the field reaches the sensor now (a plume's filament at the drone). The default shows
        nothing. It must not draw from the episode's streams: a run is the same with pictures or without."""
        return {}

    def batch(self, n: int) -> Any:
        """This model for ``n`` episodes at once (a :class:`bt_seek.engines.batch.BatchField`), or ``None``
        when it has no batch form (sweeps of it then run on the reference engine)."""
        return None


@dataclass(frozen=True)
class LogBinding:
    """A sensor's binding on a real robot that reports through named log variables (a Crazyflie).

    Attributes:
        variable: the log variable that carries the reading, ``group.name``
            (the authors' deck drivers: ``HDC2010.temp``, ``BH1750.intensity``,
            ``nrfI2C.rssi``).
        ctype: its C type in the firmware's log table (``float``, ``int8_t``, ...).
        deck: the parameter that tells the deck is attached (``deck.bcHDC2010``),
            or ``None`` when the sensor needs no deck.
        csv: the file name stem of the sensor's column in a flight log
            (``temp`` for ``temp.csv``), as in the authors' recordings.
        scale: multiplies the raw log value into the sensor's units.
    """

    variable: str
    ctype: str
    deck: str | None
    csv: str
    scale: float = 1.0


class Sensor(ABC):
    """A scalar sensor, registered in the ``bt_seek.sensors`` entry-point group.

    Attributes:
        units: the units of the signal (``lux``, ``degC``, ``dBm``, ``packets/s``).
        rate_hz: how often a new reading arrives.
        params: the sensor's options (the ``sensor:`` section of a tree file).
        description: one line for ``bt-seek list``.
        bindings: the kinds of world this sensor can be used in, and the method that gives
            each binding; collected from the methods marked with :func:`binding_for`.

    Args:
        options: the checked values of ``params``.
    """

    units: ClassVar[str] = ""
    rate_hz: ClassVar[float] = 0.0
    params: ClassVar[tuple[Param, ...]] = ()
    description: ClassVar[str] = ""
    bindings: ClassVar[dict[str, str]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "bindings" in vars(cls):  # declared by hand
            return
        found: dict[str, str] = {}
        by_name: dict[str, tuple[str, Any]] = {}
        for klass in reversed(cls.__mro__):
            for attr, value in vars(klass).items():
                kind = getattr(value, _BINDING_MARK, None)
                if isinstance(kind, str):
                    found[kind] = attr
                elif attr.endswith("_binding") and not attr.startswith("_") and callable(value) and klass is not Sensor:
                    by_name[attr[:-len("_binding")]] = (attr, value)
        for kind, (attr, fn) in by_name.items():
            if kind and kind not in found:  # bt-seek 0.1: a binding by its name alone
                found[kind] = attr
                _warn_unmarked(cls, attr, kind, fn)
        cls.bindings = found

    #: Set when a registry loads the plugin: the name it is registered under.
    plugin_name: ClassVar[str | None] = None
    #: True if the sensor may give a non-finite reading for a dropped sample (the filter then skips it);
    #: otherwise a NaN or infinite reading stops the run as a fault of this plugin.
    may_drop_readings: ClassVar[bool] = False

    def __init__(self, options: dict[str, Any] | None = None) -> None:
        from ..params import resolve_options

        self.options = resolve_options(tuple(self.params), options, f"sensor '{self.label()}'")
        if self.options.get("rate_hz"):  # a sensor may declare its rate as an option too
            self.rate_hz = float(self.options["rate_hz"])

    @classmethod
    def label(cls) -> str:
        """The sensor's registered name (its class name if it was not loaded through a registry)."""
        return cls.plugin_name or cls.__name__

    def stream(self, seed: int) -> Any:
        """The random stream the sensor's model draws its noise from in a run of ``seed``: every world
        (and every batch form) seeds the model with this one, so a sensor's draws are the same in
        whichever world computes them. Named by the sensor's class, not by the world."""
        from ..rng import stream

        return stream(seed, "sensor", type(self).__name__)

    @property
    def period(self) -> float:
        """Seconds between two readings (``1 / rate_hz``)."""
        return 1.0 / self.rate_hz

    def binding(self, kind: str) -> Any:
        """This sensor's binding for a world of ``kind``, or a clear error naming the kinds it has."""
        attr = self.bindings.get(kind)
        if attr is None:
            raise BtSeekError(f"sensor {type(self).__name__} cannot be used in a '{kind}' world",
                              choices=self.bindings, wrong=kind)
        made = getattr(self, attr)()
        if isinstance(made, FieldModel) and self.may_drop_readings:
            made.may_drop_readings = True
        return made
