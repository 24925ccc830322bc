"""Plugins, found through Python entry points and loaded lazily.

Worlds, sensors, behaviours and CLI commands all come from entry-point groups
(``bt_seek.worlds``, ``bt_seek.sensors``, ``bt_seek.behaviours``, ``bt_seek.commands``). The core
lists the names without importing anything, imports a plugin only when a tree
asks for it, and checks what it loaded against the contract, so a broken
plugin is reported by name instead of failing somewhere deep in a run.
Built-in plugins are registered exactly like third-party ones.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points
from typing import Any

from ..errors import BtSeekError, close_matches

GROUPS = {
    "world": "bt_seek.worlds",
    "sensor": "bt_seek.sensors",
    "behaviour": "bt_seek.behaviours",
    "command": "bt_seek.commands",
    "export": "bt_seek.exports",
}


@dataclass(frozen=True)
class PluginInfo:
    """An installed plugin, as its entry point names it (nothing imported).

    Attributes:
        kind: ``world``, ``sensor``, ``behaviour`` or ``command``.
        name: the name it is registered under; target: ``module:attr``.
        distribution: the installed distribution that declares it.
    """

    kind: str
    name: str
    target: str
    distribution: str


class Registry:
    """Names to plugin objects, one entry-point group per kind, loaded on first use and checked then.

    A plugin that breaks its contract (an abstract method left out, a blackboard key nobody
    writes, a parameter declaration that is not a :class:`~bt_seek.Param`...) is refused when it
    is loaded, with a :class:`BtSeekError` that names the plugin, its entry point and every
    problem: the CLI prints it on one line and exits with status 2.
    """

    def __init__(self) -> None:
        self._eps: dict[str, dict[str, EntryPoint]] = {}
        self._loaded: dict[tuple[str, str], Any] = {}

    def _group(self, kind: str) -> dict[str, EntryPoint]:
        if kind not in self._eps:
            found: dict[str, EntryPoint] = {}
            for ep in entry_points(group=GROUPS[kind]):
                found.setdefault(ep.name, ep)  # first distribution wins, deterministically
            self._eps[kind] = found
        return self._eps[kind]

    def names(self, kind: str) -> list[str]:
        """The names registered for ``kind``, sorted (nothing is imported)."""
        return sorted(self._group(kind))

    def info(self, kind: str) -> list[PluginInfo]:
        """What the entry points say of each plugin of ``kind`` (nothing is imported)."""
        out = []
        for name, ep in sorted(self._group(kind).items()):
            dist = ep.dist.name if ep.dist is not None else "?"
            out.append(PluginInfo(kind, name, ep.value, dist))
        return out

    def load(self, kind: str, name: str) -> Any:
        """The plugin object registered as ``name``, imported and checked on first use."""
        key = (kind, name)
        if key in self._loaded:
            return self._loaded[key]
        group = self._group(kind)
        if name not in group:
            raise BtSeekError(f"unknown {kind} '{name}'", choices=group, wrong=name)
        ep = group[name]
        where = f"{kind} plugin '{name}' (entry point {GROUPS[kind]}: {name} = {ep.value})"
        try:
            obj = ep.load()
        except Exception as exc:  # a broken plugin is the plugin's fault; say which
            raise BtSeekError(f"{where} failed to import: {type(exc).__name__}: {exc}") from exc
        self._loaded[key] = obj  # before the check: a behaviour's check may look at the others
        try:
            check_plugin(kind, obj, where, self)
        except BtSeekError:
            del self._loaded[key]
            raise
        if isinstance(obj, type) and kind in ("world", "sensor"):
            obj.plugin_name = name  # for messages that name the plugin
        return obj

    def name_of(self, kind: str, obj: Any) -> str | None:
        """The name a loaded plugin object is registered under, if it is."""
        return next((n for (k, n), o in self._loaded.items() if k == kind and o is obj), None)

    def provenance(self, kind: str, name: str) -> dict[str, str]:
        """Where the plugin ``name`` comes from: its entry point, distribution and version."""
        ep = self._group(kind).get(name)
        if ep is None:
            return {"name": name}
        dist = ep.dist
        return {"name": name, "entry_point": ep.value, "distribution": dist.name if dist is not None else "?",
                "version": dist.version if dist is not None else "?"}

    def add(self, kind: str, name: str, obj: Any) -> None:
        """Register an object directly (tests, notebooks); checked like an entry point."""
        target = f"{getattr(obj, '__module__', '?')}:{getattr(obj, '__qualname__', '?')}"
        check_plugin(kind, obj, f"{kind} plugin '{name}' ({target})", self)
        self._group(kind)
        self._loaded[(kind, name)] = obj
        self._eps[kind].setdefault(name, EntryPoint(name, target, GROUPS[kind]))

    def writers(self, key: str, skip: Any = None) -> list[str]:
        """The installed behaviours that declare they write blackboard ``key`` (imports them all)."""
        out = []
        for name in self.names("behaviour"):
            try:
                cls = self.load("behaviour", name)
            except BtSeekError:
                continue  # its own load reports it
            if cls is not skip and key in getattr(cls, "writes", ()):
                out.append(name)
        return out


def check_plugin(kind: str, obj: Any, where: str, reg: Registry | None = None) -> None:
    """Hold ``obj`` to the contract of ``kind``; one :class:`BtSeekError` names ``where`` and every problem."""
    problems = _CHECKS[kind](obj, reg)
    if problems:
        raise BtSeekError(f"{where} {'; '.join(problems)}")


def _base_class(obj: Any, base: type) -> list[str]:
    if not (isinstance(obj, type) and issubclass(obj, base)):
        return [f"is not a subclass of bt_seek.{base.__name__}"]
    abstract = sorted(getattr(obj, "__abstractmethods__", ()))
    if abstract:
        return [f"does not implement {', '.join(abstract)} (abstract in bt_seek.{base.__name__})"]
    return []


def _params(obj: Any) -> list[str]:
    from ..params import Param

    params = getattr(obj, "params", ())
    if not isinstance(params, tuple):
        return [f"declares params as a {type(params).__name__}, not a tuple of bt_seek.Param"]
    problems, seen = [], set()
    for p in params:
        if not isinstance(p, Param):
            problems.append(f"declares a parameter that is not a bt_seek.Param: {p!r}")
            continue
        if p.name in seen:
            problems.append(f"declares the parameter '{p.name}' twice")
        seen.add(p.name)
        if p.default is not None:
            try:
                p.coerce(p.default)
            except BtSeekError as exc:
                problems.append(f"declares a default its own declaration refuses: {exc}")
    return problems


def _check_world(obj: Any, reg: Registry | None) -> list[str]:
    from .world import World

    problems = _base_class(obj, World)
    if problems:
        return problems
    binding = getattr(obj, "sensor_binding", "")
    if not isinstance(binding, str) or not binding:
        problems.append("declares no sensor_binding (the kind of sensor binding it needs, e.g. 'sim')")
    return problems + _params(obj)


def _check_sensor(obj: Any, reg: Registry | None) -> list[str]:
    from .sensor import Sensor

    problems = _base_class(obj, Sensor)
    if problems:
        return problems
    if not isinstance(obj.units, str) or not obj.units:
        problems.append("declares no units")
    if not obj.bindings:
        problems.append("has no binding: mark a method with @bt_seek.binding_for('sim')")
    return problems + _params(obj)


def _check_behaviour(obj: Any, reg: Registry | None) -> list[str]:
    from .behaviour import SeekBehaviour
    from ..blackboard import PROVIDED_KEYS

    problems = _base_class(obj, SeekBehaviour)
    if problems:
        return problems
    for attr in ("reads", "writes", "shares"):
        keys = getattr(obj, attr, ())
        if not isinstance(keys, tuple) or not all(isinstance(k, str) and k for k in keys):
            problems.append(f"declares {attr} as {keys!r}, not a tuple of key names")
    if problems:
        return problems
    for key in obj.reads:
        if key in PROVIDED_KEYS or key in obj.writes:
            continue
        if reg is None or not reg.writers(key, skip=obj):
            close = close_matches(key, PROVIDED_KEYS)
            hint = f"; did you mean {' or '.join(repr(c) for c in close)}?" if close else ""
            problems.append(f"reads blackboard key '{key}', which neither the runner nor any installed behaviour "
                            f"writes{hint} (the runner writes: {', '.join(sorted(PROVIDED_KEYS))})")
    for key in getattr(obj, "shares", ()):
        if key not in obj.writes:
            problems.append(f"shares blackboard key '{key}', which it does not write (its writes: "
                            f"{', '.join(obj.writes) or 'none'}): a drone shares only what its own behaviours write")
    if not problems and getattr(obj, "shares", ()):
        from ..radio import check_shares

        try:
            check_shares(obj.shares, "shares")
        except BtSeekError as exc:
            problems.append(str(exc))
    if obj.node_kind not in ("action", "condition"):
        problems.append(f"declares node_kind {obj.node_kind!r} (valid: action, condition)")
    return problems + _actions(obj) + _params(obj)


def _actions(obj: Any) -> list[str]:
    """A behaviour's action, phases, their colours and its decision kind, as the base class documents them."""
    import re
    import warnings

    from ..errors import BtSeekDeprecationWarning

    problems = []
    action, phases = getattr(obj, "action", None), getattr(obj, "phases", ())
    if action is not None and not (isinstance(action, str) and action):
        problems.append(f"declares action {action!r}, not a name")
    if not isinstance(phases, tuple) or not all(isinstance(p, str) and p for p in phases):
        problems.append(f"declares phases {phases!r}, not a tuple of action names")
    elif phases and not isinstance(action, str):
        problems.append("declares phases but no action (the first phase)")
    colour = getattr(obj, "action_colour", None)
    shown = (action, *phases) if isinstance(phases, tuple) else (action,)
    colours = colour if isinstance(colour, dict) else {action: colour} if colour is not None else {}
    for name, c in colours.items():
        if name not in shown:
            problems.append(f"declares action_colour for {name!r}, not its action or one of its phases")
        elif not (isinstance(c, str) and _colour_like(c)):
            problems.append(f"declares action_colour {c!r}, not a colour ('#rrggbb' or a matplotlib colour name)")
    decision = getattr(obj, "decision", None)
    if decision is not None and not isinstance(decision, str):
        problems.append(f"declares decision {decision!r}, not a name")
    elif decision is not None and not re.fullmatch(r"[a-z][a-z0-9_]{0,31}", decision):
        # counted as given, as before 0.3; a name the docs allow reads the same in every record
        warnings.warn(f"{obj.__name__} declares decision {decision!r}: a decision is a lowercase name "
                      "([a-z][a-z0-9_]*, at most 32 characters); it is counted as given", BtSeekDeprecationWarning,
                      stacklevel=4)
    return problems


def _colour_like(text: str) -> bool:
    """A colour summary.png can draw: ``#rgb``, ``#rrggbb`` (or with alpha), or a name matplotlib knows."""
    import re

    if re.fullmatch(r"#(?:[0-9a-fA-F]{3,4}|[0-9a-fA-F]{6}|[0-9a-fA-F]{8})", text):
        return True
    from matplotlib.colors import is_color_like

    return is_color_like(text)


def _check_command(obj: Any, reg: Registry | None) -> list[str]:
    import click

    if not isinstance(obj, click.Command):
        return [f"is a {type(obj).__name__}, not a click command"]
    return []


def _check_export(obj: Any, reg: Registry | None) -> list[str]:
    if not callable(obj):
        return [f"is a {type(obj).__name__}, not a function of a bt_seek.CExport"]
    return []


_CHECKS = {"world": _check_world, "sensor": _check_sensor, "behaviour": _check_behaviour,
           "command": _check_command, "export": _check_export}


_default: Registry | None = None


def registry() -> Registry:
    """The process-wide registry of installed plugins."""
    global _default
    if _default is None:
        _default = Registry()
    return _default
