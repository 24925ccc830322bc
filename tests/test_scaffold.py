"""``bt-seek new``: the packages it writes install, pass their own tests as written, and run their trees."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT

BIN = Path(sys.executable).parent


def sh(*args, env=None, cwd=None, timeout=600):
    return subprocess.run([str(a) for a in args], capture_output=True, text=True, env=env, cwd=cwd, timeout=timeout)


@pytest.mark.parametrize("kind, name", [("behaviour", "RisingBy"), ("world", "grid"), ("behaviour --kind action", "Cast")])
def test_a_generated_package_passes_its_own_tests_and_runs(tmp_path, kind, name):
    pkg, site = tmp_path / name, tmp_path / "site"
    kind, *how = kind.split()
    r = sh(BIN / "bt-seek", "new", kind, name, pkg, *how)
    assert r.returncode == 0 and f"wrote a {kind} plugin '{name}'" in r.stdout, r.stderr
    r = sh(sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", site,
           pkg)
    assert r.returncode == 0, r.stderr
    env = {**os.environ, "PYTHONPATH": str(site)}
    r = sh(sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", env=env, cwd=pkg)
    assert r.returncode == 0, r.stdout + r.stderr
    r = sh(BIN / "bt-seek", "run", f"trees/{name}.yaml", "--no-record", "-q", "--max-time", "60", env=env, cwd=pkg)
    assert r.returncode == 0 and "simulated" in r.stdout, r.stderr


@pytest.mark.slow
def test_one_package_holds_a_sensor_an_action_and_a_condition_and_each_passes_its_tests_and_runs(tmp_path):
    """bt-seek new sensor gas, then new behaviour Cast --kind action and RisingBy --into it: one package, three entry
    points, six tests (check_behaviour among them), three trees that run, the behaviours' on the package's sensor."""
    pkg, site = tmp_path / "bt-seek-gas", tmp_path / "site"
    assert sh(BIN / "bt-seek", "new", "sensor", "gas", pkg, "--units", "ppm").returncode == 0
    r = sh(BIN / "bt-seek", "new", "behaviour", "Cast", "--kind", "action", "--into", pkg)
    assert r.returncode == 0 and f"added a behaviour plugin 'Cast' to {pkg}" in r.stdout, r.stderr
    assert sh(BIN / "bt-seek", "new", "behaviour", "RisingBy", "--into", pkg).returncode == 0
    again = sh(BIN / "bt-seek", "new", "behaviour", "Cast", "--into", pkg)
    assert again.returncode == 2 and "it has a behaviour named Cast already" in again.stderr, again.stderr
    assert "sensor: gas" in (pkg / "trees" / "Cast.yaml").read_text()
    r = sh(sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", site, pkg)
    assert r.returncode == 0, r.stderr
    env = {**os.environ, "PYTHONPATH": str(site)}
    r = sh(sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", env=env, cwd=pkg)
    assert r.returncode == 0 and "7 passed" in r.stdout, r.stdout + r.stderr
    for tree in ("gas", "Cast", "RisingBy"):
        r = sh(BIN / "bt-seek", "run", f"trees/{tree}.yaml", "--no-record", "-q", "--max-time", "60", env=env, cwd=pkg)
        assert r.returncode == 0 and "simulated" in r.stdout, (tree, r.stderr)
    for name in ("Cast", "RisingBy"):  # each scaffold is in the subset: its C is derived from its Python
        r = sh(BIN / "bt-seek", "check-behaviour", name, env=env)
        assert r.returncode == 0 and r.stdout.startswith(f"{name}: its C form agrees with the reference"), \
            r.stdout + r.stderr
    r = sh(BIN / "bt-seek", "run", "trees/Cast.yaml", "--engine", "c", "--no-record", "-q", "--max-time", "30", env=env,
           cwd=pkg)
    assert r.returncode == 0 and "simulated" in r.stdout, r.stderr


def test_into_a_folder_bt_seek_new_did_not_write_is_refused_and_nothing_is_written(tmp_path):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "pyproject.toml").write_text('[project]\nname = "mine"\n')
    r = sh(BIN / "bt-seek", "new", "behaviour", "Cast", "--into", tmp_path / "mine")
    assert r.returncode == 2 and "not a package bt-seek new wrote" in r.stderr and r.stderr.count("\n") == 1, r.stderr
    assert [p.name for p in (tmp_path / "mine").iterdir()] == ["pyproject.toml"]
    both = sh(BIN / "bt-seek", "new", "behaviour", "Cast", tmp_path / "x", "--into", tmp_path / "mine")
    assert both.returncode == 2 and "give FOLDER or --into, not both" in both.stderr


def test_new_sensor_pip_install_e_pytest_and_run_as_the_readme_says(tmp_path):
    # the user's commands, in this (in CI: a fresh) virtual environment: an editable install, then uninstalled
    pkg = tmp_path / "x"
    assert sh(BIN / "bt-seek", "new", "sensor", "humidity", pkg).returncode == 0
    r = sh(sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "-e", pkg)
    assert r.returncode == 0, r.stderr
    try:
        r = sh(sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", pkg, cwd=pkg)
        assert r.returncode == 0 and "3 passed" in r.stdout, r.stdout + r.stderr
        r = sh(BIN / "bt-seek", "run", pkg / "trees" / "humidity.yaml", "--no-record", "-q", "--max-time", "60")
        assert r.returncode == 0 and "simulated" in r.stdout, r.stderr
        r = sh(BIN / "bt-seek", "check-sensor", "humidity")
        assert r.returncode == 0 and "conforms" in r.stdout, r.stdout + r.stderr
    finally:
        sh(sys.executable, "-m", "pip", "uninstall", "--quiet", "-y", "bt-seek-humidity")


@pytest.mark.parametrize("args, message", [
    (("sensor", "Humidity"), "a sensor name is lower case"),
    (("behaviour", "hover"), "a behaviour name is CamelCase"),
    (("sensor", "class"), "a sensor name is lower case"),
    (("gadget", "x"), "'gadget' is not one of 'sensor', 'behaviour', 'world'"),
])
def test_bad_names_are_one_line_and_write_nothing(tmp_path, args, message):
    r = sh(BIN / "bt-seek", "new", *args, tmp_path / "out")
    assert r.returncode == 2 and message in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not (tmp_path / "out").exists() and not list(tmp_path.iterdir())


def test_a_folder_that_is_not_empty_is_refused(tmp_path):
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "keep.txt").write_text("mine")
    r = sh(BIN / "bt-seek", "new", "sensor", "humidity", tmp_path / "out")
    assert r.returncode == 2 and "exists and is not an empty folder" in r.stderr
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["keep.txt"]
    assert ROOT.exists()
