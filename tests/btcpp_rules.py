"""BehaviorTree.CPP 4.10's rules for an XML tree file, restated so that the tests can hold exports to them.

Read from BT.CPP's src/xml_parsing.cpp (VerifyXML, validateModelName, validatePortName,
instantiateTreeNode, writeTreeXSD) and src/basic_types.cpp (findForbiddenChar, IsReservedAttribute);
the built-in nodes and their ports were printed from a build of 4.10.0 (BehaviorTreeFactory::
builtinNodes() and manifests()). Nothing here is BT.CPP's code. docs/xml.md says how the same
exports were also loaded, ticked and XSD-checked by BT.CPP itself.

``problems(text, xsd=True)`` also applies what the XSD that ``writeTreeXSD`` writes demands: only
``include``, ``BehaviorTree`` and a last ``TreeNodesModel`` under ``<root>``, the compact notation
only, every port without a default given, and port values of the port's type or ``{key}``.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

# kind, {port: (type, has a default)} of every node BT.CPP 4.10 registers itself (input ports only:
# bt-seek writes no output ports)
BUILTIN: dict[str, tuple[str, dict[str, tuple[str, bool]]]] = {
    "AlwaysFailure": ("Action", {}), "AlwaysSuccess": ("Action", {}),
    "AsyncFallback": ("Control", {}), "AsyncSequence": ("Control", {}),
    "Delay": ("Decorator", {"delay_msec": ("unsigned", False)}),
    "Fallback": ("Control", {}), "ForceFailure": ("Decorator", {}), "ForceSuccess": ("Decorator", {}),
    "IfThenElse": ("Control", {}), "Inverter": ("Decorator", {}), "KeepRunningUntilFailure": ("Decorator", {}),
    "Parallel": ("Control", {"failure_count": ("int", True), "success_count": ("int", True)}),
    "ParallelAll": ("Control", {"max_failures": ("int", True)}),
    "ReactiveFallback": ("Control", {}), "ReactiveSequence": ("Control", {}),
    "Repeat": ("Decorator", {"num_cycles": ("int", False)}),
    "RetryUntilSuccessful": ("Decorator", {"num_attempts": ("int", False)}),
    "RunOnce": ("Decorator", {"then_skip": ("bool", True)}),
    "Script": ("Action", {"code": ("string", False)}),
    "Sequence": ("Control", {}), "SequenceWithMemory": ("Control", {}),
    "Sleep": ("Action", {"msec": ("unsigned", False)}),
    "Timeout": ("Decorator", {"msec": ("unsigned", False)}),
    "TryCatch": ("Control", {"catch_on_halt": ("bool", True)}),
    "WhileDoElse": ("Control", {}),
}
REGISTERED = set(BUILTIN) | {
    "LoopBool", "LoopDouble", "LoopInt", "LoopString", "Precondition", "ScriptCondition", "SetBlackboard",
    "SkipUnlessUpdated", "SubTree", "Switch2", "Switch3", "Switch4", "Switch5", "Switch6", "UnsetBlackboard",
    "WaitValueUpdate", "WasEntryUpdated"}
FORBIDDEN = set(" \t\n\r<>&\"'/\\:*?|.")
CONDITIONS = {"_failureIf", "_successIf", "_skipIf", "_while", "_onSuccess", "_onFailure", "_onHalted", "_post"}
RESERVED = CONDITIONS | {"name", "ID", "_autoremap"}
EXPLICIT = ("Action", "Condition", "Control", "Decorator")
_TYPES = {"double": "double", "int": "int", "bool": "bool", "std::string": "string"}
_BLACKBOARD = re.compile(r"^\{.*\}$")


def model_name_problem(name: str) -> str | None:
    if not name:
        return "empty"
    if name in ("Root", "root"):
        return "'Root' is reserved"
    for c in name:
        if ord(c) < 128 and (ord(c) < 32 or ord(c) == 127 or c in FORBIDDEN):
            return f"forbidden character {c!r}"
    return None



def port_name_problem(name: str) -> str | None:
    if not name or not ("a" <= name[0].lower() <= "z"):
        return "does not start with a letter"
    return model_name_problem(name) or ("reserved" if name in RESERVED else None)


def _value_problem(value: str, typ: str) -> str | None:
    """What the XSD's typed attribute (integerOrBlackboardType, ...) says of ``value``."""
    if _BLACKBOARD.match(value):
        return None
    if typ in ("int", "unsigned") and not re.fullmatch(r"[+-]?\d+", value.strip()):
        return "not an integer"
    if typ == "double" and not re.fullmatch(r"[+-]?(\d+(\.\d*)?|\.\d+)", value.strip()):
        return "not an xs:decimal"
    if typ == "bool" and value.strip() not in ("true", "false", "1", "0"):
        return "not an xs:boolean"
    return None


def problems(text: str, xsd: bool = False) -> list[str]:
    """Every rule of BT.CPP 4.10 (and, with ``xsd``, of its XSD) that the XML ``text`` breaks."""
    out: list[str] = []
    root = ET.fromstring(text)
    if root.tag != "root" or root.get("BTCPP_format") != "4":
        return ["the root must be <root BTCPP_format=\"4\">"]
    if xsd and set(root.attrib) - {"BTCPP_format", "main_tree_to_execute"}:
        out.append(f"<root> attributes {sorted(root.attrib)}")
    tags = [el.tag for el in root]
    if xsd:
        allowed = {"include", "BehaviorTree", "TreeNodesModel"}
        out += [f"<{t}> under <root> is not in the XSD" for t in tags if t not in allowed]
        if "TreeNodesModel" in tags and (tags.count("TreeNodesModel") > 1 or tags[-1] != "TreeNodesModel"):
            out.append("the XSD wants one TreeNodesModel, last")
    models: dict[str, tuple[str, dict[str, tuple[str, bool]]]] = {}
    for m in root.iter("TreeNodesModel"):
        for node in m:
            if node.tag not in EXPLICIT:
                out.append(f"<{node.tag}> in TreeNodesModel")
                continue
            mid = node.get("ID") or ""
            if model_name_problem(mid):
                out.append(f"model ID {mid!r}: {model_name_problem(mid)}")
            if mid in REGISTERED:
                out.append(f"model {mid!r} is a BT.CPP built-in")
            ports = {}
            for p in node:
                if p.tag in ("input_port", "output_port", "inout_port"):
                    pname = p.get("name") or ""
                    if port_name_problem(pname):
                        out.append(f"{mid}: port {pname!r}: {port_name_problem(pname)}")
                    ports[pname] = (_TYPES.get(p.get("type") or "", "string"), p.get("default") is not None)
                elif p.tag != "description":
                    out.append(f"{mid}: <{p.tag}> in a model")
            models[mid] = (node.tag, ports)
    trees = {bt.get("ID"): bt for bt in root.findall("BehaviorTree")}
    main = root.get("main_tree_to_execute")
    if main is not None and main not in trees:
        out.append(f"main_tree_to_execute {main!r} is not a BehaviorTree")
    known = {**BUILTIN, **models}
    if main in trees or (main is None and len(trees) == 1):
        out += blackboard_problems(trees[main] if main in trees else next(iter(trees.values())), trees)
    for tid, bt in trees.items():
        if model_name_problem(tid or ""):
            out.append(f"BehaviorTree ID {tid!r}: {model_name_problem(tid or '')}")
        if tid in known or tid in REGISTERED:
            out.append(f"BehaviorTree ID {tid!r} is the name of a registered node")
        if xsd and set(bt.attrib) != {"ID"}:
            out.append(f"BehaviorTree {tid!r} attributes {sorted(bt.attrib)}")
        if len(bt) != 1:
            out.append(f"BehaviorTree {tid!r} has {len(bt)} children")
        for el in bt:
            _node(el, known, trees, xsd, out)
    return out


def _node(el: ET.Element, known: dict, trees: dict, xsd: bool, out: list[str]) -> None:
    if el.tag == "SubTree":
        sid = el.get("ID") or ""
        if sid not in trees:
            out.append(f"SubTree {sid!r} is not a BehaviorTree")
        if len(el):
            out.append(f"SubTree {sid!r} has children")
        return
    if el.tag in EXPLICIT:
        if xsd:
            out.append(f"<{el.tag} ID=...>: the XSD has only the compact notation")
        ident = el.get("ID") or ""
        attrs = {k: v for k, v in el.attrib.items() if k != "ID"}
    else:
        ident, attrs = el.tag, dict(el.attrib)
        if model_name_problem(ident):
            out.append(f"<{ident}>: {model_name_problem(ident)}")
    if ident not in known:
        out.append(f"Node not recognized: {ident}")
        return
    kind, ports = known[ident]
    n = len(el)
    if kind == "Decorator" and n != 1:
        out.append(f"{ident} must have exactly 1 child, not {n}")
    if kind in ("Action", "Condition") and n:
        out.append(f"{ident} is a leaf with {n} children")
    if kind == "Control" and n == 0:
        out.append(f"{ident}: a Control node must have at least 1 child")
    for key, value in attrs.items():
        if key == "name" or key in CONDITIONS:
            continue
        if key not in ports:
            out.append(f"a port with name [{key}] is found in the XML (<{ident}>) but not in its providedPorts()")
        elif xsd and _value_problem(value, ports[key][0]):
            out.append(f"{ident}.{key}={value!r}: {_value_problem(value, ports[key][0])}")
    if xsd:
        for port, (_, has_default) in ports.items():
            if not has_default and port not in attrs:
                out.append(f"{ident}: required port {port!r} missing (no default)")
    for child in el:
        _node(child, known, trees, xsd, out)


_SCRIPT_SET = re.compile(r"([A-Za-z_@][\w]*)\s*:=")
_SUBTREE_OWN = {"ID", "name", "_autoremap", "_description", "_uid", "_fullpath"}


def _keys(value: str) -> set[str]:
    return {value.strip()[1:-1]} if _BLACKBOARD.match(value.strip()) else set()


def _reads(bt: ET.Element, trees: dict, out: list[str], stack: tuple[str, ...] = ()) -> set[str]:
    """The blackboard keys ``bt``'s nodes read from ``bt``'s own blackboard. A SubTree has a blackboard of
    its own (xml_parsing.cpp, recursivelyCreateSubtree): it sees its caller's entries only through the
    ports the <SubTree> element remaps, or all of them with _autoremap="true" (Blackboard::getEntry)."""
    reads: set[str] = set()
    for el in bt.iter():
        if el.tag == "SubTree":
            ports = {k: v for k, v in el.attrib.items() if k not in _SUBTREE_OWN}
            for v in ports.values():
                reads |= _keys(v)
            sid = el.get("ID") or ""
            if sid not in trees or sid in stack:
                continue
            inner = _reads(trees[sid], trees, out, (*stack, sid))
            missing = inner - set(ports)
            if (el.get("_autoremap") or "").strip().lower() == "true":
                reads |= missing
            else:
                out += [f"SubTree {sid!r} ({el.get('name') or sid}): getInput() of [{k}] fails, unable to find the key "
                        "(not remapped into the subtree's blackboard)" for k in sorted(missing)]
        elif el.tag == "Script":
            continue
        else:
            for key, value in el.attrib.items():
                if key not in ("name", "ID"):
                    reads |= _keys(value)
    return reads


def blackboard_problems(main: ET.Element, trees: dict) -> list[str]:
    """Each ``{key}`` a node of the main tree reads (through its SubTrees too) must be on the main tree's
    blackboard before it is read: here, set by a Script of the main tree (bt-seek's parameter Script)."""
    out: list[str] = []
    reads = _reads(main, trees, out, (main.get("ID") or "",))
    written = {m.group(1) for el in main.iter("Script") for m in _SCRIPT_SET.finditer(el.get("code") or "")}
    out += [f"main tree: getInput() of [{k}] fails, unable to find the key (no Script sets it)"
            for k in sorted(reads - written)]
    return out
