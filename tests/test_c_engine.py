"""The C back end against the reference: the tree's C, built with this machine's compiler, ticked through ctypes.

(a) The seven logged flights through `--engine c` (float, as the drone runs it) and `c-double` give every
    decision the reference replay gives.
(b) Simulated episodes: `c-double` flies the reference's episode tick for tick (the same actions, decisions and
    poses, bit for bit); bench/c_equivalence.py does this for 1000 held-out episodes per tree, in both precisions.
(c) Node by node, on the inputs tests/test_batch.py feeds the batch engine: every node's status, the tip and the
    commands, tick for tick, for the shipped trees, the node zoos and random trees (hypothesis).
Also: the random streams and the angle wrap are the reference's numbers; the export's folder and its refusals;
the on-board flight's fail-safes; the portable C cross-compiles for the Cortex-M4F without a warning.
"""

from __future__ import annotations

import ctypes
import json
import math
import os
import shutil
import subprocess
import sys
import zlib

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from bt_seek import Runner, load_tree_file, stream
from conftest import ROOT
from bt_seek.run.behaviour_check import Inputs, c_library, drive_c
from zoos import _HEAD, ITE_TREE, NODE_ZOO, PAPER_ZOO, STRATEGY_ZOOS, random_trees, reference_trace, tree_of

TREES = ROOT / "trees"
IN_CI = bool(os.environ.get("CI"))
SHIPPED = ["paper-heat", "paper-light", "heat", "light", "ble"]
#: the strategy trees (docs/strategies.md)
STRATEGIES = ["heat-adaptive", "heat-tuned", "heat-return", "heat-probe", "heat-fit", "ble-fit", "ble-return", "ble-probe",
              "light-return", "light-fit"]


def _lib(tf, real="double"):
    return c_library(tf, real)


def _c(tf, inputs: Inputs, seed: int, ticks: int, real="double"):
    """The C of ``tf`` driven as tests/test_batch.py drives the reference (bt_seek.run.behaviour_check.drive_c)."""
    r = drive_c(tf, inputs, seed, ticks, real)
    return r.statuses, r.commands, r.flight, r.declared


# -- (c) node by node ----------------------------------------------------------------------------------

@pytest.mark.parametrize("name,text", [("heat.yaml", None), ("paper-heat.yaml", None), ("zoo", NODE_ZOO),
                                       ("paper zoo", PAPER_ZOO), ("if-then-else", ITE_TREE),
                                       ("heat-adaptive.yaml", None), ("light.yaml", None), ("ble.yaml", None),
                                       ("heat-return.yaml", None), ("heat-probe.yaml", None),
                                       ("ble-fit.yaml", None), ("heat-fit.yaml", None),
                                       ("light-fit.yaml", None), *STRATEGY_ZOOS.items()])
def test_every_node_gives_the_reference_status_tip_and_commands_tick_for_tick(tmp_path, name, text):
    tf = tree_of(tmp_path, text, name)
    ticks = 400
    seen = set()
    for seed in (3, 17, 101, 2024):
        inputs = Inputs(1000 + seed, ticks)
        st_c, cmd_c, log_c, decl_c = _c(tf, inputs, seed, ticks)
        st_r, cmd_r, log_r, decl_r = reference_trace(tf, inputs, seed, ticks)
        for k in range(ticks):
            assert list(st_c[k]) == list(st_r[k]), f"seed {seed} tick {k}: node statuses or tips differ"
            assert (cmd_c[k] == cmd_r[k]).all(), f"seed {seed} tick {k}: commands differ"
        assert log_c == log_r and list(decl_c) == list(decl_r)
        seen |= {(i, s) for row in st_r for i, s in enumerate(row[:-1])}
    assert {s for _, s in seen} == {0, 1, 2, 3}  # the inputs drive the nodes through every status


@settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture,
                                                                 HealthCheck.too_slow])
@given(tree=random_trees(), seed=st.integers(0, 2**20))
@pytest.mark.slow
def test_random_trees_give_the_reference_statuses_tips_and_commands_tick_for_tick(tmp_path, tree, seed):
    tf = tree_of(tmp_path, _HEAD % tree)
    ticks = 120
    inputs = Inputs(seed, ticks)
    st_c, cmd_c, log_c, decl_c = _c(tf, inputs, seed, ticks)
    st_r, cmd_r, log_r, decl_r = reference_trace(tf, inputs, seed, ticks)
    assert (st_c == st_r).all(), f"{tree}: node statuses or tips differ"
    assert (cmd_c == cmd_r).all(), f"{tree}: commands differ"
    assert log_c == log_r and list(decl_c) == list(decl_r)


def test_the_float_build_gives_the_same_statuses_on_the_same_inputs(tmp_path):
    # in float the yaw rates carry float32's rounding, so the toy world's heading drifts from the reference's
    # by ~1e-7 rad a tick; over 400 ticks of the shipped tree the statuses stay the same
    tf = tree_of(tmp_path, None, "heat.yaml")
    inputs = Inputs(7, 400)
    st_c, cmd_c, _, _ = _c(tf, inputs, 7, 400, real="float")
    st_r, cmd_r, _, _ = reference_trace(tf, inputs, 7, 400)
    assert (st_c == st_r).all()
    assert np.allclose(cmd_c, cmd_r, rtol=1e-5, atol=1e-5)


# -- the numbers the C shares with the reference --------------------------------------------------------

def test_the_random_streams_are_numpys(tmp_path):
    lib = _lib(load_tree_file(TREES / "heat.yaml")).lib
    lib.bt_rng_seed.argtypes = [ctypes.c_void_p, ctypes.c_uint64, ctypes.POINTER(ctypes.c_uint32), ctypes.c_int]
    lib.bt_rng_random.argtypes = [ctypes.c_void_p]
    lib.bt_rng_random.restype = ctypes.c_double
    rng = (ctypes.c_uint64 * 4)()
    for seed in (0, 1, 10000, 2**31 + 5, 2**40 + 7, 2**64 - 1):
        for names in (("behaviour", "Tumble", "tumbling"), ("behaviour", "PaperTumble", "tumble"), ("x",)):
            key = (ctypes.c_uint32 * len(names))(*(zlib.crc32(n.encode()) for n in names))
            lib.bt_rng_seed(rng, seed, key, len(names))
            want = stream(seed, *names).random(50)
            got = [lib.bt_rng_random(rng) for _ in range(50)]
            assert got == list(want), (seed, names)


def test_the_angle_wrap_is_pythons():
    lib = _lib(load_tree_file(TREES / "heat.yaml")).lib
    lib.bt_wrap.argtypes = [ctypes.c_double]
    lib.bt_wrap.restype = ctypes.c_double
    rng = np.random.default_rng(1)
    values = [0.0, -0.0, math.pi, -math.pi, 2 * math.pi, -2 * math.pi, 3 * math.pi, -3 * math.pi, 5 * math.pi, 1e6,
              -1e6, math.pi - 1e-16, 3 * math.pi - 1e-15, *rng.uniform(-20, 20, 2000), *rng.uniform(-4, 4, 2000)]
    for a in values:
        want = (a + math.pi) % (2.0 * math.pi) - math.pi
        assert lib.bt_wrap(a) == want, a


# -- (b) episodes, closed loop --------------------------------------------------------------------------

class _Rec:
    def __init__(self):
        self.rows = []

    def on_start(self, start):
        pass

    def on_tick(self, v):
        p = v.perception.pose
        self.rows.append((v.tick, v.action, v.node, v.decision, p.x, p.y, p.yaw))

    def on_end(self, summary):
        pass


def _fly(tree, seed, engine):
    rec = _Rec()
    result = Runner(load_tree_file(TREES / f"{tree}.yaml", seed=seed), observers=[rec], engine=engine).run(
        catch_sigint=False)
    return rec.rows, result.summary


@pytest.mark.parametrize("tree", SHIPPED + STRATEGIES)
def test_c_double_flies_the_reference_episode_tick_for_tick(tree):
    for seed in (10000,) if tree.startswith("paper") else (10000, 10001):
        ref, s_ref = _fly(tree, seed, "reference")
        mine, s_c = _fly(tree, seed, "c-double")
        assert mine == ref, f"{tree} seed {seed}"
        assert s_c["engine"] == "c-double" and s_c["outcome"] == s_ref["outcome"]


def test_the_float_build_flies_the_same_decisions_on_the_reference_inputs():
    sys.path.insert(0, str(ROOT / "bench"))
    from c_equivalence import compare, record_reference

    for tree in ("heat", "ble"):
        ep = record_reference(str(TREES / f"{tree}.yaml"), 10002)
        for real in ("float", "double"):
            tick, how = compare(str(TREES / f"{tree}.yaml"), ep, real)
            assert tick is None, f"{tree} {real}: {how}"


# -- (a) the logged flights --------------------------------------------------------------------------------

@pytest.mark.slow
def test_the_logged_flights_give_the_reference_replays_decisions_in_c():
    from helpers import FLIGHTS, paper, seed_data

    totals = {"reference": 0, "c": 0, "c-double": 0}
    for rel, kind, params, n in FLIGHTS:
        tree, sets = paper(kind, params)
        for engine in totals:
            tf = load_tree_file(tree, world="replay", overrides=[f"world.log={seed_data(rel)}", "world.mode=decisions",
                                                                 *sets])
            report = Runner(tf, engine=engine).run(catch_sigint=False).summary["world_report"]
            assert report["decisions"] == n and report["agree"] == n, (params, engine, report["confusion"])
            totals[engine] += report["agree"]
    assert totals == {"reference": 367, "c": 367, "c-double": 367}


# -- the command line -----------------------------------------------------------------------------------------

def _cli(*args, env=None, cwd=None):
    return subprocess.run([sys.executable, "-m", "bt_seek.cli", *map(str, args)], capture_output=True, text=True,
                          env=env, cwd=cwd or ROOT, timeout=300)


def test_run_engine_c_finds_the_source_as_the_reference_does(tmp_path):
    ref = _cli("run", "trees/heat.yaml", "--no-record", "-q")
    for engine in ("c", "c-double"):
        r = _cli("run", "trees/heat.yaml", "--no-record", "-q", "--engine", engine)
        assert r.returncode == 0, r.stderr
        assert r.stdout.startswith("found the source at 0.27 m after 322.0 s")
    assert ref.stdout == _cli("run", "trees/heat.yaml", "--no-record", "-q", "--engine", "c-double").stdout
    r = _cli("run", "trees/heat.yaml", "--out", tmp_path / "rec", "-q", "--engine", "c", "--no-rrd")
    assert r.returncode == 0, r.stderr
    summary = json.loads((tmp_path / "rec" / "summary.json").read_text())
    assert summary["engine"] == "c" and summary["found"]


def test_export_c_writes_a_folder_that_builds_and_refuses_to_clobber(tmp_path):
    out = tmp_path / "heat-c"
    r = _cli("export", "trees/heat.yaml", "--format", "c", "-o", out)
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.iterdir()) == sorted(
        ["bt_seek.h", "bt_seek_tree.h", "bt_seek_runtime.c", "bt_seek_tree.c", "bt_seek_tree.json"])
    cc = shutil.which("cc") or shutil.which("gcc")
    for extra in ([], ["-DBT_SEEK_DOUBLE"]):
        subprocess.run([cc, "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Wconversion", "-Wdouble-promotion", "-Werror",
                        *extra, "-c", "bt_seek_runtime.c", "bt_seek_tree.c"], cwd=out, check=True)
    again = _cli("export", "trees/heat.yaml", "--format", "c", "-o", out)
    assert again.returncode == 2 and "exists" in again.stderr and len(again.stderr.strip().splitlines()) == 1
    assert _cli("export", "trees/light.yaml", "--format", "c", "-o", out, "--force").returncode == 0
    assert json.loads((out / "bt_seek_tree.json").read_text())["tree"] == "light"
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("keep me")
    r = _cli("export", "trees/heat.yaml", "--format", "c", "-o", mine, "--force")
    assert r.returncode == 2 and "not an earlier bt-seek export" in r.stderr
    assert (mine / "notes.txt").read_text() == "keep me"
    assert _cli("export", "trees/heat.yaml", "--format", "c").returncode == 2  # a folder needs -o


def test_a_node_without_a_c_form_is_refused_by_name(tmp_path):
    r = _cli("export", "trees/baselines/heat-oracle.yaml", "--format", "c", "-o", tmp_path / "x")
    assert r.returncode == 2 and "'OracleTurn'" in r.stderr or "(OracleTurn) has no C form" in r.stderr, r.stderr
    assert "has no C form" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "x").exists()
    r = _cli("run", "trees/baselines/heat-oracle.yaml", "--engine", "c", "--no-record", "-q")
    assert r.returncode == 2 and "(OracleTurn) has no C form" in r.stderr
    tf = tree_of(tmp_path, NODE_ZOO.replace("- AlwaysSuccess", "- Parallel: {children: [AlwaysSuccess]}"))
    tf_path = tmp_path / "zoo.yaml"
    r = _cli("export", tf_path, "--format", "c", "-o", tmp_path / "y")
    assert r.returncode == 2 and "(Parallel) has no" in r.stderr, r.stderr
    assert tf is not None


def test_engine_c_without_a_compiler_says_what_to_install(tmp_path):
    empty = tmp_path / "bin"
    empty.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "CC"}
    env["PATH"] = str(empty)
    env["BT_SEEK_C_CACHE"] = str(tmp_path / "cache")  # nothing built before
    code = ("import sys; sys.modules['ziglang'] = None; from bt_seek.cli import main; "
            "sys.argv = ['bt-seek', 'run', 'trees/heat.yaml', '--engine', 'c', '--no-record', '-q']; main()")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=ROOT, timeout=120)
    assert r.returncode == 2, r.stderr
    assert "needs a C compiler" in r.stderr and "apt install gcc" in r.stderr and "pip install ziglang" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


# -- the Crazyflie app --------------------------------------------------------------------------------------------

def test_crazyflie_app_export_is_laid_out_as_the_firmware_examples(tmp_path):
    out = tmp_path / "app"
    r = _cli("export", "trees/heat.yaml", "--format", "crazyflie-app", "-o", out)
    assert r.returncode == 0, r.stderr
    for rel in ("Makefile", "Kbuild", "app-config", "src/Kbuild", "src/bt_seek_app.c", "src/bt_seek_flight.c",
                "src/bt_seek_tree.c", "README.md"):
        assert (out / rel).is_file(), rel
    assert "include $(CRAZYFLIE_BASE)/tools/make/oot.mk" in (out / "Makefile").read_text()
    assert "CONFIG_APP_ENABLE=y" in (out / "app-config").read_text()
    app = (out / "src" / "bt_seek_app.c").read_text()
    assert 'sensor_group[] = "HDC2010";' in app and 'sensor_name[] = "temp";' in app and "PARAM_ADD(PARAM_UINT8, run, &run_param)" in app
    assert "PARAM_ADD(PARAM_FLOAT, fwd_velocity, &p_fwd_velocity)" in app and "commanderSetSetpoint" in app


def test_an_export_format_is_a_plugin_given_the_trees_c(tmp_path):
    """The Crazyflie app is one export format a plugin adds (bt_seek.exports); a third party's works the same way, and
    a bad format or a bad plugin is one line, exit 2, and writes nothing."""
    sys.path.insert(0, str(ROOT / "tests"))
    from helpers import installed_plugin

    (tmp_path / "p").mkdir()
    env = installed_plugin(tmp_path / "p", "bt_seek.exports", "listing", """
        def listing(export):
            names = sorted(export.sources)
            return {"files.txt": "\\n".join(names) + "\\n", "params.txt": repr(sorted(export.defaults)),
                    "sensor.txt": f"{type(export.sensor).__name__} {export.sensor_period_ms()} ms",
                    "flight.h": export.runtime("bt_seek_flight.h")}
        """)
    out = tmp_path / "listing"
    r = _cli("export", "trees/heat.yaml", "--format", "listing", "-o", out, env=env)
    assert r.returncode == 0, r.stderr
    assert (out / "files.txt").read_text().split() == ["bt_seek.h", "bt_seek_runtime.c", "bt_seek_tree.c",
                                                       "bt_seek_tree.h", "bt_seek_tree.json"]
    assert "fwd_velocity" in (out / "params.txt").read_text() and (out / "sensor.txt").read_text() == "Heat 200 ms"
    assert "bt_seek_flight_step" in (out / "flight.h").read_text()
    bad = _cli("export", "trees/heat.yaml", "--format", "listin", "-o", tmp_path / "x", env=env)
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "did you mean 'listing'" in bad.stderr, bad.stderr
    assert "crazyflie-app" in bad.stderr and not (tmp_path / "x").exists()


def _arm_gcc():
    gcc = shutil.which("arm-none-eabi-gcc")
    if gcc is None:
        if IN_CI:
            pytest.fail("arm-none-eabi-gcc is missing: .ci/run installs gcc-arm-none-eabi")
        pytest.skip("arm-none-eabi-gcc not installed (apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi)")
    return gcc


@pytest.mark.parametrize("tree", SHIPPED + STRATEGIES + ["swarm-heat-spaced"])  # the last: the team's packets
def test_the_trees_c_cross_compiles_for_the_cortex_m4f_without_a_warning(tmp_path, tree):
    gcc = _arm_gcc()
    out = tmp_path / "app"
    assert _cli("export", f"trees/{tree}.yaml", "--format", "crazyflie-app", "-o", out).returncode == 0
    for f in ("bt_seek_runtime.c", "bt_seek_tree.c", "bt_seek_flight.c"):
        subprocess.run([gcc, "-std=c99", "-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16", "-Os",
                        "-fno-math-errno", "-Wall", "-Wextra", "-Werror", "-Wdouble-promotion", "-Wconversion", "-c", f,
                        "-o", str(tmp_path / f"{f}.o")], cwd=out / "src", check=True)


def test_the_onboard_bench_measures_a_tree_on_an_emulated_cortex_m4(tmp_path):
    _arm_gcc()
    try:
        import unicorn  # noqa: F401
    except ImportError:
        if IN_CI:
            pytest.fail("unicorn is missing: it is in the test extra")
        pytest.skip("unicorn not installed")
    out = tmp_path / "onboard.json"
    r = subprocess.run([sys.executable, str(ROOT / "bench" / "onboard.py"), "--trees", "heat", "--json", str(out)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    rows = {row["target"]: row for row in json.loads(out.read_text())["rows"]}
    m4 = rows["cortex-m4f"]
    assert 0 < m4["flash_objects"] < 16 * 1024 and 0 < m4["ram_objects"] < 2 * 1024
    assert m4["ticks"] > 100 and 100 < m4["instr_mean"] < 20000 and m4["decisions"] > 10
    assert 0 < m4["stack_measured"] < 1200  # inside the app's default 300 words
    assert rows["cortex-m0plus"]["instr_mean"] > m4["instr_mean"]  # no FPU: floats in software


# -- the flight around the tree (bt_seek_flight.c) -------------------------------------------------------------

class _Drone:
    """A drone for the on-board flight: its height follows the setpoint at 0.5 m/s, it moves as commanded."""

    def __init__(self):
        self.x = self.y = self.z = self.yaw = 0.0
        self.motors = False

    def apply(self, sp, dt):
        if sp.motors_off:
            self.motors = False
        if sp.send:
            self.motors = True
            self.z += max(-0.5 * dt, min(0.5 * dt, sp.z - self.z))
            c, s = math.cos(math.radians(self.yaw)), math.sin(math.radians(self.yaw))
            self.x += (c * sp.vx - s * sp.vy) * dt
            self.y += (s * sp.vx + c * sp.vy) * dt
            self.yaw += sp.yaw_rate_deg * dt


def _flight(tree="heat"):
    from bt_seek import onboard_flight

    f = onboard_flight(load_tree_file(TREES / f"{tree}.yaml"))
    assert f.period_ms == 100 and f.max_time_ms == 420_000 and f.params["fwd_velocity"] == 0.3
    return f


def _fly_board(f, drone, ms, until, reading=lambda t: 20.0, run=lambda t: 1, vbat=lambda t: 4.0,
               arrives=lambda t: True):
    from bt_seek.engines.c.host import ENDS, PHASES

    phases = []
    drone.fastest = getattr(drone, "fastest", 0.0)
    while ms < until:
        b = f.board
        b.run, b.reading, b.reading_new = run(ms), reading(ms), ms % 200 == 0 and arrives(ms)
        b.x, b.y, b.z, b.yaw_deg = drone.x, drone.y, drone.z, drone.yaw
        for k in range(5):
            b.range_mm[k] = 8000
        b.vbat = vbat(ms)
        sp = f.step(ms)
        drone.fastest = max(drone.fastest, abs(sp.vx), abs(sp.vy)) if sp.send else drone.fastest
        drone.apply(sp, 0.1)
        phases.append(PHASES[f.get("phase")])
        ms += 100
    return ms, phases, ENDS[f.get("end")]


def test_the_onboard_flight_takes_off_seeks_and_lands_on_btseek_run_0():
    f, drone = _flight(), _Drone()
    f.start(0, 0)
    ms, phases, end = _fly_board(f, drone, 0, 20_000, reading=lambda t: 20.0 + (t % 1700) / 1000.0)
    assert phases[-1] == "running" and drone.z > 0.25 and f.get("decisions") > 2
    ms, phases, end = _fly_board(f, drone, ms, ms + 5_000, run=lambda t: 0)
    assert end == "stopped" and phases[-1] == "idle" and drone.z < 0.06 and not drone.motors


def test_the_onboard_flight_lands_on_a_silent_sensor_and_on_a_low_battery():
    f, drone = _flight(), _Drone()
    f.start(0, 0)
    ms, _, _ = _fly_board(f, drone, 0, 8_000, reading=lambda t: 20.0 + (t % 900) / 1000.0)
    # a reading that honestly stays the same (no gas, a dark room) still arrives: the flight goes on
    ms, phases, end = _fly_board(f, drone, ms, ms + 8_000, reading=lambda t: 0.0)
    assert end == "none" and phases[-1] == "running"
    # no reading arrives any more: the deck went silent, and the drone lands after sensor_timeout
    ms, phases, end = _fly_board(f, drone, ms, ms + 8_000, reading=lambda t: 0.0, arrives=lambda t: False)
    assert end == "sensor" and phases[-1] == "done" and drone.z < 0.06
    f, drone = _flight(), _Drone()
    f.start(0, 0)
    ms, phases, end = _fly_board(f, drone, 0, 12_000, reading=lambda t: 20.0 + (t % 900) / 1000.0,
                                 vbat=lambda t: 4.0 if t < 6_000 else 2.9)
    assert end == "battery" and phases[-1] == "done" and drone.z < 0.06


def test_under_engine_c_the_py_trees_nodes_show_the_cs_statuses(tmp_path):
    # what watches the tree (Groot2, btview's log) reads the py_trees nodes: under --engine c they carry the C's statuses
    r = _cli("run", "trees/heat.yaml", "--engine", "c-double", "--out", tmp_path / "c", "--btview-log", "--no-rrd", "-q",
             "--max-time", "30")
    ref = _cli("run", "trees/heat.yaml", "--out", tmp_path / "ref", "--btview-log", "--no-rrd", "-q", "--max-time", "30")
    assert r.returncode == 0 and ref.returncode == 0, r.stderr + ref.stderr

    def statuses(folder):
        rows = [json.loads(line) for line in (folder / "tree.btv.jsonl").read_text().splitlines()]
        return [{k: v for k, v in row.items() if k not in ("t", "wall", "time")} for row in rows]

    assert statuses(tmp_path / "c") == statuses(tmp_path / "ref")


def test_the_app_takes_a_parameter_out_of_its_range_as_the_tree_files_value():
    # a cflib client can write any float to btseek.*: NaN, 1e30 and -5 must not fly (nor convert undefinedly)
    lib = _lib(load_tree_file(TREES / "heat.yaml")).lib
    for fn in (lib.bt_ns_ends, lib.bt_ns_strict):
        fn.argtypes, fn.restype = [ctypes.c_double], ctypes.c_int64
        assert fn(math.nan) < 0 and fn(-1e30) < 0 and 0 < fn(1e30) <= 9_000_000_000 * 10**9
        assert fn(1.0) in (999_999_999, 1_000_000_000)
    f, drone = _flight(), _Drone()
    f.start(0, 0, {"fwd_velocity": 1e30, "run_time": math.nan, "settle_time": -5.0, "stop_rise": 5.0})
    assert f.setting("max_time", math.nan) == 420.0 and f.setting("min_vbat", 99.0) == 3.1
    ms, phases, end = _fly_board(f, drone, 0, 20_000, reading=lambda t: 20.0 + (t % 1700) / 1000.0)
    assert phases[-1] == "running" and f.get("decisions") > 2  # it flies with the tree file's values
    assert 0.25 < drone.fastest <= 0.3 + 1e-6  # fwd_velocity 1e30 was taken as the tree file's 0.3
    f, drone = _flight(), _Drone()
    f.start(0, 0, {"fwd_velocity": 0.2})  # in range: taken
    _fly_board(f, drone, 0, 20_000, reading=lambda t: 20.0 + (t % 1700) / 1000.0)
    assert 0.15 < drone.fastest <= 0.2 + 1e-6
