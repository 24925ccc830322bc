"""Tree files: reading them, applying command-line overrides, building the tree.

A tree file (YAML) holds everything a run needs besides the seed: the
behaviour tree, the parameters its behaviours share (the paper's Table I),
the sensor, the world and the scenario. See ``docs/tree-files.md``.
"""

from __future__ import annotations

import dataclasses

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..section import FROM_CLI, Section, to_section
from ..errors import BtSeekError, Diagnostics
from ..params import Param
from ..contracts.registry import Registry
from ..yamlfile import load_value, load_yaml, read_text

TOP_KEYS = ("version", "name", "description", "sensor", "world", "scenario", "run", "parameters", "tree",
            "subtrees")
FORMAT_VERSION = 1

#: Options of the ``run:`` section.
RUN_PARAMS: tuple[Param, ...] = (
    Param("tick_hz", float, 10.0, unit="Hz", min=0.1, max=1000.0, description="how often the tree is ticked"),
    Param("max_time", float, 600.0, unit="s", min=0.0, max=86_400.0,
          description="the run ends after this much (simulated) time; at most a day"),
    Param("seed", int, 0, min=0, max=2**63 - 1, description="seed of every random stream in the run"),
    Param("land_velocity", float, 0.3, unit="m/s", min=0.05, max=2.0,
          description="descent speed when the tree's root ends the mission (SUCCESS or FAILURE) in the air"),
)
#: Parameters the core itself reads from ``parameters:`` (besides the behaviours').
CORE_PARAMS: tuple[Param, ...] = (
    Param("window", int, 10, unit="samples", min=1, max=100_000,
          description="moving-average window of the signal filter (the paper: 10 light, 30 heat)"),
)


@dataclass
class PluginChoice:
    """A plugin named in a tree file, with its options section.

    Attributes:
        name: the plugin's registered name ('' when the section is missing).
        options: the rest of its section, checked by the plugin's declared params.
        line, col: where the name is in the file.
    """

    name: str
    options: Section
    line: int | None
    col: int | None = None


@dataclass
class TreeFile:
    """A tree file read and checked section by section, with the command line's overrides applied.

    Attributes:
        path: the file; name, description: from the file (name defaults to the file's stem).
        sensor, world: the plugins it names, with their option sections.
        scenario: the ``scenario:`` section (the world checks it).
        run: the checked ``run:`` settings (tick_hz, max_time, seed, land_velocity).
        parameters: the shared ``parameters:`` section.
        tree: the ``tree:`` section, its SubTrees expanded, built by :func:`bt_seek.tree.builder.build_tree`.
        tree_line: its line.
        overrides: plain ``--set key=value`` overrides, for the builder.
        referenced: parameters read through ``{key}`` references (:mod:`bt_seek.tree.subtrees`).
        diagnostics: where problems found while reading and building go.
    """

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
    referenced: set[str] = field(default_factory=set)
    diagnostics: Diagnostics = field(default_factory=Diagnostics)


def looks_like_xml(path: str | Path, text: str) -> bool:
    """Whether a tree file is XML: by its suffix, or a leading ``<``."""
    return str(path).lower().endswith(".xml") or text.lstrip().startswith("<")


def read_document(path: str | Path, registry: Registry | None = None,
                  diagnostics: Diagnostics | None = None) -> Any:
    """A tree file's document: YAML, or BehaviorTree.CPP XML (by suffix or a leading '<')."""
    from ..contracts.registry import registry as default_registry

    text = read_text(path)
    if looks_like_xml(path, text):
        from .xmlfile import read_xml_document  # defusedxml and the SAX machinery: only for XML

        return read_xml_document(path, registry or default_registry(), diagnostics)
    return load_yaml(text, str(path))


def parse_override(text: str) -> tuple[str, Any]:
    """``key=value`` from ``--set``; the value is read as YAML (``0.15``, ``true``, ``[1, 2]``)."""
    if "=" not in text:
        raise BtSeekError(f"--set {text!r}: expected key=value")
    key, raw = text.split("=", 1)
    key = key.strip()
    if not key:
        raise BtSeekError(f"--set {text!r}: the key is empty")
    value = load_value(raw, f"--set {key}")
    quoted = raw.strip()[:1] in ("'", '"')  # a quoted value is text, as YAML says: --log inf is the folder "inf"
    if isinstance(value, str) and not quoted:  # YAML 1.1 reads 1e6 as text; a person means the number
        try:
            value = int(value) if value.strip().lstrip("+-").isdigit() else float(value)
        except ValueError:
            pass
    return key, value


def read_params_file(path: str | Path) -> list[str]:
    """A ``--params FILE``: a YAML mapping of ``key: value`` overrides, as ``--set key=value`` strings.

    Keys are what ``--set`` takes (a parameter, or a dotted ``scenario.``/``sensor.``/``world.``/``run.``
    key); values are plain YAML. The file's own lines are kept for its errors."""
    import json

    doc = load_yaml(read_text(path), str(path))
    if not isinstance(doc, Section):
        raise BtSeekError("a parameters file is a mapping of key: value (what --set takes)", file=str(path), line=1)
    out = []
    for key in doc:
        value = doc[key]
        plain = value.to_plain() if isinstance(value, Section) else value
        if isinstance(plain, list):
            plain = [v.to_plain() if isinstance(v, Section) else v for v in plain]
        out.append(f"{key}={json.dumps(plain)}")
    return out


def load_tree_file(
    path: str | Path,
    *,
    overrides: list[str] | None = None,
    world: str | None = None,
    seed: int | None = None,
    diagnostics: Diagnostics | None = None,
    scenario: str | Path | None = None,
) -> TreeFile:
    """Read and check a tree file's sections and apply the command-line overrides.

    Problems go to ``diagnostics`` (by default one that raises the first). A collecting one
    (``bt-seek validate``) gets a missing ``sensor:`` or ``world:`` section and every problem in the
    tree too; a file that cannot be read as a tree file at all still raises.
    """
    file = str(path)
    diagnostics = diagnostics if diagnostics is not None else Diagnostics()
    doc = read_document(path, diagnostics=diagnostics)
    if not isinstance(doc, Section):
        raise BtSeekError("a tree file is a mapping with keys " + ", ".join(TOP_KEYS), file=file, line=1)
    _unknown_keys(doc, TOP_KEYS, diagnostics)  # each one; validate goes on past them
    version = doc.get("version", FORMAT_VERSION)
    if version != FORMAT_VERSION:
        raise doc.error(f"unsupported format version {version!r}", "version", choices=[str(FORMAT_VERSION)],
                        wrong=str(version))
    for key in ("sensor", "world", "tree"):
        if key not in doc:
            if key == "tree":
                raise doc.error(f"missing '{key}:' section")
            diagnostics.report(doc.error(f"missing '{key}:' section (in XML: <BtSeekConfig><{key} type=.../>)"))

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
    from ..contracts.registry import registry
    from .subtrees import expand_subtrees

    tree, referenced = expand_subtrees(doc, registry(), plain, diagnostics)

    run = _read_run(doc.sub("run"), diagnostics)
    if seed is not None:
        run["seed"] = RUN_PARAMS[2].coerce(seed, "--seed")

    name = doc.get("name", Path(file).stem)
    if not isinstance(name, str):
        raise doc.error("'name' must be text", "name")
    return TreeFile(
        path=file,
        name=name,
        description=str(doc.get("description", "")),
        sensor=_referencing(_choice(doc, "sensor"), doc, plain, referenced, diagnostics) if "sensor" in doc
        else PluginChoice("", Section(), None),
        world=_referencing(_choice(doc, "world"), doc, plain, referenced, diagnostics) if "world" in doc
        else PluginChoice("", Section(), None),
        scenario=doc.sub("scenario"),
        run=run,
        parameters=doc.sub("parameters"),
        tree=tree,
        tree_line=doc.line_of("tree"),
        overrides=plain,
        referenced=referenced,
        diagnostics=diagnostics,
    )


def _unknown_keys(section: Section, allowed: Any, diagnostics: Diagnostics) -> None:
    """Report every key of ``section`` that is not in ``allowed`` (the first raises unless collecting)."""
    allowed = list(allowed)
    for key in section:
        if key not in allowed:
            diagnostics.report(section.error(f"unknown key '{section.path(key)}'", key, choices=allowed,
                                             wrong=str(key)))


#: The most ticks one run may take (``max_time`` x ``tick_hz``): what its record grows to is bounded by it
#: (about 100 bytes of trajectory a tick, and its recording), whatever the world's battery allows.
MAX_TICKS = 2_000_000


def _read_run(section: Section, diagnostics: Diagnostics) -> dict[str, Any]:
    """The ``run:`` settings; when collecting, each bad one is reported and its default used."""
    if not diagnostics.collect:
        run = section.read(RUN_PARAMS)
    else:
        _unknown_keys(section, [p.name for p in RUN_PARAMS], diagnostics)
        run = {}
        for param in RUN_PARAMS:
            try:
                run[param.name] = section.value(param)
            except BtSeekError as exc:
                diagnostics.report(exc)
                run[param.name] = param.default
    ticks = run["max_time"] * run["tick_hz"]
    if ticks > MAX_TICKS:
        diagnostics.report(section.error(
            f"run.max_time {run['max_time']:g} s at run.tick_hz {run['tick_hz']:g} is {ticks:.0f} ticks; a run takes at "
            f"most {MAX_TICKS} (docs/limits.md): shorten max_time or tick less often", "max_time"))
    return run


SCENARIO_FILE_KEYS = ("description", "scenario", "sensor", "world", "run")


def scenario_dirs(tree: Path) -> list[Path]:
    """Where ``--scenario NAME`` looks: ./scenarios, then scenarios/ beside the tree's folder, then the
    built-in scenarios (:mod:`bt_seek.library`)."""
    from ..library import SCENARIOS

    return [Path("scenarios"), tree.resolve().parent.parent / "scenarios", SCENARIOS]


def resolve_scenario(name: str | Path, tree: Path) -> Path:
    """The scenario file ``--scenario`` names: a path, or a name in :func:`scenario_dirs`."""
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
    for key in ("sensor", "world", "run"):  # merged over the tree's: a plume scenario's wind is the gas sensor's
        extra = sdoc.sub(key)
        if not extra:
            continue
        base = data.get(key)
        if isinstance(base, str):
            base = Section({"type": base}, file=str(path), where=key)
        extra = _into_parameters(data, base, extra, path)
        merged = dict(base or {})
        merged.update(extra)
        klines = dict(getattr(base, "key_lines", {}) or {})
        klines.update(extra.key_lines)
        kfiles = dict(getattr(base, "key_files", {}) or {})
        own = getattr(base, "file", None) or str(path)  # the tree file's keys keep the tree file's name
        kfiles.update({k: str(path) for k in extra})
        data[key] = Section(merged, file=own, line=extra.line, key_lines=klines, where=key, key_files=kfiles)


def _into_parameters(data: dict[str, Any], base: Any, extra: Section, path: Path) -> Section:
    """A scenario file's sensor or world options, less those the tree reads from a parameter (``wind_dir:
    "{wind_dir}"``): those set the parameter instead, so that the sensor and the behaviours sharing it stay one
    value (the scenario's wind turns the tree's casts with it). The rest, to be merged over the tree's options."""
    from .subtrees import reference

    keep: dict[str, Any] = {}
    params = data.get("parameters")
    for k, v in extra.items():
        ref = reference(base.get(k)) if isinstance(base, Section) else None
        if ref is None or not isinstance(params, Section):
            keep[k] = v
            continue
        values = dict(params)
        values[ref] = v
        params = Section(values, file=params.file, line=params.line,
                         key_lines={**params.key_lines, ref: extra.line_of(k)}, where=params.where,
                         key_files={**params.key_files, ref: str(path)})
    if params is not None:
        data["parameters"] = params
    return Section(keep, file=extra.file, line=extra.line, key_lines={k: extra.line_of(k) for k in keep},
                   where=extra.where, key_files={k: f for k, f in extra.key_files.items() if k in keep})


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
    return Section(data, file=file, line=node.line, key_lines=lines, where=node.where,
                   key_files={k: f for k, f in node.key_files.items() if k != keys[0] or len(keys) > 1})


def _referencing(choice: PluginChoice, doc: Section, plain: dict[str, Any], referenced: set[str],
                 diagnostics: Diagnostics) -> PluginChoice:
    """``choice`` with each option written ``"{key}"`` replaced by the parameter ``key`` (``--set key=`` first,
    then the ``parameters:`` block), so a setting a sensor and a behaviour share (``wind_dir``) is written once.
    A reference to a parameter the file does not set is reported at its line."""
    from .subtrees import reference

    options = choice.options
    params = doc.sub("parameters")
    values = dict(options.items())
    for key, raw in options.items():
        ref = reference(raw)
        if ref is None:
            continue
        if ref in plain:
            values[key] = plain[ref]
        elif ref in params:
            values[key] = params[ref]
        else:
            diagnostics.report(options.error(f"{options.where} option '{key}' reads parameter '{ref}', which neither "
                                             "the parameters block nor --set gives", key, choices=list(params),
                                             wrong=ref))
            values.pop(key)  # the option's default, so that the one problem is reported once
            continue
        referenced.add(ref)
    if values == dict(options.items()):
        return choice
    return dataclasses.replace(choice, options=Section(values, file=options.file, line=options.line,
                                                       key_lines=options.key_lines, where=options.where,
                                                       key_files=options.key_files))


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
                          key_lines=value.key_lines, where=key,
                          key_files=value.key_files)  # a scenario file's keys keep its name
        return PluginChoice(kind, options, value.line_of("type"), value.col_of("type"))
    raise doc.error(f"'{key}' must be a plugin name or a mapping with 'type'", key)
