"""Sweep grids: ``--grid key=v1,v2`` options as cells, and the seed of every episode.

A cell is one combination of grid values; every episode is seeded from (sweep seed, cell,
episode) alone, so the numbers are the same whatever the worker count or backend.
"""

from __future__ import annotations

import itertools
import json
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import BtSeekError
from ..tree.treefile import parse_override


@dataclass(frozen=True)
class Cell:
    """One combination of grid values.

    Attributes:
        index: its place in the grid (0-based, stable).
        settings: (key, value) pairs, applied as ``--set key=value``.
    """

    index: int
    settings: tuple[tuple[str, Any], ...]

    @property
    def label(self) -> str:
        """The settings as ``key=value, ...`` (``(defaults)`` for none)."""
        return ", ".join(f"{k}={v}" for k, v in self.settings) or "(defaults)"

    def overrides(self, extra: list[str]) -> list[str]:
        """The ``--set`` overrides of one episode of this cell: the fixed ones, then the cell's."""
        return list(extra) + [f"{k}={json.dumps(v) if not isinstance(v, str) else v}" for k, v in self.settings]


#: The most cells one sweep's grid may have: each is checked before the first episode and described in
#: sweep.json and the report, so a grid beyond this is hours of set-up before any result.
MAX_CELLS = 1000


def parse_grid(items: list[str]) -> list[Cell]:
    """``--grid key=v1,v2`` options as the cells of their cartesian product, in a stable order; at most
    :data:`MAX_CELLS` of them."""
    axes: list[tuple[str, list[Any]]] = []
    for item in items:
        key, _, raw = item.partition("=")
        if not key or not raw:
            raise BtSeekError(f"--grid {item!r}: expected key=value1,value2,...")
        values = [parse_override(f"{key}={v}")[1] for v in split_values(raw, item)]
        axes.append((key.strip(), values))
    keys = [k for k, _ in axes]
    if len(set(keys)) != len(keys):
        raise BtSeekError(f"--grid names a key twice: {keys}")
    cells = 1
    for _, v in axes:
        cells *= len(v)
    if cells > MAX_CELLS:
        sizes = " x ".join(f"{len(v)} {k}" for k, v in axes)
        raise BtSeekError(f"--grid: {sizes} make {cells} cells; a sweep takes at most {MAX_CELLS} (docs/sweeps.md): "
                          "split it into several sweeps, or sample the space with bt-seek tune")
    return [Cell(i, tuple(zip(keys, combo))) for i, combo in
            enumerate(itertools.product(*(v for _, v in axes)))]


def split_values(raw: str, item: str) -> list[str]:
    """The values of ``--grid key=v1,v2``: split at the commas outside brackets and quotes, so a value
    may be a list (``scenario.source=[1.0,1.0],[2.0,1.0]``) or quoted text."""
    values, depth, quote, start = [], 0, "", 0
    for i, ch in enumerate(raw):
        if quote:
            quote = "" if ch == quote else quote
        elif ch in "'\"":
            quote = ch
        elif ch in "[{":
            depth += 1
        elif ch in "]}":
            depth -= 1
            if depth < 0:
                raise BtSeekError(f"--grid {item!r}: '{ch}' without its opening bracket")
        elif ch == "," and depth == 0:
            values.append(raw[start:i])
            start = i + 1
    if depth or quote:
        raise BtSeekError(f"--grid {item!r}: unclosed {'quote' if quote else 'bracket'}")
    values.append(raw[start:])
    if any(not v.strip() for v in values):
        raise BtSeekError(f"--grid {item!r}: an empty value")
    return values


def episode_seed(sweep_seed: int, cell: int, episode: int, first_seed: int | None = None) -> int:
    """A run seed that depends only on (sweep seed, cell, episode); with ``first_seed``, episode k of
    every cell runs seed ``first_seed + k`` (named seeds, the same in every cell, for held-out sets)."""
    if first_seed is not None:
        return first_seed + episode
    ss = np.random.SeedSequence(sweep_seed, spawn_key=(cell, episode))
    return int(ss.generate_state(1, dtype=np.uint64)[0] >> 1)
