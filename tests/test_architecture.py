"""The layers stay apart: the core imports no plugin, plugins use only the public API, no wall clock in sim."""

from __future__ import annotations

import ast
import re
from importlib.metadata import entry_points

from conftest import ROOT

CORE = ROOT / "bt_seek"
PLUGINS = ROOT / "plugins"
PLUGIN_PACKAGES = {p.name for p in PLUGINS.iterdir() if (p / "__init__.py").exists()}
PUBLIC = {"bt_seek"}  # plugins import from the package root only


def imports(path):
    tree = ast.parse(path.read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.module


def test_the_core_never_imports_a_plugin():
    for path in CORE.rglob("*.py"):
        for name in imports(path):
            assert name.split(".")[0] not in PLUGIN_PACKAGES, f"{path} imports {name}"
        assert not re.search(r"bt_seek_(sim|sensors|behaviours|crazyflie)", path.read_text()), path


def test_plugins_use_only_the_public_api_and_not_each_other():
    for package in PLUGIN_PACKAGES:
        for path in (PLUGINS / package).rglob("*.py"):
            for name in imports(path):
                top = name.split(".")[0]
                if top == "bt_seek":
                    assert name in PUBLIC, f"{path} reaches into {name}"
                assert top not in PLUGIN_PACKAGES - {package}, f"{path} imports another plugin {name}"


def test_built_in_plugins_are_registered_by_entry_point():
    groups = {g: {ep.name: ep.value for ep in entry_points(group=g)}
              for g in ("bt_seek.worlds", "bt_seek.sensors", "bt_seek.behaviours")}
    assert groups["bt_seek.worlds"]["sim"] == "bt_seek_sim.world:SimWorld"
    assert {"light", "heat", "ble_rssi", "ble_rate"} <= set(groups["bt_seek.sensors"])
    assert {"Run", "Tumble", "AvoidObstacle", "SourceDeclared", "TakeOff", "Land", "Settle", "ObstacleNear",
            "SignalAbove", "SignalImproved"} <= set(groups["bt_seek.behaviours"])


def test_no_sleep_or_wall_clock_outside_the_wall_clock():
    for path in list(CORE.rglob("*.py")) + list(PLUGINS.rglob("*.py")):
        text = path.read_text()
        for pattern in (r"time\.sleep\(", r"time\.time\(", r"time\.monotonic\(", r"datetime\.now\("):
            for m in re.finditer(pattern, text):
                line = text[: m.start()].count("\n") + 1
                allowed = path.name == "clock.py"
                assert allowed, f"{path}:{line} reads the wall clock or sleeps"


def test_the_parameter_reference_is_up_to_date():
    from bt_seek.docgen import reference

    committed = (ROOT / "docs" / "reference.md").read_text()
    assert committed == reference(), "run: python -m bt_seek.docgen > docs/reference.md"


# -- a command imports what it uses --------------------------------------------------------------------

_HEAVY = ("numpy", "py_trees", "pymunk", "rerun", "matplotlib", "defusedxml", "cflib", "scipy")

_IMPORTED = """
import sys
from bt_seek.cli import main
try:
    main(sys.argv[1:])
except SystemExit:
    pass
print(" ".join(m for m in {heavy!r} if m in sys.modules))
"""


def _heavy_imports(*args: str) -> set[str]:
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-c", _IMPORTED.format(heavy=_HEAVY), *args], capture_output=True,
                          text=True, cwd=ROOT, timeout=300)
    assert done.returncode == 0, done.stderr
    return set(done.stdout.split("\n")[-2].split())


def test_help_imports_no_numerical_or_plotting_library():
    assert _heavy_imports("--help") == set()


def test_a_yaml_run_without_a_record_imports_no_xml_parser_recorder_or_plotter(tmp_path):
    used = _heavy_imports("run", str(ROOT / "trees" / "heat.yaml"), "--no-record", "-q", "--set", "run.max_time=2")
    assert {"numpy", "py_trees", "pymunk"} <= used  # the simulation's own
    assert not used & {"defusedxml", "rerun", "matplotlib", "cflib"}, used


def test_the_package_root_loads_its_names_on_first_use():
    import bt_seek

    assert set(bt_seek.__all__) <= set(dir(bt_seek))
    for name in bt_seek.__all__:
        assert getattr(bt_seek, name) is not None
    try:
        bt_seek.NoSuchName  # noqa: B018
    except AttributeError as exc:
        assert "NoSuchName" in str(exc)
    else:
        raise AssertionError("an unknown name must be an AttributeError")
