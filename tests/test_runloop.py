"""The run loop as a pipeline: a tree that ends the mission, observers, the judge, contracts at registration."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from bt_seek import BtSeekError, FlightState, Observer, Runner, SeekBehaviour, Status, check_world, load_tree_file
from bt_seek.run.observers import DeclaredAt, judge
from bt_seek.contracts.registry import Registry
from bt_seek import world_factory
from conftest import ROOT, TREES, FakeWorld
from helpers import installed_plugin

SHORT = "sensor: heat\nworld: sim\nscenario: {arena: [3, 3], start: [1, 1], source: [2.5, 2.5]}\n"


def tree_file(tmp_path: Path, body: str, name: str = "t.yaml") -> Path:
    p = tmp_path / name
    p.write_text(SHORT + textwrap.dedent(body))
    return p


def test_a_tree_whose_root_succeeds_stops_and_lands_the_drone(tmp_path):
    p = tree_file(tmp_path, "tree:\n  Sequence: {name: mission, memory: true, children: [TakeOff, Run]}\n")
    result = Runner(load_tree_file(p), record_dir=tmp_path / "rec").run()
    s = result.summary
    assert s["outcome"] == "tree_success" and s["root_status"] == "SUCCESS" and s["landed"] is True
    rows = list(csv.DictReader((tmp_path / "rec" / "trajectory.csv").open()))
    end = next(i for i, r in enumerate(rows) if r["action"] == "land")  # the first tick after the root's end
    assert float(rows[-1]["z"]) == 0.0 and rows[-1]["action"] == "land"
    # stopped at once: no further run; the drift under the velocity loop's 0.3 s lag is centimetres
    drift = ((float(rows[-1]["true_x"]) - float(rows[end]["true_x"])) ** 2
             + (float(rows[-1]["true_y"]) - float(rows[end]["true_y"])) ** 2) ** 0.5
    assert drift < 0.05
    assert s["path_length_m"] < 0.3  # it used to keep flying its last setpoint: 3.7 m in 20 s
    assert s["ticks"] < 60  # 1 s climb, 1 s run, 1 s descent at run.land_velocity 0.3 m/s, not max_time


def test_a_tree_whose_root_fails_ends_as_a_failure_on_the_ground(tmp_path):
    p = tree_file(tmp_path, "tree:\n  Sequence: {name: mission, memory: true, children: [TakeOff, AlwaysFailure]}\n")
    s = Runner(load_tree_file(p), record_dir=None).run().summary
    assert s["outcome"] == "tree_failure" and s["root_status"] == "FAILURE" and s["landed"]


def test_a_root_that_ends_before_take_off_ends_at_once(tmp_path):
    p = tree_file(tmp_path, "tree: AlwaysSuccess\n")
    s = Runner(load_tree_file(p), record_dir=None).run().summary
    assert s["outcome"] == "tree_success" and s["ticks"] == 1


def test_shipped_trees_keep_seeking_after_each_decision():
    # the seek loop succeeds after every run or tumble; a Repeat starts it again, so a run does not end there
    for path in (TREES / "heat.yaml", TREES / "light.yaml"):
        s = Runner(load_tree_file(path, seed=2, overrides=["run.max_time=60"]), record_dir=None).run().summary
        assert s["outcome"] in ("found", "timeout", "false_declaration"), (path, s["outcome"])


class Watcher(Observer):
    """Notes every call, to show the protocol's order."""

    def __init__(self):
        self.calls: list[str] = []

    def on_start(self, start):
        self.calls.append(f"start {start.tree_file.name} {type(start.world).__name__}")

    def on_tick(self, view):
        self.calls.append(f"tick {view.tick}")

    def on_end(self, summary):
        self.calls.append(f"end {summary['outcome']}")


def test_observers_see_start_every_tick_and_end_in_order(tmp_path):
    p = tree_file(tmp_path, "tree:\n  Sequence: {memory: true, children: [TakeOff, Run]}\n")
    w = Watcher()
    s = Runner(load_tree_file(p), observers=[w]).run().summary
    assert w.calls[0] == "start t SimWorld" and w.calls[-1] == "end tree_success"
    assert w.calls[1:-1] == [f"tick {i}" for i in range(s["ticks"])]


class Explodes(SeekBehaviour):
    """Raises on its 5th tick."""

    def initialise(self):
        self.n = 0

    def update(self):
        self.n += 1
        if self.n == 5:
            raise RuntimeError("boom")
        return Status.RUNNING


def test_observers_get_the_end_after_an_exception_too(tmp_path):
    reg = Registry()
    reg.add("behaviour", "Explodes", Explodes)
    p = tree_file(tmp_path, "tree: Explodes\n")
    w = Watcher()
    from bt_seek.errors import PluginError

    with pytest.raises(PluginError, match="behaviour 'Explodes' at node 'Explodes' raised RuntimeError in update"):
        Runner(load_tree_file(p), reg=reg, observers=[w]).run()
    assert w.calls[-1] == "end plugin_error" and w.calls.count("tick 3") == 1 and "tick 4" not in w.calls


@pytest.mark.parametrize("end, declared, outcome", [
    ("declared", DeclaredAt(10.0, 0.2, 0.5), "found"),
    ("declared", DeclaredAt(10.0, 0.9, 0.5), "false_declaration"),
    ("declared", DeclaredAt(10.0, None, None), "declared"),
    ("timeout", None, "timeout"),
    ("tree_success", None, "tree_success"),
    ("interrupted", DeclaredAt(1.0, 0.1, 0.5), "found"),
    ("fault", DeclaredAt(1.0, 0.1, 0.5), "fault"),
    ("error", None, "error"),
])
def test_the_judge_is_a_pure_function_of_the_end_and_the_declaration(end, declared, outcome):
    assert judge(end, declared).outcome == outcome
    assert judge(end, declared) == judge(end, declared)


# -- contracts checked at registration ------------------------------------------------------------

class HalfWorld(FakeWorld.__mro__[1]):  # bt_seek.World with most of it missing
    sensor_binding = "sim"

    def take_off(self, height, velocity):
        pass


class Misspelt(SeekBehaviour):
    reads = ("signal_filterd",)

    def update(self):
        return Status.SUCCESS


def test_a_world_missing_abstract_methods_is_refused_when_registered():
    with pytest.raises(BtSeekError) as e:
        Registry().add("world", "half", HalfWorld)
    msg = str(e.value)
    assert "world plugin 'half'" in msg and "does not implement" in msg and "set_velocity" in msg and "\n" not in msg


def test_a_behaviour_reading_a_misspelt_key_is_refused_when_registered():
    with pytest.raises(BtSeekError, match="reads blackboard key 'signal_filterd'.*did you mean 'signal_filtered'"):
        Registry().add("behaviour", "Misspelt", Misspelt)


def test_a_key_written_by_another_node_of_the_tree_is_accepted_and_a_missing_writer_is_named(tmp_path):
    class Writes(SeekBehaviour):
        writes = ("heading_goal",)

        def update(self):
            self.bb.heading_goal = 1.0
            return Status.SUCCESS

    class Reads(SeekBehaviour):
        reads = ("heading_goal",)

        def update(self):
            return Status.SUCCESS if self.bb.heading_goal else Status.FAILURE

    reg = Registry()
    reg.add("behaviour", "Writes", Writes)
    reg.add("behaviour", "Reads", Reads)
    ok = tree_file(tmp_path, "tree:\n  Sequence: {memory: true, children: [Writes, Reads]}\n", "ok.yaml")
    assert Runner(load_tree_file(ok), reg=reg).run().summary["outcome"] == "tree_success"
    lonely = tree_file(tmp_path, "tree: Reads\n", "lonely.yaml")
    with pytest.raises(BtSeekError, match=r"lonely.yaml:4.*reads blackboard key 'heading_goal', which neither"):
        Runner(load_tree_file(lonely), reg=reg)


def test_a_parameter_declaration_whose_default_fails_itself_is_refused():
    from bt_seek import Param

    class BadDefault(SeekBehaviour):
        params = (Param("speed", float, -1.0, min=0.0),)

        def update(self):
            return Status.SUCCESS

    with pytest.raises(BtSeekError, match="declares a default its own declaration refuses"):
        Registry().add("behaviour", "BadDefault", BadDefault)


@pytest.mark.parametrize("group, name, source, message", [
    ("bt_seek.worlds", "half", """
        from bt_seek import World
        class half(World):
            sensor_binding = "sim"
     """, "world plugin 'half' (entry point bt_seek.worlds: half = broken_plugin:half) does not implement advance"),
    ("bt_seek.behaviours", "Misspelt", """
        from bt_seek import SeekBehaviour, Status
        class Misspelt(SeekBehaviour):
            reads = ("signal_filterd",)
            def update(self):
                return Status.SUCCESS
     """, "behaviour plugin 'Misspelt' (entry point bt_seek.behaviours: Misspelt = broken_plugin:Misspelt) reads "
          "blackboard key 'signal_filterd'"),
])
def test_broken_installed_plugins_are_refused_at_load_with_one_line_and_exit_2(tmp_path, group, name, source,
                                                                                message):
    env = installed_plugin(tmp_path, group, name, source)
    tree = tmp_path / "t.yaml"
    if group == "bt_seek.worlds":
        tree.write_text("sensor: heat\nworld: half\ntree: TakeOff\n")
    else:
        tree.write_text(SHORT + "tree: Misspelt\n")
    r = subprocess.run([sys.executable, "-m", "bt_seek", "run", str(tree), "--no-record"], env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and lines[0].startswith("bt-seek: error: "), r.stderr


def test_a_plugin_command_that_is_not_a_click_command_is_refused(tmp_path):
    env = installed_plugin(tmp_path, "bt_seek.commands", "oops", "oops = 42\n")
    r = subprocess.run([sys.executable, "-m", "bt_seek", "oops"], env=env, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 2 and "command plugin 'oops'" in r.stderr and "not a click command" in r.stderr


# -- check_world ------------------------------------------------------------------------------------

def test_check_world_passes_the_sim_world():
    report = check_world(world_factory(str(TREES / "heat.yaml")), name="sim")
    assert report.ok, report.problems
    assert "flight states: landed -> climbing -> flying -> landing -> landed" in report.checked


def test_check_world_passes_the_fake_world():
    class Fake(FakeWorld):
        def __init__(self):
            super().__init__()
            self.mode = FlightState.LANDED

    assert check_world(Fake, name="fake").ok


def test_check_world_names_what_a_broken_world_gets_wrong():
    class Wrong(FakeWorld):
        calls = 0

        def __init__(self):
            super().__init__()
            self.mode = FlightState.LANDED
            Wrong.calls += 1
            self.x = 0.001 * Wrong.calls  # a different start every time: not a function of the seed

        def ranges(self):
            return {"front": -1.0, "sideways": 2.0}

        def land(self, velocity):
            pass  # never lands

        def close(self):
            if getattr(self, "closed", False):
                raise RuntimeError("closed twice")
            self.closed = True

    problems = " | ".join(check_world(Wrong, name="wrong").problems)
    for expected in ("ranges() must have exactly the beams", "beam 'front' reads -1.0", "still flying after land",
                     "close() twice raised RuntimeError", "is not deterministic"):
        assert expected in problems, problems


def test_check_world_passes_the_replay_world():
    from helpers import seed_data

    flight = seed_data("temp/controller/trial1")
    # the command-driven contract holds in the free mode; in decisions mode the log flies the drone
    report = check_world(world_factory(str(TREES / "heat.yaml"), world="replay",
                                       overrides=[f"world.log={flight}", "world.mode=free"]), name="replay")
    assert report.ok, report.problems


# -- the core's own shape ---------------------------------------------------------------------------

def test_no_function_in_the_core_is_above_complexity_15():
    import ast

    import mccabe

    too = []
    for path in sorted((ROOT / "bt_seek").rglob("*.py")):
        visitor = mccabe.PathGraphingAstVisitor()
        visitor.preorder(ast.parse(path.read_text()), visitor)
        too += [f"{path.name}:{g.lineno} {g.entity} {g.complexity()}" for g in visitor.graphs.values()
                if g.complexity() > 15]
    assert not too, too


def test_every_public_definition_in_the_core_and_the_plugins_has_a_docstring():
    import ast

    missing = []
    defs = (ast.FunctionDef, ast.ClassDef, ast.AsyncFunctionDef)
    for path in sorted((ROOT / "bt_seek").rglob("*.py")) + sorted((ROOT / "plugins").rglob("*.py")):
        for node in ast.parse(path.read_text()).body:  # public module-level names, and public classes' methods
            if not isinstance(node, defs) or node.name.startswith("_"):
                continue
            inner = [n for n in node.body if isinstance(n, defs) and not n.name.startswith("_")] \
                if isinstance(node, ast.ClassDef) else []
            missing += [f"{path.name}:{n.lineno} {n.name}" for n in [node, *inner] if not ast.get_docstring(n)]
    # methods that implement a documented hook (on_tick, update, ...) inherit its contract
    allowed = {"on_start", "on_tick", "on_end", "update", "initialise", "take_off", "land", "set_velocity", "pose",
               "ranges", "signal", "state", "advance", "close", "reset", "sample", "expected", "startElement",
               "endElement", "characters", "setDocumentLocator", "on_setup", "ground_truth", "field_map",
               "static_scene", "record_flight", "observe", "sim_binding", "crazyflie_binding",
               # and the batch forms' (bt_seek.engines.batch's BatchWorld, BatchField, BatchLeaf)
               "compact", "flying", "landed", "truth", "success_radius", "landing_reason"}
    missing = [m for m in missing if m.split()[-1] not in allowed]
    assert not missing, missing


def test_summary_json_names_the_root_status(tmp_path):
    p = tree_file(tmp_path, "tree:\n  Sequence: {memory: true, children: [TakeOff, Run]}\n")
    Runner(load_tree_file(p), record_dir=tmp_path / "r").run()
    s = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert s["root_status"] == "SUCCESS" and s["outcome"] == "tree_success"


def test_the_observer_example_in_the_plugin_docs_runs(capsys, monkeypatch):
    text = (ROOT / "docs" / "plugins.md").read_text()
    section = text[text.index("## An observer"):]
    code = section[section.index("```python") + len("```python"):]
    code = code[:code.index("```")]
    monkeypatch.chdir(ROOT)
    exec(compile(code, "docs/plugins.md", "exec"), {})
    out = capsys.readouterr().out
    assert out.startswith("found closest ")


def test_perception_carries_landed_and_battery_for_the_behaviours():
    class Watch(Observer):
        def __init__(self):
            self.seen = []

        def on_tick(self, view):
            p = view.perception
            self.seen.append((p.landed, p.battery, p.flying))

    watch = Watch()
    Runner(load_tree_file(TREES / "heat.yaml", seed=5, overrides=["run.max_time=20"]), observers=[watch]).run()
    first_landed, first_battery, _ = watch.seen[0]
    assert first_landed is True and first_battery == 1.0  # on the ground, a full flight-time budget
    assert any(flying for _, _, flying in watch.seen) and not any(landed for landed, _, flying in watch.seen if flying)
    charge = [b for _, b, _ in watch.seen]
    assert charge == sorted(charge, reverse=True) and 0.9 < charge[-1] < 1.0  # 20 s of a 360 s battery
