"""The command line end to end, as a user runs it (a subprocess of the installed console script)."""

from __future__ import annotations

import csv
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT, TREES
from helpers import bt_seek

SUMMARY_KEYS = {"found", "sim_time_s", "wall_time_s", "ticks", "seed", "path_length_m", "collisions",
                "start_distance_m", "final_distance_m", "tree", "world", "sensor"}


def test_run_heat_writes_a_record(tmp_path):
    out = tmp_path / "rec"
    r = bt_seek("run", "trees/heat.yaml", "--seed", "1", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("\n") == 1 and "found the source" in r.stdout and str(out) in r.stdout
    summary = json.loads((out / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(summary)
    assert summary["found"] is True and summary["seed"] == 1 and summary["world"] == "sim"
    assert summary["sensor"] == "heat" and summary["collisions"] == 0
    rows = list(csv.DictReader((out / "trajectory.csv").open()))
    assert len(rows) == summary["ticks"]
    assert {"run", "tumble", "takeoff", "declare"} <= {row["action"] for row in rows}
    assert float(rows[-1]["t"]) == pytest.approx(summary["sim_time_s"])
    assert (out / "tree.yaml").read_text() == (TREES / "heat.yaml").read_text()
    assert json.loads((out / "scene.json").read_text())["source"] == [2.9, 1.1]


def test_run_light_with_seed_out_and_set(tmp_path):
    out = tmp_path / "light7"
    r = bt_seek("run", "trees/light.yaml", "--seed", "7", "--out", str(out), "--set", "fwd_velocity=0.15")
    assert r.returncode == 0, r.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["seed"] == 7 and summary["overrides"] == {"fwd_velocity": 0.15}
    rows = list(csv.DictReader((out / "trajectory.csv").open()))
    # a run at 0.15 m/s: somewhere the drone moves at (nearly) that speed between ticks
    steps = [((float(b["true_x"]) - float(a["true_x"])) ** 2 + (float(b["true_y"]) - float(a["true_y"])) ** 2) ** 0.5
             for a, b in zip(rows, rows[1:]) if a["action"] == b["action"] == "run"]
    assert max(steps) == pytest.approx(0.015, abs=0.001)


def test_default_record_folder_is_new_each_time(tmp_path):
    shutil.copytree(TREES, tmp_path / "trees")
    for expected in ("heat-seed3", "heat-seed3-2"):
        r = bt_seek("run", "trees/heat.yaml", "--seed", "3", "--max-time", "5", cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        assert (tmp_path / "runs" / expected / "summary.json").exists()
        assert "source not found (timeout)" in r.stdout


def test_an_existing_record_is_not_overwritten_without_force(tmp_path):
    out = tmp_path / "rec"
    assert bt_seek("run", "trees/heat.yaml", "--max-time", "2", "--out", str(out)).returncode == 0
    before = (out / "summary.json").read_text()
    r = bt_seek("run", "trees/heat.yaml", "--max-time", "3", "--out", str(out))
    assert r.returncode == 2 and "--force" in r.stderr
    assert (out / "summary.json").read_text() == before
    r = bt_seek("run", "trees/heat.yaml", "--max-time", "3", "--out", str(out), "--force")
    assert r.returncode == 0 and json.loads((out / "summary.json").read_text())["max_time_s"] == 3.0


def test_run_shipped_ble_tree():
    r = bt_seek("run", "trees/ble.yaml", "--no-record", "-q")
    assert r.returncode == 0, r.stderr
    assert "found the source" in r.stdout and r.stderr == ""


@pytest.mark.parametrize("args,needle", [
    (["run", "missing.yaml"], "missing.yaml: no such file"),
    (["run", "trees/heat.yaml", "--world", "crazyfly"], "unknown world 'crazyfly'"),
    (["run", "trees/heat.yaml", "--set", "fwd_velocity=fast"], "must be a finite number"),
    (["run", "trees/heat.yaml", "--set", "fwd_velocity=9"], "above its maximum"),
    (["run", "trees/heat.yaml", "--seed", "-4"], "below its minimum"),
    (["run", "trees/heat.yaml", "--seed", "x"], "is not a valid integer"),
])
def test_bad_input_is_one_line_and_exit_2(args, needle, tmp_path):
    r = bt_seek(*args, cwd=ROOT)
    assert r.returncode == 2
    assert needle in r.stderr
    assert "Traceback" not in r.stderr
    assert not (ROOT / "runs" / "should-not-exist").exists()


def test_bad_tree_files_leave_nothing_behind(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text((TREES / "heat.yaml").read_text().replace("- Run ", "- Rnu "))
    r = bt_seek("run", str(bad), cwd=tmp_path)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"bt-seek: error: {bad}:")
    assert "did you mean 'Run'" in lines[0]
    assert not (tmp_path / "runs").exists()


def test_debug_shows_the_traceback():
    r = bt_seek("run", "missing.yaml", "--debug")
    assert r.returncode == 2 and "Traceback" in r.stderr and "no such file" in r.stderr


def test_list_shows_what_the_entry_points_provide():
    r = bt_seek("list", "--params")
    assert r.returncode == 0, r.stderr
    for name in ("sim", "light", "heat", "ble_rssi", "ble_rate", "Run", "Tumble", "AvoidObstacle",
                 "SourceDeclared", "Sequence", "Selector", "Parallel", "Timeout"):
        assert f"  {name} " in r.stdout
    assert "fwd_velocity (number, m/s, 0..5) = 0.1" in r.stdout


def test_ctrl_c_ends_the_run_with_a_complete_record(tmp_path):
    import signal
    import time

    exe = Path(sys.executable).with_name("bt-seek")
    out = tmp_path / "intr"
    proc = subprocess.Popen([str(exe), "run", "trees/heat.yaml", "--out", str(out), "--set", "run.max_time=86400",
                             "--set", "stop_rise=1e9", "--set", "world.battery=0", "-q"], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    traj = out / "trajectory.csv"
    while time.monotonic() < deadline and not (traj.exists() and traj.read_text().count("\n") > 200):
        time.sleep(0.1)  # well into the tick loop
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "interrupted" in err and "Traceback" not in err, err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["outcome"] == "interrupted"
    rows = list(csv.DictReader((out / "trajectory.csv").open()))
    assert len(rows) == summary["ticks"]


def test_a_sensor_setting_beyond_its_physical_range_is_the_settings_error_not_the_worlds(tmp_path):
    r = bt_seek("run", str(TREES / "heat.yaml"), "--set", "sensor.amplitude=1e308", "--no-record", "-q",
                cwd=tmp_path)
    assert r.returncode == 2 and "'sensor.amplitude' = 1e+308 is above its maximum 2000.0" in r.stderr, r.stderr
    assert "world 'sim'" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_the_help_finds_plugin_commands_as_importlib_metadata_does_without_importing_it(tmp_path, monkeypatch):
    import importlib.metadata as metadata

    from bt_seek.cli.commands import _entry_points

    for group in ("bt_seek.commands", "bt_seek.behaviours", "bt_seek.sensors", "bt_seek.worlds", "console_scripts"):
        want = {}
        for ep in metadata.entry_points(group=group):
            want.setdefault(ep.name, ep.value)
        assert _entry_points(group) == want, group
    (tmp_path / "plugins.zip").write_bytes(b"PK\x05\x06" + bytes(18))  # a zip on the path: importlib.metadata's job
    monkeypatch.syspath_prepend(str(tmp_path / "plugins.zip"))
    assert _entry_points("bt_seek.commands") is None
    r = subprocess.run([sys.executable, "-c", "import sys; from bt_seek.cli import main; sys.argv = ['bt-seek', '--help'];"
                        "\ntry:\n    main()\nexcept SystemExit:\n    pass\nprint('importlib.metadata' in sys.modules)"],
                       capture_output=True, text=True, timeout=120)
    assert "cfsim" in r.stdout and r.stdout.splitlines()[-1] == "False", r.stdout + r.stderr
