"""The control-node table: IfThenElse (the node added through it alone), and the forms every entry derives."""

from __future__ import annotations

import py_trees
import pytest

from bt_seek import BtSeekError, Runner, load_tree_file
from bt_seek.tree.nodes import IfThenElse
from conftest import ROOT

S, F, R, INVALID = (py_trees.common.Status.SUCCESS, py_trees.common.Status.FAILURE, py_trees.common.Status.RUNNING,
                    py_trees.common.Status.INVALID)


class Scripted(py_trees.behaviour.Behaviour):
    """Returns the next status of its script on each tick, and counts its ticks."""

    def __init__(self, name: str, script: list[py_trees.common.Status]) -> None:
        super().__init__(name)
        self.script, self.ticked = list(script), 0

    def update(self) -> py_trees.common.Status:
        self.ticked += 1
        return self.script.pop(0) if len(self.script) > 1 else self.script[0]


def _tick(root, n=1):
    out = []
    for _ in range(n):
        root.tick_once()
        out.append(root.status)
    return out


def test_if_then_else_takes_the_branch_its_condition_chose_and_reports_the_branch():
    cond, then, other = Scripted("c", [S]), Scripted("t", [R, R, S]), Scripted("e", [S])
    root = IfThenElse("ite", [cond, then, other])
    assert _tick(root, 3) == [R, R, S]
    assert cond.ticked == 1, "the condition is not ticked again while the branch runs (BT.CPP's IfThenElse)"
    assert then.ticked == 3 and other.ticked == 0
    assert root.tip() is then


def test_if_then_else_without_a_third_child_fails_when_its_condition_fails():
    cond, then = Scripted("c", [F]), Scripted("t", [S])
    root = IfThenElse("ite", [cond, then])
    assert _tick(root) == [F] and then.ticked == 0
    cond3, then3, other3 = Scripted("c", [F]), Scripted("t", [S]), Scripted("e", [F])
    root3 = IfThenElse("ite3", [cond3, then3, other3])
    assert _tick(root3) == [F] and other3.ticked == 1 and then3.ticked == 0


def test_if_then_else_waits_for_a_running_condition_and_starts_afresh_after_it_ends():
    cond, then, other = Scripted("c", [R, S, F]), Scripted("t", [S]), Scripted("e", [R])
    root = IfThenElse("ite", [cond, then, other])
    assert _tick(root, 2) == [R, S]
    assert _tick(root) == [R] and other.ticked == 1  # a new start re-asks the condition: now it fails
    assert then.status == INVALID  # the branch not taken was reset when the node started again


def _heat_with(tmp_path, tree: str):
    text = (ROOT / "trees" / "heat.yaml").read_text()
    path = tmp_path / "ite.yaml"
    path.write_text(text[:text.index("\ntree:\n") + 1] + tree)
    return path


ITE = """tree:
  Sequence:
    memory: true
    children:
      - TakeOff
      - Repeat:
          num_success: -1
          child:
            Selector:
              children:
                - Sequence: {children: [SignalRisen, SourceDeclared]}
                - IfThenElse:
                    children:
                      - ObstacleNear
                      - AvoidObstacle
                      - IfThenElse:
                          children:
                            - SignalImproved
                            - Sequence: {memory: true, children: [Run, Settle]}
                            - Sequence: {memory: true, children: [Tumble, Run, Settle]}
"""


def test_a_tree_with_if_then_else_runs_exports_to_btcpp_and_reads_back_the_same(tmp_path):
    from bt_seek.contracts.registry import registry
    from bt_seek.tree.export import to_xml, to_yaml
    from bt_seek.tree.treefile import read_document

    path = _heat_with(tmp_path, ITE)
    import btcpp_rules

    xml = to_xml(read_document(path), registry())
    assert "<IfThenElse>" in xml and "IfThenElse" not in xml.split("<TreeNodesModel>")[1]  # BT.CPP's own node
    assert btcpp_rules.problems(xml) == []  # what BT.CPP 4.10's parser would say of the file
    (tmp_path / "ite.xml").write_text(xml)
    assert to_yaml(read_document(tmp_path / "ite.xml")) == to_yaml(read_document(path))
    a = Runner(load_tree_file(path, seed=4, overrides=["run.max_time=60"]), keep_trajectory=True).run()
    b = Runner(load_tree_file(tmp_path / "ite.xml", seed=4, overrides=["run.max_time=60"]), keep_trajectory=True).run()
    assert a.trajectory == b.trajectory
    assert a.summary["decisions"], "the tree decided"


@pytest.mark.parametrize("kids", [1, 4])
def test_if_then_else_with_the_wrong_number_of_children_is_refused_naming_the_line(tmp_path, kids):
    children = ", ".join(["ObstacleNear"] * kids)
    path = _heat_with(tmp_path, f"tree:\n  IfThenElse:\n    children: [{children}]\n")
    from bt_seek.tree.builder import build_tree
    from bt_seek.contracts.registry import registry

    with pytest.raises(BtSeekError) as err:
        build_tree(load_tree_file(path), registry())
    assert "IfThenElse 'IfThenElse' takes 2 to 3 children, not " + str(kids) in str(err.value)
    assert err.value.line is not None and err.value.file == str(path)


def test_the_batch_engine_runs_if_then_else_and_sweep_auto_may_choose_it(tmp_path):
    from bt_seek.engines.batch import check_batch, run_batch

    tf = load_tree_file(_heat_with(tmp_path, ITE), seed=0, overrides=["run.max_time=60"])
    check_batch(tf)  # compiles: no fallback
    rows = run_batch(tf, [10000, 10001])
    assert len(rows) == 2 and all(r["decisions"] for r in rows)
