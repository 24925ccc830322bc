"""``bt-seek export --format c`` and the export formats plugins add (``--format crazyflie-app``, the crazyflie
plugin's): a tree's C, written as a folder.

A plugin's format is a function found through the entry point group ``bt_seek.exports``: it is given a
:class:`CExport` (the tree's C, its settable parameters and their ranges, the sensor, and the runtime's portable
files) and returns the folder's files. The core knows no firmware: the Crazyflie app's glue is the plugin's.

A folder is written whole or not at all: into a temporary folder beside it, then renamed into place.
An existing folder is refused; with ``--force`` it is replaced only if it holds an earlier export
(its ``bt_seek_tree.json``), so a mistyped ``-o`` never deletes someone's files.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ...errors import BtSeekError, NotCompilable
from .generate import c_comment, c_sources, c_string, runtime_text
from .settings import APP_SETTINGS, sensor_period_ms

#: The folder formats the core writes itself; plugins add theirs (``bt_seek.exports``).
FORMATS = ("c",)


@dataclass(frozen=True)
class CExport:
    """What an export format plugin is given (``bt_seek.exports``): a tree's C and what goes around it.

    Attributes:
        tree: the tree file (:class:`~bt_seek.tree.treefile.TreeFile`: ``name``, ``path``, ``run``, ``sensor``).
        sources: the tree's C (``bt_seek.h``, ``bt_seek_runtime.c``, ``bt_seek_tree.c``/``.h``, ``bt_seek_tree.json``),
            file name -> text, its parameters' values written in.
        defaults: the tree's settable numeric parameters and their values (an app's parameters).
        ranges: each one's range (the narrowest its nodes' Params declare).
        sensor: the tree's sensor (:class:`bt_seek.Sensor`); its bindings say what an app reads.
        app_settings: the on-board flight's own settings (``max_time``, ``sensor_timeout``, ``min_vbat``,
            ``land_velocity``) and their ranges, which ``bt_seek_flight.c`` and ``cfsim --onboard`` use.
    """

    tree: Any
    sources: dict[str, str]
    defaults: dict[str, float]
    ranges: dict[str, tuple[float, float]]
    sensor: Any
    app_settings: dict[str, tuple[float, float]]

    @staticmethod
    def runtime(name: str) -> str:
        """One of the runtime's portable files (``bt_seek_flight.c``, ``bt_seek_flight.h``)."""
        return runtime_text(name)

    @staticmethod
    def c_string(text: str) -> str:
        """``text`` as a safe C string literal (no trigraph, no splice, no escape reading on)."""
        return c_string(text)

    @staticmethod
    def c_comment(text: str) -> str:
        """``text`` made safe inside a C comment."""
        return c_comment(text)

    def sensor_period_ms(self) -> int:
        """How often the on-board flight counts a new reading of the sensor (whole 10 ms, 10 ms to 2.5 s)."""
        return sensor_period_ms(self.sensor.rate_hz)


def tree_sources(tf: Any, reg: Any, values: str = "literal") -> tuple[dict[str, str], Any, Any]:
    """The C of ``tf``'s tree, its built tree and its program; ``values="table"``: as ``--engine c`` builds it
    (:func:`~bt_seek.engines.c.generate.c_sources`).

    Raises:
        BtSeekError: a node has no C form (named), with the tree file's name.
    """
    from ...tree.builder import build_tree
    from ..compiled import compile_tree

    built = build_tree(tf, reg)
    try:
        program = compile_tree(built.root, "c")
        return c_sources(program, tf.name, built.core["window"], built.followers, tf.run["tick_hz"], values), built, program
    except NotCompilable as exc:
        raise BtSeekError(f"{tf.path}: cannot export to C: {exc}") from None


def folder_formats(reg: Any) -> list[str]:
    """The folder formats ``export`` writes: ``c`` and each plugin's (``bt_seek.exports``)."""
    return [*FORMATS, *sorted(reg.names("export"))]


def export_files(tf: Any, reg: Any, fmt: str) -> dict[str, str]:
    """The files of an export of ``tf`` in format ``fmt`` (relative path -> text): ``c``, the tree's C; any other,
    the plugin format of that name, given the tree's :class:`CExport`."""
    if fmt not in FORMATS and fmt not in reg.names("export"):
        raise BtSeekError(f"no export format '{fmt}'", choices=folder_formats(reg), wrong=fmt)
    sources, built, program = tree_sources(tf, reg)
    if fmt == "c":
        return sources
    from ...tree.factory import make_sensor

    exporter = reg.load("export", fmt)
    defaults = param_defaults(sources, program)
    files = exporter(CExport(tf, sources, defaults, param_ranges(program, defaults), make_sensor(tf, reg),
                             dict(APP_SETTINGS)))
    if not isinstance(files, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in files.items()):
        raise BtSeekError(f"export format '{fmt}' (a plugin's) gave {type(files).__name__}, not a dict of file names "
                          "to texts")
    return files


def param_defaults(sources: dict[str, str], program: Any) -> dict[str, float]:
    """The tree's settable numeric parameters (those its nodes take from the tree file) and their values:
    what the app exposes as ``btseek.<name>``."""
    manifest = json.loads(sources["bt_seek_tree.json"])
    values: dict[str, float] = {}
    by_name = {nd.name: nd for nd in program.leaves}
    for key, nodes in manifest["parameters"].items():
        for node_name in nodes:
            value = by_name[node_name].params.get(key) if node_name in by_name else None
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                values[key] = float(value)
                break
    return values


def param_ranges(program: Any, defaults: dict[str, float]) -> dict[str, tuple[float, float]]:
    """Each settable parameter's range: the narrowest of the ranges its nodes' Params declare (unbounded: the
    float range). A value the app is given outside it, or not a number, is replaced by the tree file's."""
    out: dict[str, tuple[float, float]] = {}
    for key in defaults:
        lo, hi = -3.0e38, 3.0e38
        for leaf in program.leaves:
            for p in type(leaf.source).params:
                if p.name == key:
                    lo = max(lo, -3.0e38 if p.min is None else float(p.min))
                    hi = min(hi, 3.0e38 if p.max is None else float(p.max))
        out[key] = (lo, hi)
    return out


def write_folder(files: dict[str, str], out: Path, force: bool) -> None:
    """Write ``files`` as the folder ``out``, whole or not at all."""
    out = Path(out)
    if out.exists() or out.is_symlink():
        if not force:
            raise BtSeekError(f"-o {out}: exists; choose another folder or pass --force to replace an earlier export")
        if out.is_symlink() or not out.is_dir() or not (out / "bt_seek_tree.json").is_file():
            raise BtSeekError(f"-o {out}: exists and is not an earlier bt-seek export (no bt_seek_tree.json): "
                              "not replaced")
    from ...files import write_folder

    write_folder(out, files, f"-o {out}")
