"""C forms derived from a behaviour's Python (bt_seek/engines/c/derive.py): a plugin behaviour written only in
Python runs in C as its reference does, and each construct outside the subset is refused with its file, its line
and the rule it breaks."""

from __future__ import annotations

import importlib.util
import math
import os
import sys
import re
import textwrap

import pytest

from bt_seek import Param, SeekBehaviour, Status, check_behaviour
from bt_seek.engines.c.build import find_compiler
from bt_seek.engines.c.derive import c_form_of, derive_cform
from bt_seek.errors import NotCompilable
from conftest import ROOT
from helpers import bt_seek, installed_plugin, one_line_error

IN_CI = bool(os.environ.get("CI"))

if not IN_CI and find_compiler() is None:  # under CI a missing compiler is a failure, not a skip
    pytest.skip("no C compiler", allow_module_level=True)

#: The yaw rate of a cast (deg/s): a module constant, which reaches the C by name.
CAST_YAW = 30.0


def _toward(err: float, gain: float) -> float:
    """A module helper: a proportional yaw rate, capped at 1 rad/s."""
    return max(-1.0, min(1.0, gain * err))


class Cast(SeekBehaviour):
    """Sweep crosswind for a random share of ``cast_time``, on the other side each time it starts: the side is kept
    across pre-emption (a state field with a first value on the class), as a plugin author writes it."""

    params = (Param("cast_time", float, 1.0, unit="s", min=0.0, max=60.0, description="how long a cast lasts"),
              Param("fwd_velocity", float, 0.2, unit="m/s", min=0.0, max=2.0, description="the cast's speed"),
              Param("mode", str, "sweep", choices=("sweep", "hold"), description="sweep sideways or hold"))
    reads = ("pose",)
    action = "cast"
    decision = "cast"
    description = "cast crosswind, the other side each time"
    _side = 0.0
    _casts = 0
    _gain = 0.5  # a first value on the class, set when the C's tree starts

    def on_setup(self) -> None:
        self._rng = self.context.rng("Cast", self.name)
        self._side = 1.0 if self.p.mode == "sweep" else -1.0  # a first value made of a parameter

    def initialise(self) -> None:
        self._side = 1.0 if self._side <= 0.0 else -1.0
        self._casts += 1
        self._end = self.now() + self.p.cast_time * (0.5 + self._rng.random())
        self._heading = self.bb.pose.yaw

    def update(self) -> Status:
        if self.p.mode == "hold":
            self.command.stop()
        else:
            yaw_rate = math.radians(CAST_YAW) * self._side + _toward(self._heading - self.bb.pose.yaw, self._gain)
            self.command.set_velocity(0.5 * self.p.fwd_velocity, self._side * self.p.fwd_velocity, yaw_rate)
        return Status.SUCCESS if self.now() >= self._end - 1e-9 else Status.RUNNING


def test_a_behaviour_written_only_in_python_runs_in_c_as_its_reference_does():
    report = check_behaviour(Cast, seeds=(3, 17))
    assert report.ok, report.problems
    assert report.forms == ["reference", "C"], report.checked  # the batch engine ticks the C
    form = derive_cform(Cast)
    assert "#define BT_K_TEST_C_DERIVE_CAST_YAW 30.0" in form.helpers  # the constant by name
    assert "bt_d_test_c_derive__toward(" in form.helpers  # the helper as a function
    assert form.stream == ("Cast",) and "int32_t s_casts;" in form.state
    assert "bt_real s_side;" in form.state and "double s_end;" in form.state  # a float is a bt_real, the clock's a double
    assert "p->mode == 1" in form.helpers  # the choice by its index
    assert "st->s_gain = ((bt_real)0.5);" in form.setup and "st->s_side = " in form.setup


def test_every_built_in_behaviour_has_its_c_derived_from_its_python():
    from bt_seek.contracts.registry import registry

    reg = registry()
    named = {n: reg.load("behaviour", n) for n in reg.names("behaviour")}
    named = {n: cls for n, cls in named.items() if cls.runs_per_episode and cls.__module__.startswith("bt_seek_")}
    team = {n for n, cls in named.items() if "team" in cls.reads}  # a swarm's: read with self.heard, derived too
    assert team == {"TeamBetter", "TeamTooClose", "FitSourceTeam"}, team
    assert len(named) >= 28
    for name, cls in named.items():
        assert cls.c_form is None, f"{name} names a hand-written C form"
        assert derive_cform(cls).name == cls.__name__


def test_a_behaviour_that_reads_the_world_is_refused_for_what_it_is():
    from bt_seek_behaviours.baselines import OracleTurn

    with pytest.raises(NotCompilable, match=r"\(OracleTurn\) has no C form: it reads the world"):
        c_form_of(OracleTurn("o"), "o")


MODULE = '''\
from __future__ import annotations
import math
import numpy as np
from bt_seek import Param, SeekBehaviour, Status

LIMIT = 2 ** 40


def helper(x):
    return x


def again(x: float) -> float:
    return again(x)


class Bad(SeekBehaviour):
    params = (Param("k", float, 1.0, min=0.0, max=10.0, description="a number"),)
    _n = "three"

    def update(self) -> Status:
{body}
        return Status.SUCCESS
'''

OUTSIDE = {
    "a while loop": ("while self.p.k > 0:\n    break", "while", "a While statement is not in the subset"),
    "a loop over a list": ("for x in [1, 2]:\n    pass", "for x", "a for loop is `for i in range(N):`"),
    "a loop of no constant length": ("n = 3\nfor i in range(n):\n    pass", "for i", "a constant N from 0 to 4096"),
    "text": ("s = 'a' + 'b'", "s =", "the constant 'a' has no C value"),
    "a list": ("x = [1.0, 2.0]", "x =", "a list is made as [number] * n, for an array field"),
    "an undeclared array": ("self._a = [0.0] * 3", "self._a", "self._a is given an array: declare it, arrays = "),
    "an array read after its loop": ("a = np.zeros(3)\nx = 1.0\nb = a + 1.0", "b = a",
                                      "'a' holds an array, read only in the array statements right after it"),
    "an array in an if": ("if np.zeros(2) > 0.0:\n    pass", "if np", "an array (a numpy expression) is assigned"),
    "an unknown numpy function": ("a = np.cumsum(np.zeros(2))", "a = np", "np.cumsum() is not in the subset"),
    "an unannotated helper": ("x = helper(1.0)", "def helper", "argument 'x' needs an annotation"),
    "keyword arguments": ("self.command.set_velocity(vx=1.0, vy=0.0, yaw_rate=0.0)", "set_velocity",
                          "with positional arguments"),
    "the world": ("x = self.world.ground_truth()", "ground_truth", "self.world.ground_truth() is not in the subset"),
    "an unknown parameter": ("x = self.p.nope", "nope", "self.p.nope: not one of its params (k)"),
    "recursion": ("x = again(1.0)", "return again", "again calls itself: the C has no recursion"),
    "try": ("try:\n    pass\nexcept Exception:\n    pass", "try:", "a Try statement is not in the subset"),
    "a first value that is not a number": ("x = self._n", "x = self._n", "the class gives it the first value 'three'"),
    "a constant too big for 32 bits": ("x = LIMIT", "x = LIMIT", "the constant LIMIT fits 32 bits"),
    "a text parameter compared with no choice": ("x = 1.0 if self.p.k == 'big' else 0.0", "x = 1.0",
                                                 "the constant 'big' has no C value"),
    "the team, undeclared": ("x = self.heard(1, 'best_x')", "x = self.heard", "self.heard reads the team: the "
                                                                                "class declares it"),
    "the team as a mapping": ("x = self.bb.team", "x = self.bb.team", "self.bb.team is a mapping, outside the subset"),
}


@pytest.mark.parametrize("case", OUTSIDE, ids=list(OUTSIDE))
def test_a_construct_outside_the_subset_is_named_with_its_file_line_and_rule(tmp_path, case):
    body, marker, rule = OUTSIDE[case]
    path = tmp_path / f"bad_{re.sub(r'[^a-z]', '_', case)}.py"
    path.write_text(MODULE.format(body=textwrap.indent(body, " " * 8)))
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    with pytest.raises(NotCompilable) as info:
        c_form_of(module.Bad("b"), "b")
    message = str(info.value)
    assert "\n" not in message
    found = re.search(r"has no C form: (.+?):(\d+): Bad: (.+)", message)
    assert found, message
    assert found.group(1) == str(path)
    line = path.read_text().splitlines()[int(found.group(2)) - 1]
    assert marker in line, (line, message)
    assert rule in found.group(3), message


def test_export_refuses_such_a_behaviour_in_one_line_and_writes_nothing(tmp_path):
    env = installed_plugin(tmp_path, "bt_seek.behaviours", "Listy", """
        from bt_seek import SeekBehaviour, Status


        class Listy(SeekBehaviour):
            description = "keeps a list"

            def update(self):
                seen = [self.now()]
                return Status.SUCCESS if seen else Status.FAILURE
    """)
    tree = tmp_path / "t.yaml"
    tree.write_text((ROOT / "trees" / "heat.yaml").read_text().replace("- Run", "- Listy", 1))
    assert "- Listy" in tree.read_text()
    r = bt_seek("export", str(tree), "--format", "c", "-o", str(tmp_path / "out"), env=env)
    one_line_error(r, "node 'Listy' (Listy) has no C form: ", "broken_plugin.py:9: Listy: "
                   "a list is made as [number] * n")
    assert not (tmp_path / "out").exists()
    ok = bt_seek("run", str(tree), "--no-record", "-q", "--set", "run.max_time=5", env=env)  # the reference runs it
    assert ok.returncode == 0, ok.stderr
    v = bt_seek("validate", str(tree), env=env)  # validate says so too: a note, not a problem
    assert v.returncode == 0, v.stderr
    assert v.stdout.splitlines()[0] == f"{tree}: ok", v.stdout
    assert "note: node 'Listy' (Listy) has no C, so the tree runs on the PC only" in v.stdout
    assert "broken_plugin.py:9: Listy: a list is made as [number] * n" in v.stdout
    shipped = bt_seek("validate", str(ROOT / "trees" / "heat.yaml"))
    assert shipped.returncode == 0 and "note:" not in shipped.stdout, shipped.stdout


def test_a_hand_written_c_form_the_python_could_give_warns_once_and_still_wins():
    import warnings

    from bt_seek import CForm
    from bt_seek.errors import BtSeekDeprecationWarning

    class OldCast(Cast):
        """A plugin written before the C was derived: its own C form, which still wins."""

        c_form = f"{__name__}:OLD_CAST_C"

    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        form = c_form_of(OldCast("o"), "o")
        c_form_of(OldCast("p"), "p")  # once per class
    assert form is OLD_CAST_C and isinstance(form, CForm)
    mine = [w for w in seen if issubclass(w.category, BtSeekDeprecationWarning)]
    assert len(mine) == 1 and "OldCast names a hand-written C form" in str(mine[0].message), [str(w.message) for w in seen]
    assert mine[0].filename.endswith("test_c_derive.py")

    class OutsideCast(Cast):
        """A form for a behaviour outside the subset: the only C it has, kept without a word."""

        c_form = f"{__name__}:OLD_CAST_C"

        def update(self):
            return Status.SUCCESS if [self.now()] else Status.FAILURE

    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        assert c_form_of(OutsideCast("a"), "a") is OLD_CAST_C
    assert not [w for w in seen if issubclass(w.category, BtSeekDeprecationWarning)]


OLD_CAST_C = derive_cform(Cast)


sys.path.insert(0, str(ROOT / "examples"))
from pyrun_plugin import PyRun  # noqa: E402  (a plugin behaviour written only in Python)


def test_a_python_only_plugin_behaviour_flies_on_board_in_cfsim_on_the_simulated_clock(tmp_path, monkeypatch):
    """The tree's C, with the plugin's derived form, runs in cfsim's on-board app (the drone's own tick), on a
    simulated clock: it finds the fire and lands, and the link sends no setpoint while it flies."""
    pytest.importorskip("cflib")
    from bt_seek import SimClock
    from bt_seek.contracts.registry import registry
    from bt_seek_crazyflie.peer import peer_for_tree

    reg = registry()
    reg.names("behaviour")  # the entry points read first, so that the additions below are undone with them
    monkeypatch.setitem(reg._eps["behaviour"], "PyRun", reg._eps["behaviour"].get("Run"))
    monkeypatch.setitem(reg._loaded, ("behaviour", "PyRun"), PyRun)
    tree = tmp_path / "pyrun.yaml"
    tree.write_text((ROOT / "trees" / "heat-tuned.yaml").read_text().replace("- Run ", "- PyRun "))
    assert "- PyRun " in tree.read_text()
    from bt_seek.engines.c import derive

    derived = []
    original = derive.derived_form
    monkeypatch.setattr(derive, "derived_form", lambda cls: derived.append(cls) or original(cls))
    clock = SimClock()
    peer = peer_for_tree(tree, seed=19, port=0, clock=clock, onboard=True,
                         overrides=["scenario.start_distance=[1.1,1.2]", "scenario.random_obstacles.count=0"])
    try:
        report = peer.fly_onboard(300)  # at most 300 s of the drone's clock, in 5 ms steps
    finally:
        peer.close()
    assert PyRun in derived  # the app's C holds the plugin's derived form
    run = report["onboard"]["runs"][0]
    assert run["end"] == "declared", report["onboard"]
    assert report["distance_to_source_m"] <= report["success_radius_m"] and report["landed"]
    assert run["decisions"] > 3 and run["link_setpoints_after"] == 0
    assert run["t_end"] - run["t_run"] > 5  # a flight of the drone's clock, not a shortcut


def test_a_name_c_cannot_hold_is_refused_not_written(tmp_path):
    """Every name that reaches the C is a Python identifier (no C syntax can ride in), with a prefix of the derivation's
    own (no C keyword); one that is not ASCII is refused, since a C identifier must be."""
    path = tmp_path / "wide.py"
    path.write_text(MODULE.format(body="        größe = self.p.k"))
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    with pytest.raises(NotCompilable, match=r"\(Bad\) has no C form: Bad: a name in its Python .* is not ASCII"):
        c_form_of(module.Bad("b"), "b")
