"""``bt-seek show``: a tree drawn in the terminal, or as Graphviz DOT."""

from __future__ import annotations

from typing import Any

import py_trees

from ..contracts.behaviour import SeekBehaviour


def _label(node: py_trees.behaviour.Behaviour) -> str:
    kind = type(node).__name__
    if isinstance(node, py_trees.composites.Composite):
        memory = getattr(node, "memory", None)
        flag = "" if memory is None else (" [memory]" if memory else " [reactive]")
        return f"{kind}{flag}"
    if isinstance(node, SeekBehaviour):
        params = ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in vars(node.p).items())
        return f"{kind}({params})" if params else kind
    return kind


def text_tree(root: py_trees.behaviour.Behaviour) -> str:
    """The tree as indented text with box-drawing branches: name, type, memory flag, parameters."""
    lines: list[str] = []

    def walk(node: py_trees.behaviour.Behaviour, prefix: str, last: bool, top: bool) -> None:
        branch = "" if top else ("└── " if last else "├── ")
        label = _label(node)
        text = label if node.name == type(node).__name__ else f"{node.name}  {label}"
        lines.append(f"{prefix}{branch}{text}")
        kids = list(node.children)
        ext = "" if top else ("    " if last else "│   ")
        for i, child in enumerate(kids):
            walk(child, prefix + ext, i == len(kids) - 1, False)

    walk(root, "", True, True)
    return "\n".join(lines) + "\n"


def _dot_label(node: py_trees.behaviour.Behaviour) -> str:
    """The node's name, its type (and memory flag) if the name is not the type, a parameter a line."""
    kind = _label(node).split("(", 1)[0]
    lines = [node.name] if node.name == kind else [node.name, kind]
    if isinstance(node, SeekBehaviour):
        lines += [f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in vars(node.p).items()]
    return "\\n".join(line.replace("\\", "\\\\").replace('"', '\\"') for line in lines)


#: how each kind of node is drawn: composites as boxes (blue with memory, orange reactive: re-checked
#: every tick), decorators as diamonds, conditions as grey ellipses, actions as white ones
_STYLE = {"memory": 'shape=box, style="rounded,filled", fillcolor="#cfe2f3"',
          "reactive": 'shape=box, style="rounded,filled", fillcolor="#fce5cd"',
          "parallel": 'shape=box, style="rounded,filled", fillcolor="#d9ead3"',
          "decorator": 'shape=diamond, style=filled, fillcolor="#eeeeee"',
          "condition": 'shape=ellipse, style=filled, fillcolor="#e6e6e6"',
          "action": "shape=ellipse"}


def _style(node: py_trees.behaviour.Behaviour) -> str:
    if isinstance(node, py_trees.composites.Composite):
        memory = getattr(node, "memory", None)
        return _STYLE["parallel" if memory is None else "memory" if memory else "reactive"]
    if isinstance(node, py_trees.decorators.Decorator):
        return _STYLE["decorator"]
    return _STYLE["condition" if getattr(node, "node_kind", "action") == "condition" else "action"]


def dot_tree(root: py_trees.behaviour.Behaviour, title: str = "tree") -> str:
    """Graphviz DOT of the tree, children left to right in tick order: composites as boxes (blue with
    memory, orange reactive, green parallel), decorators as diamonds, conditions as grey ellipses,
    actions as white ones; each node's parameters under its name."""
    out = [f'digraph "{title}" {{', "  rankdir=TB;", "  ordering=out;",
           '  node [fontname="Helvetica", fontsize=11];']
    ids: dict[int, str] = {}

    def nid(node: Any) -> str:
        return ids.setdefault(id(node), f"n{len(ids)}")

    def walk(node: py_trees.behaviour.Behaviour) -> None:
        out.append(f'  {nid(node)} [{_style(node)}, label="{_dot_label(node)}"];')
        for child in node.children:
            walk(child)
        for child in node.children:
            out.append(f"  {nid(node)} -> {nid(child)};")

    walk(root)
    out.append("}")
    return "\n".join(out) + "\n"
