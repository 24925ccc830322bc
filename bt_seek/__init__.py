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
- :class:`Command`, :data:`READ`, :data:`WRITE`: a behaviour's command path and its blackboard access.
- :class:`Param`, :class:`Section`, :class:`BtSeekError`, :class:`Diagnostics`: declaring and
  checking options, and reporting mistakes to people.
- :class:`Clock`, :class:`SimClock`, :class:`WallClock`, :func:`stream`: time and randomness.
- :func:`load_tree_file`, :class:`Runner`, :class:`RunResult`, :func:`make_sensor`, :func:`make_world`:
  running trees from Python (a hardware emulator builds its simulated world with these).
- :class:`LogBinding`, :class:`WorldFault`: sensors on log-variable robots, and
  worlds that must stop a run for safety.
- :func:`write_atomic`, :func:`check_writable`, :func:`trajectory_rows`: a file written whole or not at
  all (records plugins add), a folder checked before a run writes it, a record's trajectory read back.
- :func:`check_sensor`, :class:`SensorReport`, :func:`check_world`, :class:`WorldReport`,
  :func:`world_factory`: holding a sensor or world plugin to the contract, what the check found,
  and the worlds a tree file makes, to check; :func:`check_behaviour`, :class:`BehaviourReport`: a
  behaviour's batch and C forms held to its reference.
- :class:`BatchWorld`, :class:`BatchField`, :class:`PerEpisodeField`, :class:`BatchDraws`, :class:`BatchStatus`:
  batch forms of worlds and sensor models (:mod:`bt_seek.contracts.batch`), for the batch engine that runs sweeps
  many episodes at a time (:mod:`bt_seek.engines.batch`, whose :class:`Batch` is the flight state it keeps);
  :class:`BatchLeaf`, a behaviour's batch form, is deprecated: no engine runs it.
- :class:`CForm`: a behaviour's C form, for the C back end that runs a tree on the drone's own
  microcontroller (``bt-seek export --format c``, ``bt-seek run --engine c``); :class:`CExport`: what an export
  format plugin (entry point group ``bt_seek.exports``, the crazyflie plugin's ``crazyflie-app``) is given; :func:`onboard_flight`,
  :class:`OnboardFlight`: that app, loaded on the host, for a simulated drone to run (``cfsim --onboard``).
"""

__version__ = "0.3.0"  # the one source of the version (pyproject.toml reads it); CHANGELOG.md says what each brought

from .moved import install as _install_moved

_install_moved()  # bt-seek 0.1's module paths (bt_seek.runner, ...) still import, with a warning

# Every public name is loaded on first use (PEP 562), so that ``import bt_seek`` and ``bt-seek --help``
# cost what they use: numpy and py_trees come in with the first name that needs them.
_HOME = {
    **dict.fromkeys(("READ", "WRITE", "Command", "Declaration", "RunContext", "SeekBehaviour", "Status"), "contracts.behaviour"),
    **dict.fromkeys(("Clock", "SimClock", "WallClock"), "clock"),
    **dict.fromkeys(("BtSeekDeprecationWarning", "BtSeekError", "BtSeekWarning", "Diagnostics", "NotCompilable",
                     "PluginError", "ReadingError", "WorldFault"), "errors"),
    "Section": "section",
    "Param": "params",
    "stream": "rng",
    **dict.fromkeys(("RADIO_PARAMS", "Radio", "RadioSettings", "TEAM_MAX"), "radio"),
    **dict.fromkeys(("FieldModel", "LogBinding", "Probe", "Sensor", "binding_for"), "contracts.sensor"),
    **dict.fromkeys(("BEAM_ANGLES", "HORIZONTAL_BEAMS", "RANGE_DIRECTIONS", "FlightState", "GroundTruth", "Pose",
                     "SignalSample", "World"), "contracts.world"),
    **dict.fromkeys(("Runner", "RunResult"), "run.runner"),
    **dict.fromkeys(("make_sensor", "make_world", "world_factory"), "tree.factory"),
    **dict.fromkeys(("check_sensor", "SensorReport"), "contracts.sensor_check"),
    **dict.fromkeys(("check_world", "WorldReport"), "contracts.world_check"),
    **dict.fromkeys(("check_behaviour", "BehaviourReport"), "run.behaviour_check"),
    **dict.fromkeys(("Observer", "RunStart", "TickView"), "run.observers"),
    "Perception": "run.perception",
    **dict.fromkeys(("BatchDraws", "BatchField", "BatchLeaf", "BatchStatus", "BatchWorld", "PerEpisodeField"),
                    "contracts.batch"),
    "Batch": "engines.batch",
    "write_atomic": "files",
    **dict.fromkeys(("check_writable", "trajectory_rows"), "run.record"),
    "load_tree_file": "tree.treefile",
    "CForm": "contracts.cform",
    "CExport": "engines.c.export",
    **dict.fromkeys(("OnboardFlight", "onboard_flight"), "engines.c.host"),
}


#: Public names that went, kept importable with a deprecation warning: name -> (module, name, why).
_GONE = {"PerEpisodeLeaf": ("contracts.batch", "BatchLeaf",
                            "bt_seek.PerEpisodeLeaf is gone: the batch engine ticks a tree's C and runs no leaf per "
                            "episode (a tree with a node that has no C runs on the reference engine); this name is "
                            "now BatchLeaf, and goes in a later release")}


def __getattr__(name: str):
    if name in _GONE:
        import importlib
        import warnings

        from .errors import BtSeekDeprecationWarning

        module, real, why = _GONE[name]
        warnings.warn(why, BtSeekDeprecationWarning, stacklevel=2)
        return getattr(importlib.import_module(f".{module}", __name__), real)
    home = _HOME.get(name)
    if home is None:
        raise AttributeError(f"module 'bt_seek' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f".{home}", __name__), name)
    globals()[name] = value  # once loaded, a plain attribute
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_HOME))


#: The public names: the keys of the one table above.
__all__ = sorted(_HOME)
