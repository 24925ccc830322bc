"""SubTrees in YAML and XML: one expansion for both, references and ports, errors, and exports that keep them."""

from __future__ import annotations

import textwrap
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from bt_seek import BtSeekError
from bt_seek.tree.builder import build_tree
from bt_seek.tree.export import to_xml, to_yaml
from bt_seek.contracts.registry import registry
from bt_seek.run.runner import Runner
from bt_seek.tree.treefile import load_tree_file, read_document
from bt_seek.tree.validate import validate_file

import btcpp_rules

HEAD = """\
version: 1
name: legs
sensor: heat
world: sim
scenario: {arena: [3.0, 3.0], source: [2.5, 1.5], start: [0.5, 1.5]}
run: {max_time: 20}
parameters:
  fwd_velocity: 0.2
  fast: 0.7
"""
LEGS = HEAD + """\
tree:
  Sequence:
    memory: true
    children:
      - TakeOff
      - SubTree: {id: Leg, name: first, ports: {speed: 0.3, time: "{fast}"}}
      - SubTree: {id: Leg, name: second, ports: {speed: {fwd_velocity}, time: 2.5}}
subtrees:
  Leg:
    Sequence:
      name: leg
      memory: false
      children:
        - Run: {name: go, fwd_velocity: "{speed}", run_time: "{time}"}
        - SubTree: {id: Turn, name: turn}
  Turn:
    Tumble: {name: spin, max_angle: "{angle}"}
"""


def write(tmp_path: Path, text: str, name: str = "t.yaml") -> Path:
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def nodes(path: Path, overrides: list[str] | None = None) -> dict:
    return {n.name: n for n in build_tree(load_tree_file(path, overrides=overrides), registry()).root.iterate()}


def legs(tmp_path: Path, angle: str = "90.0") -> Path:
    return write(tmp_path, LEGS.replace("  fast: 0.7\n", f"  fast: 0.7\n  angle: {angle}\n"))


def problems(path: Path) -> list[str]:
    return [str(e) for e in validate_file(path, registry())]


def test_yaml_subtrees_take_their_ports_and_names_are_prefixed(tmp_path):
    n = nodes(legs(tmp_path))
    assert (n["first/go"].p.fwd_velocity, n["first/go"].p.run_time) == (0.3, 0.7)
    assert (n["second/go"].p.fwd_velocity, n["second/go"].p.run_time) == (0.2, 2.5)  # unquoted {key} too
    assert n["first/turn/spin"].p.max_angle == 90.0  # no port maps {angle}: out to the parameter
    assert n["first/leg"].memory is False
    assert problems(legs(tmp_path)) == []


def test_a_reference_reads_the_calling_trees_ports_before_the_parameters(tmp_path):
    # Turn's {angle} is mapped by the port of the SubTree that calls Leg: the chain of callers, then parameters
    text = LEGS.replace("name: first, ports: {speed: 0.3,", "name: first, ports: {angle: 45, speed: 0.3,")
    p = write(tmp_path, text.replace("  fast: 0.7\n", "  fast: 0.7\n  angle: 90.0\n"))
    n = nodes(p)
    assert n["first/turn/spin"].p.max_angle == 45.0 and n["second/turn/spin"].p.max_angle == 90.0


def test_set_reaches_a_parameter_read_only_through_a_reference(tmp_path):
    p = legs(tmp_path)
    n = nodes(p, overrides=["fast=1.25", "angle=30"])
    assert n["first/go"].p.run_time == 1.25 and n["first/turn/spin"].p.max_angle == 30.0
    tf = load_tree_file(p, overrides=["fast=1.25"])
    assert "fast" in tf.referenced  # not "no node takes a parameter 'fast'"


def test_the_expanded_tree_runs_like_the_same_tree_written_flat(tmp_path):
    flat = write(tmp_path, HEAD + """\
    tree:
      Sequence:
        memory: true
        children:
          - TakeOff
          - Sequence: {name: first/leg, memory: false, children: [
              {Run: {name: first/go, fwd_velocity: 0.3, run_time: 0.7}},
              {Tumble: {name: first/turn/spin, max_angle: 90.0}}]}
          - Sequence: {name: second/leg, memory: false, children: [
              {Run: {name: second/go, fwd_velocity: 0.2, run_time: 2.5}},
              {Tumble: {name: second/turn/spin, max_angle: 90.0}}]}
    """.replace("    ", "", 1).replace("\n    ", "\n"), "flat.yaml")
    flat.write_text(flat.read_text().replace("  fast: 0.7\n", ""))
    runs = [Runner(load_tree_file(p), keep_trajectory=True).run() for p in (legs(tmp_path), flat)]
    assert runs[0].trajectory == runs[1].trajectory and len(runs[0].trajectory) > 100


def test_yaml_xml_yaml_keeps_the_subtrees_and_the_trajectory(tmp_path):
    src = legs(tmp_path)
    xml = tmp_path / "legs.xml"
    xml.write_text(to_xml(read_document(src), registry()))
    assert btcpp_rules.problems(xml.read_text()) == []
    root = ET.fromstring(xml.read_text())
    assert [bt.get("ID") for bt in root.findall("BehaviorTree")] == ["legs", "Leg", "Turn"]
    # what each subtree reads from its caller is passed in, as BT.CPP's SubTree blackboards need
    assert {e.get("name"): e.get("angle") for e in root.iter("SubTree")} == {
        "first": "{angle}", "second": "{angle}", "turn": "{angle}"}
    back = tmp_path / "back.yaml"
    back.write_text(to_yaml(read_document(xml)))
    assert to_yaml(read_document(back)) == to_yaml(read_document(src))
    assert "subtrees:\n  Leg:" in back.read_text()
    assert problems(xml) == [] and problems(back) == []
    runs = [Runner(load_tree_file(p), keep_trajectory=True).run() for p in (src, xml, back)]
    assert runs[0].trajectory == runs[1].trajectory == runs[2].trajectory


@pytest.mark.parametrize("edit, message", [
    (("id: Turn, name: turn", "id: Trun, name: turn"), "SubTree id 'Trun' is not a subtree of this file; did you mean 'Turn'? (valid: Leg, Turn)"),
    (("id: Turn, name: turn}", "id: Turn, name: turn, prots: {}}"), "SubTree.prots'; did you mean 'ports'? (valid: autoremap, id, name, ports)"),
    (("max_angle: \"{angle}\"", "max_angle: \"{angel}\""), "unresolved blackboard reference {angel} in 'max_angle'"),
    (("ports: {speed: 0.3, ", "ports: {sped: 1, speed: 0.3, "), "port 'sped' of SubTree 'first' is read by no node"),
    (("Tumble: {name: spin, max_angle: \"{angle}\"}", "SubTree: {id: Leg}"), "SubTree cycle: Leg -> Turn -> Leg"),
    (("  Turn:\n", "  Unused: AlwaysSuccess\n  Turn:\n"), "subtree 'Unused' is not used"),
    (("  Turn:\n", "  Run: AlwaysSuccess\n  Turn:\n"), "subtree ID 'Run' is not one BehaviorTree.CPP accepts"),
    (("  Turn:\n", "  my leg: AlwaysSuccess\n  Turn:\n"), "subtree ID 'my leg' is not one BehaviorTree.CPP accepts"),
    (("- SubTree: {id: Turn, name: turn}", "- SubTree: {name: turn}"), "a SubTree needs 'id:'"),
])
def test_bad_subtrees_get_one_line_with_the_place_and_the_choices(tmp_path, edit, message):
    text = legs(tmp_path).read_text()
    assert text.count(edit[0]) >= 1, edit[0]
    p = write(tmp_path, text.replace(edit[0], edit[1], 1), "bad.yaml")
    with pytest.raises(BtSeekError) as err:
        build_tree(load_tree_file(p), registry())
    assert message in str(err.value) and str(err.value).startswith(f"{p}:")
    assert "\n" not in str(err.value)
    assert any(message in m for m in problems(p))  # validate lists it too


def test_validate_lists_every_subtree_problem_at_once(tmp_path):
    text = legs(tmp_path).read_text().replace('"{angle}"', '"{angel}"').replace("id: Turn, name", "id: Trun, name")
    text = text.replace("  Turn:\n", "  Unused: AlwaysSuccess\n  Turn:\n")
    found = problems(write(tmp_path, text, "bad.yaml"))
    assert len([m for m in found if "Trun" in m or "Unused" in m]) == 2
    assert any("'Turn' is not used" in m for m in found)  # nothing calls Turn now either


def test_export_refuses_a_port_that_bt_cpp_would_give_to_nodes_bt_seek_gives_the_parameter(tmp_path):
    # Tumble in Turn takes fwd_velocity unset (the parameter); a port of that name would reach it in BT.CPP
    p = write(tmp_path, legs(tmp_path).read_text().replace("id: Turn, name: turn}", "id: Turn, name: turn, "
                                                            "ports: {fwd_velocity: 45.0}}"), "clash.yaml")
    text = p.read_text().replace('Tumble: {name: spin, max_angle: "{angle}"}',
                                 'Tumble: {name: spin, max_angle: "{angle}", turn_rate: "{fwd_velocity}"}')
    p.write_text(text)
    assert problems(p) == []
    with pytest.raises(BtSeekError, match="SubTree 'turn' has a port 'fwd_velocity', and nodes in subtree 'Turn' "
                                          "take the parameter 'fwd_velocity' unset"):
        to_xml(read_document(p), registry())


def test_the_bt_cpp_rules_catch_a_subtree_that_lacks_what_it_reads(tmp_path):
    xml = to_xml(read_document(legs(tmp_path)), registry())
    assert btcpp_rules.problems(xml) == []
    # BT.CPP 4.10 itself: "Tumble.fwd_velocity: getInput() failed because it was unable to find the key"
    broken = xml.replace('name="turn" angle="{angle}" fwd_velocity="{fwd_velocity}"', 'name="turn" angle="{angle}"')
    assert broken != xml
    assert btcpp_rules.problems(broken) == [  # once for each instance of Leg, which calls Turn
        "SubTree 'Turn' (turn): getInput() of [fwd_velocity] fails, unable to find the key (not remapped into the "
        "subtree's blackboard)"] * 2
    script = xml.replace("fast:=0.7; ", "")
    assert "main tree: getInput() of [fast] fails, unable to find the key (no Script sets it)" in \
        btcpp_rules.problems(script)


def test_xml_subtree_ports_are_typed_where_they_are_read(tmp_path):
    p = tmp_path / "t.xml"
    p.write_text(to_xml(read_document(legs(tmp_path)), registry()))
    doc = read_document(p)
    first = doc["tree"]["Sequence"]["children"][1]["SubTree"]
    assert dict(first["ports"]) == {"speed": 0.3, "time": "{fast}"}  # a value as YAML reads it; references kept
    assert "fwd_velocity" not in first["ports"]  # the pass-through the export adds is read back as nothing
    bad = p.read_text().replace('speed="0.3"', 'speed="fast"')
    p.write_text(bad)
    with pytest.raises(BtSeekError, match="'Run.fwd_velocity' must be a finite number|must be a finite number"):
        build_tree(load_tree_file(p), registry())
