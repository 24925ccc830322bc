"""Writing a sensor plugin: the conformance checker, and the example plugin from outside the package."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bt_seek import BtSeekError, FieldModel, LogBinding, Param, Sensor, binding_for, check_sensor
from bt_seek.contracts.registry import registry

from conftest import ROOT

EXAMPLE = ROOT / "docs" / "examples" / "bt-seek-co2"


@pytest.mark.parametrize("name", ["light", "heat", "ble_rssi", "ble_rate"])
def test_built_in_sensors_conform(name):
    report = check_sensor(registry().load("sensor", name), name=name)
    assert report.ok, report.problems
    assert report.checked == ["declaration", "options across their ranges", "crazyflie binding",
                              "paths near, mid-range and far", "expected() against the noiseless readings",
                              "sim binding"]


# -- a deliberately broken plugin: each flaw must be named -------------------------------------

class _GlobalNoise(FieldModel):
    def reset(self, rng, probe):
        pass

    def expected(self, x, y, z, source):
        return math.hypot(x - source[0], y - source[1])  # weaker towards the source

    def sample(self, probe):
        if probe.x == 0.0:
            return float("nan")  # not finite at the source
        return np.random.random()  # global generator: not reproducible


class Broken(Sensor):
    units = ""
    rate_hz = 1.0
    params = (Param("mode", str, "a", choices=("a", "b")),
              Param("taps", int, 1, min=1, max=8))

    def __init__(self, options):
        super().__init__(options)
        if options["taps"] == 8:
            raise ValueError("taps too big")  # allowed by its declaration, but crashes

    @binding_for("sim")
    def sim_binding(self):
        return _GlobalNoise()

    @binding_for("crazyflie")
    def crazyflie_binding(self):
        return LogBinding("a-deck.reading with spaces", "double", "bcFoo", "../x", 0.0)


def test_the_checker_rejects_a_broken_plugin_and_says_why():
    report = check_sensor(Broken)
    assert not report.ok
    text = " | ".join(report.problems)
    assert "'units' must name the signal's units" in text
    assert "needs a one-line 'description'" in text
    assert "'taps' = 8 is allowed by its declaration but makes the sensor raise ValueError" in text
    assert "readings 0 m from the source are NaN" in text  # named as what it is
    assert "differ between two runs with seed 0" in text
    assert "not stronger at the source" in text
    assert "the log variable 'a-deck.reading with spaces' must be 'group.name'" in text
    assert "log type 'double' is not one of" in text and "'deck.bcName'" in text
    assert "must be a plain file name stem" in text and "scale 0.0 must be a finite, non-zero" in text
    with pytest.raises(BtSeekError, match="sensor Broken breaks the contract"):
        report.raise_for_problems()


def test_the_checker_rejects_what_is_not_a_sensor():
    assert check_sensor(dict).problems == ["it is not a subclass of bt_seek.Sensor"]

    class NoRate(Sensor):
        """A sensor with no rate."""
        units = "V"
        rate_hz = 0.0

    assert "positive finite number" in check_sensor(NoRate).problems[0]


def test_check_sensor_cli(tmp_path):
    from helpers import bt_seek

    r = bt_seek("check-sensor", "heat")
    assert r.returncode == 0 and "conforms" in r.stdout
    r = bt_seek("check-sensor", "haet")
    assert r.returncode == 2 and "did you mean 'heat'" in r.stderr


# -- the example plugin, installed from outside the bt_seek package ----------------------------

@pytest.fixture(scope="module")
def installed_example(tmp_path_factory):
    target = tmp_path_factory.mktemp("site")
    r = subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps",
                        "--target", str(target), str(EXAMPLE)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert list(target.glob("bt_seek_co2-*.dist-info"))
    env = dict(os.environ, PYTHONPATH=str(target))
    return env


def _cli(env, *args, cwd=ROOT):
    exe = Path(sys.executable).with_name("bt-seek")
    return subprocess.run([str(exe), *args], capture_output=True, text=True, env=env, cwd=cwd, timeout=300)


def test_example_plugin_is_found_by_entry_point(installed_example):
    r = _cli(installed_example, "list")
    assert r.returncode == 0 and "  co2 " in r.stdout and "(bt-seek-co2)" in r.stdout
    r = _cli(installed_example, "check-sensor", "co2")
    assert r.returncode == 0, r.stdout + r.stderr
    r = _cli(installed_example, "check-sensor", "trees/co2.yaml", cwd=EXAMPLE)  # as writing-a-sensor.md runs it
    assert r.returncode == 0 and r.stdout.startswith("sensor 'co2' conforms"), r.stdout + r.stderr


def test_example_plugin_runs_a_tree_through_the_cli(installed_example, tmp_path):
    out = tmp_path / "co2"
    r = _cli(installed_example, "run", str(EXAMPLE / "trees" / "co2.yaml"), "--seed", "2", "--out", str(out))
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["sensor"] == "co2" and summary["sensor_units"] == "ppm"
    assert summary["found"] is True


def test_example_plugin_own_tests_pass(installed_example):
    r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(EXAMPLE / "tests")],
                       capture_output=True, text=True, env=installed_example, cwd=EXAMPLE, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr


def test_without_the_plugin_the_tree_names_the_missing_sensor(tmp_path):
    from helpers import bt_seek

    r = bt_seek("run", str(EXAMPLE / "trees" / "co2.yaml"), "--no-record")
    assert r.returncode == 2 and "unknown sensor 'co2'" in r.stderr
