"""Seeing a plume: the puffs and the hits in the Rerun recording, the infotaxis posterior under the drone, and
summary.png shading the plume's time-mean with the hits marked; none of it changes the run."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from bt_seek import Probe
from bt_seek.contracts.sensor_check import _defaults
from bt_seek.run.picture import _scaled, read_hits
from bt_seek_gas.gas import HIT_PPM, Gas, from_plume_frame, to_plume_frame

from helpers import bt_seek
from test_recording import chunks, rows_of


@pytest.fixture(scope="module")
def plume_record(tmp_path_factory):
    out = tmp_path_factory.mktemp("plume") / "infotaxis"
    r = bt_seek("run", "trees/plume-infotaxis.yaml", "--seed", "10001", "--out", str(out), "--max-time", "40")
    assert r.returncode == 0, r.stderr
    return out


def _model(wind_dir=0.0):
    sensor = Gas(_defaults(Gas.params, {"wind_dir": wind_dir}))
    m = sensor.binding("sim")
    m.noise_scale = 1.0
    return m


def test_the_recording_shows_the_puffs_every_five_ticks_sized_by_their_spread(plume_record):
    puffs = rows_of(plume_record / "recording.rrd", "/world/overlay/puffs", "positions")
    radii = rows_of(plume_record / "recording.rrd", "/world/overlay/puffs", "radii")
    ticks = json.loads((plume_record / "summary.json").read_text())["ticks"]
    assert [t for t, _ in puffs] == list(range(0, ticks, 5))
    assert all(len(p) > 50 for _, p in puffs)  # the plume has flowed before the flight
    r = np.concatenate([np.asarray(v, float) for _, v in radii])
    assert r.min() >= _defaults(Gas.params, {})["puff_init_rad"] - 1e-6 and r.max() < 1.0
    # the puffs are downwind of the leak (the wind blows toward +x), at most a meander's swing upwind
    xs = np.concatenate([np.asarray(p, float)[:, 0] for _, p in puffs])
    assert np.quantile(xs, 0.01) > 1.0 and np.median(xs) > 3.0


def test_the_hits_are_where_a_filament_reached_the_drone(plume_record):
    hits = rows_of(plume_record / "recording.rrd", "/world/hits", "positions")
    kept = list(csv.DictReader((plume_record / "hits.csv").open()))
    assert len(hits) == len(kept) > 5
    traj = {round(float(r["t"]), 3): r for r in csv.DictReader((plume_record / "trajectory.csv").open())}
    for h in kept:  # each at the drone's true place at its tick
        row = traj[round(float(h["t"]), 3)]
        assert math.isclose(float(h["x"]), float(row["true_x"]), abs_tol=1e-3)
        assert math.isclose(float(h["y"]), float(row["true_y"]), abs_tol=1e-3)
    assert read_hits(plume_record / "hits.csv") == [(float(h["x"]), float(h["y"])) for h in kept]


def test_a_hit_is_the_plume_over_its_level_at_the_sensor_and_looking_draws_nothing():
    """The overlay reads the plume the sensor sampled; asking for it (with its puffs) leaves the readings as
    they were."""
    a, b = _model(), _model()
    probe = Probe(0.0, 3.5, 3.0, 0.3, (1.5, 3.0, 0.0), lambda p, q: True)
    a.reset(np.random.default_rng(7), probe)
    b.reset(np.random.default_rng(7), probe)
    for _ in range(300):
        va = a.sample(probe)
        shown = a.overlay(points=True)
        assert b.sample(probe) == va
        along, across = to_plume_frame(3.5 - 1.5, 0.0, 0.0)
        c = float(a._m.plume.concentration(np.array([along]), np.array([across]), 0.0)[0])
        assert shown["hit"] == (c > HIT_PPM)
    xy, radii = shown["points"]["puffs"]
    assert xy.shape == (len(radii), 2) and len(radii) == int(a._m.plume.puff_count()[0])


def test_the_time_mean_map_lies_along_the_wind_and_is_its_own_stream():
    for wind_dir in (0.0, 90.0):
        m = _model(wind_dir)
        probe = Probe(0.0, 4.0, 3.0, 0.3, (5.0, 3.0, 0.0), lambda p, q: True)
        m.reset(np.random.default_rng(3), probe)
        before = [m.sample(probe) for _ in range(5)]
        xs, ys = np.arange(0.05, 10.0, 0.1), np.arange(0.05, 6.0, 0.1)
        mean = m.mean_map(xs, ys, 0.3, (5.0, 3.0, 0.0))
        assert mean.shape == (len(ys), len(xs)) and np.all(mean >= 0)
        if wind_dir == 0.0:
            assert np.array_equal(mean, m.mean_map(xs, ys, 0.3, (5.0, 3.0, 0.0)))  # deterministic
        gx, gy = np.meshgrid(xs, ys)
        along, across = to_plume_frame(gx - 5.0, gy - 3.0, wind_dir)
        down = (along > 1.0) & (along < 2.5)
        up = along < -0.5
        assert mean[up].sum() < 0.01 * mean[down].sum()  # the mean is downwind of the leak
        centre = (mean[down] * across[down]).sum() / mean[down].sum()
        assert abs(centre) < 0.3  # ... and about its axis
        # the episode's own stream is untouched: its next readings are those of a model that drew no map
        twin = _model(wind_dir)
        twin.reset(np.random.default_rng(3), probe)
        assert [twin.sample(probe) for _ in range(5)] == before
        assert m.sample(probe) == twin.sample(probe)
    assert from_plume_frame(*to_plume_frame(0.3, -1.2, 37.0), 37.0) == pytest.approx((0.3, -1.2))


def test_the_infotaxis_posterior_is_drawn_under_the_drone(plume_record):
    cs = chunks(plume_record / "recording.rrd")
    images = [c for c in cs if str(c.entity_path).startswith("/world/pictures/") and not c.is_static]
    assert images, sorted({str(c.entity_path) for c in cs})
    shown = rows_of(plume_record / "recording.rrd", str(images[0].entity_path), "buffer")
    assert shown and all(t % 10 == 0 for t, _ in shown)
    scales = rows_of(plume_record / "recording.rrd", str(images[0].entity_path), "scale")
    assert scales and np.allclose(scales[0][1], [10.0 / 20, 6.0 / 12, 1.0])  # the grid's cells, in metres


def test_the_infotaxis_picture_is_its_posterior_as_a_map():
    from bt_seek_gas.seeking import Infotaxis

    node = Infotaxis("it", cells_x=4, cells_y=3, grid_min_x=0.0, grid_max_x=8.0, grid_min_y=0.0, grid_max_y=3.0)
    node._ready, node._p = False, [0.0] * 400
    assert node.picture() is None  # no grid before the first leg
    node._ready = True
    node._p[:12] = [float(k) for k in range(12)]
    values, extent = node.picture()
    assert extent == (0.0, 8.0, 0.0, 3.0) and values.shape == (3, 4)
    assert values[2, 1] == 1 * 3 + 2  # row j (y), column i (x): cell k = i * cells_y + j


def test_a_field_over_decades_is_shaded_on_a_log_scale():
    v, norm = _scaled(np.array([[0.0, 0.01], [1.0, 20.0]]))
    assert norm is not None and norm.vmin == pytest.approx(0.02) and v.min() == pytest.approx(0.02)
    assert _scaled(np.array([[20.0, 25.0], [30.0, 35.0]]))[1] is None  # heat: linear, as before
    assert _scaled(np.array([[-1.0, 5.0]]))[1] is None


def test_the_summary_shows_the_plume_the_same_with_a_record_or_without(plume_record, tmp_path):
    """Pictures only look: the run's line is the same with a record, a recording and hits, or with none."""
    r = bt_seek("run", "trees/plume-infotaxis.yaml", "--seed", "10001", "--no-record", "--max-time", "40")
    summary = json.loads((plume_record / "summary.json").read_text())
    assert r.returncode == 0 and f"{summary['ticks']} ticks" in r.stdout
    assert f"path {summary['path_length_m']:.2f} m" in r.stdout
    assert (plume_record / "summary.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
