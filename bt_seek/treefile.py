"""Tree files: reading them, applying command-line overrides, building the tree.

A tree file (YAML) holds everything a run needs besides the seed: the
behaviour tree, the parameters its behaviours share (the paper's Table I),
the sensor, the world and the scenario. See ``docs/tree-files.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import py_trees
import yaml

from .config import FROM_CLI, Section, to_section
from .errors import BtSeekError
from .nodes import ALIASES, CONTROL_NODES
from .params import Param
from .registry import Registry
from .yamlfile import LocatedList, load_yaml, read_text

TOP_KEYS = ("version", "name", "description", "sensor", "world", "scenario", "run", "parameters", "tree")
FORMAT_VERSION = 1

#: Options of the ``run:`` section.
RUN_PARAMS: tuple[Param, ...] = (
    Param("tick_hz", float, 10.0, unit="Hz", min=0.1, max=1000.0, description="how often the tree is ticked"),
    Param("max_time", float, 600.0, unit="s", min=0.0, description="the run ends after this much (simulated) time"),
    Param("seed", int, 0, min=0, max=2**63 - 1, description="seed of every random stream in the run"),
)
#: Parameters the core itself reads from ``parameters:`` (besides the behaviours').
CORE_PARAMS: tuple[Param, ...] = (
    Param("window", int, 10, unit="samples", min=1, max=100_000,
          description="moving-average window of the signal filter (the paper: 10 light, 30 heat)"),
)


@dataclass
class PluginChoice:
    """A plugin named in a tree file, with its options section."""

    name: str
    options: Section
    line: int | None
    col: int | None = None


@dataclass
class TreeFile:
    path: str
    name: str
    description: str
    sensor: PluginChoice
    world: PluginChoice
    scenario: Section
    run: dict[str, Any]
    parameters: Section
    tree: Any
    tree_line: int | None
    overrides: dict[str, Any] = field(default_factory=dict)
    referenced: set[str] = field(default_factory=set)  # parameters used through XML {key} references
    problems: list[BtSeekError] = field(default_factory=list)  # found while reading the file


def read_document(path: str | Path, registry: Registry | None = None) -> Any:
    """A tree file's document: YAML, or BehaviorTree.CPP XML (by suffix or a leading '<')."""
    from .registry import registry as default_registry
    from .xmlfile import looks_like_xml, read_xml_document

    text = read_text(path)
    if looks_like_xml(path, text):
        return read_xml_document(path, registry or default_registry())
    return load_yaml(text, str(path))


def parse_override(text: str) -> tuple[str, Any]:
    """``key=value`` from ``--set``; the value is read as YAML (``0.15``, ``true``, ``[1, 2]``)."""
    if "=" not in text:
        raise BtSeekError(f"--set {text!r}: expected key=value")
    key, raw = text.split("=", 1)
    key = key.strip()
    if not key:
        raise BtSeekError(f"--set {text!r}: the key is empty")
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError:
        value = raw
    if isinstance(value, str):  # YAML 1.1 reads 1e6 as text; a person means the number
        try:
            value = int(value) if value.strip().lstrip("+-").isdigit() else float(value)
        except ValueError:
            pass
    return key, value


def load_tree_file(
    path: str | Path,
    *,
    overrides: list[str] | None = None,
    world: str | None = None,
    seed: int | None = None,
    missing: list[BtSeekError] | None = None,
    scenario: str | Path | None = None,
) -> TreeFile:
    """Read and check a tree file's sections and apply the command-line overrides.

    A missing ``sensor:`` or ``world:`` section is an error, unless ``missing`` is given: then it is
    appended there and the file is read on (``bt-seek validate`` reports it with everything else).
    """
    file = str(path)
    doc = read_document(path)
    referenced = set(getattr(doc, "referenced_parameters", ()))
    problems = list(getattr(doc, "problems", ()))
    if not isinstance(doc, Section):
        raise BtSeekError("a tree file is a mapping with keys " + ", ".join(TOP_KEYS), file=file, line=1)
    doc.check_keys(TOP_KEYS)
    version = doc.get("version", FORMAT_VERSION)
    if version != FORMAT_VERSION:
        raise doc.error(f"unsupported format version {version!r}", "version", choices=[str(FORMAT_VERSION)],
                        wrong=str(version))
    for key in ("sensor", "world", "tree"):
        if key not in doc:
            if missing is None or key == "tree":
                raise doc.error(f"missing '{key}:' section")
            missing.append(doc.error(f"missing '{key}:' section (in XML: <{'BtSeekConfig'}><{key} type=.../>)"))

    data = {k: doc[k] for k in doc}
    lines = dict(doc.key_lines)
    if scenario is not None:  # a scenario file replaces the tree file's scenario before any --set
        _apply_scenario_file(data, lines, resolve_scenario(scenario, Path(file)))
    if world is not None:
        data["world"] = world  # another world's options do not carry over; --set world.* below still applies
    plain: dict[str, Any] = {}
    for item in overrides or []:
        key, value = parse_override(item)
        head, _, rest = key.partition(".")
        if rest and head in ("scenario", "sensor", "world", "run"):
            data[head] = _set_path(data.get(head), head, rest.split("."), value, file, doc.line_of(head))
        elif rest:
            raise BtSeekError(f"--set {key}: dotted keys start with scenario., sensor., world. or run.",
                              choices=["scenario", "sensor", "world", "run"], wrong=head)
        else:
            plain[key] = value
    doc = Section(data, file=file, line=doc.line, key_lines=lines)

    run_section = doc.sub("run")
    run = run_section.read(RUN_PARAMS)
    if seed is not None:
        run["seed"] = RUN_PARAMS[2].coerce(seed, "--seed")

    name = doc.get("name", Path(file).stem)
    if not isinstance(name, str):
        raise doc.error("'name' must be text", "name")
    return TreeFile(
        path=file,
        name=name,
        description=str(doc.get("description", "")),
        sensor=_choice(doc, "sensor") if "sensor" in doc else PluginChoice("", Section(), None),
        world=_choice(doc, "world") if "world" in doc else PluginChoice("", Section(), None),
        scenario=doc.sub("scenario"),
        run=run,
        parameters=doc.sub("parameters"),
        tree=doc["tree"],
        tree_line=doc.line_of("tree"),
        overrides=plain,
        referenced=referenced,
        problems=problems,
    )


SCENARIO_FILE_KEYS = ("description", "scenario", "world", "run")


def scenario_dirs(tree: Path) -> list[Path]:
    """Where ``--scenario NAME`` looks: ./scenarios, then scenarios/ beside the tree's folder."""
    return [Path("scenarios"), tree.resolve().parent.parent / "scenarios"]


def resolve_scenario(name: str | Path, tree: Path) -> Path:
    p = Path(name)
    if p.suffix in (".yaml", ".yml") and p.is_file():
        return p
    found: dict[str, Path] = {}
    for d in scenario_dirs(tree):
        if d.is_dir():
            for f in sorted(d.glob("*.yaml")):
                found.setdefault(f.stem, f)
    if str(name) in found:
        return found[str(name)]
    raise BtSeekError(f"unknown scenario '{name}'", choices=found, wrong=str(name))


def _apply_scenario_file(data: dict[str, Any], lines: dict[str, int], path: Path) -> None:
    sdoc = load_yaml(read_text(path), str(path))
    if not isinstance(sdoc, Section) or "scenario" not in sdoc:
        raise BtSeekError("a scenario file is a mapping with a 'scenario:' section", file=str(path), line=1)
    sdoc.check_keys(SCENARIO_FILE_KEYS)
    data["scenario"] = sdoc.sub("scenario")
    lines["scenario"] = sdoc.line_of("scenario") or 1
    for key in ("world", "run"):
        extra = sdoc.sub(key)
        if not extra:
            continue
        base = data.get(key)
        if isinstance(base, str):
            base = Section({"type": base}, file=str(path), where=key)
        merged = dict(base or {})
        merged.update(extra)
        klines = dict(getattr(base, "key_lines", {}) or {})
        klines.update(extra.key_lines)
        data[key] = Section(merged, file=str(path), line=extra.line, key_lines=klines, where=key)


def _set_path(node: Any, head: str, keys: list[str], value: Any, file: str, line: int | None) -> Section:
    if isinstance(node, str) and head in ("sensor", "world"):
        node = Section({"type": node}, file=file, line=line, where=head)
    if node is None:
        node = Section(file=file, line=line, where=head)
    if not isinstance(node, Section):
        raise BtSeekError(f"--set {head}.{'.'.join(keys)}: '{head}' is not a mapping", file=file, line=line)
    data = dict(node)
    lines = dict(node.key_lines)
    if len(keys) == 1:
        data[keys[0]] = to_section(value, "--set", FROM_CLI, node.path(keys[0]))
        lines[keys[0]] = FROM_CLI
    else:
        data[keys[0]] = _set_path(data.get(keys[0]), node.path(keys[0]), keys[1:], value, file, node.line_of(keys[0]))
    return Section(data, file=file, line=node.line, key_lines=lines, where=node.where)


def _choice(doc: Section, key: str) -> PluginChoice:
    value = doc[key]
    line = doc.line_of(key)
    if isinstance(value, str):
        return PluginChoice(value, Section(file=doc.file, line=line, where=key), line, doc.col_of(key))
    if isinstance(value, Section):
        kind = value.get("type")
        if not isinstance(kind, str):
            raise value.error(f"'{key}' needs 'type: <name>' (or just '{key}: <name>')", "type")
        options = Section({k: v for k, v in value.items() if k != "type"}, file=doc.file, line=value.line,
                          key_lines=value.key_lines, where=key)
        return PluginChoice(kind, options, value.line_of("type"), value.col_of("type"))
    raise doc.error(f"'{key}' must be a plugin name or a mapping with 'type'", key)


# -- building the py_trees tree ------------------------------------------------

@dataclass
class BuiltTree:
    """A py_trees tree built from a tree file, with what the build resolved."""

    root: py_trees.behaviour.Behaviour
    core: dict[str, Any]  # values of CORE_PARAMS
    node_lines: dict[str, int | None]  # node name -> line in the file


class _TreeBuilder:
    def __init__(self, tf: TreeFile, registry: Registry, errors: list[BtSeekError] | None = None) -> None:
        self.tf = tf
        self.registry = registry
        self.errors = errors  # collect every problem instead of stopping at the first
        self.file = tf.path
        self.used: set[str] = set()
        self.names: dict[str, int | None] = {}
        self.counts: dict[str, int] = {}
        self.behaviour_params: dict[str, Param] = {p.name: p for p in CORE_PARAMS}

    def shared(self, param: Param) -> tuple[bool, Any]:
        """A value for ``param`` from --set or the parameters block, if either has one."""
        if param.name in self.tf.overrides:
            self.used.add(param.name)
            try:
                return True, param.coerce(self.tf.overrides[param.name], f"--set {param.name}")
            except BtSeekError as exc:
                raise BtSeekError(exc.message) from None
        if param.name in self.tf.parameters:
            self.used.add(param.name)
            return True, self.tf.parameters.value(param)
        return False, None

    def report(self, exc: BtSeekError) -> None:
        if self.errors is None:
            raise exc
        self.errors.append(exc)

    def build(self) -> BuiltTree:
        for problem in self.tf.problems:
            self.report(problem)
        root = self.node(self.tf.tree, self.tf.tree_line, "tree", 0)
        core = {}
        for p in CORE_PARAMS:
            try:
                found, value = self.shared(p)
            except BtSeekError as exc:
                self.report(exc)
                found, value = False, None
            core[p.name] = value if found else p.default
        known = sorted(self.behaviour_params)
        for key in self.tf.parameters:
            if key not in self.used and key not in self.tf.referenced:
                self.report(self.tf.parameters.error(
                    f"parameter '{key}' is not taken by any node in this tree", key, choices=known, wrong=key))
        for key in self.tf.overrides:
            if key not in self.used:
                self.report(BtSeekError(f"--set {key}: no node in this tree takes a parameter '{key}' "
                                        "(dotted keys reach scenario., sensor., world., run.)",
                                        choices=known, wrong=key))
        return BuiltTree(root, core, self.names)

    def node(self, spec: Any, line: int | None, where: str, depth: int) -> py_trees.behaviour.Behaviour:
        try:
            return self._node(spec, line, where, depth)
        except BtSeekError as exc:
            self.report(exc)
            return py_trees.behaviours.Dummy(name=f"<invalid {where}>")

    def _node(self, spec: Any, line: int | None, where: str, depth: int,
              col: int | None = None) -> py_trees.behaviour.Behaviour:
        if isinstance(spec, str):
            kind, body = spec, Section(file=self.file, line=line, where=where, col=col)
        elif isinstance(spec, Section) and len(spec) == 1:
            kind = next(iter(spec))
            body = spec[kind]
            line, col = spec.line_of(kind), spec.col_of(kind)
            if body is None:
                body = Section(file=self.file, line=line, where=where, col=col)
            if not isinstance(body, Section):
                raise BtSeekError(f"the body of '{kind}' must be a mapping of its settings, not {body!r}",
                                  file=self.file, line=line, column=col)
        else:
            found = ", ".join(map(str, spec)) if isinstance(spec, Section) else repr(spec)
            raise BtSeekError(f"a node is a node type, or a mapping with one key, the node type (found: {found})",
                              file=self.file, line=getattr(spec, "line", line), column=getattr(spec, "col", col))
        loc = (line, col)
        kind = ALIASES.get(kind, kind)
        if kind in CONTROL_NODES:
            return self.control(kind, body, loc, depth)
        return self.leaf(kind, body, loc)

    def err(self, message: str, loc: tuple[int | None, int | None], **kwargs: Any) -> BtSeekError:
        return BtSeekError(message, file=self.file, line=loc[0], column=loc[1], **kwargs)

    def unique_name(self, body: Section, kind: str, line: int | None) -> str:
        name = body.get("name")
        if name is not None:
            if not isinstance(name, str) or not name:
                raise body.error("'name' must be non-empty text", "name")
            if name in self.names:
                raise body.error(f"duplicate node name '{name}' (first on line {self.names[name]})", "name")
        else:
            n = self.counts.get(kind, 0) + 1
            self.counts[kind] = n
            name = kind if n == 1 else f"{kind}#{n}"
            while name in self.names:
                n += 1
                name = f"{kind}#{n}"
            self.counts[kind] = n
        self.names[name] = line
        return name

    def _children(self, items: LocatedList, name: str, depth: int) -> list[py_trees.behaviour.Behaviour]:
        cols = getattr(items, "item_cols", [None] * len(items))
        out = []
        for i, c in enumerate(items):
            try:
                out.append(self._node(c, items.item_lines[i], f"{name}[{i}]", depth + 1, cols[i]))
            except BtSeekError as exc:
                self.report(exc)
                out.append(py_trees.behaviours.Dummy(name=f"<invalid {name}[{i}]>"))
        return out

    def control(self, kind: str, body: Section, loc: tuple[int | None, int | None],
                depth: int) -> py_trees.behaviour.Behaviour:
        spec = CONTROL_NODES[kind]
        structural = {"composite": ["children"], "decorator": ["child"]}.get(spec.kind, [])
        allowed = ["name", *structural] + [p.name for p in spec.params]
        body.check_keys(allowed)
        name = self.unique_name(body, kind, loc[0])
        values = {p.name: body.value(p) for p in spec.params}
        for p in spec.params:
            if values[p.name] is None and p.required:
                raise self.err(f"{kind} '{name}' needs '{p.name}'", loc)
        if spec.kind == "leaf":
            return spec.build(name=name, **values)
        if spec.kind == "composite":
            children_spec = body.get("children")
            if not isinstance(children_spec, LocatedList) or not children_spec:
                raise self.err(f"{kind} '{name}' needs 'children:', a list of nodes",
                               (body.line_of("children") or loc[0], body.col_of("children") or loc[1]))
            return spec.build(name=name, children=self._children(children_spec, name, depth), **values)
        child_spec = body.get("child")
        if child_spec is None:
            raise self.err(f"{kind} '{name}' needs 'child:', one node", loc)
        if isinstance(child_spec, LocatedList):
            raise self.err(f"{kind} '{name}' decorates one node: 'child:' must not be a list",
                           (body.line_of("child"), body.col_of("child")))
        child = self.node(child_spec, body.line_of("child"), f"{name}.child", depth + 1)
        return spec.build(name=name, child=child, **values)

    def leaf(self, kind: str, body: Section, loc: tuple[int | None, int | None]) -> py_trees.behaviour.Behaviour:
        try:
            cls = self.registry.load("behaviour", kind)
        except BtSeekError as exc:
            if exc.choices is not None:  # unknown: offer control nodes too
                error = self.err(f"unknown node type '{kind}'", loc,
                                 choices=list(exc.choices) + list(CONTROL_NODES) + list(ALIASES), wrong=kind)
                if self.errors is not None:  # validating: look inside it too
                    self.report(error)
                    nested = body.get("children")
                    if isinstance(nested, LocatedList):
                        self._children(nested, kind, 0)
                    elif body.get("child") is not None:
                        self.node(body["child"], body.line_of("child"), f"{kind}.child", 0)
                    return py_trees.behaviours.Dummy(name=f"<unknown {kind}>")
                raise error from None
            raise exc.located(self.file, *loc) from None
        params = {p.name: p for p in cls.params}
        self.behaviour_params.update(params)
        bad = False
        for key in body:
            if key != "name" and key not in params:
                self.report(body.error(f"{kind} has no parameter '{key}'", key, choices=["name", *params], wrong=key))
                bad = True
        name = self.unique_name(body, kind, loc[0])
        values: dict[str, Any] = {}
        for p in cls.params:
            try:
                found, value = self.shared(p)
                if p.name in self.tf.overrides:
                    values[p.name] = value
                elif p.name in body:
                    values[p.name] = body.value(p)
                elif found:
                    values[p.name] = value
                elif p.required:
                    raise self.err(f"{kind} '{name}' needs parameter '{p.name}' ({p.describe()}); set it on the "
                                   "node or in 'parameters:'", loc)
            except BtSeekError as exc:
                self.report(exc)
                bad = True
        if bad:
            return py_trees.behaviours.Dummy(name=f"<invalid {name}>")
        try:
            return cls(name=name, **values)
        except (TypeError, ValueError) as exc:
            raise self.err(f"{kind} '{name}': {exc}", loc) from None


def build_tree(tf: TreeFile, registry: Registry, errors: list[BtSeekError] | None = None) -> BuiltTree:
    """Build the py_trees tree of ``tf`` with behaviours from ``registry``.

    With ``errors`` given, every problem is appended to it and the build goes on (invalid nodes
    become placeholders), so that ``bt-seek validate`` can report them all at once.
    """
    return _TreeBuilder(tf, registry, errors).build()
