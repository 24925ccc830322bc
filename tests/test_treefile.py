"""The tree-file loader: the shipped trees load, and every kind of bad input gets a located error."""

from __future__ import annotations

import textwrap
from pathlib import Path

import py_trees
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bt_seek import BtSeekError
from bt_seek.contracts.registry import registry
from bt_seek.run.runner import Runner
from bt_seek.tree.builder import build_tree
from bt_seek.tree.treefile import load_tree_file

from conftest import SHIPPED_TREES, TREES, load_mutated

MINIMAL = """\
version: 1
sensor: heat
world: sim
scenario:
  arena: [3.0, 3.0]
  source: [2.5, 1.5]
  start: [0.5, 1.5]
parameters:
  fwd_velocity: 0.2
  stop_threshold: 20.0
tree:
  Sequence:
    name: root
    memory: true
    children:
      - TakeOff
      - Selector:
          name: loop
          children:
            - Sequence:
                children: [SignalAbove, SourceDeclared]
            - Run: {run_time: 2.0}
"""


def write(tmp_path: Path, text: str, name: str = "t.yaml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def error_of(path: Path, **kwargs) -> BtSeekError:
    with pytest.raises(BtSeekError) as info:
        tf = load_tree_file(path, **kwargs)
        Runner(tf, record_dir=None)
    return info.value


@pytest.mark.parametrize("path", SHIPPED_TREES, ids=lambda p: p.name)
def test_shipped_trees_load_and_build(path):
    import warnings

    from bt_seek.errors import BtSeekWarning

    tf = load_tree_file(path)
    with warnings.catch_warnings():
        warnings.simplefilter("error", BtSeekWarning)  # no shared parameter of two meanings in a shipped tree
        built = build_tree(tf, registry())
    names = [n.name for n in built.root.iterate()]
    assert len(names) == len(set(names))  # stable, unique node names
    types = {type(n).__name__ for n in built.root.iterate()}
    if path.stem == "authors-sim":  # the authors' simulator: raw readings compared, their manoeuvres
        assert {"Run", "PaperTumble", "PaperAvoid", "SourceDeclared", "AnyBeamWithin", "SignalImproved",
                "ReadingAbove"} <= types
    elif path.stem in ("paper-heat", "paper-light"):  # the authors' flight logic
        assert {"Run", "PaperTumble", "PaperAvoid", "SourceDeclared", "AnyBeamWithin", "RawAboveMean",
                "ReadingAbove"} <= types
    elif path.stem == "heat-adaptive":  # heat.yaml with run-length-adaptive runs (docs/strategies.md)
        assert {"AdaptiveRun", "SignalImproving", "Run", "Tumble", "AvoidObstacle", "SourceDeclared",
                "ObstacleNear"} <= types
    elif "plume" in path.stem:  # the gas plume's trees (docs/plumes.md, swarms.md): each its strategy
        assert {"TakeOff", "AvoidObstacle", "SourceDeclared", "ObstacleNear"} <= types
        assert types & {"CastAndSurge", "Infotaxis", "Tumble"} and types & {"PlumeSourceNear", "SourceLikely"}
    else:
        assert {"Run", "Tumble", "AvoidObstacle", "SourceDeclared", "ObstacleNear", "SignalImproved"} <= types


def test_parameters_block_and_node_values_and_overrides(tmp_path):
    p = write(tmp_path, MINIMAL)
    run = next(n for n in build_tree(load_tree_file(p), registry()).root.iterate() if n.name == "Run")
    assert run.p.fwd_velocity == 0.2  # from parameters:
    assert run.p.run_time == 2.0  # from the node
    tf = load_tree_file(p, overrides=["fwd_velocity=0.15", "run_time=3"])
    run = next(n for n in build_tree(tf, registry()).root.iterate() if n.name == "Run")
    assert (run.p.fwd_velocity, run.p.run_time) == (0.15, 3.0)  # --set wins everywhere


def test_composites_and_memory_flags(tmp_path):
    p = write(tmp_path, MINIMAL)
    root = build_tree(load_tree_file(p), registry()).root
    assert isinstance(root, py_trees.composites.Sequence) and root.memory is True
    loop = root.children[1]
    assert isinstance(loop, py_trees.composites.Selector) and loop.memory is False  # the default


def test_decorators_and_parallel(tmp_path):
    p = write(tmp_path, MINIMAL.replace("            - Run: {run_time: 2.0}\n", """\
            - Parallel:
                policy: one
                children:
                  - Timeout:
                      duration: 5
                      child: {Run: {run_time: 9}}
                  - Inverter: {child: ObstacleNear}
                  - Repeat: {num_success: 2, child: Settle}
"""))
    root = build_tree(load_tree_file(p), registry()).root
    kinds = [type(n).__name__ for n in root.iterate()]
    assert {"Parallel", "ClockTimeout", "Inverter", "Repeat"} <= set(kinds)


def test_duplicate_default_names_are_numbered(tmp_path):
    p = write(tmp_path, MINIMAL.replace("            - Run: {run_time: 2.0}\n",
                                        "            - Sequence:\n                children: [Run, Run]\n"))
    names = [n.name for n in build_tree(load_tree_file(p), registry()).root.iterate()]
    assert "Run" in names and "Run#2" in names and "Sequence#2" in names


def test_seed_world_and_run_overrides(tmp_path):
    p = write(tmp_path, MINIMAL)
    tf = load_tree_file(p, seed=42, overrides=["run.max_time=12", "scenario.success_radius=0.3"])
    assert tf.run["seed"] == 42 and tf.run["max_time"] == 12.0
    assert tf.scenario["success_radius"] == 0.3


# -- bad input: one located message each ---------------------------------------------------------

def test_missing_file(tmp_path):
    e = error_of(tmp_path / "nope.yaml")
    assert "no such file" in str(e) and "nope.yaml" in str(e)


def test_invalid_yaml_names_the_line(tmp_path):
    p = write(tmp_path, "sensor: heat\nworld: sim\ntree:\n  Run: {run_time: [1\n")
    e = error_of(p)
    assert e.file == str(p) and e.line == 5 and "invalid YAML" in e.message


def test_unknown_behaviour_suggests_close_matches(tmp_path):
    p = write(tmp_path, MINIMAL.replace("- Run: {run_time: 2.0}", "- Rnu: {run_time: 2.0}"))
    e = error_of(p)
    assert e.line == 22 and "unknown node type 'Rnu'" in str(e)
    assert "did you mean 'Run'" in str(e) and "Tumble" in e.choices


def test_wrong_parameter_type(tmp_path):
    p = write(tmp_path, MINIMAL.replace("fwd_velocity: 0.2", "fwd_velocity: fast"))
    e = error_of(p)
    assert e.line == 9 and "must be a finite number (m/s)" in str(e) and "'fast'" in str(e)


def test_boolean_is_not_a_number(tmp_path):
    p = write(tmp_path, MINIMAL.replace("run_time: 2.0", "run_time: true"))
    assert error_of(p).line == 22


def test_parameter_out_of_range(tmp_path):
    p = write(tmp_path, MINIMAL.replace("run_time: 2.0", "run_time: -1"))
    e = error_of(p)
    assert e.line == 22 and "below its minimum" in str(e)


def test_unknown_parameter_on_a_node(tmp_path):
    p = write(tmp_path, MINIMAL.replace("run_time: 2.0", "run_tme: 2.0"))
    e = error_of(p)
    assert e.line == 22 and "did you mean 'run_time'" in str(e)


def test_unused_shared_parameter_is_a_typo(tmp_path):
    p = write(tmp_path, MINIMAL.replace("fwd_velocity: 0.2", "fwd_velocty: 0.2"))
    e = error_of(p)
    assert e.line == 9 and "not taken by any node" in str(e) and "'fwd_velocity'" in str(e)


def test_unknown_world_and_sensor(tmp_path):
    e = error_of(write(tmp_path, MINIMAL.replace("world: sim", "world: simm")))
    assert e.line == 3 and "unknown world 'simm'" in str(e) and e.choices == ["crazyflie", "replay", "sim"]
    e = error_of(write(tmp_path, MINIMAL.replace("sensor: heat", "sensor: haet")))
    assert e.line == 2 and "did you mean 'heat'" in str(e) and "light" in e.choices
    e = error_of(write(tmp_path, MINIMAL), world="crazyfly")
    assert "unknown world 'crazyfly'" in str(e)


def test_unknown_top_level_and_scenario_keys(tmp_path):
    e = error_of(write(tmp_path, MINIMAL.replace("parameters:", "paramters:")))
    assert e.line == 8 and "did you mean 'parameters'" in str(e)
    e = error_of(write(tmp_path, MINIMAL.replace("  start: [0.5, 1.5]", "  strat: [0.5, 1.5]")))
    assert e.line == 7 and "did you mean 'start'" in str(e)


def test_bad_scenario_values(tmp_path):
    e = error_of(write(tmp_path, MINIMAL.replace("start: [0.5, 1.5]", "start: [5.0, 1.5]")))
    assert e.line == 7 and "outside" in str(e)
    e = error_of(write(tmp_path, MINIMAL.replace("arena: [3.0, 3.0]", "arena: 3")))
    assert e.line == 5 and "list of 2 numbers" in str(e)


def test_duplicate_keys_are_refused(tmp_path):
    e = error_of(write(tmp_path, MINIMAL.replace("world: sim\n", "world: sim\nworld: sim\n")))
    assert e.line == 4 and "duplicate key 'world'" in str(e)


def test_python_tags_are_refused_not_executed(tmp_path):
    marker = tmp_path / "pwned"
    p = write(tmp_path, f"sensor: heat\nworld: sim\ntree: !!python/object/apply:os.system ['touch {marker}']\n")
    e = error_of(p)
    assert "unsupported YAML tag" in str(e) and e.line == 3
    assert not marker.exists()


def test_alias_bombs_are_bounded(tmp_path):
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    for i in range(1, 9):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]")
    p = write(tmp_path, "\n".join(lines) + "\nsensor: heat\nworld: sim\ntree: Run\n")
    assert "refusing" in str(error_of(p))


def test_bad_overrides(tmp_path):
    p = write(tmp_path, MINIMAL)
    assert "expected key=value" in str(error_of(p, overrides=["fwd_velocity"]))
    e = error_of(p, overrides=["fwd_velocity=abc"])
    assert str(e).startswith("'--set fwd_velocity' must be a finite number")
    e = error_of(p, overrides=["fwd_velocty=1"])
    assert "did you mean 'fwd_velocity'" in str(e)
    e = error_of(p, overrides=["sensor.tua=3"])
    assert "did you mean 'tau'" in str(e)
    e = error_of(p, overrides=["scenario.arena=3"])
    assert e.file == "--set" and e.line is None


def test_missing_sections_and_node_shapes(tmp_path):
    assert "missing 'tree:'" in str(error_of(write(tmp_path, "sensor: heat\nworld: sim\n")))
    e = error_of(write(tmp_path, "sensor: heat\nworld: sim\ntree:\n  Run: 3\n"))
    assert "must be a mapping" in str(e) and e.line == 4
    e = error_of(write(tmp_path, "sensor: heat\nworld: sim\ntree:\n  Sequence: {memory: true}\n"))
    assert "needs 'children:'" in str(e)
    e = error_of(write(tmp_path, "sensor: heat\nworld: sim\ntree:\n  Inverter: {}\n"))
    assert "needs 'child:'" in str(e)
    assert "empty" in str(error_of(write(tmp_path, "")))


def test_every_message_is_one_line_with_file_and_line(tmp_path):
    bad = [MINIMAL.replace("world: sim", "world: simm"), MINIMAL.replace("run_time: 2.0", "run_time: x"),
           MINIMAL.replace("- Run:", "- Rnu:"), "sensor: heat\nworld: sim\ntree: [\n"]
    for i, text in enumerate(bad):
        p = write(tmp_path, text, f"b{i}.yaml")
        msg = str(error_of(p))
        assert "\n" not in msg and msg.startswith(f"{p}:")


# -- property: nothing but BtSeekError escapes the loader ----------------------------------------

_yaml_scalars = st.one_of(st.none(), st.booleans(), st.integers(-5, 5), st.floats(allow_nan=True),
                          st.text(max_size=8), st.sampled_from(["Run", "Tumble", "Sequence", "heat", "sim"]))
_docs = st.recursive(_yaml_scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=4),
    st.dictionaries(st.sampled_from(["sensor", "world", "tree", "Run", "Sequence", "children", "memory",
                                     "parameters", "run_time", "name", "child", "scenario", "run"]),
                    inner, max_size=4)), max_leaves=20)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(doc=_docs)
def test_random_documents_fail_only_with_bt_seek_errors(tmp_path, doc):
    import yaml

    p = tmp_path / "fuzz.yaml"
    p.write_text(yaml.safe_dump(doc))
    try:
        tf = load_tree_file(p)
        build_tree(tf, registry())
    except BtSeekError:
        pass


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=st.integers(0, 3000), junk=st.text(max_size=5))
def test_mutated_shipped_tree_fails_only_with_bt_seek_errors(tmp_path, cut, junk):
    load_mutated(tmp_path, TREES / "heat.yaml", cut, junk)

# -- YAML 1.2 booleans: `on` is a key, `yes` is text ---------------------------------------------------

_ONESHOT = """\
sensor: heat
world: sim
scenario: {arena: [3, 3], start: [1, 1], source: [2, 2]}
run: {max_time: 5}
tree:
  Sequence:
    memory: MEMORY
    children:
      - TakeOff
      - OneShot: {on: completion, child: Settle}
"""


def test_a_key_named_on_is_a_key_and_only_true_and_false_are_booleans(tmp_path):
    from bt_seek.yamlfile import load_value, load_yaml

    doc = load_yaml("a: on\nb: yes\nc: no\nd: off\ne: true\nf: False\ng: TRUE\non: 1\n", "x.yaml")
    assert {k: doc[k] for k in doc} == {"a": "on", "b": "yes", "c": "no", "d": "off", "e": True, "f": False,
                                        "g": True, "on": 1}
    assert load_value("yes", "--set x") == "yes" and load_value("false", "--set x") is False
    path = tmp_path / "oneshot.yaml"
    path.write_text(_ONESHOT.replace("MEMORY", "true"))  # docs/tree-files.md names OneShot's `on:` key
    built = build_tree(load_tree_file(path), registry())
    oneshot = next(n for n in built.root.iterate() if isinstance(n, py_trees.decorators.OneShot))
    assert oneshot.policy == py_trees.common.OneShotPolicy.ON_COMPLETION


def test_yes_where_a_boolean_belongs_says_yaml_1_2_on_its_line(tmp_path):
    path = tmp_path / "oneshot.yaml"
    path.write_text(_ONESHOT.replace("MEMORY", "yes"))
    with pytest.raises(BtSeekError) as e:
        build_tree(load_tree_file(path), registry())
    assert e.value.line == 7 and "must be true or false, not 'yes'" in str(e.value) and "YAML 1.2" in str(e.value)


def test_validate_lists_top_level_and_run_problems_with_the_parameter_ones(tmp_path):
    """A bad top-level key or run: setting no longer hides the problems after it."""
    from bt_seek.tree.validate import validate_file

    text = (TREES / "heat.yaml").read_text()
    for old, new in [("name: heat", "nme: heat"), ("version: 1", "versio: 1"), ("tick_hz: 10", "tick_hz: 0"),
                     ("max_time: 420", "max_time: -5"), ("fwd_velocity: 0.3", "fwd_velocity: fast"),
                     ("obst_threshold: 0.35", "obst_threshold: -1")]:
        assert text.count(old) == 1, old
        text = text.replace(old, new)
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    problems = [p.format() for p in validate_file(bad, registry())]
    wanted = ["unknown key 'versio'", "unknown key 'nme'", "'run.tick_hz' = 0.0", "'run.max_time' = -5.0",
              "'parameters.fwd_velocity' must be a finite number", "'parameters.obst_threshold' = -1.0"]
    assert len(problems) == len(wanted), problems
    for text_, want in zip(problems, wanted):
        assert want in text_ and text_.startswith(str(bad) + ":"), (text_, want)
    assert "nme" not in problems[0].split("valid:")[1]  # the valid choices are the real keys only
    with pytest.raises(BtSeekError, match="unknown key 'versio'"):  # a run still stops at the first
        load_tree_file(bad)


def test_a_shared_parameter_two_behaviours_take_with_different_meanings_is_warned_at_its_line(tmp_path):
    """The swarm trees' ``margin`` once set SignalImproved's margin too (a run needed a 0.5 degC rise): a shared
    value that behaviours read as different things is warned of, naming them; the tree still runs."""
    import re
    import subprocess
    import sys

    from conftest import ROOT
    from helpers import installed_plugin

    env = installed_plugin(tmp_path, "bt_seek.behaviours", "Wide", """
        from bt_seek import Param, SeekBehaviour, Status


        class Wide(SeekBehaviour):
            params = (Param("margin", float, 1.0, unit="m", description="how wide a berth to give"),)

            def update(self):
                return Status.FAILURE
    """)
    text = (TREES / "heat.yaml").read_text()
    text = re.sub(r"^parameters:.*$", lambda m: m.group(0) + "\n  margin: 0.2", text, count=1, flags=re.M)
    text = text.replace("- SignalRisen ", "- Wide\n                      - SignalRisen ", 1)
    tree = tmp_path / "t.yaml"
    tree.write_text(text)
    line = text.splitlines().index("  margin: 0.2") + 1
    r = subprocess.run([sys.executable, "-m", "bt_seek", "run", str(tree), "--max-time", "1", "--no-record"],
                       capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    warned = [x for x in r.stderr.splitlines() if "different meanings" in x]
    assert len(warned) == 1, r.stderr
    assert f"t.yaml:{line}" in warned[0] and "SignalImproved" in warned[0] and "Wide" in warned[0], warned
    same = text.replace("  margin: 0.2\n", "", 1).replace("- Wide\n", "- Wide: {margin: 0.2}\n", 1)
    tree.write_text(same)  # each node its own value: nothing to warn of
    r = subprocess.run([sys.executable, "-m", "bt_seek", "run", str(tree), "--max-time", "1", "--no-record"],
                       capture_output=True, text=True, env=env, cwd=ROOT, timeout=300)
    assert r.returncode == 0 and "different meanings" not in r.stderr, r.stderr
