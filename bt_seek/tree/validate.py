"""``bt-seek validate``: every problem in a tree file at once, without running it."""

from __future__ import annotations

from pathlib import Path

from .builder import build_tree
from ..errors import BtSeekError, Diagnostics
from ..contracts.registry import Registry
from .factory import make_sensor, make_world
from .treefile import load_tree_file


def validate_file(path: str | Path, reg: Registry, warnings: list[str] | None = None) -> list[BtSeekError]:
    """The problems of one tree file: structure, node types, names, parameter types and ranges,
    and whether the named sensor and world are installed and accept their options and scenario.
    Warnings (a tree that can end after its first decision, with the drone in the air) go into
    ``warnings`` when it is given.

    A file that cannot be read as a tree file at all (bad syntax, a bad top-level section) gives
    that one problem. Worlds are constructed to check their scenario, so a world must not reach
    hardware in its constructor (connect in ``take_off`` or on first use).
    """
    diag = Diagnostics(collect=True)
    try:
        tf = load_tree_file(path, diagnostics=diag)
    except BtSeekError as exc:
        return [*diag.problems, exc.located(str(path))]
    sensor = None
    if tf.sensor.name:
        try:
            sensor = make_sensor(tf, reg)
        except BtSeekError as exc:
            diag.report(exc.located(tf.path, tf.sensor.line, tf.sensor.col))
    try:
        built = build_tree(tf, reg)
    except BtSeekError as exc:  # a bound on the built tree: the build stopped there
        return [*diag.problems, exc.located(str(path))]
    early = built.early_end(str(path)) if not diag.problems else None
    if early is not None and warnings is not None:
        warnings.append(early)
    try:
        if sensor is not None and tf.world.name:
            make_world(tf, reg, sensor).close()
        elif tf.world.name:
            reg.load("world", tf.world.name)
    except BtSeekError as exc:
        diag.report(exc.located(tf.path, tf.world.line, tf.world.col))
    return diag.problems
