"""The Multi-ranger deck's VL53L1X beams: noise growing with distance, dropouts, spurious far readings.

Calibrated on the range logs of the paper's flights (seed-data ``*/trial*/range.csv``, 10 Hz,
about 25 000 refreshes over five heat and two light flights). The noise is the robust spread
(MAD x 1.4826 / sqrt 2) of the change between consecutive refreshes, binned by distance; the
heavier tails in the logs come from the beam sweeping across different objects as the drone
turns, which the simulation's geometry produces by itself.
"""

from __future__ import annotations

from bisect import bisect_right

import numpy as np

#: distance (m) -> standard deviation (m) of a reading, from the flight logs
NOISE_TABLE_M = (
    (0.15, 0.005), (0.40, 0.013), (0.62, 0.022), (0.87, 0.045), (1.25, 0.082),
    (1.75, 0.20), (2.50, 0.23), (3.50, 0.33),
)
#: share of refreshes that read 4-5.5 m whatever is in front (1.7 % of the logged readings)
SPURIOUS_FAR = 0.017
SPURIOUS_RANGE_M = (4.0, 5.5)
#: share of refreshes that are invalid (0xFFFF, read as out of range; 1.6 % of the logged readings)
INVALID = 0.016

_D = [d for d, _ in NOISE_TABLE_M]
_S = [s for _, s in NOISE_TABLE_M]


def ray_offsets(rays: int, fov: float) -> list[float]:
    """The angles (rad) of a beam's ``rays`` rays about its axis, spread evenly over ``fov`` (rad)."""
    return [0.0] if rays == 1 else [fov * (i / (rays - 1) - 0.5) for i in range(rays)]


def noise_sd(d: float) -> float:
    """Standard deviation (m) of a reading at true distance ``d`` (m), linear between table rows."""
    i = bisect_right(_D, d)
    if i == 0:
        return _S[0]
    if i == len(_D):
        return _S[-1]
    f = (d - _D[i - 1]) / (_D[i] - _D[i - 1])
    return _S[i - 1] + f * (_S[i] - _S[i - 1])


def reading(true: float | None, rng: np.random.Generator, scale: float, range_max: float) -> float | None:
    """One refresh of a beam whose nearest target is at ``true`` (None: nothing within range).

    ``scale`` multiplies the noise and the rates of dropouts and spurious readings (0: exact).
    """
    if scale <= 0:
        return true
    u = rng.random()
    if u < INVALID * scale:
        return None
    if u < (INVALID + SPURIOUS_FAR) * scale:
        return float(rng.uniform(*SPURIOUS_RANGE_M))
    if true is None:
        return None
    d = max(0.0, true + scale * noise_sd(true) * rng.standard_normal())
    return d if d <= range_max else None
