"""bt_seek.check_behaviour and bt-seek check-behaviour: every built-in behaviour's C agrees with its reference, and
each planted fault in a C form is caught, named with the form, the inputs and the tick."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import pytest

from bt_seek import check_behaviour
from bt_seek.engines.c.build import find_compiler
from bt_seek.engines.c.derive import derive_cform
from bt_seek.run.behaviour_check import SCRIPTS
from bt_seek_behaviours.conditions import SignalImproved
from bt_seek_behaviours.motion import Run, Tumble
from bt_seek_behaviours.team import TeamBetter
from conftest import ROOT

import os

IN_CI = bool(os.environ.get("CI"))
if not IN_CI and find_compiler() is None:  # under CI a missing compiler is a failure, not a skip
    pytest.skip("no C compiler", allow_module_level=True)

BUILT_IN = ["TakeOff", "Land", "SourceDeclared", "Run", "AdaptiveRun", "Tumble", "AvoidObstacle", "Settle", "ObstacleNear",
            "SignalAbove", "SignalRisen", "SignalImproved", "SignalImproving", "SignalLost", "ReturnToBest", "TurnBy",
            "ProbeMark", "FaceProbeBest", "FitSource", "FaceEstimate", "AnyBeamWithin", "RawAboveMean", "ReadingAbove",
            "PaperTumble", "PaperAvoid"]


@pytest.mark.slow
@pytest.mark.parametrize("name", BUILT_IN)
def test_every_built_in_behaviours_c_agrees_with_its_reference(name):
    # one seed and no 3,000-tick run here: tests/test_c_engine.py holds the same forms node by node
    # on four seeds, and whole episodes elsewhere; the planted faults below meet every input
    report = check_behaviour(name, seeds=(3,), scripts={k: n for k, n in SCRIPTS.items() if k != "long"})
    assert report.ok, report.problems
    assert report.forms == ["reference", "C"], report.checked  # the batch engine ticks the C
    assert "batch: the batch engine ticks the tree's C (checked as the C form)" in report.checked
    wide = next(c for c in report.checked if c.startswith("C: kept in double in the float build: "))
    if name == "FitSource":  # each place the float build keeps a double, counted
        assert "FitSource._sg, FitSource._sgg, FitSource._sr, FitSource._srg, FitSource._srr (doubles)" in wide, wide
    assert any(c.startswith("'missing' inputs") for c in report.checked)


def test_a_behaviour_that_reads_the_world_is_checked_on_the_reference_alone():
    report = check_behaviour("OracleTurn")
    assert report.ok and report.forms == ["reference"], report.checked


# -- planted faults: each a subclass of a built-in whose C form is wrong in one way ------------------------------

def _planted_c(name, base, old, new):
    """The C form derived from a subclass of ``base`` called ``name``, with ``old`` replaced by ``new`` in its C."""
    form = derive_cform(type(name, (base,), {"__module__": __name__}))
    assert old in form.helpers, form.helpers
    return dataclasses.replace(form, helpers=form.helpers.replace(old, new))


FAST_RUN_C = _planted_c("FastRunC", Run, "bt_cmd_velocity(c, p->fwd_velocity,",
                        "bt_cmd_velocity(c, (bt_real)1.01 * p->fwd_velocity,")
LONG_RUN_C = _planted_c("LongRunC", Run, "(st->s_end - 1e-09)", "(st->s_end + 0.1 - 1e-09)")  # +0.1 s
STALE_RUN_C = _planted_c("StaleRunC", Run, "    st->s_end = (((double)c->in->t_ns",  # a pre-empted run never restarts
                         "    if (st->s_end == 0.0) st->s_end = (((double)c->in->t_ns")
NAN_IMPROVED_C = _planted_c("NaNImprovedC", SignalImproved, "if (bt_isnan(v_value)) {\n        return BT_FAILURE;",
                            "if (bt_isnan(v_value)) {\n        return BT_SUCCESS;")
SIDE_TUMBLE_C = _planted_c("SideTumbleC", Tumble, "< 0.5 ? 1.0 : (-1.0)", "< 0.5 ? (-1.0) : 1.0")  # the other side
STALE_TEAM_C = _planted_c("StaleTeamC", TeamBetter, "v_age <= ((double)p->max_age)",  # acts on stale packets
                          "v_age <= ((double)p->max_age) + 3.0")
NEXT_DRONE_C = _planted_c("NextDroneC", TeamBetter, "v_x = bt_team_value(c, v_k, BT_SHARE_best_x);",  # a teammate's x,
                          "v_x = bt_team_value(c, (v_k + 1) % 16, BT_SHARE_best_x);")  # another's


def _fault(base, name, **forms):
    """A subclass of ``base`` in this module with ``forms`` replaced (the rest still the built-in's)."""
    return type(name, (base,), {"__module__": __name__, **forms})


FAULTS = {
    "a C run 1 % too fast": (_fault(Run, "FastRunC", c_form=f"{__name__}:FAST_RUN_C"), "C", "velocity command"),
    "a C run that ends a tick late": (_fault(Run, "LongRunC", c_form=f"{__name__}:LONG_RUN_C"), "C", "node 'LongRunC' is"),
    "a C run that does not restart after pre-emption": (_fault(Run, "StaleRunC", c_form=f"{__name__}:STALE_RUN_C"), "C",
                                                        "parts from the reference"),
    "a C condition that takes NaN for a rise": (_fault(SignalImproved, "NaNImprovedC",
                                                       c_form=f"{__name__}:NAN_IMPROVED_C"), "C", "'nan' inputs"),
    "a C tumble that turns to the other side": (_fault(Tumble, "SideTumbleC", c_form=f"{__name__}:SIDE_TUMBLE_C"), "C",
                                                "velocity command"),
    # the team: the check scripts teammates' packets (TeamScript), so a C that misreads them parts too
    "a C team rule that acts on stale packets": (_fault(TeamBetter, "StaleTeamC", c_form=f"{__name__}:STALE_TEAM_C"),
                                                 "C", "parts from the reference"),
    "a C team rule that takes one drone's x for another's": (_fault(TeamBetter, "NextDroneC",
                                                                    c_form=f"{__name__}:NEXT_DRONE_C"), "C",
                                                             "parts from the reference"),
}


@pytest.mark.filterwarnings("ignore::bt_seek.BtSeekDeprecationWarning")  # the C faults are hand-written forms on purpose
@pytest.mark.parametrize("fault", FAULTS, ids=list(FAULTS))
def test_each_planted_fault_is_caught_and_named(fault):
    cls, form, words = FAULTS[fault]
    report = check_behaviour(cls)
    assert not report.ok, fault
    text = " | ".join(report.problems)
    assert f"its {form} form parts from the reference" in text and words in text, text
    assert "tick " in text and "seed " in text


def test_a_class_that_breaks_the_registration_rules_is_named_before_anything_runs():
    bad = type("Bad", (Run,), {"__module__": __name__, "node_kind": "sometimes"})
    report = check_behaviour(bad)
    assert not report.ok and "node_kind 'sometimes'" in report.problems[0] and report.forms == []


def test_the_command_checks_a_behaviour_and_says_what_it_compared(tmp_path):
    r = subprocess.run([sys.executable, "-m", "bt_seek.cli", "check-behaviour", "Run"], capture_output=True, text=True,
                       cwd=ROOT, timeout=300)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines()[0] == "Run: its C form agrees with the reference", r.stdout
    bad = subprocess.run([sys.executable, "-m", "bt_seek.cli", "check-behaviour", "Rnu"], capture_output=True, text=True,
                         cwd=ROOT, timeout=300)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "did you mean 'Run'" in bad.stderr, bad.stderr
