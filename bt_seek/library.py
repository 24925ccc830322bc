"""The trees and scenarios that come with bt-seek, wherever it is installed.

They travel in the package (``bt_seek/shipped/``; in a checkout those are links to ``trees/`` and
``scenarios/``), so a wheel installed outside the checkout runs them too:

- ``bt-seek run heat`` runs the built-in tree ``heat`` (``trees/heat.yaml``); ``heat.xml`` its XML
  twin, ``baselines/heat-oracle`` one of the baselines;
- ``bt-seek run trees/heat.yaml`` runs the file where there is one, and the built-in file of that
  name where there is none (it says so on stderr);
- ``--scenario clutter-10`` finds the built-in scenarios after ``./scenarios`` and the tree's own.

The look-up is by file name only: nothing here imports a plugin.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

from .errors import BtSeekError

SHIPPED = Path(__file__).parent / "shipped"
TREES = SHIPPED / "trees"
SCENARIOS = SHIPPED / "scenarios"
_SUFFIXES = (".yaml", ".yml", ".xml")


def tree_files() -> dict[str, Path]:
    """The built-in trees by name: ``heat`` -> trees/heat.yaml, ``heat.xml`` -> trees/heat.xml,
    ``baselines/heat-oracle`` -> trees/baselines/heat-oracle.yaml (the paper-flights files are
    parameter files, not trees: see :func:`params_files`)."""
    found: dict[str, Path] = {}
    for folder in (TREES, TREES / "baselines"):
        prefix = "" if folder == TREES else folder.name + "/"
        for f in sorted(folder.glob("*.yaml")) if folder.is_dir() else ():
            found[prefix + f.stem] = f
        for f in sorted(folder.glob("*.xml")) if folder.is_dir() else ():
            found[prefix + f.name] = f
    return found


def params_files() -> dict[str, Path]:
    """The built-in parameter files (``--params``): the constants of each of the paper's flights."""
    folder = TREES / "paper-flights"
    return {f"paper-flights/{f.stem}": f for f in sorted(folder.glob("*.yaml"))} if folder.is_dir() else {}


def scenario_files() -> dict[str, Path]:
    """The built-in scenarios by name (``clutter-10`` -> scenarios/clutter-10.yaml)."""
    return {f.stem: f for f in sorted(SCENARIOS.glob("*.yaml"))} if SCENARIOS.is_dir() else {}


def _shipped_twin(arg: str) -> Path | None:
    """The built-in file a missing path names: ``trees/heat.yaml`` (or ``heat.yaml``) is the shipped
    trees/heat.yaml; a path that leaves the shipped folder names nothing."""
    parts = Path(arg).parts
    if parts and parts[0] == "trees":
        parts = parts[1:]
    if not parts or any(p in ("..", "") or os.sep in p for p in parts) or Path(arg).is_absolute():
        return None
    candidate = TREES.joinpath(*parts)
    return candidate if candidate.suffix in _SUFFIXES and candidate.is_file() else None


def resolve_tree(arg: str | Path, what: str = "tree") -> Path:
    """The tree file ``arg`` names: an existing path; else a built-in name (``heat``); else the
    built-in file of that relative path (``trees/heat.yaml`` outside a checkout), said on stderr.
    Anything else is refused with the built-in names as the valid choices."""
    text = str(arg)
    path = Path(text)
    if path.exists():
        return path
    table = tree_files() if what == "tree" else params_files()
    if text in table:
        return table[text]
    twin = _shipped_twin(text)
    if twin is not None:
        print(f"bt-seek: {text} is not here; using the built-in {what} file {twin}", file=sys.stderr)
        return twin
    if path.suffix in _SUFFIXES or os.sep in text:
        raise BtSeekError(f"no such file, nor a built-in {what} (bt-seek trees lists them)", file=text,
                          choices=sorted(table))
    raise BtSeekError(f"unknown built-in {what} '{text}' and no such file", choices=sorted(table), wrong=text)


def describe(path: Path) -> str:
    """A built-in file's ``description:`` (its first line that has one), without reading it as a tree."""
    try:
        for line in path.read_text(encoding="utf-8").splitlines():
            if line.startswith("description:"):
                return line.split(":", 1)[1].strip()
    except OSError:
        return ""
    return ""


def listing() -> list[tuple[str, str, Any]]:
    """(section, name, description) for ``bt-seek trees``: trees, parameter files, scenarios."""
    rows: list[tuple[str, str, Any]] = []
    for name, f in tree_files().items():
        if f.suffix != ".xml":
            rows.append(("tree", name, describe(f)))
    for name, f in params_files().items():
        first = f.read_text(encoding="utf-8").splitlines()[:1]
        rows.append(("params", name, first[0].lstrip("# ").strip() if first else ""))
    for name, f in scenario_files().items():
        rows.append(("scenario", name, describe(f)))
    return rows
