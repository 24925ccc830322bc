"""The filament plume (plugins/bt_seek_gas/plume.py): Farrell et al. (2002)'s model, for one episode or many at once.

What is held here: an episode's plume is a function of its seed, whatever batch it is in; the puffs are released at the
rate asked and carried downwind at the wind's speed; a puff grows at the spread rate; the concentration is the sum of
the puffs' Gaussians; bad settings are refused by name. Its statistics against pompy's: bench/plume_pompy.py.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from bt_seek_gas.plume import FilamentPlume, PlumeSettings

CALM = dict(noise_gain=0.0, centre_rel_diff_scale=0.0, model_z_disp=False)  # no meander, no puff's own motion


def plumes(settings, seeds):
    return FilamentPlume(settings, [np.random.default_rng(s) for s in seeds])


def test_an_episodes_plume_is_a_function_of_its_seed_whatever_batch_it_is_in():
    s = PlumeSettings(max_puffs=300)
    alone, batch = plumes(s, [11]), plumes(s, [5, 11, 23])
    other = plumes(s, [12])
    for _ in range(400):
        for p in (alone, batch, other):
            p.step(0.01)
    assert np.array_equal(alone.alive[0], batch.alive[1])
    for name in ("x", "y", "z", "r_sq"):
        assert np.array_equal(getattr(alone, name)[0][alone.alive[0]], getattr(batch, name)[1][batch.alive[1]])
    assert not np.array_equal(alone.x[0][alone.alive[0]][:50], other.x[0][other.alive[0]][:50])
    point = (np.array([12.0]), np.array([0.5]))
    assert alone.concentration(*point)[0] == batch.concentration(np.array([0.0, 12.0, 0.0]), np.array([0.0, 0.5, 0.0]))[1]
    batch.compact(np.array([1]))  # a batch that drops its other episodes steps on as the one alone
    for _ in range(100):
        alone.step(0.01)
        batch.step(0.01)
    assert np.array_equal(alone.x[0][alone.alive[0]], batch.x[0][batch.alive[0]])


def test_puffs_are_released_at_the_rate_asked_and_carried_at_the_winds_speed():
    s = PlumeSettings(region=(0.0, 200.0, -10.0, 10.0), source=(1.0, 0.0, 0.0), wind_u=2.0, puff_release_rate=20.0,
                      init_num_puffs=0, max_puffs=5000, **CALM)
    p = plumes(s, range(8))
    for _ in range(1000):  # 10 s: no puff has reached the far edge
        p.step(0.01)
    released = p.puff_count()
    assert abs(released.mean() - 200.0) < 4 * math.sqrt(200.0 / 8)  # Poisson: 20 a second for 10 s, over 8 runs
    x = p.x[p.alive]
    assert x.max() <= 1.0 + 2.0 * 10.0 + 1e-9 and x.max() > 1.0 + 2.0 * 9.5  # the oldest went 2 m/s for 10 s
    assert np.allclose(p.y[p.alive], 0.0)  # no meander: the centre line
    oldest = p.r_sq[p.alive].max()  # grown at the spread rate for as long as the farthest one flew
    assert oldest - s.puff_init_rad ** 2 == pytest.approx(s.puff_spread_rate * (x.max() - 1.0) / 2.0, rel=1e-9)


def test_a_puff_leaving_the_region_frees_its_slot():
    s = PlumeSettings(region=(0.0, 5.0, -5.0, 5.0), source=(1.0, 0.0, 0.0), wind_u=1.0, puff_release_rate=0.0,
                      init_num_puffs=4, max_puffs=4, **CALM)
    p = plumes(s, [1])
    for _ in range(390):
        p.step(0.01)
    assert p.puff_count()[0] == 4  # at x = 4.9 m
    for _ in range(20):
        p.step(0.01)
    assert p.puff_count()[0] == 0
    assert p.concentration(np.array([4.9]), np.array([0.0]))[0] == 0.0


def test_the_concentration_is_the_sum_of_the_puffs_gaussians():
    s = PlumeSettings(init_num_puffs=2, puff_release_rate=0.0, max_puffs=2, **CALM)
    p = plumes(s, [3])
    p.x[0] = [10.0, 11.0]
    p.y[0] = [0.0, 1.0]
    p.z[0] = [0.0, 0.0]
    p.r_sq[0] = [0.04, 0.09]
    got = p.concentration(np.array([10.5]), np.array([0.2]), 0.1)[0]
    want = sum(1.0 / math.sqrt(8 * math.pi ** 3) / r ** 1.5 * math.exp(-((10.5 - x) ** 2 + (0.2 - y) ** 2 + 0.01) / (2 * r))
               for x, y, r in ((10.0, 0.0, 0.04), (11.0, 1.0, 0.09)))
    assert got == pytest.approx(want, rel=1e-12)


def test_the_wind_meanders_about_its_mean_and_the_meander_moves_the_plume():
    s = PlumeSettings(max_puffs=400)
    p = plumes(s, range(4))
    for _ in range(3000):  # 30 s
        p.step(0.01)
    u, v = p.wind_at(np.full((4, 1), 25.0), np.zeros((4, 1)))
    assert np.all(np.abs(u - 1.0) < 3.0) and np.any(np.abs(v) > 0.01)  # about the 1 m/s mean, not on it
    assert np.ptp(p.y[p.alive]) > 1.0  # the puffs have spread across the centre line


@pytest.mark.parametrize("change,named", [
    (dict(region=(10.0, 0.0, -1.0, 1.0)), "x_min < x_max"),
    (dict(source=(60.0, 0.0, 0.0)), "outside its region"),
    (dict(grid_x=2), "grid_x and grid_y"),
    (dict(max_puffs=0), "max_puffs"),
    (dict(k_x=-1.0), "k_x"),
    (dict(puff_release_rate=math.nan), "puff_release_rate"),
    (dict(puff_init_rad=0.0), "puff_init_rad"),
])
def test_settings_the_model_cannot_run_are_refused_by_name(change, named):
    with pytest.raises(ValueError, match=named):
        plumes(PlumeSettings(**change), [0])


def test_the_stable_step_is_the_winds_explicit_update_limit():
    s = PlumeSettings()  # dx 2.5 m, dy 1.25 m, k 20: dt <= 1.25^2 / 40
    assert s.stable_dt() == pytest.approx(1.25 ** 2 / 40.0)
