"""bt-seek: behaviour trees for source-seeking robots, built on py_trees.

The public API, which plugins (the built-in ones included) use and nothing
more:

- :class:`SeekBehaviour`, :class:`RunContext`, :class:`Declaration`, :data:`Status`:
  writing behaviours.
- :class:`World`, :class:`FlightState`, :class:`Pose`, :class:`SignalSample`,
  :class:`GroundTruth`, :data:`RANGE_DIRECTIONS`, :data:`HORIZONTAL_BEAMS`,
  :data:`BEAM_ANGLES`: writing worlds.
- :class:`Sensor`, :func:`binding_for`, :class:`FieldModel`, :class:`Probe`: writing sensors.
- :class:`Observer`, :class:`RunStart`, :class:`TickView`, :class:`Perception`: watching runs.
- :class:`Param`, :class:`Section`, :class:`BtSeekError`, :class:`Diagnostics`: declaring and
  checking options, and reporting mistakes to people.
- :class:`SimClock`, :class:`WallClock`, :func:`stream`: time and randomness.
- :func:`load_tree_file`, :class:`Runner`, :func:`make_sensor`, :func:`make_world`:
  running trees from Python (a hardware emulator builds its simulated world with these).
- :class:`LogBinding`, :class:`WorldFault`: sensors on log-variable robots, and
  worlds that must stop a run for safety.
- :func:`write_atomic`: a file written whole or not at all (records plugins add).
- :func:`check_sensor`, :func:`check_world`: holding a sensor or world plugin to the contract.
"""

from .behaviour import READ, WRITE, Declaration, RunContext, SeekBehaviour, Status
from .clock import Clock, SimClock, WallClock
from .errors import BtSeekError, Diagnostics
from .section import Section
from .params import Param
from .rng import stream
from .sensor import FieldModel, LogBinding, Probe, Sensor, binding_for
from .world import (BEAM_ANGLES, HORIZONTAL_BEAMS, RANGE_DIRECTIONS, FlightState, GroundTruth, Pose, SignalSample,
                    World, WorldFault)

__version__ = "0.1.0"


def __getattr__(name: str):  # the runner pulls in more; load it on first use
    if name in ("Runner", "RunResult"):
        from . import runner

        return getattr(runner, name)
    if name in ("check_sensor", "SensorReport"):
        from . import checker

        return getattr(checker, name)
    if name in ("check_world", "WorldReport"):
        from . import world_checker

        return getattr(world_checker, name)
    if name in ("Observer", "RunStart", "TickView"):
        from . import observers

        return getattr(observers, name)
    if name == "Perception":
        from .perception import Perception

        return Perception
    if name in ("make_sensor", "make_world"):
        from . import runner

        return getattr(runner, name)
    if name in ("write_atomic", "check_writable", "trajectory_rows"):
        from . import run_folder

        return getattr(run_folder, name)
    if name == "load_tree_file":
        from .treefile import load_tree_file

        return load_tree_file
    raise AttributeError(name)


__all__ = [
    "BEAM_ANGLES", "HORIZONTAL_BEAMS", "RANGE_DIRECTIONS", "READ", "WRITE", "BtSeekError", "Clock", "Declaration",
    "Diagnostics", "FieldModel", "FlightState", "GroundTruth", "LogBinding", "Observer", "Param", "Pose",
    "Perception", "Probe", "RunContext", "RunStart", "Runner", "RunResult", "Section", "SeekBehaviour", "Sensor",
    "SensorReport", "SignalSample", "SimClock", "Status", "TickView", "WallClock", "World", "WorldFault",
    "WorldReport", "binding_for", "check_sensor", "check_writable", "check_world", "load_tree_file", "make_sensor", "make_world",
    "stream", "trajectory_rows", "write_atomic",
]
