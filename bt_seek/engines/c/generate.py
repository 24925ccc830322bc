"""A compiled tree as portable C99: the C back end's code generator.

:func:`c_sources` turns a :class:`~bt_seek.engines.compiled.Program` into the files of an export:

- ``bt_seek.h``: the API (inputs, command, perception, the helpers behaviours' C forms call), the same
  for every tree;
- ``bt_seek_runtime.c``: perception, the control nodes (each entry's ``c`` in
  :data:`bt_seek.tree.nodes.CONTROL_NODES`), the random streams; the same for every tree;
- ``bt_seek_tree.h``: this tree's sizes, its parameter and state structs (``struct bt_seek_state``);
- ``bt_seek_tree.c``: its behaviours' C forms (:class:`bt_seek.CForm`), once each, its node table and
  leaf table, the parameters' values, the seeding of its random streams, ``bt_seek_set_param``;
- ``bt_seek_tree.json``: what a host needs to read a tick's command (the node names, the action and
  decision codes, the parameters), for ``--engine c`` and the Crazyflie app.

Nothing is allocated: the state's size is fixed here. A node with no C form is refused
(:class:`~bt_seek.errors.NotCompilable`, naming it).
"""

from __future__ import annotations

import json
import math
import re
import string
import zlib
from dataclasses import dataclass
from importlib import resources
from typing import Any

from ...contracts.world import HORIZONTAL_BEAMS, RANGE_DIRECTIONS
from ...errors import NotCompilable
from ...tree.nodes import CONTROL_NODES
from ..compiled import Node, Program
from .derive import c_form_of
from ...contracts.cform import CForm

#: The files of an export, in the order a reader meets them.
FILES = ("bt_seek.h", "bt_seek_tree.h", "bt_seek_runtime.c", "bt_seek_tree.c", "bt_seek_tree.json")
_CODES = {"INVALID": 0, "RUNNING": 1, "SUCCESS": 2, "FAILURE": 3}
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def runtime_text(name: str) -> str:
    """One of the runtime's fixed files (``bt_seek.h``, ``bt_seek_runtime.c``)."""
    return resources.files(__package__).joinpath("runtime", name).read_text(encoding="utf-8")


def c_string(text: str) -> str:
    """``text`` as a C string literal: printable ASCII but ``?``, ``"`` and ``\\`` as it is, every other byte of its
    UTF-8 as a three-digit octal escape (so no trigraph, no line splice and no escape reads on past it)."""
    out = []
    for ch in str(text):
        code = ord(ch)
        if ch in '"\\':
            out.append("\\" + ch)
        elif 32 <= code < 127 and ch != "?":  # '?' escaped: no trigraphs
            out.append(ch)
        else:
            out.extend(f"\\{b:03o}" for b in ch.encode("utf-8", "surrogatepass"))
    return '"' + "".join(out) + '"'


#: The characters a comment keeps from user text; every other one becomes ``_``. No ``*`` or ``/`` (no comment
#: delimiter), no ``\\`` or ``?`` (no line splice, no trigraph), no control character and nothing outside ASCII.
COMMENT_SAFE = frozenset(string.ascii_letters + string.digits + " _-.,:;=+()[]<>#@!&|^~$%'\"{}")
#: The longest user text a comment holds (the rest is cut, with "...").
MAX_COMMENT = 80


def c_comment(text: str) -> str:
    """``text`` made safe inside a C comment: only :data:`COMMENT_SAFE` characters, at most :data:`MAX_COMMENT`
    of them. A name reaches C as code only through :func:`c_string` (the name tables); a comment is for a reader."""
    out = "".join(ch if ch in COMMENT_SAFE else "_" for ch in str(text))
    return out if len(out) <= MAX_COMMENT else out[:MAX_COMMENT - 3] + "..."


#: C99's keywords, which no generated identifier may be.
C_KEYWORDS = frozenset("""auto break case char const continue default do double else enum extern float for goto if inline int
long register restrict return short signed sizeof static struct switch typedef union unsigned void volatile while _Bool
_Complex _Imaginary""".split())


def c_ident(text: str, what: str) -> str:
    """``text`` as a C identifier, checked: letters, digits and ``_``, not a keyword, at most 63 characters.

    Raises:
        NotCompilable: it is not one (the message says ``what`` it names).
    """
    if not isinstance(text, str) or not _IDENT.match(text) or text in C_KEYWORDS or len(text) > 63:
        raise NotCompilable(f"{what} {text!r} is not a C identifier (letters, digits and _, not a C keyword, "
                            "at most 63 characters)")
    return text


def _double(value: float) -> str:
    """A double literal that reads back as ``value`` exactly."""
    if math.isnan(value):  # (NAN and INFINITY are floats in some C libraries: clang's -Wdouble-promotion)
        return "((double)NAN)"
    if math.isinf(value):
        return "((double)INFINITY)" if value > 0 else "(-(double)INFINITY)"
    return repr(float(value))


@dataclass
class _Leaf:
    node: Node
    form: CForm
    params: list[Any]  # the behaviour's Params


def _form_of(node: Node) -> CForm:
    """The node's C form: the one its behaviour names (``c_form``), else the one derived from its Python (derive.py)."""
    if node.source is None:
        raise NotCompilable(f"node '{node.name}' ({node.behaviour}) has no C form")
    form = c_form_of(node.source, node.name)
    if not isinstance(form, CForm):
        raise NotCompilable(f"node '{node.name}' ({node.behaviour}): its c_form is not a bt_seek.CForm")
    c_ident(form.name, f"node '{node.name}' ({node.behaviour}): its C form's name")
    return form


def _ctype(param: Any) -> str:
    if param.type is bool:
        return "uint8_t"
    if param.type is int or param.type is str:
        return "int32_t"
    return "bt_real"


def _value(param: Any, value: Any, where: str) -> str:
    if param.type is str:
        if not param.choices or value not in param.choices:
            raise NotCompilable(f"{where}: parameter '{param.name}' is text without a fixed set of choices, "
                                "which C cannot hold")
        return str(list(param.choices).index(value))
    if param.type is bool:
        return "1" if value else "0"
    if value is None:
        return "((bt_real)NAN)" if param.type is float else "0"
    if param.type is int:
        return str(int(value))
    return f"(bt_real){_double(float(value))}"


def _control_c(node: Node) -> str:
    for entry in CONTROL_NODES.values():
        if entry.compiled == node.kind:
            if entry.c is None:
                raise NotCompilable(f"node '{node.name}' ({entry.type}) has no C form")
            if node.kind in ("repeat", "retry") and entry.c != f"bt_seek_{node.kind}":
                continue
            return entry.c
    raise NotCompilable(f"node '{node.name}' ({node.kind}) has no C form")


def _leaves(program: Program) -> list[_Leaf]:
    """The tree's leaves with their C forms, in node order; a control node without a C form is refused."""
    leaves: list[_Leaf] = []
    for nd in program.nodes:
        if nd.kind == "leaf":
            leaves.append(_Leaf(nd, _form_of(nd), list(type(nd.source).params)))
        else:
            _control_c(nd)
    return leaves


def param_values(program: Program) -> list[float]:
    """The tree's parameter values in the order ``bt_seek_set_values`` takes them (``c_sources(values="table")``):
    a choice by its index, a flag as 0 or 1, a float not given as NaN, an int not given as 0."""
    out: list[float] = []
    for leaf in _leaves(program):
        for p in leaf.params:
            value = leaf.node.params.get(p.name)
            if p.type is str:
                _value(p, value, f"node {leaf.node.name!r}")  # refuses a text without fixed choices
                out.append(float(list(p.choices).index(value)))
            elif value is None:
                out.append(math.nan if p.type is float else 0.0)
            else:
                out.append(float(int(value)) if p.type in (int, bool) else float(value))
    return out


def c_sources(program: Program, tree_name: str, window: int, followers: dict[str, tuple[str, ...]] | None = None,
              tick_hz: float | None = None, values: str = "literal") -> dict[str, str]:
    """The C files of ``program`` (see the module's docstring), by file name.

    Args:
        program: the compiled tree.
        tree_name: its name, for comments and the manifest.
        window: the moving-average window (samples): the perception's buffer is this big.
        followers: the built tree's :attr:`~bt_seek.tree.builder.BuiltTree.followers`, for
            ``bt_seek_set_param``.
        tick_hz: the tree's tick rate, for the manifest.
        values: ``"literal"`` (an export: the parameters' values are written into ``bt_seek_init_tree``) or
            ``"table"`` (the host's library: ``bt_seek_set_values(state, values)`` sets them before
            ``bt_seek_init``, in :func:`param_values`' order, so one library serves every set of values of a
            tree's shape: a sweep or a tuning run builds once).

    Raises:
        NotCompilable: a node has no C form (the message names it).
    """
    if values not in ("literal", "table"):
        raise ValueError(f"values is {values!r}; 'literal' or 'table'")
    nodes = program.nodes
    leaves = _leaves(program)
    by_name: dict[str, CForm] = {}
    for leaf in leaves:  # one form per C name
        other = by_name.setdefault(leaf.form.name, leaf.form)
        if other is not leaf.form:
            raise NotCompilable(f"node '{leaf.node.name}' ({leaf.node.behaviour}): two different C forms are "
                                f"named {leaf.form.name!r}")
    _check_fits(program, leaves, window)
    actions = sorted({nd.action for nd in nodes if nd.action})
    decisions = sorted({nd.decision for nd in nodes if nd.decision and nd.counts_decision})
    keys = _merged_keys(leaves)
    shares = _tree_shares(program, leaves, keys)
    header = _tree_header(program, tree_name, window, leaves, keys, values == "table", shares)
    source = _tree_source(program, tree_name, leaves, actions, decisions, keys, followers or {}, values == "table",
                          shares)
    manifest = {
        "format": 1, "tree": tree_name, "window": window, "tick_hz": tick_hz,
        "nodes": [{"name": nd.name, "kind": nd.kind, "behaviour": nd.behaviour, "action": nd.action,
                   "decision": nd.decision if nd.counts_decision else None} for nd in nodes],
        "actions": actions, "decisions": decisions, "shares": [key for key, _ in shares],
        "parameters": {k: list(v) for k, v in sorted((followers or {}).items()) if _settable(k, v, leaves)},
    }
    return {"bt_seek.h": runtime_text("bt_seek.h"), "bt_seek_tree.h": header,
            "bt_seek_runtime.c": runtime_text("bt_seek_runtime.c"), "bt_seek_tree.c": source,
            "bt_seek_tree.json": json.dumps(manifest, indent=1) + "\n"}


#: The perception's numbers a tree may share, as bt_seek_shared reads them (the rest it shares are written keys).
_SHAREABLE_PERCEPTION = {"signal_prev": "s->pc.signal_prev", "signal_filtered": "s->pc.filtered",
                         "signal_filtered_min": "s->pc.filtered_min", "signal_filtered_first": "s->pc.filtered_first",
                         "signal": "(double)s->pc.signal"}


def _tree_shares(program: Program, leaves: list[_Leaf], keys: dict[str, tuple[str, str]]) -> list[tuple[str, str]]:
    """The keys the tree shares, in its packets' order (:func:`bt_seek.radio.tree_shares`), each with the C that reads
    it from the state; refused where a shared key has no number in the C."""
    from ...radio import P2P_MAX_PAYLOAD, packet_size, tree_shares

    names = tree_shares(nd.source for nd in program.leaves)
    if packet_size(names) > P2P_MAX_PAYLOAD:
        raise NotCompilable(f"the tree shares {len(names)} values, over the {P2P_MAX_PAYLOAD}-byte packet's 11")
    out = []
    for key in names:
        if key in keys and keys[key][0] in ("double", "float", "bt_real"):
            out.append((key, f"(double)s->keys.{key}"))
        elif key in _SHAREABLE_PERCEPTION:
            out.append((key, _SHAREABLE_PERCEPTION[key]))
        else:
            raise NotCompilable(f"the tree shares '{key}', which no behaviour's C keeps as a number")
    return out


def _merged_keys(leaves: list[_Leaf]) -> dict[str, tuple[str, str]]:
    """The blackboard keys of every form, once each: a form that only reads a key gives no first value (``""``), so the
    one that sets it (``on_setup``) does; two forms that give a key different C types are refused."""
    keys: dict[str, tuple[str, str]] = {}
    for leaf in leaves:
        for key, ctype, init in leaf.form.keys:
            have = keys.get(key)
            if have is None or (not have[1] and init):
                if have is not None and have[0] != ctype:
                    raise NotCompilable(f"node '{leaf.node.name}' ({leaf.node.behaviour}): blackboard key '{key}' is a "
                                        f"{ctype} here and a {have[0]} in another node's C form")
                keys[key] = (ctype, init)
            elif have[0] != ctype:
                raise NotCompilable(f"node '{leaf.node.name}' ({leaf.node.behaviour}): blackboard key '{key}' is a "
                                    f"{ctype} here and a {have[0]} in another node's C form")
    return {k: (t, i or (f"(({t})NAN)" if t in ("double", "float", "bt_real") else "0")) for k, (t, i) in keys.items()}


#: The C's fixed widths (bt_seek.h): node indices and a composite's current child are int16_t, counts int32_t,
#: the window's count int32_t; a float parameter is a float on the drone.
MAX_C_NODES = 32767
MAX_C_CHILDREN = 32767
MAX_C_COUNT = 2**31 - 1
MAX_C_WINDOW = 1_000_000
FLOAT_MAX = 3.4028234663852886e38
INT32 = (-(2**31), 2**31 - 1)


def _check_fits(program: Program, leaves: list[_Leaf], window: int) -> None:
    """Every value the tree puts in a fixed-width field of the C fits it (docs/limits.md), else one line naming the
    node and the parameter: a value that wrapped would be silent memory corruption or a wrong decision on the drone."""
    if len(program.nodes) > MAX_C_NODES:
        raise NotCompilable(f"the tree has {len(program.nodes)} nodes; its C holds at most {MAX_C_NODES}")
    if not 1 <= int(window) <= MAX_C_WINDOW:
        raise NotCompilable(f"parameter 'window' is {window}; the C's moving average holds 1 to {MAX_C_WINDOW} samples")
    for nd in program.nodes:
        if len(nd.children) > MAX_C_CHILDREN:
            raise NotCompilable(f"node '{nd.name}' has {len(nd.children)} children; the C holds at most {MAX_C_CHILDREN}")
        for key in ("num_success", "num_failures"):
            if key in nd.settings and not -1 <= int(nd.settings[key]) <= MAX_C_COUNT:
                raise NotCompilable(f"node '{nd.name}': parameter '{key}' is {nd.settings[key]}; the C counts "
                                    f"from -1 to {MAX_C_COUNT}")
        if "duration" in nd.settings and not math.isfinite(float(nd.settings["duration"])):
            raise NotCompilable(f"node '{nd.name}': parameter 'duration' is {nd.settings['duration']}; give a "
                                "finite number of seconds")
    for leaf in leaves:
        for p in leaf.params:
            c_ident(p.name, f"node '{leaf.node.name}' ({leaf.node.behaviour}): parameter")
            value = leaf.node.params.get(p.name)
            if value is None or isinstance(value, (bool, str)):
                continue
            if p.type is int and not INT32[0] <= int(value) <= INT32[1]:
                raise NotCompilable(f"node '{leaf.node.name}' ({leaf.node.behaviour}): parameter '{p.name}' is "
                                    f"{value}; the C holds it in 32 bits ({INT32[0]} to {INT32[1]})")
            if p.type is float and math.isfinite(float(value)) and abs(float(value)) > FLOAT_MAX:
                raise NotCompilable(f"node '{leaf.node.name}' ({leaf.node.behaviour}): parameter '{p.name}' is "
                                    f"{float(value):g}, beyond the range of the drone's float (at most {FLOAT_MAX:.4g} "
                                    "in size)")
        for key, _, _ in leaf.form.keys:
            c_ident(key, f"node '{leaf.node.name}' ({leaf.node.behaviour}): blackboard key")


def tree_depth(program: Program) -> int:
    """The number of nodes on the longest path from the root to a leaf: the frames the C's iterative tick needs."""
    depth = [1] * len(program.nodes)
    for nd in reversed(program.nodes):  # pre-order: children come after their parent
        if nd.children:
            depth[nd.index] = 1 + max(depth[c] for c in nd.children)
    return depth[0] if depth else 1


def _settable(name: str, node_names: tuple[str, ...], leaves: list[_Leaf]) -> bool:
    return any(leaf.node.name in node_names and any(p.name == name for p in leaf.params) for leaf in leaves)


def _tree_header(program: Program, tree_name: str, window: int, leaves: list[_Leaf],
                 keys: dict[str, tuple[str, str]], table: bool = False,
                 shares: list[tuple[str, str]] | None = None) -> str:
    out = [f"/* The tree '{c_comment(tree_name)}', exported by bt-seek: its sizes and its state. Generated: do not edit. */",
           "#ifndef BT_SEEK_TREE_H", "#define BT_SEEK_TREE_H", "",
           f"#define BT_SEEK_NODES {len(program.nodes)}", f"#define BT_SEEK_LEAVES {len(leaves)}",
           f"#define BT_SEEK_WINDOW {int(window)}  /* samples in the moving average */",
           f"#define BT_SEEK_DEPTH {tree_depth(program)}  /* the longest path from the root, in nodes: the tick's stack of frames */",
           ""]
    index = {key: i for i, (key, _) in enumerate(shares or ())}
    read = [k for leaf in leaves for k in leaf.form.team_keys]
    out.append(f"#define BT_SEEK_SHARES {len(index)}  /* the values its packets carry (what its behaviours share) */")
    for key in dict.fromkeys([*index, *read]):
        out.append(f"#define BT_SHARE_{key} {index.get(key, -1)}" + ("" if key in index else "  /* shared by none */"))
    out.append("")
    done_types: set[str] = set()
    done_forms: set[str] = set()
    for leaf in leaves:
        form = leaf.form
        if form.types and form.types not in done_types:
            done_types.add(form.types)
            out.append(form.types.strip("\n"))
            out.append("")
        if form.name in done_forms:
            continue
        done_forms.add(form.name)
        out.append(f"/* {form.name}: parameters and state */")
        for p in leaf.params:
            if p.type is str and p.choices:
                for k, choice in enumerate(p.choices):
                    out.append(f"#define {form.name.upper()}_{p.name.upper()}_{re.sub(r'[^A-Za-z0-9]', '_', str(choice)).upper()} {k}")
        fields = [f"    {_ctype(p)} {p.name};" for p in leaf.params] or ["    uint8_t none_;"]
        out += ["typedef struct {", *fields, f"}} {form.name}_params;"]
        state = [f"    {line.strip()}" for line in re.split(r"(?<=;)\s*", form.state.strip()) if line.strip()]
        if form.stream is not None:
            state.append("    bt_seek_rng rng;")
        out += ["typedef struct {", *(state or ["    uint8_t none_;"]), f"}} {form.name}_state;", ""]
    key_fields = [f"    {ctype} {key};" for key, (ctype, _) in keys.items()] or ["    uint8_t none_;"]
    out += ["/* the blackboard keys the tree's behaviours write, beyond the perception */",
            "typedef struct {", *key_fields, "} bt_seek_keys;", ""]
    out.append("typedef struct {")
    out += [f"    {leaf.form.name}_params n{leaf.node.index};  /* {c_comment(leaf.node.name)} */" for leaf in leaves] or ["    uint8_t none_;"]
    out += ["} bt_seek_params;", "", "typedef struct {"]
    out += [f"    {leaf.form.name}_state n{leaf.node.index};" for leaf in leaves] or ["    uint8_t none_;"]
    out += ["} bt_seek_leaf_states;", "",
            "/* everything the tree keeps between ticks */",
            "struct bt_seek_state {",
            "    bt_seek_perception pc;",
            "    bt_real window_buf[BT_SEEK_WINDOW];",
            "    int8_t status[BT_SEEK_NODES];     /* each node's status (BT_*) */",
            "    int16_t current[BT_SEEK_NODES];   /* a composite's current child (position), -1: none */",
            "    int64_t aux[BT_SEEK_NODES];       /* Repeat's successes, Retry's failures, Timeout's deadline (ns) */",
            "    bt_seek_keys keys;",
            "    bt_seek_team team;               /* what the other drones last shared */",
            "    bt_seek_params params;",
            "    bt_seek_leaf_states leaves;",
            "};", ""]
    if table:
        out += ["/* the parameters' values, set before bt_seek_init (the host's library: one build for every set) */",
                "void bt_seek_set_values(struct bt_seek_state *s, const double *v);", ""]
    out += ["#endif /* BT_SEEK_TREE_H */", ""]
    return "\n".join(out)


def _tree_source(program: Program, tree_name: str, leaves: list[_Leaf], actions: list[str], decisions: list[str],
                 keys: dict[str, tuple[str, str]], followers: dict[str, tuple[str, ...]], table: bool = False,
                 shares: list[tuple[str, str]] | None = None) -> str:
    out = [f"/* The tree '{c_comment(tree_name)}', exported by bt-seek: its behaviours' C forms and its tables.",
           " * Generated: do not edit; export the tree file again. */",
           "#include <stddef.h>", "#include <string.h>", '#include "bt_seek.h"', ""]
    out += _forms_source(leaves)
    out += _tables_source(program, leaves, actions, decisions)
    out += _init_source(leaves, keys, table)
    out += _set_param_source(leaves, followers)
    out += _shared_source(shares or [])
    if table:
        out += _set_values_source(leaves)
    return "\n".join(out)


def _forms_source(leaves: list[_Leaf]) -> list[str]:
    """Each behaviour's C form once (and each shared helper once)."""
    out: list[str] = []
    done_helpers: set[str] = set()
    done_forms: set[str] = set()
    for leaf in leaves:
        form = leaf.form
        if form.helpers and form.helpers not in done_helpers:
            done_helpers.add(form.helpers)
            out += [form.helpers.strip("\n"), ""]
        if form.name in done_forms:
            continue
        done_forms.add(form.name)
        behaviour = type(leaf.node.source)
        out.append(f"/* {form.name}: the C form of {c_comment(behaviour.__module__ + '.' + behaviour.__qualname__)} */")
        if form.setup.strip():
            out += [f"static void {form.name}_setup(void *params, void *state)", "{",
                    f"    {form.name}_params *p = ({form.name}_params *)params;",
                    f"    {form.name}_state *st = ({form.name}_state *)state;", "    (void)p; (void)st;",
                    *("    " + line for line in form.setup.strip("\n").split("\n")), "}", ""]
        for fn, body, ret in (("initialise", form.initialise, "void"), ("update", form.update, "int8_t")):
            if fn == "initialise" and not body.strip():
                continue
            out += [f"static {ret} {form.name}_{fn}(bt_seek_ctx *c, void *params, void *state)", "{",
                    f"    {form.name}_params *p = ({form.name}_params *)params;",
                    f"    {form.name}_state *st = ({form.name}_state *)state;",
                    "    (void)c; (void)p; (void)st;",
                    "    {", *("    " + line if line.strip() else "" for line in body.strip("\n").split("\n")), "    }",
                    "}", ""]
    return out


def _tables_source(program: Program, leaves: list[_Leaf], actions: list[str], decisions: list[str]) -> list[str]:
    """The leaf table, the node table and the names."""
    out = ["const bt_seek_leaf bt_seek_leaves[] = {"]
    for leaf in leaves:
        form, i = leaf.form, leaf.node.index
        init = f"{form.name}_initialise" if form.initialise.strip() else "0"
        out.append(f"    {{{init}, {form.name}_update, (uint32_t)offsetof(bt_seek_state, params.n{i}), "
                   f"(uint32_t)offsetof(bt_seek_state, leaves.n{i})}},  /* {c_comment(leaf.node.name)} */")
    if not leaves:
        out.append("    {0, 0, 0, 0}")
    out += ["};", ""]
    leaf_row = {leaf.node.index: k for k, leaf in enumerate(leaves)}
    composites = {n.compiled for n in CONTROL_NODES.values() if n.kind == "composite" and n.compiled}
    out.append("const bt_seek_node bt_seek_nodes[] = {")
    for nd in program.nodes:
        tick = "BT_KIND_LEAF" if nd.kind == "leaf" else _control_c(nd).upper().replace("BT_SEEK_", "BT_KIND_", 1)
        count = nd.settings.get("num_success", nd.settings.get("num_failures", 0))
        duration = float(nd.settings.get("duration", 0.0))
        status_map = [0, 1, 2, 3]
        for a, z in nd.settings.get("map", {}).items():
            status_map[_CODES[a]] = _CODES[z]
        action = actions.index(nd.action) if nd.action else -1
        decision = decisions.index(nd.decision) if nd.decision and nd.counts_decision else -1
        out.append(f"    {{{tick}, {int(nd.memory)}, {int(nd.kind in composites)}, {int(nd.counts_decision)}, "
                   f"{len(nd.children)}, {nd.end}, {leaf_row.get(nd.index, -1)}, {action}, {decision}, {int(count)}, "
                   f"{_double(duration)}, {{{', '.join(map(str, status_map))}}}}},  /* {nd.index}: {c_comment(nd.name)} */")
    out += ["};", ""]
    out += ["/* second guards: this tree's sizes fit the runtime's fixed-width fields (bt_seek.h; the exporter checks",
            " * every value first, docs/limits.md) */",
            f"typedef char bt_seek_fits_nodes[(BT_SEEK_NODES <= {MAX_C_NODES}) ? 1 : -1];",
            f"typedef char bt_seek_fits_window[(BT_SEEK_WINDOW >= 1 && BT_SEEK_WINDOW <= {MAX_C_WINDOW}) ? 1 : -1];",
            "typedef char bt_seek_fits_state[(sizeof(bt_seek_state) <= 0xFFFFFFFFu) ? 1 : -1];", ""]
    for title, names in (("node", [nd.name for nd in program.nodes]), ("action", actions), ("decision", decisions)):
        out.append(f"const char *const bt_seek_{title}_names[] = {{")
        out += [f"    {c_string(n)}," for n in names]
        out += ["    0", "};", ""]
    return out


def _init_source(leaves: list[_Leaf], keys: dict[str, tuple[str, str]], table: bool = False) -> list[str]:
    """bt_seek_init_tree: the parameters' values (unless ``table``: bt_seek_set_values set them), the keys' first
    values, the random streams' seeds."""
    out = ["void bt_seek_init_tree(bt_seek_state *s, uint64_t seed, int32_t drone)", "{",
           "    memset(&s->leaves, 0, sizeof(s->leaves));  /* every node's state starts at zero, once */"]
    streams = []
    for leaf in leaves:
        i, form = leaf.node.index, leaf.form
        values = leaf.node.params
        for p in leaf.params if not table else ():
            out.append(f"    s->params.n{i}.{p.name} = {_value(p, values.get(p.name), f'node {leaf.node.name!r}')};")
        if form.stream is not None:
            names = ("behaviour", *form.stream, leaf.node.name)
            words = ", ".join(f"0x{zlib.crc32(n.encode('utf-8')):08x}u" for n in names)
            streams.append((i, words, names))
    for key, (_, init) in keys.items():
        out.append(f"    s->keys.{key} = {init};")
    for i, words, names in streams:
        out += ["    {", f"        /* stream {c_comment(repr(names))} */", f"        static const uint32_t key[] = {{{words}}};",
                f"        bt_seek_seed_stream(&s->leaves.n{i}.rng, seed, key, {len(names)}, drone);", "    }"]
    for leaf in leaves:
        if leaf.form.setup.strip():
            i = leaf.node.index
            out.append(f"    {leaf.form.name}_setup(&s->params.n{i}, &s->leaves.n{i});  /* its on_setup */")
    return out + ["    (void)s; (void)seed; (void)drone;", "}", ""]


def _shared_source(shares: list[tuple[str, str]]) -> list[str]:
    """bt_seek_shared: the tree's shared values now, each as its packet carries it (a float32), NaN for none."""
    out = ["void bt_seek_shared(const bt_seek_state *s, double out[BT_SEEK_SHARES_MAX])", "{", "    int32_t i;",
           "    for (i = 0; i < BT_SEEK_SHARES_MAX; i++) {", "        out[i] = (double)NAN;", "    }"]
    for i, (key, code) in enumerate(shares):
        out += [f"    {{  /* {c_comment(key)} */", f"        double v = {code};",
                "        float f = (float)v;  /* a value beyond float32 (or NaN, None) is not sent */",
                f"        out[{i}] = (f - f == 0.0f) ? (double)f : (double)NAN;  /* finite */",
                "    }"]
    return out + ["    (void)s;", "}", ""]


def _set_values_source(leaves: list[_Leaf]) -> list[str]:
    """bt_seek_set_values: every parameter from ``v``, in :func:`param_values`' order."""
    out = ["void bt_seek_set_values(bt_seek_state *s, const double *v)", "{"]
    k = 0
    for leaf in leaves:
        for p in leaf.params:
            out.append(f"    s->params.n{leaf.node.index}.{p.name} = ({_ctype(p)})v[{k}];")
            k += 1
    return out + ["    (void)s; (void)v;", "}", ""]


def _set_param_source(leaves: list[_Leaf], followers: dict[str, tuple[str, ...]]) -> list[str]:
    """bt_seek_set_param: a shared parameter set in every node that takes it from the tree file."""
    out = ["int bt_seek_set_param(bt_seek_state *s, const char *name, double value)", "{"]
    by_node = {leaf.node.name: leaf for leaf in leaves}
    for name, node_names in sorted(followers.items()):
        sets = []
        for node_name in node_names:
            leaf = by_node.get(node_name)
            param = next((p for p in leaf.params if p.name == name), None) if leaf is not None else None
            if leaf is not None and param is not None:
                sets.append(f"        s->params.n{leaf.node.index}.{name} = ({_ctype(param)})value;")
        if sets:
            out += [f"    if (strcmp(name, {c_string(name)}) == 0) {{", *sets, "        return 0;", "    }"]
    return out + ["    (void)s; (void)name; (void)value;", "    return -1;", "}", ""]


#: The horizontal beams are the first ones, in the order the runtime's BT_BEAM_* constants give them.
assert RANGE_DIRECTIONS[:4] == HORIZONTAL_BEAMS == ("front", "back", "left", "right") and len(RANGE_DIRECTIONS) == 5
