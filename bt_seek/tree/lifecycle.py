"""Trees that can end too soon: the seek loop of a tree with no ``Repeat`` above it.

The root's end is the mission's end (docs/tree-files.md, "The lifecycle"): when the root returns
SUCCESS or FAILURE, the runner stops the drone and lands it. A tree written to bt-seek 0.1's docs, whose
seek loop is a Selector under the mission Sequence with no ``Repeat``, therefore ends after its first
decision: it lands, undeclared, a few seconds after take-off. Nothing in the tree is wrong as a tree,
so this is a warning (``validate`` and ``run`` give it), not an error.
"""

from __future__ import annotations

from typing import Any

import py_trees

def decision_nodes(root: py_trees.behaviour.Behaviour) -> list[Any]:
    """The leaves whose start is a decision: a declared ``decision`` kind, and no earlier sibling in the
    same Sequence with one (so the Run of ``[Tumble, Run]`` belongs to the tumble)."""
    out = []
    for node in root.iterate():
        if getattr(node, "decision", None) is None:
            continue
        parent = node.parent
        if isinstance(parent, py_trees.composites.Sequence):
            earlier = parent.children[:parent.children.index(node)]
            if any(getattr(c, "decision", None) for c in earlier):
                continue
        out.append(node)
    return out


#: Where the docs explain it.
LIFECYCLE_DOC = 'docs/tree-files.md, "The lifecycle"'


def _bound(node: Any) -> int | None:
    """How many times ``node`` loops its child: -1 forever, k > 0 that many, None if it is not a Repeat."""
    if isinstance(node, py_trees.decorators.Repeat):
        return int(node.num_success)
    return None


def early_end(root: py_trees.behaviour.Behaviour, lines: dict[str, int | None] | None = None,
              path: str | None = None) -> str | None:
    """The warning for a tree whose root can end, with the drone airborne and no declaration, after a bounded
    number of seek decisions; ``None`` when every seek decision (run, tumble, avoid) is under a ``Repeat`` that
    loops forever, or the tree makes none. ``lines`` maps node names to their lines in ``path``."""
    seekers = [n for n in decision_nodes(root) if getattr(n, "decision", None) not in (None, "declare")]
    for leaf in seekers:
        chain = []
        node = leaf.parent
        while node is not None:
            chain.append(node)
            node = node.parent
        bounds = [b for b in map(_bound, chain) if b is not None]
        if -1 in bounds:
            continue
        top = chain[-2] if len(chain) >= 2 else (chain[-1] if chain else leaf)  # the root's child holding it
        if isinstance(root, py_trees.composites.Sequence) and top is not root:
            target = top
        else:
            target = root
        times = "its first decision" if not bounds else f"{min(bounds)} rounds of its seek loop"
        line = (lines or {}).get(target.name)
        where = f"{path}:{line}: " if path and line else (f"{path}: " if path else "")
        return (f"{where}warning: the tree can end after {times}, with the drone in the air and no declaration: "
                f"'{target.name}' ({type(target).__name__}) is not under a Repeat that loops, and the root's end "
                f"is the mission's end; wrap it as `Repeat: {{num_success: -1, child: ...}}` ({LIFECYCLE_DOC})")
    return None
