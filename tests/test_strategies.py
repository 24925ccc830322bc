"""The strategies beyond the paper (docs/strategies.md): the source estimator's fit, and that a strategy tree
beats the tree it varies on the same seeds, outside the intervals.

The reference, batch and C forms of each strategy behaviour are held to each other tick for tick in
test_batch.py and test_c_engine.py (the strategy zoos and the shipped strategy trees).
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from conftest import ROOT

from bt_seek_behaviours.strategies import EXPLAINED, fit_error, grid_centres, regressor

TREES = ROOT / "trees"


def _fit(readings, xs, ys, model, length, half, cells, slope=0.0, origin=(0.0, 0.0)):
    cx, cy = grid_centres(origin[0], origin[1], half, cells)
    n, sr, srr = 0, 0.0, 0.0
    sg, sgg, srg = np.zeros(len(cx)), np.zeros(len(cx)), np.zeros(len(cx))
    for v, x, y in zip(readings, xs, ys):
        g = regressor(np.sqrt((cx - x) ** 2 + (cy - y) ** 2), model, length)
        n, sr, srr = n + 1, sr + v, srr + v * v
        sg, sgg, srg = sg + g, sgg + g * g, srg + v * g
    err = fit_error(n, sr, srr, sg, sgg, srg, slope)
    k = int(np.argmin(err))
    return (float(cx[k]), float(cy[k])), bool(err[k] < (1.0 - EXPLAINED) * (srr - sr * sr / n))


@pytest.mark.parametrize("slope", [0.0, 13.3])
def test_the_path_loss_fit_finds_a_transmitter_from_readings_along_a_path(slope):
    # readings from a log-distance path loss (the dev board's -58.6 dBm at 1 m, 10 n = 13.3) with 2 dB noise,
    # taken along a random walk 10-20 m from the transmitter: the best cell is within two cells of it
    rng = np.random.default_rng(4)
    source = np.array([9.0, -6.0])
    steps = rng.normal(0.0, 1.0, (120, 2)).cumsum(axis=0)
    d = np.linalg.norm(steps - source, axis=1)
    rssi = -58.6 - 13.3 * np.log10(d) + rng.normal(0.0, 2.0, len(d))
    (ex, ey), ok = _fit(rssi, steps[:, 0], steps[:, 1], "log", 0.5, 25.0, 24, slope)
    assert ok
    assert math.dist((ex, ey), source) < 2 * (50.0 / 24)


def test_the_decay_fit_finds_a_fire_and_says_when_it_cannot():
    rng = np.random.default_rng(1)
    fire = np.array([1.2, 0.4])
    xs, ys = rng.uniform(-1.0, 1.0, 80), rng.uniform(-1.0, 1.0, 80)
    temp = 14.0 + 30.0 * np.exp(-np.hypot(xs - fire[0], ys - fire[1]) / 0.5) + rng.normal(0.0, 0.2, 80)
    (ex, ey), ok = _fit(temp, xs, ys, "exp", 0.5, 3.0, 24)
    assert ok and math.dist((ex, ey), fire) < 0.5
    # readings that do not depend on where they were taken: no cell's fit rises towards it
    _, ok = _fit(20.0 + rng.normal(0.0, 0.2, 80), np.zeros(80), np.zeros(80), "exp", 0.5, 3.0, 24)
    assert not ok


def test_the_inverse_square_fit_finds_a_light():
    rng = np.random.default_rng(2)
    light = np.array([-0.7, 0.9])
    xs, ys = rng.uniform(-1.0, 1.0, 80), rng.uniform(-1.0, 1.0, 80)
    lux = (20.0 + 56.0 / ((xs - light[0]) ** 2 + (ys - light[1]) ** 2 + 0.19 ** 2)) * np.exp(rng.normal(0.0, 0.1, 80))
    (ex, ey), ok = _fit(lux, xs, ys, "inverse", 0.19, 3.0, 24)
    assert ok and math.dist((ex, ey), light) < 0.5


def test_the_grid_is_centred_where_it_is_told_and_row_by_row():
    cx, cy = grid_centres(10.0, -2.0, 1.0, 2)
    assert list(cx) == [9.5, 10.5, 9.5, 10.5] and list(cy) == [-2.5, -2.5, -1.5, -1.5]


def test_a_grid_larger_than_the_c_state_is_refused_in_one_line(tmp_path):
    bad = tmp_path / "big.yaml"
    bad.write_text((TREES / "ble-fit.yaml").read_text().replace("grid_cells: 24 ", "grid_cells: 40 "))
    done = subprocess.run([sys.executable, "-m", "bt_seek", "validate", str(bad)], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 2
    problem = done.stdout + done.stderr
    assert "grid_cells" in problem and "40" in problem and "24" in problem and "big.yaml" in problem


def _sweep(tree, out, episodes=100):
    from bt_seek.sweep import parse_grid, run_sweep
    from bt_seek.sweep.statistics import succeeded, wilson

    # one worker: the suite runs on every core already
    rows = run_sweep(str(TREES / tree), out, parse_grid([]), episodes, 1, 0, [], first_seed=0, engine="batch")
    k = sum(map(succeeded, rows))
    return k, wilson(k, len(rows))


@pytest.mark.slow
def test_the_path_loss_fit_beats_run_and_tumble_on_ble_outside_the_intervals(tmp_path):
    # on tuning seeds (0-99, of the 0-199 where ble-fit's window and threshold were chosen: 65 and 96 of 100 found,
    # intervals 55-74 % and 90-98 %); docs/results.md has the held-out figures. Both trees fly the same episodes:
    # same fields, same starts, same shadowing.
    k_rt, ci_rt = _sweep("ble.yaml", tmp_path / "rt")
    k_fit, ci_fit = _sweep("ble-fit.yaml", tmp_path / "fit")
    assert ci_fit[0] > ci_rt[1], (k_fit, ci_fit, k_rt, ci_rt)
