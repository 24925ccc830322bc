"""The module paths bt-seek 0.1 had, kept importable with a deprecation warning.

bt-seek's core was flat until 0.2; it is now grouped by concern (``contracts/``, ``tree/``, ``run/``,
``engines/``, ``cli/``: ``docs/architecture.md``). Plugins import from the package root and never
noticed. A script or a generated plugin test that imported a module by its old path
(``bt_seek.runner``, ``bt_seek.world_checker``) still works: the old name is a module that forwards
every attribute to the new one, and importing it warns once (``DeprecationWarning``), naming the
new path.
"""

from __future__ import annotations

import importlib
import importlib.machinery
import sys
import types
import warnings
from typing import Any

#: Names that left their 0.1 module for another one: old module -> {name: its module now}.
SPLIT: dict[str, dict[str, str]] = {"bt_seek.world_checker": {"world_factory": "bt_seek.tree.factory"}}
#: bt-seek 0.1's module -> where it lives now.
MOVED: dict[str, str] = {f"bt_seek.{old}": f"bt_seek.{new}" for old, new in {
    "world": "contracts.world", "sensor": "contracts.sensor", "behaviour": "contracts.behaviour",
    "registry": "contracts.registry", "checker": "contracts.sensor_check", "world_checker": "contracts.world_check",
    "nodes": "tree.nodes", "decorators": "tree.decorators", "subtrees": "tree.subtrees", "xmlfile": "tree.xmlfile",
    "treefile": "tree.treefile", "builder": "tree.builder", "export": "tree.export", "docgen": "tree.docgen",
    "show": "tree.show", "validate": "tree.validate", "runner": "run.runner", "perception": "run.perception",
    "observers": "run.observers", "run_folder": "run.record", "figure": "run.picture",
    "rerun_stream": "run.rerun_stream", "groot2": "run.groot2", "compiled": "engines.compiled",
    "batch": "engines.batch", "scaffold": "cli.scaffold",
}.items()}


class _Forward:
    """The loader of an old path (the loader protocol without importlib.abc, whose import costs every ``bt-seek``
    command 8 ms)."""

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType | None:
        return None  # a fresh module, filled in below

    def exec_module(self, module: types.ModuleType) -> None:
        new = MOVED[module.__name__]
        warnings.warn(f"{module.__name__} is now {new}; import from there (or, for the public names, from "
                      "bt_seek): the old path goes in a later release", DeprecationWarning, stacklevel=2)
        target = importlib.import_module(new)

        elsewhere = SPLIT.get(module.__name__, {})

        def forward(name: str) -> Any:
            if name in elsewhere:
                return getattr(importlib.import_module(elsewhere[name]), name)
            return getattr(target, name)

        module.__getattr__ = forward  # type: ignore[method-assign]
        module.__dict__["__all__"] = getattr(target, "__all__", [n for n in vars(target) if not n.startswith("_")])
        module.__doc__ = f"Moved: see {new}."


class _Finder:
    """The finder of bt-seek 0.1's paths, last on ``sys.meta_path`` (the meta path finder protocol)."""

    def find_spec(self, fullname: str, path: Any, target: Any = None) -> importlib.machinery.ModuleSpec | None:
        if fullname not in MOVED:
            return None
        return importlib.machinery.ModuleSpec(fullname, _Forward())


def install() -> None:
    """Make the old paths importable (after every real module: a real module of that name wins)."""
    if not any(isinstance(f, _Finder) for f in sys.meta_path):
        sys.meta_path.append(_Finder())
