"""bt-seek: behaviour trees for source-seeking robots, built on py_trees.

The public API, which plugins (the built-in ones included) use and nothing
more:

- :class:`SeekBehaviour`, :class:`RunContext`, :data:`Status`: writing behaviours.
- :class:`World`, :class:`Pose`, :class:`SignalSample`, :class:`GroundTruth`,
  :data:`RANGE_DIRECTIONS`, :data:`BEAM_ANGLES`: writing worlds.
- :class:`Sensor`, :class:`FieldModel`, :class:`Probe`: writing sensors.
- :class:`Param`, :class:`Section`, :class:`BtSeekError`: declaring and
  checking options, and reporting mistakes to people.
- :class:`SimClock`, :class:`WallClock`, :func:`stream`: time and randomness.
- :func:`load_tree_file`, :class:`Runner`, :func:`make_sensor`, :func:`make_world`:
  running trees from Python (a hardware emulator builds its simulated world with these).
- :class:`LogBinding`, :class:`WorldFault`: sensors on log-variable robots, and
  worlds that must stop a run for safety.
- :func:`write_atomic`: a file written whole or not at all (records plugins add).
- :func:`check_sensor`: holding a sensor plugin to the contract.
"""

from .behaviour import READ, WRITE, RunContext, SeekBehaviour, Status
from .clock import Clock, SimClock, WallClock
from .config import Section
from .errors import BtSeekError
from .params import Param
from .rng import stream
from .sensor import FieldModel, LogBinding, Probe, Sensor
from .world import BEAM_ANGLES, RANGE_DIRECTIONS, GroundTruth, Pose, SignalSample, World, WorldFault

__version__ = "0.1.0"


def __getattr__(name: str):  # the runner pulls in more; load it on first use
    if name in ("Runner", "RunResult"):
        from . import runner

        return getattr(runner, name)
    if name in ("check_sensor", "SensorReport"):
        from . import checker

        return getattr(checker, name)
    if name in ("make_sensor", "make_world"):
        from . import runner

        return getattr(runner, name)
    if name == "write_atomic":
        from .record import write_atomic

        return write_atomic
    if name == "load_tree_file":
        from .treefile import load_tree_file

        return load_tree_file
    raise AttributeError(name)


__all__ = [
    "BEAM_ANGLES", "RANGE_DIRECTIONS", "READ", "WRITE", "BtSeekError", "Clock", "FieldModel", "GroundTruth",
    "LogBinding", "Param", "Pose", "Probe", "RunContext", "Runner", "RunResult", "Section", "SeekBehaviour", "Sensor",
    "SensorReport", "SignalSample", "SimClock", "Status", "WallClock", "World", "WorldFault", "check_sensor",
    "load_tree_file", "make_sensor", "make_world", "write_atomic",
    "stream",
]
