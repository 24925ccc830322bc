"""Input that is too big or too strange is refused in one line, at its place, before any work: amplified tree
files (aliases, subtree fan-out), scenario bounds, integers beyond 4300 digits, grids and runs that would never
end, a special file as a tree file."""

from __future__ import annotations

import time
from pathlib import Path

import pytest

from bt_seek import BtSeekError
from bt_seek.tree.nodes import MAX_TREE_NODES
from bt_seek.tree.treefile import parse_override
from conftest import TREES
from helpers import bt_seek, one_line_error

HEAT = str(TREES / "heat.yaml")
CONFIG = '<BtSeekConfig><sensor type="heat"/><world type="sim"/></BtSeekConfig>'


# -- 1. amplification ----------------------------------------------------------------------------------

def subtree_bomb(levels: int, fan: int = 10) -> str:
    trees = ['<BehaviorTree ID="L0"><AlwaysSuccess/></BehaviorTree>']
    for k in range(1, levels + 1):
        kids = "".join(f'<SubTree ID="L{k - 1}"/>' for _ in range(fan))
        trees.append(f'<BehaviorTree ID="L{k}"><Sequence>{kids}</Sequence></BehaviorTree>')
    return f'<root BTCPP_format="4" main_tree_to_execute="L{levels}">{CONFIG}{"".join(trees)}</root>'


@pytest.mark.parametrize("levels", [5, 7, 12])
def test_subtree_instances_are_counted_as_they_are_built(tmp_path, levels):
    f = tmp_path / "bomb.xml"
    f.write_text(subtree_bomb(levels))
    assert f.stat().st_size < 4096
    import resource

    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    r = bt_seek("validate", str(f))
    after = resource.getrusage(resource.RUSAGE_CHILDREN)  # the child's CPU, counted once it is waited for
    assert r.returncode == 2
    assert f"more than {MAX_TREE_NODES} nodes once its SubTrees are instantiated" in r.stdout
    cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
    assert 0 < cpu < 20  # about 1 s; the unbounded 5-level build took 41 s, the 7-level one did not end


def test_a_small_subtree_fan_out_still_builds(tmp_path):
    f = tmp_path / "fan.xml"
    f.write_text(subtree_bomb(3))  # 10**3 leaves: under the budget
    assert bt_seek("validate", str(f)).returncode == 0


def test_subtree_nesting_counts_across_subtrees(tmp_path):
    trees = ['<BehaviorTree ID="T0"><AlwaysSuccess/></BehaviorTree>']
    for k in range(1, 60):  # each level two deep (Inverter + SubTree): 120 through the SubTrees
        trees.append(f'<BehaviorTree ID="T{k}"><Inverter><SubTree ID="T{k - 1}"/></Inverter></BehaviorTree>')
    f = tmp_path / "deep.xml"
    f.write_text(f'<root BTCPP_format="4" main_tree_to_execute="T59">{CONFIG}{"".join(trees)}</root>')
    r = bt_seek("validate", str(f))
    assert r.returncode == 2 and "nests more than 100 deep through its SubTrees" in r.stdout


def test_each_included_file_is_read_once(tmp_path):
    for i in range(5):
        inc = "".join(f'<include path="inc{i + 1}.xml"/>' for _ in range(30)) if i < 4 else ""
        body = f'<BehaviorTree ID="Main"><AlwaysSuccess/></BehaviorTree>{CONFIG}' if i == 0 else ""
        (tmp_path / f"inc{i}.xml").write_text(f'<root BTCPP_format="4">{inc}{body}</root>')
    r = bt_seek("validate", str(tmp_path / "inc0.xml"), timeout=60)
    assert r.returncode == 0, r.stdout + r.stderr


def test_include_cycles_are_still_found(tmp_path):
    (tmp_path / "a.xml").write_text(f'<root BTCPP_format="4"><include path="b.xml"/>{CONFIG}'
                                    '<BehaviorTree ID="M"><AlwaysSuccess/></BehaviorTree></root>')
    (tmp_path / "b.xml").write_text('<root BTCPP_format="4"><include path="a.xml"/></root>')
    r = bt_seek("validate", str(tmp_path / "a.xml"))
    assert r.returncode == 2 and "<include> cycle" in r.stdout


LAUGHS = "[&a [l, l, l, l, l, l, l, l, l], " + ", ".join(
    f"&{b} [{', '.join(['*' + a] * 9)}]" for a, b in zip("abcdefg", "bcdefgh")) + "]"


def test_yaml_aliases_in_a_set_value_are_bounded():
    with pytest.raises(BtSeekError, match="more than 50000 YAML nodes"):
        parse_override(f"scenario.x={LAUGHS}")


def test_yaml_aliases_in_an_xml_config_attribute_are_bounded(tmp_path):
    from xml.sax.saxutils import quoteattr

    f = tmp_path / "lol.xml"
    f.write_text(f'<root BTCPP_format="4"><BtSeekConfig><sensor type="heat"/><world type="sim"/>'
                 f'<scenario x={quoteattr(LAUGHS)}/></BtSeekConfig>'
                 '<BehaviorTree ID="M"><AlwaysSuccess/></BehaviorTree></root>')
    r = bt_seek("validate", str(f))
    assert r.returncode == 2 and "<scenario x>: more than 50000 YAML nodes" in r.stdout


def test_a_deep_set_value_is_an_input_error():
    one_line_error(bt_seek("run", "trees/heat.yaml", "--no-record", "--set", "fwd_velocity=" + "[" * 5000 + "]" * 5000),
                   "--set fwd_velocity: nested too deep")


def test_yaml_aliases_in_the_tree_body_are_bounded_by_the_built_nodes(tmp_path):
    lines = ["sensor: heat", "world: sim", "tree:", "  Sequence:", "    children:",
             "    - Sequence: &a", "        children: [Run, Run, Run, Run, Run, Run, Run, Run, Run, Run]"]
    lines += ["    - Sequence: *a"] * 2000
    f = tmp_path / "alias.yaml"
    f.write_text("\n".join(lines) + "\n")
    r = bt_seek("validate", str(f))
    assert r.returncode == 2 and f"more than {MAX_TREE_NODES} nodes" in r.stdout


def test_a_merge_key_can_be_overridden_but_a_key_twice_is_refused():
    from bt_seek.yamlfile import load_yaml

    doc = load_yaml("base: &b {a: 1, b: 2}\nx:\n  <<: *b\n  a: 3\n", "m.yaml")
    assert dict(doc["x"]) == {"a": 3, "b": 2}
    doc = load_yaml("x:\n  <<: [{a: 1}, {a: 2, c: 4}]\n  b: 5\n", "m.yaml")
    assert dict(doc["x"]) == {"a": 1, "c": 4, "b": 5}  # YAML: the first mapping merged wins
    with pytest.raises(BtSeekError, match="duplicate key 'a'"):
        load_yaml("x:\n  <<: {a: 1}\n  a: 3\n  a: 4\n", "m.yaml")


# -- 2. scenario bounds --------------------------------------------------------------------------------

@pytest.mark.parametrize("setting, message", [
    ("scenario.arena=[500.0, 500.0]", "larger than 100 m on a side"),
    ("scenario.arena=[1000.0, 4.0]", "larger than 100 m on a side"),
    ("scenario.random_obstacles={cover: 0.1, size: 0}", "must be at least 0.01 m"),
    ("scenario.random_obstacles={cover: 0.5, size: 0.01}", "at most 1000 in all"),
    ("scenario.random_obstacles={count: 1000, size: 0.3, gap: 1.0}", "could not lay out the random obstacles"),
])
def test_scenario_values_are_bounded(setting, message):
    t0 = time.monotonic()
    one_line_error(bt_seek("run", "trees/heat.yaml", "--no-record", "--set", setting, timeout=120), message)
    assert time.monotonic() - t0 < 120


def test_a_large_arena_with_a_passage_check_uses_a_bounded_grid():
    from bt_seek_sim.scenario import MAX_ROUTE_CELLS, Scenario, has_route

    calls = []
    sc = Scenario(100.0, 100.0, (50.0, 50.0), (10.0, 10.0), 0.0, 0.5, None, [])
    budget = [10**9]
    assert has_route(sc, 0.45, budget=budget)
    calls.append(10**9 - budget[0])
    assert calls[0] <= MAX_ROUTE_CELLS // 400 + 1


# -- 5. integers beyond Python's 4300 digits -----------------------------------------------------------------------

BIG = "9" * 5000


@pytest.mark.parametrize("make", [
    lambda d: ["validate", _file(d, "t.yaml", f"sensor: heat\nworld: sim\nrun: {{max_time: {BIG}}}\ntree: TakeOff\n")],
    lambda d: ["show", _file(d, "t.yaml", f"sensor: heat\nworld: sim\nparameters: {{window: {BIG}}}\ntree: TakeOff\n")],
    lambda d: ["export", _file(d, "t.yaml", f"sensor: heat\nworld: sim\nrun: {{seed: {BIG}}}\ntree: TakeOff\n"),
               "--format", "xml"],
    lambda d: ["run", HEAT, "--set", f"run.seed={BIG}"],
    lambda d: ["run", HEAT, "--set", f"window={BIG}"],
    lambda d: ["sweep", HEAT, "--grid", f"window={BIG},3", "--out", str(d / "s")],
])
def test_an_integer_over_4300_digits_is_a_one_line_error_with_its_place(tmp_path, make):
    args = make(tmp_path)
    r = bt_seek(*args)
    assert r.returncode == 2 and "internal error" not in r.stderr, r.stderr
    if args[0] == "validate":  # validate lists each problem on standard output, at its place
        assert "t.yaml:3:17: a number of 5000 digits is too long to read" in r.stdout, r.stdout
    else:
        assert "a number of 5000 digits is too long to read" in one_line_error(r)


def _file(folder: Path, name: str, text: str) -> str:
    p = folder / name
    p.write_text(text)
    return str(p)


def test_an_xml_attribute_over_4300_digits_is_refused_at_its_place(tmp_path):
    p = _file(tmp_path, "t.xml", '<root BTCPP_format="4"><BehaviorTree ID="M"><Repeat num_cycles="' + BIG +
              '"><AlwaysSuccess/></Repeat></BehaviorTree></root>')
    r = bt_seek("validate", p)
    assert r.returncode == 2 and "internal error" not in r.stderr and "t.xml:1:" in r.stdout


# -- 9, 10. grids and runs that would never end --------------------------------------------------------------------

def test_a_grid_over_max_cells_is_refused_before_anything_runs(tmp_path):
    from bt_seek.sweep.grid import MAX_CELLS

    values = ",".join(str(k) for k in range(1, 101))
    r = bt_seek("sweep", HEAT, "--grid", f"window={values}", "--grid", f"settle_time={values}", "--out",
                str(tmp_path / "s"), timeout=60)
    one_line_error(r, "100 window x 100 settle_time make 10000 cells", f"at most {MAX_CELLS}")
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize("sets, needle", [
    (["world.battery=0", "run.max_time=1e9"], "'run.max_time' = 1000000000.0 is above its maximum 86400.0"),
    (["run.tick_hz=1000", "run.max_time=86400"], "is 86400000 ticks; a run takes at most 2000000"),
])
def test_a_run_without_end_is_refused_before_it_starts(tmp_path, sets, needle):
    args = [a for s in sets for a in ("--set", s)]
    one_line_error(bt_seek("run", HEAT, *args, "--out", str(tmp_path / "r"), timeout=60), needle)
    assert not (tmp_path / "r").exists()


# -- 11. the smaller ones ------------------------------------------------------------------------------------------

def test_a_special_file_as_a_tree_file_names_itself():
    one_line_error(bt_seek("run", "/proc/self/mem", timeout=60), "/proc/self/mem: cannot read it")


def test_show_dot_replaces_a_file_only_with_force(tmp_path):
    dot = tmp_path / "t.dot"
    dot.write_text("mine")
    one_line_error(bt_seek("show", HEAT, "--dot", str(dot)), "exists; choose another name or pass --force")
    assert dot.read_text() == "mine"
    r = bt_seek("show", HEAT, "--dot", str(dot), "--force")
    assert r.returncode == 0 and dot.read_text().startswith("digraph")
