"""Plugins, found through Python entry points and loaded lazily.

Worlds, sensors and behaviours all come from entry-point groups
(``bt_seek.worlds``, ``bt_seek.sensors``, ``bt_seek.behaviours``). The core
lists the names without importing anything, imports a plugin only when a tree
asks for it, and checks what it loaded against the contract, so a broken
plugin is reported by name instead of failing somewhere deep in a run.
Built-in plugins are registered exactly like third-party ones.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib.metadata import EntryPoint, entry_points
from typing import Any

from .errors import BtSeekError

GROUPS = {
    "world": "bt_seek.worlds",
    "sensor": "bt_seek.sensors",
    "behaviour": "bt_seek.behaviours",
}


@dataclass(frozen=True)
class PluginInfo:
    kind: str
    name: str
    target: str  # "module:attr"
    distribution: str


class Registry:
    """Names to plugin objects for one entry-point group each."""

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
        return sorted(self._group(kind))

    def info(self, kind: str) -> list[PluginInfo]:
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
        try:
            obj = ep.load()
        except Exception as exc:  # a broken plugin is the plugin's fault; say which
            raise BtSeekError(
                f"{kind} plugin '{name}' ({ep.value}) failed to import: "
                f"{type(exc).__name__}: {exc}"
            ) from exc
        _check(kind, name, ep.value, obj)
        self._loaded[key] = obj
        return obj

    def add(self, kind: str, name: str, obj: Any) -> None:
        """Register an object directly (tests, notebooks); checked like an entry point."""
        _check(kind, name, f"{getattr(obj, '__module__', '?')}:{getattr(obj, '__name__', '?')}", obj)
        self._group(kind)
        self._loaded[(kind, name)] = obj
        self._eps[kind].setdefault(name, EntryPoint(name, f"{obj.__module__}:{obj.__qualname__}",
                                                    GROUPS[kind]))


def _check(kind: str, name: str, target: str, obj: Any) -> None:
    from .behaviour import SeekBehaviour
    from .sensor import Sensor
    from .world import World

    base = {"world": World, "sensor": Sensor, "behaviour": SeekBehaviour}[kind]
    if not (isinstance(obj, type) and issubclass(obj, base)):
        raise BtSeekError(
            f"{kind} plugin '{name}' ({target}) is not a subclass of bt_seek.{base.__name__}"
        )
    for p in getattr(obj, "params", ()):
        if not hasattr(p, "coerce"):
            raise BtSeekError(f"{kind} plugin '{name}' declares a parameter that is not a bt_seek.Param: {p!r}")


_default: Registry | None = None


def registry() -> Registry:
    """The process-wide registry of installed plugins."""
    global _default
    if _default is None:
        _default = Registry()
    return _default
