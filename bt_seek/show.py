"""``bt-seek show``: a tree drawn in the terminal, or as Graphviz DOT."""

from __future__ import annotations

from typing import Any

import py_trees

from .behaviour import SeekBehaviour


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


def dot_tree(root: py_trees.behaviour.Behaviour, title: str = "tree") -> str:
    """Graphviz DOT of the tree (composites as boxes, decorators as diamonds, leaves as ellipses)."""
    out = [f'digraph "{title}" {{', "  rankdir=TB;", '  node [fontname="Helvetica", fontsize=11];']
    ids: dict[int, str] = {}

    def nid(node: Any) -> str:
        return ids.setdefault(id(node), f"n{len(ids)}")

    for node in root.iterate():
        shape = ("box" if isinstance(node, py_trees.composites.Composite)
                 else "diamond" if isinstance(node, py_trees.decorators.Decorator) else "ellipse")
        label = (node.name + "\\n" + _label(node)).replace('"', '\\"')
        out.append(f'  {nid(node)} [shape={shape}, label="{label}"];')
        for child in node.children:
            out.append(f"  {nid(node)} -> {nid(child)};")
    out.append("}")
    return "\n".join(out) + "\n"
