"""Seeded random streams, one per component.

A run is a function of (tree file, world config, seed). Each component that
needs randomness (the obstacle generator, a sensor's noise, a Tumble node)
asks for its own stream by a stable name, so adding a node or a sensor does
not shift the random numbers every other component sees.
"""

from __future__ import annotations

import zlib

import numpy as np


def stream(seed: int, *names: str) -> np.random.Generator:
    """A generator that depends only on ``seed`` and the component ``names``."""
    key = tuple(zlib.crc32(n.encode("utf-8")) for n in names)
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(seed, spawn_key=key)))
