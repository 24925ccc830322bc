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
    from bt_seek.tree.docgen import reference

    committed = (ROOT / "docs" / "reference.md").read_text()
    assert committed == reference(), "run: python -m bt_seek.tree.docgen > docs/reference.md"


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


# -- one home per concept: layers, cycles, private names, the linter ---------------------------------

#: The core's layers, lowest first: the foundation's modules at the package root, then one subpackage a layer. A
#: module imports only from its own layer or the ones below: the engines (batch, C) know nothing of the reference
#: runner, which ticks a tree on them (``--engine c``) and counts decisions with the compiler's rule; the outcome
#: rules and the file writing they share are in the foundation. ``bt_seek/__init__`` is the facade: it names every
#: layer's public names and imports them lazily.
LAYERS: dict[str, tuple[str, ...]] = {
    "foundation": ("errors", "params", "clock", "rng", "section", "yamlfile", "filters", "metrics", "library",
                   "blackboard", "moved", "outcomes", "files", "radio"),
    "contracts": ("contracts",),
    "tree": ("tree",),
    "engines": ("engines",),
    "run": ("run",),
    "sweep": ("sweep",),
    "cli": ("cli", "__main__"),
}


def _layer_of(module: str) -> int | None:
    """The layer of a core module (``run.runner``: its subpackage's; ``errors``: the foundation's)."""
    for i, homes in enumerate(LAYERS.values()):
        if module in homes or module.split(".")[0] in homes:
            return i
    return None


def _core_modules() -> dict[str, object]:
    out = {}
    for path in CORE.rglob("*.py"):
        rel = path.relative_to(CORE).with_suffix("")
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        out[".".join(parts)] = path
    return out


def _core_imports(name: str, path) -> set[tuple[str, tuple[str, ...]]]:
    """(module imported, names taken) for every import of a core module in ``path``, function-level ones included."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = [p for p in package.split(".") if p]
                base = base[:len(base) - (node.level - 1)] if node.level > 1 else base
                module = ".".join(base + ([node.module] if node.module else []))
            elif node.module and node.module.startswith("bt_seek"):
                module = node.module[len("bt_seek."):] if node.module != "bt_seek" else ""
            else:
                continue
            found.add((module, tuple(a.name for a in node.names)))
        elif isinstance(node, ast.Import):
            found |= {(a.name[len("bt_seek."):], ()) for a in node.names if a.name.startswith("bt_seek.")}
    return found


def _graph() -> dict[str, set[str]]:
    mods = _core_modules()
    graph = {}
    for name, path in mods.items():
        deps = set()
        for module, names in _core_imports(name, path):
            for candidate in [module, *(f"{module}.{n}" if module else n for n in names)]:
                if candidate in mods and candidate != name:
                    deps.add(candidate)
        graph[name] = deps
    return graph


def test_every_core_module_has_a_layer_and_imports_only_downwards():
    graph = _graph()
    names = list(LAYERS)
    unplaced = sorted(m for m in graph if m and _layer_of(m) is None)
    assert not unplaced, f"give these modules a layer in LAYERS (or move them into a layer's subpackage): {unplaced}"
    for module, deps in graph.items():
        if not module:
            continue  # the facade
        for dep in deps - {""}:
            assert _layer_of(dep) <= _layer_of(module), (
                f"bt_seek.{module} ({names[_layer_of(module)]}) imports bt_seek.{dep} ({names[_layer_of(dep)]}), "
                "a higher layer")


def test_the_folders_show_the_layers():
    """Every subpackage of the core is a layer's, and the package root holds only the foundation."""
    packages = {p.parent.name for p in CORE.glob("*/__init__.py")}
    placed = {home for homes in LAYERS.values() for home in homes}
    assert packages <= placed, packages - placed
    roots = {p.stem for p in CORE.glob("*.py")} - {"__init__", "__main__"}
    assert roots == set(LAYERS["foundation"]), roots ^ set(LAYERS["foundation"])


def test_no_import_cycle_in_the_core_function_level_imports_included():
    graph = _graph()
    state: dict[str, int] = {}

    def visit(m, path):
        state[m] = 1
        for d in sorted(graph.get(m, ())):
            if d == "":
                continue
            assert state.get(d) != 1, "import cycle: " + " -> ".join(path + [d])
            if d not in state:
                visit(d, path + [d])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])


def test_no_core_module_imports_another_modules_private_names():
    for name, path in _core_modules().items():
        for module, names in _core_imports(name, path):
            private = [n for n in names if n.startswith("_") and not (n.startswith("__") and n.endswith("__"))]
            assert not private, f"bt_seek.{name} imports {private} from bt_seek.{module}: make it public or move it"


def test_the_code_passes_the_linter_configured_in_pyproject():
    import subprocess
    import sys

    done = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", "--output-format", "concise", str(ROOT)],
                          capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr


def test_every_control_node_has_every_form_in_its_entry():
    """One entry per control node: its tags read back to it, its C form is in the runtime, its name map is derived."""
    from bt_seek.tree.btcpp import BTCPP_READS, write_tag
    from bt_seek.tree.nodes import BY_CLASS, CONTROL_NODES

    for node in CONTROL_NODES.values():
        assert BY_CLASS[node.built] is node
        for tag in node.btcpp.tags:
            assert BTCPP_READS[tag][0] == node.type
        settings = {p.name: 1.0 if p.default is None else p.default for p in node.params}
        tag = write_tag(node, settings, {})
        assert tag in node.btcpp.tags, node.type
        # the C form: a kind the runtime declares and its iterative tick handles, for every compiled kind
        assert (node.compiled is None) == (node.c is None), node.type
        if node.c is not None:
            runtime = (ROOT / "bt_seek" / "engines" / "c" / "runtime")
            kind = node.c.upper().replace("BT_SEEK_", "BT_KIND_", 1)
            assert re.search(rf"#define {kind} \d+\n", (runtime / "bt_seek.h").read_text()), node.type
            assert f"case {kind}:" in (runtime / "bt_seek_runtime.c").read_text() \
                or f"/* {kind} */" in (runtime / "bt_seek_runtime.c").read_text(), node.type


def test_every_built_in_behaviour_has_a_c_form_named_or_derived_but_the_baselines():
    """The swarm's too: a behaviour reads the team with self.heard and self.heard_age, which derive."""
    from bt_seek import CForm
    from bt_seek.contracts.registry import registry
    from bt_seek.engines.c.derive import c_form_of

    reg = registry()
    for name in reg.names("behaviour"):
        cls = reg.load("behaviour", name)
        if cls.__module__.startswith("bt_seek_behaviours.baselines"):
            assert cls.c_form is None  # ground truth: never on a drone
            continue
        if cls.__module__.startswith("bt_seek_behaviours"):
            form = c_form_of(cls(name="x", **{p.name: 1.0 for p in cls.params if p.required}), "x")
            assert isinstance(form, CForm) and form.name == name, name


def test_bt_seek_0_1_module_paths_still_import_with_a_deprecation_warning():
    import importlib
    import sys
    import warnings

    import bt_seek
    from bt_seek.moved import MOVED

    for old, new in MOVED.items():
        sys.modules.pop(old, None)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            module = importlib.import_module(old)
        assert any(issubclass(c.category, DeprecationWarning) and new in str(c.message) for c in caught), old
        real = importlib.import_module(new)
        for name in [n for n in vars(real) if not n.startswith("_")][:8]:
            assert getattr(module, name) is getattr(real, name), f"{old}.{name}"
    from bt_seek.world_checker import world_factory  # a plugin generated by bt-seek 0.1 imports it from here

    assert world_factory is bt_seek.world_factory
    import bt_seek.runner  # noqa: F401 - a real module of the new layout is never shadowed

    assert importlib.import_module("bt_seek.run.runner").__name__ == "bt_seek.run.runner"


def test_the_built_in_behaviours_perceive_through_the_blackboard_and_act_through_the_command_path():
    """What a behaviour knows comes from perception and what it does goes through self.command, so the
    same tree runs where there is no world object; only the oracle baseline reads ground truth."""
    for path in sorted((PLUGINS / "bt_seek_behaviours").glob("*.py")):
        for n, line in enumerate(path.read_text().splitlines(), 1):
            for use in re.findall(r"self\.world\.(\w+)", line):
                assert use == "ground_truth", f"{path.name}:{n}: self.world.{use} (read the blackboard, or use self.command)"
