"""The sensor checker refuses the mistakes plugin authors make, each with a message that names the cause;
the run refuses readings that are not numbers; plugin errors name the plugin."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys
import time

import numpy as np
import pytest

from bt_seek import BtSeekError, FieldModel, Param, Runner, Sensor, binding_for, check_sensor, load_tree_file
from bt_seek.contracts.registry import Registry
from conftest import ROOT


class Gas(FieldModel):
    """A well-behaved gas field: ambient + peak / (1 + (d / length)^2), white noise."""

    def __init__(self, o):
        self.o = o

    def reset(self, rng, probe):
        self.rng = rng

    def level(self, d):
        return self.o["ambient"] + self.o["peak"] / (1.0 + (d / self.o["length"]) ** 2)

    def expected(self, x, y, z, source):
        return self.level(math.hypot(x - source[0], y - source[1]))

    def sample(self, probe):
        d = math.hypot(probe.x - probe.source[0], probe.y - probe.source[1])
        return float(round(self.level(d) + self.noise_scale * self.rng.standard_normal()))


def sensor(model_cls, extra_params=(), length_min=0.01, **attrs):
    """A sensor class around ``model_cls``, with the gas field's options."""

    class S(Sensor):
        """A gas sensor (ppm) for the checker's tests."""

        units = "ppm"
        rate_hz = 2.0
        description = "a test gas sensor"
        params = (Param("ambient", float, 400.0, min=0.0, max=1e4), Param("peak", float, 800.0, min=0.0, max=1e4),
                  Param("length", float, 0.5, min=length_min, max=10.0), *extra_params)

        @binding_for("sim")
        def sim_binding(self):
            return model_cls(self.options)

    for k, v in attrs.items():
        setattr(S, k, v)
    return S


def problems(cls):
    return " | ".join(check_sensor(cls, name="voc").problems)


def test_a_well_behaved_sensor_conforms():
    assert check_sensor(sensor(Gas), name="voc").ok


class RareNaN(Gas):
    def sample(self, probe):
        v = super().sample(probe)
        return math.nan if self.rng.random() < 0.02 else v


class OneIn500NaN(Gas):
    def sample(self, probe):
        v = super().sample(probe)
        return math.nan if self.rng.random() < 0.002 else v


class NaNNear(Gas):
    def sample(self, probe):
        return math.nan if math.hypot(probe.x, probe.y) < 0.2 else super().sample(probe)


class WallClockField(Gas):
    def sample(self, probe):  # a drift read from the wall clock, hidden under whole-ppm quantisation
        return float(round(self.expected(probe.x, probe.y, probe.z, probe.source) + 1e-4 * (time.time() % 1e4)))


class WallClockLag(Gas):
    def reset(self, rng, probe):
        super().reset(rng, probe)
        self.reading, self.t = self.expected(probe.x, probe.y, probe.z, probe.source), time.monotonic()

    def sample(self, probe):
        now = time.monotonic()
        a = 1.0 - math.exp(-(now - self.t) / 2.0)
        self.t = now
        self.reading += (self.expected(probe.x, probe.y, probe.z, probe.source) - self.reading) * a
        return float(round(self.reading))


class Divides(Gas):
    def expected(self, x, y, z, source):
        return self.o["ambient"] + self.o["peak"] * self.o["length"] / self.o["length"] / (1 + math.hypot(x, y))


class Off1000(Gas):
    def expected(self, x, y, z, source):
        return 1000.0 * super().expected(x, y, z, source)


class Undeclared(Gas):
    def sample(self, probe):
        return super().sample(probe) * self.o["gain"]


@pytest.mark.parametrize("model, kwargs, message", [
    (RareNaN, {}, "readings on the near path are NaN"),
    (NaNNear, {}, "readings on the near path are NaN (the first 0."),
    (WallClockField, {}, "differ between two runs with seed 0 when the wall clock has moved"),
    (WallClockLag, {}, "differ between two runs with seed 0 when the wall clock has moved"),
    (Divides, {"length_min": 0.0}, "'length' = 0.0 is allowed by its declaration but makes the sensor raise "
                                   "ZeroDivisionError"),
    (Off1000, {}, "expected() gives"),
    (Undeclared, {}, "it reads option 'gain', which its params do not declare"),
])
def test_the_checker_names_each_mistake(model, kwargs, message):
    text = problems(sensor(model, **kwargs))
    assert message in text, text


@pytest.mark.parametrize("seed", range(6))
def test_a_slow_sensor_that_gives_nan_once_in_500_readings_is_caught_whatever_the_seed(seed):
    """At 1 Hz a minute in each place is 420 readings, and the fault hid two times in five; the checker reads at
    least 1,500 in each place."""
    report = check_sensor(sensor(OneIn500NaN, rate_hz=1.0), name="voc", seed=seed)
    assert any("are NaN" in p for p in report.problems), report.problems


def test_nan_is_reported_as_nan_not_as_non_determinism():
    text = problems(sensor(RareNaN))
    assert "NaN" in text and "differ between two runs" not in text


def test_a_sensor_that_declares_it_drops_readings_may_give_nan():
    assert "NaN" not in problems(sensor(RareNaN, may_drop_readings=True))


def test_options_are_checked_against_the_declaration_when_a_sensor_is_built():
    S = sensor(Gas)
    assert S({}).options == {"ambient": 400.0, "peak": 800.0, "length": 0.5}  # missing keys: the defaults
    with pytest.raises(BtSeekError, match="has no option 'bogus'"):
        S({"peak": 100.0, "bogus": 1})
    with pytest.raises(BtSeekError, match="'peak' = -5.0 is below its minimum"):
        S({"peak": -5.0})


def test_the_built_in_sensors_and_the_co2_example_still_conform():
    from bt_seek.contracts.registry import registry

    for name in ("light", "heat", "ble_rssi", "ble_rate"):
        report = check_sensor(registry().load("sensor", name), name=name)
        assert report.ok, (name, report.problems)
    sys.path.insert(0, str(ROOT / "docs" / "examples" / "bt-seek-co2"))
    try:
        from bt_seek_co2 import Co2

        assert check_sensor(Co2, name="co2").ok
    finally:
        sys.path.pop(0)


# -- at run time ------------------------------------------------------------------------------------

TREE = """sensor: voc
world: sim
scenario: {arena: [3.6, 2.2], source: [2.9, 1.1], start_distance: [1.2, 1.8], success_radius: 0.5}
parameters: {stop_threshold: 1100.0, window: 10, fwd_velocity: 0.2}
run: {max_time: 120}
tree:
  Sequence:
    memory: true
    children:
      - TakeOff
      - Repeat:
          child:
            Selector:
              children:
                - Sequence: {children: [SignalAbove, SourceDeclared]}
                - Selector:
                    memory: true
                    children:
                      - Sequence: {memory: true, children: [SignalImproved, Run]}
                      - Sequence: {memory: true, children: [Tumble, Run]}
"""


def run_with(tmp_path, model, **attrs):
    reg = Registry()
    reg.add("sensor", "voc", sensor(model, **attrs))
    p = tmp_path / "voc.yaml"
    p.write_text(TREE)
    return Runner(load_tree_file(p, seed=1), reg=reg, record_dir=tmp_path / "rec")


def test_a_nan_reading_stops_the_run_as_the_sensors_fault_with_a_complete_record(tmp_path):
    from bt_seek.errors import PluginError

    with pytest.raises(PluginError, match=r"sensor 'voc' .*gave a reading that is not a number \(nan\)"):
        run_with(tmp_path, RareNaN).run()
    s = json.loads((tmp_path / "rec" / "summary.json").read_text())
    assert s["outcome"] == "plugin_error" and not s["false_declaration"] and "not a number" in s["error"]
    rows = (tmp_path / "rec" / "trajectory.csv").read_text().splitlines()
    assert len(rows) == s["ticks"] + 1 and "nan" not in rows[-1].split(",")[7]  # the filter never saw it


def test_a_sensor_that_drops_readings_runs_on_and_the_filter_skips_them(tmp_path):
    r = run_with(tmp_path, RareNaN, may_drop_readings=True).run()
    import csv

    rows = list(csv.DictReader((tmp_path / "rec" / "trajectory.csv").open()))
    assert r.summary["outcome"] in ("found", "timeout", "false_declaration")
    assert all(row["signal_filtered"] in ("", None) or math.isfinite(float(row["signal_filtered"])) for row in rows)


class Explodes(Gas):
    def sample(self, probe):
        if probe.t > 5.0:
            return 1.0 / 0.0
        return super().sample(probe)


def test_an_exception_in_a_plugin_names_the_plugin_its_version_and_the_method(tmp_path):
    from bt_seek.errors import PluginError

    with pytest.raises(PluginError) as e:
        run_with(tmp_path, Explodes).run()
    assert re.match(r"sensor 'voc' raised ZeroDivisionError in sample\(\) at tests/test_sensor_checker.py:\d+: ",
                    str(e.value)), str(e.value)
    s = json.loads((tmp_path / "rec" / "summary.json").read_text())
    assert s["outcome"] == "plugin_error" and "ZeroDivisionError in sample()" in s["error"]


def test_an_installed_plugins_error_names_its_distribution_and_version_on_one_line(tmp_path):
    from helpers import installed_plugin

    env = installed_plugin(tmp_path, "bt_seek.sensors", "voc", """
        import math
        from bt_seek import FieldModel, Param, Sensor, binding_for

        class Model(FieldModel):
            def reset(self, rng, probe):
                pass
            def expected(self, x, y, z, source):
                return 1.0 / (1.0 + math.hypot(x, y))
            def sample(self, probe):
                return 1.0 / (0.0 if probe.t > 3.0 else 1.0)

        class voc(Sensor):
            units = "ppb"
            rate_hz = 2.0
            @binding_for("sim")
            def sim_binding(self):
                return Model()
    """)
    tree = tmp_path / "voc.yaml"
    tree.write_text(TREE)
    r = subprocess.run([sys.executable, "-m", "bt_seek", "run", str(tree), "--out", str(tmp_path / "rec")], env=env,
                       capture_output=True, text=True, timeout=120)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and re.fullmatch(r"bt-seek: error: sensor 'voc' \(broken-plugin 0\.1\) raised "
                                              r"ZeroDivisionError in sample\(\) at \S*broken_plugin\.py:\d+: .* "
                                              r"\(--debug for the traceback\)", lines[-1]), r.stderr
    s = json.loads((tmp_path / "rec" / "summary.json").read_text())
    assert s["outcome"] == "plugin_error" and s["plugins"]["sensor"]["distribution"] == "broken-plugin"


def test_summary_json_records_each_plugins_distribution_and_version(tmp_path):
    Runner(load_tree_file(ROOT / "trees" / "heat.yaml", seed=2, overrides=["run.max_time=5"]),
           record_dir=tmp_path / "r").run()
    plugins = json.loads((tmp_path / "r" / "summary.json").read_text())["plugins"]
    assert plugins["sensor"]["distribution"] == "bt-seek" and plugins["sensor"]["entry_point"].endswith(":Heat")
    assert plugins["world"]["name"] == "sim" and "Run" in plugins["behaviours"]
    assert all(p["version"] for p in plugins["behaviours"].values())


def test_a_plugin_error_on_the_cli_is_one_line_and_exit_2(tmp_path):
    tree = tmp_path / "t.yaml"
    tree.write_text("sensor: {type: heat, tau: -1.0}\nworld: sim\ntree: TakeOff\n")
    r = subprocess.run([sys.executable, "-m", "bt_seek", "run", str(tree), "--no-record"], capture_output=True,
                       text=True, cwd=ROOT)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "'sensor.tau' = -1.0" in r.stderr
    assert np  # numpy is the fields' language
