"""BehaviorTree.CPP v4 XML tree files, read into the same document a YAML tree file gives.

The XML is parsed with defusedxml (no DTD, no entities, no external references), with size,
depth and element-count bounds, and every element keeps its line and column. The
``<BehaviorTree>``s the main tree instantiates become the document's ``subtrees:`` and each
``<SubTree>`` a ``SubTree`` node with its ports (:mod:`bt_seek.tree.subtrees` expands them, for XML and
YAML alike), ``<include>`` files are read relative to the including file, and BT.CPP's node names are mapped
to bt-seek's (``ReactiveSequence`` is a ``Sequence`` without memory, and so on; see
docs/xml.md). The run configuration travels in a ``<BtSeekConfig>`` element, which
BehaviorTree.CPP ignores.
"""

from __future__ import annotations

import math
import xml.sax
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import defusedxml
import defusedxml.sax

from ..section import Section, to_section
from ..errors import BtSeekError, Diagnostics
from .btcpp import BTCPP_READS, PARAMS_WRAPPER, btcpp_port_problem, tree_id_problem
from .nodes import ALIASES, CONTROL_NODES
from ..params import Param
from ..contracts.registry import Registry
from .subtrees import reference
from ..yamlfile import MAX_BYTES, LocatedList, load_value, read_text

#: Elements nest at most this deep in one file.
MAX_DEPTH = 100
#: At most this many elements in one XML file, as parsed.
MAX_ELEMENTS = 50_000
#: Includes nest at most this deep.
MAX_INCLUDE_DEPTH = 16
#: At most this many files are read through <include> for one tree file (each is read once).
MAX_INCLUDE_FILES = 64
CONFIG_TAG = "BtSeekConfig"
CONFIG_SECTIONS = ("sensor", "world", "scenario", "run", "parameters")

@dataclass
class XElement:
    """An XML element with its line and column, as the safe reader keeps it."""
    tag: str
    attrs: dict[str, str]
    line: int
    col: int
    children: list[XElement] = field(default_factory=list)
    text: str = ""


class _Handler(xml.sax.handler.ContentHandler):
    def __init__(self, file: str) -> None:
        super().__init__()
        self.file = file
        self.stack: list[XElement] = []
        self.root: XElement | None = None
        self.count = 0
        self._locator: Any = None

    def setDocumentLocator(self, locator: Any) -> None:  # noqa: N802 - SAX API
        self._locator = locator

    def startElement(self, name: str, attrs: Any) -> None:  # noqa: N802 - SAX API
        line, col = self._locator.getLineNumber(), self._locator.getColumnNumber() + 1
        self.count += 1
        if self.count > MAX_ELEMENTS:
            raise BtSeekError(f"more than {MAX_ELEMENTS} XML elements; refusing", file=self.file, line=line, column=col)
        if len(self.stack) >= MAX_DEPTH:
            raise BtSeekError(f"nested more than {MAX_DEPTH} deep; refusing", file=self.file, line=line, column=col)
        el = XElement(name, {k: attrs[k] for k in attrs.getNames()}, line, col)
        if self.stack:
            self.stack[-1].children.append(el)
        else:
            self.root = el
        self.stack.append(el)

    def endElement(self, name: str) -> None:  # noqa: N802 - SAX API
        self.stack.pop()

    def characters(self, content: str) -> None:
        if self.stack:
            self.stack[-1].text += content


def parse_xml(text: str, file: str) -> XElement:
    """Parse XML safely into XElements with lines and columns."""
    handler = _Handler(file)
    try:
        defusedxml.sax.parseString(text.encode("utf-8"), handler, forbid_dtd=True, forbid_entities=True,
                                   forbid_external=True)
    except xml.sax.SAXParseException as exc:
        raise BtSeekError(f"invalid XML: {exc.getMessage()}", file=file, line=exc.getLineNumber(),
                          column=exc.getColumnNumber() + 1) from None
    except defusedxml.DTDForbidden:
        raise BtSeekError("XML with a DTD (<!DOCTYPE ...>) is refused: tree files need none, and DTDs carry "
                          "entity expansion and external references", file=file) from None
    except (defusedxml.EntitiesForbidden, defusedxml.ExternalReferenceForbidden) as exc:
        raise BtSeekError(f"XML entities and external references are refused ({type(exc).__name__})",
                          file=file) from None
    except RecursionError:
        raise BtSeekError("XML nested too deep; refusing", file=file) from None
    except LookupError as exc:  # <?xml ... encoding="ATF-8"?>
        raise BtSeekError(f"the XML declaration names an encoding Python does not know ({exc}); "
                          "tree files are UTF-8", file=file, line=1, choices=["UTF-8"]) from None
    if handler.root is None:
        raise BtSeekError("the XML has no root element", file=file, line=1)
    return handler.root


# -- XML -> document ------------------------------------------------------------------------------

def _flow(value: str, what: str, file: str, el: XElement) -> Any:
    """An attribute of the configuration, read as YAML (plain data only, bounded like a file)."""
    try:
        return load_value(value, what)
    except BtSeekError as exc:
        raise exc.located(file, el.line, el.col) from None


def _typed(raw: str, param: Param | None, where: str, el: XElement, file: str) -> Any:
    """An attribute string converted to its parameter's declared type (checks come later)."""
    if param is None:
        return raw
    text = raw.strip()
    try:
        if param.type is bool:
            if text.lower() in ("true", "1"):
                return True
            if text.lower() in ("false", "0"):
                return False
            raise ValueError
        if param.type is int:
            return int(text)
        if param.type is float:
            value = float(text)
            if not math.isfinite(value):
                raise ValueError
            return value
    except ValueError:
        kind = {bool: "true/false", int: "an integer", float: "a finite number"}[param.type]
        raise BtSeekError(f"'{where}' must be {kind}{f' ({param.unit})' if param.unit else ''}, not {raw!r}",
                          file=file, line=el.line, column=el.col) from None
    return raw


#: what a configuration file beside an XML tree may hold (the tree file's keys but the tree)
CONFIG_KEYS = ("version", "name", "description", *CONFIG_SECTIONS)


def config_file_beside(xml_path: Path) -> Path:
    """Where ``bt-seek export --config beside`` puts an XML tree's configuration: NAME.bt-seek.yaml."""
    return xml_path.with_name(xml_path.stem + ".bt-seek.yaml")


def parse_parameter_script(code: str, file: str, el: XElement) -> dict[str, Any]:
    """The assignments of an exported parameter Script (``a:=1; b:=2.5; c:=true; d:='text'``): the
    subset of BT.CPP's script language that :func:`bt_seek.tree.export.parameter_script` writes."""
    out: dict[str, Any] = {}
    for stmt in (s.strip() for s in code.split(";")):
        if not stmt:
            continue
        key, sep, literal = (part.strip() for part in stmt.partition(":="))
        if not sep or not key or btcpp_port_problem(key) is not None:
            raise BtSeekError(f"the parameter Script's statement {stmt!r} is not 'name:=value'", file=file,
                              line=el.line, column=el.col)
        if key in out:
            raise BtSeekError(f"the parameter Script sets '{key}' twice", file=file, line=el.line, column=el.col)
        if len(literal) >= 2 and literal[0] == literal[-1] == "'" and "'" not in literal[1:-1]:
            out[key] = literal[1:-1]
        elif literal in ("true", "false"):
            out[key] = literal == "true"
        else:
            try:
                out[key] = int(literal) if literal.lstrip("-").isdigit() else float(literal)
            except ValueError:
                raise BtSeekError(f"the parameter Script gives '{key}' the value {literal!r}: a number, true, false "
                                  "or 'text'", file=file, line=el.line, column=el.col) from None
            if isinstance(out[key], float) and not math.isfinite(out[key]):
                raise BtSeekError(f"the parameter Script gives '{key}' the value {literal!r}: not finite", file=file,
                                  line=el.line, column=el.col)
    return out


class _XmlReader:
    """Reads one XML tree file (and its includes) into the document a YAML tree file gives."""

    def __init__(self, path: Path, registry: Registry | None, diagnostics: Diagnostics) -> None:
        self.path = path
        self.file = str(path)
        self.registry = registry
        self.trees: dict[str, tuple[XElement, str]] = {}  # ID -> (element, file)
        self.parameters: dict[str, Any] = {}
        self.diag = diagnostics
        self.loaded: set[Path] = set()  # files already read (an include of one of them adds nothing)
        self.called: list[str] = []  # the BehaviorTree IDs some <SubTree> of the main tree reaches
        self.port_names: set[str] = set()  # every SubTree port given a value of its own (not {same name})

    # -- files and includes ---------------------------------------------------------------------
    def load(self, path: Path, chain: tuple[Path, ...]) -> XElement:
        resolved = path.resolve()
        if resolved in chain:
            cycle = " -> ".join(p.name for p in (*chain, resolved))
            raise BtSeekError(f"<include> cycle: {cycle}", file=str(path))
        if len(chain) > MAX_INCLUDE_DEPTH:
            raise BtSeekError(f"<include> nested more than {MAX_INCLUDE_DEPTH} deep", file=str(path))
        if len(self.loaded) >= MAX_INCLUDE_FILES:
            raise BtSeekError(f"more than {MAX_INCLUDE_FILES} files through <include>; refusing", file=str(path))
        self.loaded.add(resolved)
        root = parse_xml(read_text(path), str(path))
        if root.tag != "root":
            raise BtSeekError(f"the root element must be <root>, not <{root.tag}>", file=str(path), line=root.line,
                              column=root.col)
        fmt = root.attrs.get("BTCPP_format")
        if fmt is not None and fmt.strip() != "4":
            raise BtSeekError(f"BTCPP_format {fmt!r} is not supported", file=str(path), line=root.line,
                              column=root.col, choices=["4"], wrong=fmt)
        for el in root.children:
            if el.tag == "include":
                if "path" not in el.attrs:
                    raise BtSeekError("<include> needs a 'path'", file=str(path), line=el.line, column=el.col)
                if "ros_pkg" in el.attrs:
                    raise BtSeekError("<include ros_pkg=...> needs ROS; give a path relative to this file",
                                      file=str(path), line=el.line, column=el.col)
                target = (path.parent / el.attrs["path"])
                if not target.exists():
                    raise BtSeekError(f"<include> file not found: {el.attrs['path']}", file=str(path), line=el.line,
                                      column=el.col)
                again = target.resolve()
                if again not in self.loaded or again in (*chain, resolved):  # each file is read once (a cycle fails)
                    self.load(target, (*chain, resolved))
            elif el.tag == "BehaviorTree":
                tid = el.attrs.get("ID")
                if not tid:
                    raise BtSeekError("<BehaviorTree> needs an ID", file=str(path), line=el.line, column=el.col)
                self.check_tree_id(tid, path, el)
                if tid in self.trees:
                    raise BtSeekError(f"BehaviorTree ID '{tid}' is defined twice", file=str(path), line=el.line,
                                      column=el.col)
                self.trees[tid] = (el, str(path))
        return root

    def check_tree_id(self, tid: str, path: Path, el: XElement) -> None:
        """BT.CPP refuses a tree ID that is not a model name or that names a registered node; so does bt-seek."""
        why = tree_id_problem(tid, self.registry)
        if why is not None:
            self.diag.report(BtSeekError(f"BehaviorTree ID '{tid}' is not one BehaviorTree.CPP accepts: {why}",
                                         file=str(path), line=el.line, column=el.col))

    # -- the document ---------------------------------------------------------------------------
    def document(self) -> Section:
        root = self.load(self.path, ())
        configs = [el for el in root.children if el.tag == CONFIG_TAG]
        if len(configs) > 1:
            raise BtSeekError(f"only one <{CONFIG_TAG}> is allowed", file=self.file, line=configs[1].line,
                              column=configs[1].col)
        data: dict[str, Any] = {}
        lines: dict[str, int] = {}
        cols: dict[str, int] = {}
        main = root.attrs.get("main_tree_to_execute")
        if configs:
            cfg = configs[0]
            for key in ("name", "description", "version"):
                if key in cfg.attrs:
                    data[key] = _flow(cfg.attrs[key], key, self.file, cfg) if key == "version" else cfg.attrs[key]
                    lines[key], cols[key] = cfg.line, cfg.col
            for el in cfg.children:
                if el.tag not in CONFIG_SECTIONS:
                    raise BtSeekError(f"unknown element <{el.tag}> in <{CONFIG_TAG}>", file=self.file, line=el.line,
                                      column=el.col, choices=CONFIG_SECTIONS, wrong=el.tag)
                if el.tag in data:
                    raise BtSeekError(f"<{el.tag}> appears twice", file=self.file, line=el.line, column=el.col)
                values = {k: to_section(_flow(v, f"<{el.tag} {k}>", self.file, el), self.file, el.line, f"{el.tag}.{k}") for k, v in el.attrs.items()}
                data[el.tag] = Section(values, file=self.file, line=el.line, key_lines={k: el.line for k in values},
                                       key_cols={k: el.col for k in values}, where=el.tag, col=el.col)
                lines[el.tag], cols[el.tag] = el.line, el.col
        if not configs:
            self.config_beside(data, lines, cols)
        params = data.get("parameters")
        self.parameters = dict(params) if isinstance(params, Section) else {}
        if main is None:
            if len(self.trees) != 1:
                raise BtSeekError("several <BehaviorTree>s and no main_tree_to_execute on <root>", file=self.file,
                                  line=root.line, column=root.col, choices=list(self.trees))
            main = next(iter(self.trees))
        if main not in self.trees:
            raise BtSeekError(f"main_tree_to_execute '{main}' is not a BehaviorTree here", file=self.file,
                              line=root.line, column=root.col, choices=list(self.trees), wrong=main)
        el, file = self.trees[main]
        el = self.unwrap_parameters(el, file, data, lines, cols)
        self.port_names = {k for t, _ in self.trees.values() for s in _iter(t) if s.tag == "SubTree"
                           for k, v in s.attrs.items() if v.strip() != f"{{{k}}}"}
        self.check_cycles(main, (main,), set())
        data["tree"] = self.tree_root(el, file)
        lines["tree"], cols["tree"] = el.line, el.col
        subtrees: dict[str, Any] = {}
        for tid in self.called:  # grows while the subtrees are read
            if tid != main and tid in self.trees and tid not in subtrees:
                sub, sub_file = self.trees[tid]
                subtrees[tid] = self.tree_root(sub, sub_file)
                lines.setdefault("subtrees", sub.line)
        if subtrees:
            order = [t for t in self.trees if t in subtrees]  # as the file defines them
            data["subtrees"] = Section({t: subtrees[t] for t in order}, file=self.file, line=lines["subtrees"],
                                       key_lines={t: self.trees[t][0].line for t in order},
                                       key_cols={t: self.trees[t][0].col for t in order}, where="subtrees")
        data.setdefault("name", main)
        return Section(data, file=self.file, line=root.line, key_lines=lines, key_cols=cols, col=root.col)

    def check_cycles(self, tid: str, stack: tuple[str, ...], done: set[str]) -> None:
        """Refuse a BehaviorTree that instantiates itself through its SubTrees (``A -> B -> A``)."""
        bt, file = self.trees[tid]
        for el in _iter(bt):
            callee = el.attrs.get("ID") if el.tag == "SubTree" else None
            if callee is None or callee not in self.trees or callee in done:
                continue
            if callee in stack:
                raise BtSeekError(f"SubTree cycle: {' -> '.join((*stack, callee))}", file=file, line=el.line,
                                  column=el.col)
            if len(stack) >= MAX_DEPTH:
                raise BtSeekError(f"SubTrees nest more than {MAX_DEPTH} deep; refusing", file=file, line=el.line,
                                  column=el.col)
            self.check_cycles(callee, (*stack, callee), done)
        done.add(tid)

    def config_beside(self, data: dict[str, Any], lines: dict[str, int], cols: dict[str, int]) -> None:
        """The configuration from ``NAME.bt-seek.yaml`` beside ``NAME.xml`` (``bt-seek export --config
        beside``), for a file that holds only what BT.CPP's XSD allows."""
        from ..yamlfile import load_yaml

        beside = config_file_beside(self.path)
        if not beside.is_file():
            return
        sdoc = load_yaml(read_text(beside), str(beside))
        if not isinstance(sdoc, Section):
            raise BtSeekError("a tree's configuration file is a mapping of " + ", ".join(CONFIG_KEYS), file=str(beside),
                              line=1)
        sdoc.check_keys(CONFIG_KEYS)
        for key in CONFIG_KEYS:
            if key in sdoc:
                data[key] = sdoc[key]
                lines[key], cols[key] = sdoc.line_of(key) or 1, 1

    def unwrap_parameters(self, bt: XElement, file: str, data: dict[str, Any], lines: dict[str, int],
                          cols: dict[str, int]) -> XElement:
        """The main tree without the wrapper an export adds (:data:`PARAMS_WRAPPER`), its Script's
        assignments taken as the tree file's parameters."""
        kids = bt.children
        wrapper = kids[0] if len(kids) == 1 else None
        if wrapper is None or wrapper.tag != "Sequence" or wrapper.attrs.get("name") != PARAMS_WRAPPER:
            return bt
        if len(wrapper.children) != 2 or wrapper.children[0].tag != "Script" or set(wrapper.attrs) != {"name"}:
            raise BtSeekError(f"<Sequence name=\"{PARAMS_WRAPPER}\"> holds a <Script code=...> and the tree, nothing "
                              "else", file=file, line=wrapper.line, column=wrapper.col)
        script = wrapper.children[0]
        values = parse_parameter_script(script.attrs.get("code", ""), file, script)
        given = data.get("parameters")
        for key, value in (given or {}).items():
            if key in values and values[key] != value:
                raise BtSeekError(f"parameter '{key}' is {values[key]!r} in the Script and {value!r} in "
                                  f"<{CONFIG_TAG}><parameters>; give it once", file=file, line=script.line,
                                  column=script.col)
        merged = {**dict(given or {}), **values}
        data["parameters"] = Section(merged, file=file, line=script.line, key_lines={k: script.line for k in merged},
                                     key_cols={k: script.col for k in merged}, where="parameters", col=script.col)
        lines["parameters"], cols["parameters"] = script.line, script.col
        self.parameters = dict(merged)
        return XElement(bt.tag, bt.attrs, bt.line, bt.col, [wrapper.children[1]])

    def tree_root(self, bt: XElement, file: str) -> Any:
        kids = bt.children
        if len(kids) != 1:
            raise BtSeekError(f"<BehaviorTree ID=\"{bt.attrs.get('ID')}\"> must have exactly one child, "
                              f"not {len(kids)}", file=file, line=bt.line, column=bt.col)
        return self.node(kids[0], file)

    def params_of(self, kind: str) -> dict[str, Param]:
        if kind in CONTROL_NODES:
            return {p.name: p for p in CONTROL_NODES[kind].params}
        if self.registry is not None:
            try:
                return {p.name: p for p in self.registry.load("behaviour", kind).params}
            except BtSeekError:
                return {}
        return {}

    def node(self, el: XElement, file: str) -> Section:
        """One element as the mapping a YAML tree file would hold: ``{kind: {settings, children}}``."""
        if el.tag == "SubTree":
            return self.subtree(el, file)
        attrs = dict(el.attrs)
        tag, kind, fixed, renames = self._identify(el, attrs, file)
        declared = self.params_of(kind)
        body: dict[str, Any] = dict(fixed)
        for key, raw in attrs.items():
            self._attribute(body, key, raw, tag, kind, declared, renames, el, file)
        if tag == "Parallel":
            body = self.parallel(body, el, file)
        self._children(body, tag, kind, declared, el, file)
        inner = Section(body, file=file, line=el.line, key_lines={k: el.line for k in body},
                        key_cols={k: el.col for k in body}, where=kind, col=el.col)
        return Section({kind: inner}, file=file, line=el.line, key_lines={kind: el.line}, key_cols={kind: el.col},
                       col=el.col)

    def _identify(self, el: XElement, attrs: dict[str, str],
                  file: str) -> tuple[str, str, dict[str, Any], dict[str, tuple[str, type, float]]]:
        """The element's BT.CPP tag, bt-seek's node kind, fixed settings and renamed ports."""
        if el.tag in ("Action", "Condition", "Control", "Decorator"):  # explicit notation: <Action ID="Run"/>
            tag = attrs.pop("ID", None)
            if not tag:
                raise BtSeekError(f"<{el.tag}> needs an ID", file=file, line=el.line, column=el.col)
        else:
            tag = el.tag
        if tag in BTCPP_READS:
            kind, fixed, renames = BTCPP_READS[tag]
            return tag, kind, dict(fixed), renames
        return tag, ALIASES.get(tag, tag), {}, {}

    def _attribute(self, body: dict[str, Any], key: str, raw: str, tag: str, kind: str, declared: dict[str, Param],
                   renames: dict[str, tuple[str, type, float]], el: XElement, file: str) -> None:
        """Put one attribute into ``body``, typed by the node's declaration; problems go to the diagnostics."""
        if key.startswith("_"):
            if key in ("_description", "_uid", "_fullpath"):
                return  # Groot2 metadata
            raise BtSeekError(f"special attribute '{key}' is not supported by bt-seek", file=file, line=el.line,
                              column=el.col, choices=["_description"], wrong=key)
        value: Any = raw
        if reference(raw) is not None and key != "name":
            if raw.strip() == f"{{{key}}}" and key in self.parameters and key not in self.port_names:
                return  # the port reads the tree file's shared parameter of the same name: implicit
            if key in renames and renames[key][2] != 1:
                raise BtSeekError(f"<{tag} {key}=\"{raw}\">: a reference cannot be scaled to bt-seek's "
                                  f"'{renames[key][0]}'; give a number", file=file, line=el.line, column=el.col)
            body[renames[key][0] if key in renames else key] = raw.strip()  # resolved by bt_seek.tree.subtrees
            return
        if key == "name":
            body["name"] = value
            return
        if tag == "Parallel" and key in ("success_count", "failure_count"):
            body[key] = value
            return
        try:
            if key in renames:  # a BT.CPP port with its own name and unit
                target, typ, scale = renames[key]
                if isinstance(value, str):
                    value = _typed(value, Param(target, typ), f"{tag}.{key}", el, file)
                body[target] = value * scale if scale != 1 else value
                return
            if isinstance(value, str):
                value = _typed(value, declared.get(key), f"{kind}.{key}", el, file)
            body[key] = value
        except BtSeekError as exc:
            self.diag.report(exc)

    def _children(self, body: dict[str, Any], tag: str, kind: str, declared: dict[str, Param], el: XElement,
                  file: str) -> None:
        """The element's children as ``children:`` (composites, unknown nodes) or ``child:`` (decorators)."""
        spec = CONTROL_NODES.get(kind)
        kids = el.children
        if spec is not None and spec.kind == "decorator":
            if len(kids) != 1:
                raise BtSeekError(f"<{tag}> decorates exactly one node, not {len(kids)}", file=file, line=el.line,
                                  column=el.col)
            body["child"] = self.node(kids[0], file)
            return
        composite = spec is not None and spec.kind == "composite"
        # an unknown node keeps its children, so that validation reports what is inside it too
        if composite or (kids and not declared and spec is None):
            items = [self.node(c, file) for c in kids]
            body["children"] = LocatedList(items, el.line, [c.line for c in kids])
            body["children"].item_cols = [c.col for c in kids]
        elif kids:
            raise BtSeekError(f"<{tag}> is a leaf and cannot have children", file=file, line=el.line, column=el.col)

    def parallel(self, body: dict[str, Any], el: XElement, file: str) -> dict[str, Any]:
        """BT.CPP's Parallel(success_count, failure_count) as a py_trees policy, where one matches."""
        if "success_count" not in body and "failure_count" not in body:
            return body  # bt-seek's own spelling (policy, memory) or BtSeekParallel
        n = len(el.children)
        try:
            s = int(str(body.pop("success_count", -1)))
            f = int(str(body.pop("failure_count", 1)))
        except ValueError:
            raise BtSeekError("Parallel success_count and failure_count must be integers", file=file, line=el.line,
                              column=el.col) from None
        if f != 1:
            raise BtSeekError(f"Parallel failure_count={f} has no py_trees equivalent (py_trees fails on the first "
                              "failure: use 1)", file=file, line=el.line, column=el.col)
        if s == -1 or s == n:
            body.update(policy="all", memory=True)
        elif s == 1:
            body.update(policy="one")
        else:
            raise BtSeekError(f"Parallel success_count={s} has no py_trees equivalent (use -1, {n} or 1)", file=file,
                              line=el.line, column=el.col)
        return body

    def subtree(self, el: XElement, file: str) -> Section:
        """``<SubTree ID=... name=... port="value"/>`` as ``{SubTree: {id, name, autoremap, ports}}``; a
        port ``key="{key}"`` is left out: an unmapped reference reads the calling scope anyway."""
        tid = el.attrs.get("ID")
        if not tid:
            raise BtSeekError("<SubTree> needs an ID", file=file, line=el.line, column=el.col)
        if el.children:
            raise BtSeekError(f"<SubTree ID=\"{tid}\"> cannot have children", file=file, line=el.line, column=el.col)
        if tid not in self.trees:
            self.diag.report(BtSeekError(f"SubTree ID '{tid}' is not a BehaviorTree here or in an <include>",
                                         file=file, line=el.line, column=el.col, choices=list(self.trees),
                                         wrong=tid))
            stand_in = Section({}, file=file, line=el.line, col=el.col)  # keeps validating the rest
            return Section({"AlwaysFailure": stand_in}, file=file, line=el.line, key_lines={"AlwaysFailure": el.line},
                           key_cols={"AlwaysFailure": el.col}, col=el.col)
        self.called.append(tid)
        body: dict[str, Any] = {"id": tid}
        if "name" in el.attrs:
            body["name"] = el.attrs["name"]
        auto = el.attrs.get("_autoremap")
        if auto is not None:
            if auto.strip().lower() not in ("true", "false"):
                raise BtSeekError(f"_autoremap must be true or false, not {auto!r}", file=file, line=el.line,
                                  column=el.col)
            body["autoremap"] = auto.strip().lower() == "true"
        ports: dict[str, Any] = {}
        for key, raw in el.attrs.items():
            if key in ("ID", "name", "_autoremap", "_description", "_uid", "_fullpath") or raw.strip() == f"{{{key}}}":
                continue
            if key.startswith("_"):
                raise BtSeekError(f"special attribute '{key}' is not supported by bt-seek", file=file, line=el.line,
                                  column=el.col, choices=["_autoremap", "_description"], wrong=key)
            ports[key] = raw.strip() if reference(raw) is not None else _flow(raw, f"<SubTree {key}>", file, el)
        if ports:
            body["ports"] = Section(ports, file=file, line=el.line, key_lines=dict.fromkeys(ports, el.line),
                                    key_cols=dict.fromkeys(ports, el.col), where="ports", col=el.col)
        inner = Section(body, file=file, line=el.line, key_lines=dict.fromkeys(body, el.line),
                        key_cols=dict.fromkeys(body, el.col), where="SubTree", col=el.col)
        return Section({"SubTree": inner}, file=file, line=el.line, key_lines={"SubTree": el.line},
                       key_cols={"SubTree": el.col}, col=el.col)


def _iter(el: XElement) -> Any:
    """The element and every element below it."""
    yield el
    for c in el.children:
        yield from _iter(c)


def read_xml_document(path: str | Path, registry: Registry | None = None,
                      diagnostics: Diagnostics | None = None) -> Section:
    """An XML tree file as the document a YAML tree file gives (sections, tree, lines and columns).

    Problems that leave the rest readable (an unknown SubTree, an unresolved reference, a bad
    value) go to ``diagnostics``; by default the first one raises."""
    p = Path(path)
    if p.exists() and p.is_file() and p.stat().st_size > MAX_BYTES:
        read_text(p)  # raises the size error
    return _XmlReader(p, registry, diagnostics if diagnostics is not None else Diagnostics()).document()
