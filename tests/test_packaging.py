"""bt-seek as a user installs it: built-in trees by name, a wheel that carries them, ``python -m bt_seek``.

The wheel test builds the wheel from the files git tracks (so a link or a file left out of the
commit fails here, not on a user's machine), installs it in a new virtual environment outside the
checkout, and runs the main job there by path and by name.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from bt_seek.library import params_files, resolve_tree, scenario_files, tree_files
from bt_seek.errors import BtSeekError

ROOT = Path(__file__).resolve().parent.parent


def cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    """The installed command, as a user runs it (exit status and streams as they are)."""
    exe = Path(sys.executable).with_name("bt-seek")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "bt_seek"]
    return subprocess.run([*cmd, *args], capture_output=True, text=True, cwd=cwd, timeout=300)


def test_every_shipped_tree_and_scenario_has_a_built_in_name():
    names = tree_files()
    for f in sorted((ROOT / "trees").glob("*.yaml")) + sorted((ROOT / "trees" / "baselines").glob("*.yaml")):
        rel = f.relative_to(ROOT / "trees").with_suffix("").as_posix()
        assert names[rel].read_bytes() == f.read_bytes()
    for f in sorted((ROOT / "trees").glob("*.xml")):
        assert names[f.name].read_bytes() == f.read_bytes()
    assert set(scenario_files()) == {f.stem for f in (ROOT / "scenarios").glob("*.yaml")}
    assert set(params_files()) == {f"paper-flights/{f.stem}" for f in (ROOT / "trees" / "paper-flights").glob("*.yaml")}


def test_a_tree_is_found_by_path_then_by_name_then_as_the_built_in_twin(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert resolve_tree("heat") == tree_files()["heat"]
    assert capsys.readouterr().err == ""  # a name is not a guess: nothing to say
    assert resolve_tree("trees/heat.yaml") == tree_files()["heat"]
    assert "trees/heat.yaml is not here; using the built-in tree file" in capsys.readouterr().err
    (tmp_path / "heat").write_text("mine")
    assert resolve_tree("heat") == Path("heat")  # a file of that name wins over the built-in


@pytest.mark.parametrize("arg, needle", [
    ("hea", "unknown built-in tree 'hea' and no such file; did you mean 'heat'?"),
    ("trees/nope.yaml", "trees/nope.yaml: no such file, nor a built-in tree"),
    ("../trees/heat.yaml", "no such file"),  # a path out of the shipped folder names nothing
    ("trees/../../pyproject.toml", "no such file"),
    ("/trees/heat.yaml", "no such file"),
])
def test_a_name_that_is_nothing_is_refused_with_the_choices(arg, needle, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(BtSeekError) as err:
        resolve_tree(arg)
    assert needle in str(err.value)
    assert "heat.xml" in str(err.value) and "baselines/heat-oracle" in str(err.value)


def test_run_by_name_with_a_built_in_scenario_and_params_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no trees/ or scenarios/ here
    res = cli("run", "heat", "--scenario", "clutter-10", "--params", "paper-flights/heat-trial4",
              "--max-time", "3", "--out", "rec", "-q", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    assert "-> rec" in res.stdout and res.stderr == ""
    meta = (tmp_path / "rec" / "summary.json").read_text()
    assert '"window": 30' in meta or '"window":30' in meta.replace(" ", "")


def test_trees_lists_every_built_in_name(tmp_path):
    res = cli("trees", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    for name in list(n for n in tree_files() if not n.endswith(".xml")) + list(scenario_files()) + list(params_files()):
        assert f"  {name} " in res.stdout
    assert "Heat seeking around a fire" in res.stdout


def test_init_copies_a_tree_to_edit_and_never_overwrites(tmp_path):
    res = cli("init", "mine", "--from", "light", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    copy = tmp_path / "mine" / "trees" / "light.yaml"
    assert copy.read_bytes() == tree_files()["light"].read_bytes()
    copy.write_text(copy.read_text() + "\n# edited\n")
    res = cli("init", "mine", "--from", "light", cwd=tmp_path)
    assert res.returncode == 2 and "exists; choose another folder or pass --force" in res.stderr
    assert copy.read_text().endswith("# edited\n")  # the user's edit is kept
    res = cli("validate", "trees/light.yaml", cwd=tmp_path / "mine")
    assert res.returncode == 0 and res.stdout == "trees/light.yaml: ok\n" and res.stderr == ""  # the copy, not the twin
    res = cli("init", "x", "--from", "nosuch", cwd=tmp_path)
    assert res.returncode == 2 and "unknown built-in tree 'nosuch'" in res.stderr
    assert len(res.stderr.splitlines()) == 1 and not (tmp_path / "x").exists()


def test_the_version_has_one_source_and_the_changelog_a_section_for_it():
    import bt_seek

    r = cli("--version", cwd=ROOT)
    assert r.returncode == 0 and r.stdout == f"bt-seek, version {bt_seek.__version__}\n", r.stdout
    changelog = (ROOT / "CHANGELOG.md").read_text()
    assert f"\n## {bt_seek.__version__} - " in changelog
    assert 'dynamic = ["version"]' in (ROOT / "pyproject.toml").read_text()
    scaffold = (ROOT / "bt_seek" / "cli" / "scaffold.py").read_text()
    assert "bt-seek>=0.1" not in scaffold


def test_python_dash_m_is_the_command():
    res = subprocess.run([sys.executable, "-m", "bt_seek", "trees"], capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.startswith("Trees (bt-seek run NAME")


def _tracked_copy(dest: Path) -> Path:
    """The checkout's tracked files (links kept as links), as a clean clone would have them."""
    try:
        listed = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
        files = [f for f in listed.decode().split("\0") if f]
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("not a git checkout")
    for rel in files:
        src, dst = ROOT / rel, dest / rel
        if not src.exists() and not src.is_symlink():
            continue  # deleted in the work tree, not yet committed
        dst.parent.mkdir(parents=True, exist_ok=True)
        if src.is_symlink():
            os.symlink(os.readlink(src), dst)
        else:
            shutil.copy2(src, dst)
    return dest


@pytest.mark.slow
def test_a_wheel_installed_outside_the_checkout_runs_the_main_job(tmp_path):
    src = _tracked_copy(tmp_path / "src")
    wheels = tmp_path / "wheels"
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", str(src), "-w", str(wheels)],
                           capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stderr[-3000:]
    (wheel,) = wheels.glob("bt_seek-*.whl")
    import bt_seek

    assert wheel.name.startswith(f"bt_seek-{bt_seek.__version__}-")  # the version's one source is the wheel's
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        metadata = z.read(next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
    assert f"\nVersion: {bt_seek.__version__}\n" in metadata
    assert "bt_seek/shipped/trees/heat.yaml" in names and "bt_seek/shipped/scenarios/clutter-10.yaml" in names
    assert "bt_seek/__main__.py" in names and "bt_seek_sim/world.py" in names
    assert {"bt_seek/engines/c/runtime/bt_seek.h", "bt_seek/engines/c/runtime/bt_seek_runtime.c",
            "bt_seek/engines/c/runtime/bt_seek_flight.c", "bt_seek/engines/c/runtime/bt_seek_flight.h"} <= names

    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    py = venv / "bin" / "python"
    inst = subprocess.run([str(py), "-m", "pip", "install", "--quiet", str(wheel)],
                          capture_output=True, text=True, timeout=1200)
    assert inst.returncode == 0, inst.stderr[-3000:]

    elsewhere = tmp_path / "elsewhere"  # no trees/, no scenarios/, not the checkout
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    where = subprocess.run([str(py), "-c", "import bt_seek, bt_seek_sim; print(bt_seek.__file__, bt_seek_sim.__file__)"],
                           cwd=elsewhere, env=env, capture_output=True, text=True, timeout=120)
    assert where.returncode == 0, where.stderr
    assert str(ROOT) not in where.stdout and str(venv) in where.stdout

    bt_seek = venv / "bin" / "bt-seek"
    main_job = subprocess.run([str(bt_seek), "run", "trees/heat.yaml", "--out", "heat-run"], cwd=elsewhere, env=env,
                              capture_output=True, text=True, timeout=600)
    assert main_job.returncode == 0, main_job.stderr[-3000:]
    assert "using the built-in tree file" in main_job.stderr
    assert main_job.stdout.startswith(("found the source", "declared the source", "source not found"))
    assert main_job.stdout.rstrip().endswith("-> heat-run")
    for f in ("summary.json", "trajectory.csv", "summary.png", "recording.rrd"):
        assert (elsewhere / "heat-run" / f).is_file(), f

    # the same run by name, as python -m, with a built-in scenario, matches the checkout's own run
    by_name = subprocess.run([str(py), "-m", "bt_seek", "run", "heat", "--scenario", "clutter-10", "--no-record",
                              "--max-time", "20"], cwd=elsewhere, env=env, capture_output=True, text=True, timeout=600)
    assert by_name.returncode == 0, by_name.stderr[-3000:]
    here = cli("run", str(ROOT / "trees" / "heat.yaml"), "--scenario", "clutter-10", "--no-record", "--max-time", "20",
               "-q", cwd=elsewhere)
    assert here.returncode == 0, here.stderr
    assert by_name.stdout == here.stdout

    # the C back end from the wheel: its runtime is package data
    in_c = subprocess.run([str(bt_seek), "run", "heat", "--engine", "c", "--no-record", "-q", "--max-time", "20"],
                          cwd=elsewhere, env=env, capture_output=True, text=True, timeout=600)
    assert in_c.returncode == 0, in_c.stderr[-3000:]


def test_the_shell_completes_built_in_tree_names(tmp_path):
    exe = Path(sys.executable).with_name("bt-seek")
    if not exe.exists():
        pytest.skip("no console script")
    env = dict(os.environ, COMP_WORDS="bt-seek run he", COMP_CWORD="2", _BT_SEEK_COMPLETE="bash_complete")
    res = subprocess.run([str(exe)], env=env, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    stems = ["heat-adaptive", "heat-fit", "heat-probe", "heat-return", "heat-tuned"]
    assert res.stdout.splitlines() == [f"plain,{s}" for s in [*stems, "heat", *[f"{t}.xml" for t in stems], "heat.xml"]] \
        + ["file,he"]
