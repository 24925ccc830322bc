"""Plugins at run time (#30): a plugin's fault named and landed, old trees and plugins warned, plugin
behaviours in the batch engine, and the small things a plugin author meets."""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import re
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

from bt_seek import (BtSeekDeprecationWarning, FieldModel, PluginError, Runner, SeekBehaviour, Sensor, Status,
                     binding_for, load_tree_file)
from bt_seek.contracts.registry import Registry, registry
from conftest import ROOT
from helpers import installed_plugin

TREES = ROOT / "trees"

SEEK = """sensor: voc
world: sim
scenario: {arena: [3.6, 2.2], source: [2.9, 1.1], start_distance: [1.2, 1.8], success_radius: 0.5}
parameters: {stop_threshold: 1100.0, window: 5, fwd_velocity: 0.2}
run: {max_time: 60}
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


def _later(value):
    """A sensor model that reads well for 3 s (airborne by then), then gives ``value``."""

    class Model(FieldModel):
        def reset(self, rng, probe):
            self.rng = rng

        def expected(self, x, y, z, source):
            return 400.0 + 800.0 / (1.0 + math.hypot(x - source[0], y - source[1]) ** 2)

        def sample(self, probe):
            if probe.t > 3.0:
                return value() if callable(value) else value
            return self.expected(probe.x, probe.y, probe.z, probe.source) + self.rng.standard_normal()

    return Model


def _sensor(model, **attrs):
    class Voc(Sensor):
        """A test VOC sensor."""

        units = "ppb"
        rate_hz = 2.0
        description = "a test VOC sensor"

        @binding_for("sim")
        def sim_binding(self):
            return model()

    for k, v in attrs.items():
        setattr(Voc, k, v)
    return Voc


def _run(tmp_path, model=None, text=SEEK, reg=None, **attrs):
    reg = reg or Registry()
    if model is not None:
        reg.add("sensor", "voc", _sensor(model, **attrs))
    p = tmp_path / "voc.yaml"
    p.write_text(text)
    return Runner(load_tree_file(p, seed=1), reg=reg, record_dir=tmp_path / "rec", force=True)


def _record(tmp_path):
    summary = json.loads((tmp_path / "rec" / "summary.json").read_text())
    rows = list(csv.DictReader((tmp_path / "rec" / "trajectory.csv").open()))
    return summary, rows


def _assert_landed_in_the_record(summary, rows):
    assert summary["landed"] is True and float(rows[-1]["z"]) == 0.0
    assert rows[-1]["action"] == "land" and max(float(r["z"]) for r in rows) == pytest.approx(0.3)
    assert len(rows) == summary["ticks"]


# -- 1. readings judged at run time by check-sensor's contract ----------------------------------------------------

@pytest.mark.parametrize("value, shown", [
    ("123.4", "('123.4', a str)"),
    ("n/a", "('n/a', a str)"),
    (lambda: np.array([1.0, 2.0]), "a ndarray"),
    (None, "(None, a NoneType)"),
    (True, "(True, a bool)"),
    ([1.0], "([1.0], a list)"),
])
def test_a_reading_that_is_not_a_number_ends_the_run_as_the_sensors_error_and_lands(tmp_path, value, shown):
    with pytest.raises(PluginError) as e:
        _run(tmp_path, _later(value)).run()
    message = str(e.value)
    assert message.startswith("sensor 'voc' gave a reading that is not a number ") and shown in message, message
    assert re.search(r"at t = 3\.\d\d s, from sample\(\) at tests/test_plugin_runtime\.py:\d+$", message), message
    summary, rows = _record(tmp_path)
    assert summary["outcome"] == "plugin_error" and summary["error"] == message
    _assert_landed_in_the_record(summary, rows)


@pytest.mark.parametrize("value, word", [(math.inf, "inf"), (math.nan, "nan")])
def test_an_infinite_or_nan_reading_ends_the_run_as_the_sensors_error_and_lands(tmp_path, value, word):
    with pytest.raises(PluginError, match=rf"sensor 'voc' gave a reading that is not a number \({word}\) at t = 3"):
        _run(tmp_path, _later(value)).run()
    _assert_landed_in_the_record(*_record(tmp_path))


def test_numbers_of_every_kind_are_readings_and_none_is_a_dropped_sample_where_the_sensor_may_drop(tmp_path):
    for value in (np.float32(500.0), np.int64(500), 500):
        summary = _run(tmp_path, _later(value)).run().summary
        assert summary["outcome"] == "timeout" and summary["error"] is None, value
    summary = _run(tmp_path, _later(None), may_drop_readings=True).run().summary
    assert summary["outcome"] == "timeout" and summary["error"] is None


def _helper_that_divides():
    return 1.0 / 0.0


def test_an_exception_deep_in_a_sensors_code_is_the_sensors_and_names_its_last_frame(tmp_path):
    with pytest.raises(PluginError) as e:
        _run(tmp_path, _later(_helper_that_divides)).run()
    line = _helper_that_divides.__code__.co_firstlineno + 1
    assert str(e.value) == (f"sensor 'voc' raised ZeroDivisionError in sample() at tests/test_plugin_runtime.py:{line}: "
                            "float division by zero")
    _assert_landed_in_the_record(*_record(tmp_path))


def test_fieldmodel_read_judges_and_then_stays_quiet_for_the_landing():
    from bt_seek import Probe
    from bt_seek.errors import ReadingError

    model = _later("x")()
    model.reset(np.random.default_rng(0), None)
    probe = Probe(5.0, 0.0, 0.0, 0.3, (1.0, 1.0, 0.0), lambda a, b: True)
    with pytest.raises(ReadingError, match=r"not a number \('x', a str\) at t = 5.00 s"):
        model.read(probe)
    assert math.isnan(model.read(probe))  # the run has ended as the sensor's error; its world may still land


def test_on_the_cli_a_sensors_bad_reading_is_one_line_naming_its_distribution_and_exit_2(tmp_path):
    env = installed_plugin(tmp_path, "bt_seek.sensors", "voc", """
        import math
        from bt_seek import FieldModel, Sensor, binding_for

        class Model(FieldModel):
            def reset(self, rng, probe):
                pass
            def expected(self, x, y, z, source):
                return 1.0 / (1.0 + math.hypot(x, y))
            def sample(self, probe):
                return "123.4" if probe.t > 3.0 else 1.0

        class voc(Sensor):
            units = "ppb"
            rate_hz = 2.0
            @binding_for("sim")
            def sim_binding(self):
                return Model()
    """)
    tree = tmp_path / "voc.yaml"
    tree.write_text(SEEK)
    cmd = [sys.executable, "-m", "bt_seek", "run", str(tree), "--out", str(tmp_path / "rec"), "--no-rrd"]
    r = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120, cwd=tmp_path)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1, r.stderr
    assert re.fullmatch(r"bt-seek: error: sensor 'voc' \(broken-plugin 0\.1\) gave a reading that is not a number "
                        r"\('123\.4', a str\) at t = 3\.\d\d s, from sample\(\) at broken_plugin\.py:\d+ "
                        r"\(--debug for the traceback\)", lines[0]), lines[0]
    assert json.loads((tmp_path / "rec" / "summary.json").read_text())["landed"] is True
    r = subprocess.run(cmd + ["--force", "--debug"], env=env, capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" in r.stderr and "(--debug for the traceback)" not in r.stderr


# -- 2. a behaviour that returns a non-Status, or raises --------------------------------------------------------

class ReturnsTrue(SeekBehaviour):
    """Returns True instead of a Status once airborne."""

    node_kind = "condition"
    reads = ("flying",)

    def update(self):
        return True if self.bb.flying else Status.FAILURE


class Raises(SeekBehaviour):
    """Raises once airborne."""

    node_kind = "condition"
    reads = ("flying",)

    def update(self):
        if self.bb.flying:
            raise RuntimeError("boom")
        return Status.FAILURE


@pytest.mark.parametrize("cls, what", [(ReturnsTrue, r"TypeError in update\(\): update\(\) at tests/test_plugin_"
                                                     r"runtime\.py:\d+ returned True, not a py_trees Status .*"),
                                       (Raises, r"RuntimeError in update\(\) at tests/test_plugin_runtime\.py:\d+: boom")])
def test_a_behaviour_that_returns_a_non_status_or_raises_is_its_error_and_the_drone_lands(tmp_path, cls, what):
    reg = Registry()
    reg.add("behaviour", cls.__name__, cls)
    text = SEEK.replace("sensor: voc", "sensor: heat").replace("stop_threshold: 1100.0", "stop_threshold: 30.0")
    text = text.replace("[SignalImproved, Run]", f"[{cls.__name__}, Run]")
    with pytest.raises(PluginError) as e:
        _run(tmp_path, text=text, reg=reg).run()
    assert re.fullmatch(rf"behaviour '{cls.__name__}' at node '{cls.__name__}' raised {what}", str(e.value)), str(e.value)
    summary, rows = _record(tmp_path)
    assert summary["outcome"] == "plugin_error"
    _assert_landed_in_the_record(summary, rows)


def test_an_undeclared_read_says_which_key_to_add_to_reads(tmp_path):
    class Peeks(SeekBehaviour):
        """Reads ranges without declaring it."""

        node_kind = "condition"

        def update(self):
            return Status.SUCCESS if self.bb.ranges else Status.FAILURE

    reg = Registry()
    reg.add("behaviour", "Peeks", Peeks)
    text = SEEK.replace("sensor: voc", "sensor: heat").replace("[SignalImproved, Run]", "[Peeks, Run]")
    with pytest.raises(PluginError, match=r"reads blackboard key 'ranges' without declaring it: add 'ranges' to its "
                                          r"reads \(reads = \(\.\.\., \"ranges\"\)\)"):
        _run(tmp_path, text=text, reg=reg).run()


# -- 4. trees that end too soon ---------------------------------------------------------------------------------

OLD_TREE = """sensor: heat
world: sim
scenario: {arena: [3.6, 2.2], source: [2.9, 1.1], start_distance: [1.2, 1.8], success_radius: 0.5}
parameters: {stop_threshold: 20.5}
tree:
  Sequence:
    name: mission
    memory: true
    children:
      - TakeOff
      - Selector:
          name: seek loop
          children:
            - Sequence: {name: 'at source?', children: [SignalAbove, SourceDeclared]}
            - Selector:
                name: run or tumble
                memory: true
                children:
                  - Sequence: {name: improving, memory: true, children: [SignalImproved, Run, Settle]}
                  - Sequence: {name: tumbling, memory: true, children: [Tumble, Run, Settle]}
"""


def _cli(*args, cwd=ROOT):
    return subprocess.run([sys.executable, "-m", "bt_seek", *args], capture_output=True, text=True, timeout=300, cwd=cwd)


def test_a_tree_without_a_repeat_is_warned_about_by_validate_and_run_and_its_outcome_says_why(tmp_path):
    tree = tmp_path / "old.yaml"
    tree.write_text(OLD_TREE)
    warning = (f"{tree}:11: warning: the tree can end after its first decision, with the drone in the air and no "
               "declaration: 'seek loop' (Selector) is not under a Repeat that loops, and the root's end is the "
               "mission's end; wrap it as `Repeat: {num_success: -1, child: ...}` (docs/tree-files.md, \"The lifecycle\")")
    r = _cli("validate", str(tree))
    assert r.returncode == 0 and r.stdout.splitlines() == [warning, f"{tree}: ok (1 warning)"], r.stdout
    r = _cli("run", str(tree), "--no-record")
    assert r.returncode == 0 and r.stderr.strip() == f"bt-seek: {warning}", r.stderr
    assert r.stdout.startswith('source not found (tree_success: the tree ended after its first decision, with the '
                               'drone in the air; see docs/tree-files.md, "The lifecycle"): '), r.stdout


def test_no_shipped_tree_and_no_bounded_loop_is_missed():
    from bt_seek.tree.builder import build_tree

    for tree in sorted(TREES.glob("*.yaml")) + sorted(TREES.glob("*.xml")):
        assert build_tree(load_tree_file(tree), registry()).early_end(str(tree)) is None, tree
    head, _, seek = OLD_TREE.partition("      - Selector:\n")
    looped = "      - Repeat:\n          num_success: 3\n          child:\n            Selector:\n" + "".join(
        "    " + line + "\n" for line in seek.splitlines())
    p = Path(__import__("tempfile").mkdtemp()) / "bounded.yaml"
    p.write_text(head + looped)
    early = build_tree(load_tree_file(p), registry()).early_end(str(p))
    assert early is not None and "after 3 rounds of its seek loop" in early and "'mission' (Sequence)" not in early


# -- 5. a 0.1 plugin keeps working, warned ------------------------------------------------------------------------

def test_a_sensor_with_a_binding_by_name_only_works_with_a_deprecation_warning_naming_the_decorator():
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")

        class Old(Sensor):
            """A 0.1 sensor."""

            units = "ppm"
            rate_hz = 1.0

            def sim_binding(self):
                return _later(500.0)()

    found = [w for w in caught if issubclass(w.category, BtSeekDeprecationWarning)]
    assert len(found) == 1 and "mark it @binding_for('sim')" in str(found[0].message)
    assert found[0].filename == __file__ and Old.bindings == {"sim": "sim_binding"}
    assert isinstance(Old({}).binding("sim"), FieldModel)
    Registry().add("sensor", "old", Old)  # and the registry takes it


def test_on_the_cli_the_deprecation_is_one_line_and_the_run_goes_on(tmp_path):
    env = installed_plugin(tmp_path, "bt_seek.sensors", "voc", """
        from bt_seek import FieldModel, Sensor

        class Model(FieldModel):
            def reset(self, rng, probe):
                pass
            def expected(self, x, y, z, source):
                return 400.0
            def sample(self, probe):
                return 400.0

        class voc(Sensor):
            units = "ppb"
            rate_hz = 2.0
            def sim_binding(self):
                return Model()
    """)
    tree = tmp_path / "voc.yaml"
    tree.write_text(SEEK.replace("max_time: 60", "max_time: 5"))
    r = subprocess.run([sys.executable, "-m", "bt_seek", "run", str(tree), "--no-record"], env=env, capture_output=True,
                       text=True, timeout=120, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert re.fullmatch(r"bt-seek: deprecated: broken_plugin\.py:\d+: sensor voc: 'sim_binding' is a binding by its "
                        r"name only .*@binding_for\('sim'\).*", r.stderr.strip()), r.stderr


# -- 7. summary.png ---------------------------------------------------------------------------------------------

def test_the_picture_shades_a_plugins_actions_lists_them_has_a_colour_bar_and_keeps_legends_off_the_data():
    from bt_seek.run.picture import PALETTE, action_colour, draw_summary

    rows = [{"t": k * 0.1, "x": 0.1 * k, "y": 0.5, "z": 0.3, "true_x": 0.1 * k, "true_y": 0.5, "distance": 2 - 0.1 * k,
             "signal": 20.0, "signal_filtered": 20.0, "action": a} for k, a in enumerate(
                 ["takeoff"] * 3 + ["cast"] * 4 + ["zig"] * 3 + ["run"] * 3 + ["takeoff"])]
    field = (np.ones((4, 4)), (0.0, 3.0, 0.0, 2.0))
    summary = {"outcome": "plugin_error", "error": "behaviour 'Zig' (bt-seek-zig 0.2) at node 'z' raised ...",
               "tree_name": "t", "seed": 1, "sensor_units": "degC"}
    fig = draw_summary(rows, {"arena": [3.0, 2.0], "source": [2.5, 1.0], "start": [0.0, 0.5]}, summary, field,
                       {"cast": "#7f3fbf"})
    labels = [t.get_text() for t in fig.axes[1].get_legend().get_texts()]
    assert labels[:4] == ["takeoff", "cast", "zig", "run"]
    colours = [c.get_facecolor()[0][:3] for c in fig.axes[1].collections]
    from matplotlib.colors import to_rgb

    assert np.allclose(colours[1], to_rgb("#7f3fbf")) and np.allclose(colours[2], to_rgb(action_colour("zig")))
    assert action_colour("zig") in PALETTE and action_colour("zig") == action_colour("zig")
    assert any(ax.get_ylabel() == "expected signal (degC)" for ax in fig.axes)  # the colour bar
    fig.canvas.draw()
    for ax in fig.axes[:2]:
        legend = ax.get_legend().get_window_extent()
        assert legend.y1 < ax.get_window_extent().y0, ax  # under the axes: it covers no data
    assert fig.axes[0].get_title() == "t seed 1: plugin_error in behaviour 'Zig' (bt-seek-zig 0.2)"


def test_a_declared_action_colour_must_be_a_colour():
    class Bad(SeekBehaviour):
        """Bad colour."""

        action = "bad"
        action_colour = "not-a-colour"

        def update(self):
            return Status.SUCCESS

    with pytest.raises(Exception, match="declares action_colour 'not-a-colour', not a colour"):
        Registry().add("behaviour", "Bad", Bad)


class SurgeCast(SeekBehaviour):
    """Surges for 1 s, then casts for 1 s: a behaviour with two phases."""

    action, phases = "surge", ("cast",)
    action_colour = {"surge": "tab:green", "cast": "#ff7f0e"}
    decision = "cast"
    params = ()

    def initialise(self):
        self.t0 = self.now()
        self.show_action("surge")

    def update(self):
        dt = self.now() - self.t0
        if dt >= 1.0:
            self.show_action("cast")
        self.command.set_velocity(0.2 if dt < 1.0 else 0.0, 0.0 if dt < 1.0 else 0.2, 0.0)
        return Status.SUCCESS if dt >= 2.0 else Status.RUNNING


PHASED = """sensor: heat
world: sim
run: {max_time: 12}
tree:
  Sequence:
    memory: true
    children:
      - TakeOff
      - Repeat: {child: SurgeCast}
"""


def test_a_behaviour_shows_its_phases_as_actions_of_their_own_in_the_record_and_the_picture(tmp_path):
    reg = Registry()
    reg.add("behaviour", "SurgeCast", SurgeCast)
    (tmp_path / "t.yaml").write_text(PHASED)
    result = Runner(load_tree_file(tmp_path / "t.yaml", seed=2), reg=reg, record_dir=tmp_path / "rec").run(
        catch_sigint=False)
    rows = list(csv.DictReader((tmp_path / "rec" / "trajectory.csv").open()))
    actions = [r["action"] for r in rows if r["action"] in ("surge", "cast")]
    assert actions[:10] == ["surge"] * 10 and actions[10:21] == ["cast"] * 11 and actions[21] == "surge"  # 1 s, then 1 s
    times = result.summary["action_time_s"]
    assert times["surge"] == pytest.approx(times["cast"], abs=1.0) and times["surge"] > 3
    assert result.summary["decisions"]["cast"] >= 3  # a decision kind of its own, counted as given
    from bt_seek.run.picture import declared_colours

    class Root:
        def iterate(self):
            return [SurgeCast("s")]

    assert declared_colours(Root()) == {"surge": "tab:green", "cast": "#ff7f0e"}
    with pytest.raises(ValueError, match=r"show_action\('hover'\): not its action or one of its phases \(valid: "
                                         r"surge, cast\)"):
        SurgeCast("s").show_action("hover")


@pytest.mark.parametrize("attrs, message", [
    ({"phases": ["cast"]}, "declares phases ['cast'], not a tuple of action names"),
    ({"phases": ("cast",), "action": None}, "declares phases but no action"),
    ({"action_colour": {"spin": "red"}}, "declares action_colour for 'spin', not its action or one of its phases"),
    ({"action_colour": {"cast": "nope"}}, "declares action_colour 'nope', not a colour"),
    ({"decision": 7}, "declares decision 7, not a name"),
])
def test_phases_colours_and_decisions_are_checked_on_registration(attrs, message):
    bad = type("BadPhases", (SurgeCast,), {"__module__": __name__, **attrs})
    with pytest.raises(Exception, match=re.escape(message)):
        Registry().add("behaviour", "BadPhases", bad)


def test_a_decision_outside_the_naming_rule_is_counted_as_given_with_a_warning():
    odd = type("OddDecision", (SurgeCast,), {"__module__": __name__, "decision": "Cast Wide"})
    with pytest.warns(BtSeekDeprecationWarning, match=r"declares decision 'Cast Wide': a decision is a lowercase name"):
        Registry().add("behaviour", "OddDecision", odd)


# -- 8. plugin behaviours in the batch engine ------------------------------------------------------------------

PLAIN = ("TakeOff", "SignalRisen", "SourceDeclared", "ObstacleNear", "AvoidObstacle", "SignalImproved", "Tumble", "Run",
         "Settle")


def _plain_heat(tmp_path):
    """heat.yaml with every behaviour replaced by a copy that has no batch form: the whole tree per episode."""
    reg = Registry()
    for name in PLAIN:
        base = registry().load("behaviour", name)
        reg.add("behaviour", f"Plain{name}", type(f"Plain{name}", (base,), {"batch_form": None, "c_form": None}))
    text = re.sub(r"- (" + "|".join(PLAIN) + r")\b", r"- Plain\1", (TREES / "heat.yaml").read_text())
    p = tmp_path / "plain-heat.yaml"
    p.write_text(text)
    return p, reg


def test_a_tree_of_plugin_behaviours_runs_in_their_derived_c_in_the_batch_as_on_the_reference(tmp_path):
    from bt_seek.engines.batch import check_batch, run_batch

    p, reg = _plain_heat(tmp_path)
    tf = load_tree_file(p, overrides=["world.range_noise=0", "run.max_time=120"])
    assert check_batch(tf, reg=reg) == []  # every leaf's C derived from its Python
    seeds = [10000, 10001, 10002, 10003]
    keys = ("outcome", "found", "declared_time_s", "sim_time_s", "ticks", "collisions", "decisions", "action_time_s")
    rows = run_batch(tf, seeds, reg=reg)
    compared = 0
    for seed, row in zip(seeds, rows):
        ref = Runner(dataclasses.replace(tf, run={**tf.run, "seed": seed}), reg=reg).run(catch_sigint=False).summary
        if ref["collisions"]:
            continue  # contacts are where the engines differ (pymunk's solver against a projection)
        assert {k: row[k] for k in keys} == {k: ref[k] for k in keys}, seed
        assert row["path_length_m"] == pytest.approx(ref["path_length_m"], abs=1e-6)
        compared += 1
    assert compared >= 3


CAST = """
    from bt_seek import SeekBehaviour, Status

    class Cast(SeekBehaviour):
        action = "cast"
        decision = "tumble"
        def initialise(self):
            self._end = self.now() + 1.0
        def update(self):
            {move}
            return Status.SUCCESS if self.now() >= self._end else Status.RUNNING
"""


def _cast_sweep(folder, move, engine="batch"):
    """A 4-episode batch sweep of heat with its Tumble a plugin's Cast that moves by ``move``: its stderr."""
    folder.mkdir(exist_ok=True)
    env = installed_plugin(folder, "bt_seek.behaviours", "Cast", CAST.replace("{move}", move))
    tree = folder / "cast.yaml"
    tree.write_text((TREES / "heat.yaml").read_text().replace("- Tumble ", "- Cast "))
    r = subprocess.run([sys.executable, "-m", "bt_seek", "sweep", str(tree), "--episodes", "4", "--engine", "batch",
                        "--set", "run.max_time=20", "--out", str(folder / "s")], env=env, capture_output=True,
                       text=True, timeout=300, cwd=folder)
    assert r.returncode == 0, r.stderr
    assert len((folder / "s" / "episodes.jsonl").read_text().splitlines()) == 4
    assert json.loads((folder / "s" / "sweep.json").read_text())["engine"] == engine
    return next(x for x in r.stderr.splitlines() if x.startswith("bt-seek: sweep: 4 episodes"))


def test_a_sweep_says_which_engine_it_took_and_why_naming_the_node_with_no_c(tmp_path):
    from bt_seek.sweep import parse_grid
    from bt_seek.sweep.execution import choose_engine

    line = _cast_sweep(tmp_path / "in", "self.command.set_velocity(0.0, 0.2, 0.0)")
    assert line == ("bt-seek: sweep: 4 episodes on the batch engine (--engine batch: the tree's C, every episode of a "
                    "batch in one call)")  # the plugin's Python is in the subset: its C is derived
    line = _cast_sweep(tmp_path / "outside", "for vy in [0.2]:  # a loop over a list: outside the subset\n"
                                             "                self.command.set_velocity(0.0, vy, 0.0)", "reference")
    assert line.startswith("bt-seek: sweep: 4 episodes on the reference engine (the batch engine cannot run it: node "
                           "'Cast' (Cast) has no C form: "), line
    assert "a for loop is `for i in range(N):`" in line, line
    heat = choose_engine("reference", str(TREES / "heat.yaml"), tmp_path / "n", parse_grid([]), 4, 2, [])
    assert heat.line(4) == "sweep: 4 episodes on the reference engine (--engine reference)"


# -- 9. the small ones ------------------------------------------------------------------------------------------

def test_a_report_with_no_success_says_dash_never_nan(tmp_path):
    from bt_seek.sweep.report import write_report

    r = _cli("sweep", str(TREES / "heat.yaml"), "--episodes", "2", "--set", "run.max_time=3", "--out",
             str(tmp_path / "s"), "-q")
    assert r.returncode == 0, r.stderr
    table = write_report(tmp_path / "s")
    assert "nan" not in table.lower() and "| - |" in table
    assert "nan" not in (tmp_path / "s" / "report.md").read_text().lower()


def test_the_scaffold_says_the_units_it_is_given_and_arbitrary_units_otherwise():
    from bt_seek.cli.scaffold import files
    from bt_seek.errors import BtSeekError

    assert 'units = "a.u."' in files("sensor", "voc")["bt_seek_voc/__init__.py"]
    text = files("sensor", "voc", units="ppb")["bt_seek_voc/__init__.py"]
    assert 'units = "ppb"' in text and 'unit="ppb"' in text and "%RH" not in text
    with pytest.raises(BtSeekError, match="--units"):
        files("sensor", "voc", units='pp"b')


def test_check_sensor_takes_a_tree_and_checks_its_sensor_with_its_options(tmp_path):
    tree = tmp_path / "t.yaml"
    tree.write_text((TREES / "heat.yaml").read_text().replace("sensor: heat", "sensor: {type: heat, tau: 2.0}"))
    r = _cli("check-sensor", str(tree))
    assert r.returncode == 0 and r.stdout.startswith("sensor 'heat' conforms"), r.stderr
    r = _cli("check-sensor", str(tree), "--set", "tau=-1")
    assert r.returncode == 2 and "'sensor.tau' = -1.0 is below its minimum" in r.stderr


def test_summary_json_records_the_recording_and_view_finds_it(tmp_path):
    from bt_seek.cli.commands import _recording_of
    from bt_seek.errors import BtSeekError

    rrd = tmp_path / "elsewhere.rrd"
    r = _cli("run", str(TREES / "heat.yaml"), "--max-time", "3", "--out", str(tmp_path / "rec"), "--rrd", str(rrd))
    assert r.returncode == 0, r.stderr
    assert json.loads((tmp_path / "rec" / "summary.json").read_text())["recording"] == str(rrd.resolve())
    assert _recording_of(tmp_path / "rec") == rrd.resolve()
    rrd.unlink()
    with pytest.raises(BtSeekError, match="saved the recording to .*elsewhere.rrd, which is no longer there"):
        _recording_of(tmp_path / "rec")


def test_pytest_q_prints_the_count_and_runs_print_no_progress_lines_off_a_terminal(tmp_path):
    import tomllib

    assert "-q" not in tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"].get(
        "addopts", "")
    r = _cli("run", str(TREES / "heat.yaml"), "--no-record", "--max-time", "120")
    assert r.returncode == 0 and r.stderr == "", r.stderr  # no progress lines into a pipe
    assert len(r.stdout.splitlines()) == 1


def test_a_sensor_option_can_reference_a_tree_parameter_and_a_missing_one_is_named(tmp_path):
    from bt_seek.errors import BtSeekError
    from bt_seek.tree.factory import make_sensor

    text = (TREES / "heat.yaml").read_text().replace("sensor: heat", 'sensor: {type: heat, tau: "{tau}"}')
    text = re.sub(r"^parameters:.*\n", lambda m: m.group(0) + "  tau: 2.5\n", text, count=1, flags=re.M)
    p = tmp_path / "ref.yaml"
    p.write_text(text)
    assert make_sensor(load_tree_file(p), registry()).options["tau"] == 2.5
    assert make_sensor(load_tree_file(p, overrides=["tau=4.0"]), registry()).options["tau"] == 4.0
    Runner(load_tree_file(p, overrides=["run.max_time=2"])).run()  # a referenced parameter is a used one
    p.write_text(text.replace("  tau: 2.5\n", ""))
    with pytest.raises(BtSeekError, match=r"ref.yaml:\d+: sensor option 'tau' reads parameter 'tau', which neither "
                                          r"the parameters block nor --set gives"):
        load_tree_file(p)


def test_an_error_located_at_a_command_line_value_says_set_never_line_minus_one():
    from bt_seek.errors import BtSeekError
    from bt_seek.section import FROM_CLI

    assert str(BtSeekError("sensor 'voc': bad").located("trees/voc.yaml", FROM_CLI, 3)) == "--set: sensor 'voc': bad"
    assert str(BtSeekError("bad", file="trees/voc.yaml", line=FROM_CLI)) == "trees/voc.yaml: bad"
    assert str(BtSeekError("bad").located("trees/voc.yaml", 12, 3)) == "trees/voc.yaml:12:3: bad"


def test_in_a_batch_a_bad_reading_is_the_sensors_error_too(tmp_path):
    from bt_seek.engines.batch import run_batch

    reg = Registry()
    reg.add("sensor", "voc", _sensor(_later("123.4")))
    p = tmp_path / "voc.yaml"
    p.write_text(SEEK)
    with pytest.raises(PluginError, match=r"sensor 'voc' gave a reading that is not a number \('123\.4', a str\) .*"
                                          r"from sample\(\) at tests/test_plugin_runtime\.py:\d+ \(in a batch of seeds 1\.\.3\)"):
        run_batch(load_tree_file(p), [1, 2, 3], reg=reg)
