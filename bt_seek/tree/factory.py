"""Plugins made into the objects a run uses: the tree file's sensor and world, and the guard that
names a plugin when its code raises.

The runner, ``validate``, the checkers and the engines all make their plugins here, so a plugin is
built, and its mistakes are reported, the same way whoever asks.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ..errors import BtSeekError, PluginError, WorldFault
from ..contracts.registry import Registry, registry as default_registry
from ..contracts.sensor import Sensor
from .treefile import TreeFile, load_tree_file
from ..contracts.world import World

__all__ = ["make_batch_world", "make_sensor", "make_world", "plugin_code", "world_factory"]


def make_sensor(tf: TreeFile, reg: Registry | None = None) -> Sensor:
    """The tree file's sensor, with its options checked."""
    reg = reg or default_registry()
    try:
        cls = reg.load("sensor", tf.sensor.name)
    except BtSeekError as exc:
        raise exc.located(tf.path, tf.sensor.line, tf.sensor.col) from None
    options = tf.sensor.options.read(cls.params)
    with plugin_code(reg, "sensor", tf.sensor.name, "its constructor"):
        return cls(options)


class plugin_code:
    """Turns an exception other than BtSeekError, raised inside plugin code, into a PluginError naming it."""

    def __init__(self, reg: Registry, kind: str, name: str, where: str) -> None:
        self.reg, self.kind, self.name, self.where = reg, kind, name, where

    def __enter__(self) -> None:
        return None

    def __exit__(self, typ: Any, exc: BaseException | None, tb: Any) -> bool:
        if exc is None or isinstance(exc, (BtSeekError, KeyboardInterrupt, WorldFault)) or not isinstance(exc, Exception):
            return False
        prov = self.reg.provenance(self.kind, self.name)
        dist = f" ({prov['distribution']} {prov['version']})" if prov.get("distribution", "?") != "?" else ""
        raise PluginError(f"{self.kind} '{self.name}'{dist} raised {typ.__name__} in {self.where}: {exc}") from exc


def make_world(tf: TreeFile, reg: Registry | None = None, sensor: Sensor | None = None) -> World:
    """The tree file's world, carrying ``sensor`` (default: the tree file's own)."""
    reg = reg or default_registry()
    sensor = sensor if sensor is not None else make_sensor(tf, reg)
    try:
        cls = reg.load("world", tf.world.name)
    except BtSeekError as exc:
        raise exc.located(tf.path, tf.world.line, tf.world.col) from None
    options = tf.world.options.read(cls.params)
    try:
        with plugin_code(reg, "world", tf.world.name, "its constructor"):
            return cls(options=options, scenario=tf.scenario, sensor=sensor, seed=tf.run["seed"])
    except PluginError:
        raise
    except BtSeekError as exc:
        raise exc.located(tf.path, tf.scenario.line) from None


def make_batch_world(tf: TreeFile, reg: Registry, sensor: Sensor, seeds: list[int]) -> Any:
    """The tree file's world in its batch form, for ``seeds``; ``None`` when the world class has no
    batch form, or none for this sensor."""
    cls = reg.load("world", tf.world.name)
    make = getattr(cls, "batch", None)
    if make is None:
        return None
    options = tf.world.options.read(cls.params)
    with plugin_code(reg, "world", tf.world.name, "its batch form"):
        return make(options=options, scenario=tf.scenario, sensor=sensor, seeds=seeds)


def world_factory(tree: str, world: str | None = None, overrides: list[str] | None = None,
                  seed: int = 0) -> Callable[[], Any]:
    """A factory of the worlds a tree file's ``world:`` (or ``world``) makes, for :func:`bt_seek.check_world`
    (a world plugin's own tests use it: ``check_world(world_factory("trees/mine.yaml"))``)."""
    def make() -> World:
        return make_world(load_tree_file(tree, world=world, overrides=overrides, seed=seed))

    return make
