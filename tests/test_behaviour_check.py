"""bt_seek.check_behaviour and bt-seek check-behaviour: every built-in behaviour's forms agree with its reference,
and each planted fault in a batch or C form is caught, named with the form, the inputs and the tick."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

from bt_seek import BatchStatus, check_behaviour
from bt_seek.engines.c.build import find_compiler
from bt_seek.engines.c.derive import derive_cform
from bt_seek.run.behaviour_check import SCRIPTS
import plugin_batch_forms as batch_forms
from bt_seek_behaviours.conditions import SignalImproved
from bt_seek_behaviours.motion import Run, Tumble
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
def test_every_built_in_behaviours_batch_and_c_forms_agree_with_its_reference(name):
    # one seed and no 3,000-tick run here: tests/test_batch.py and test_c_engine.py hold the same forms node by node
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


# -- planted faults: each a subclass of a built-in whose batch or C form is wrong in one way ------------------

class LateRunLeaf(batch_forms.Run):
    """Ends one tick after run_time."""

    def update(self, b, m):
        b.world.set_velocity(m, self.p.fwd_velocity, 0.0, 0.0)
        return np.where(b.t >= self.end + 0.1 - 1e-9, BatchStatus.SUCCESS, BatchStatus.RUNNING).astype(np.int8)


class StaleRunLeaf(batch_forms.Run):
    """Keeps the first run's end: a pre-empted run does not start again."""

    def initialise(self, b, m):
        fresh = m & (self.end == 0)
        self.end[fresh] = b.t + self.p.run_time


class NaNImprovedLeaf(batch_forms.SignalImproved):
    """Takes a missing reading for an improvement."""

    def update(self, b, m):
        status = super().update(b, m)
        return np.where(np.isnan(b.filtered), BatchStatus.SUCCESS, status).astype(np.int8)


class OtherDrawLeaf(batch_forms.Tumble):
    """Draws its angle from another stream than the reference's."""

    def initialise(self, b, m):
        angle = np.zeros(self.n)
        for i in np.flatnonzero(m).tolist():
            rng = b.rng(i, "Tumble", self.name, "another")
            angle[i] = (1.0 if rng.random() < 0.5 else -1.0) * np.radians(rng.uniform(0.0, self.p.max_angle))
        self.start_turn(b, m, angle)


def _planted_c(name, old, new):
    """The C form derived from a subclass of Run called ``name``, with ``old`` replaced by ``new`` in its C."""
    form = derive_cform(type(name, (Run,), {"__module__": __name__}))
    assert old in form.helpers, form.helpers
    return dataclasses.replace(form, helpers=form.helpers.replace(old, new))


FAST_RUN_C = _planted_c("FastRunC", "bt_cmd_velocity(c, p->fwd_velocity,", "bt_cmd_velocity(c, (bt_real)1.01 * p->fwd_velocity,")
LONG_RUN_C = _planted_c("LongRunC", "(st->s_end - 1e-09)", "(st->s_end + 0.1 - 1e-09)")  # +0.1 s


def _fault(base, name, **forms):
    """A subclass of ``base`` in this module with ``forms`` replaced (the rest still the built-in's)."""
    return type(name, (base,), {"__module__": __name__, **forms})


FAULTS = {
    "a batch run that ends a tick late": (_fault(Run, "LateRun", batch_form=f"{__name__}:LateRunLeaf"), "batch",
                                          "node 'LateRun' is"),
    "a batch run that does not restart after pre-emption": (_fault(Run, "StaleRun", batch_form=f"{__name__}:StaleRunLeaf"),
                                                            "batch", "parts from the reference"),
    "a batch condition that takes NaN for a rise": (_fault(SignalImproved, "NaNImproved",
                                                           batch_form=f"{__name__}:NaNImprovedLeaf"), "batch", "'nan' inputs"),
    "a batch tumble on another random stream": (_fault(Tumble, "OtherDraw", batch_form=f"{__name__}:OtherDrawLeaf"), "batch",
                                                "velocity command"),
    "a C run 1 % too fast": (_fault(Run, "FastRunC", c_form=f"{__name__}:FAST_RUN_C"), "C", "velocity command"),
    "a C run that ends a tick late": (_fault(Run, "LongRunC", c_form=f"{__name__}:LONG_RUN_C"), "C", "node 'LongRunC' is"),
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
