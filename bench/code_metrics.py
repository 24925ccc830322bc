"""The core's shape in numbers: the most complex functions (McCabe) and the docstring coverage.

    python bench/code_metrics.py            # the core (bt_seek/)
    python bench/code_metrics.py plugins    # or any folder

Complexity is mccabe's (the decision points of a function, plus one). Docstring coverage counts the
public modules, classes, functions and methods (names without a leading underscore, in modules without
one) that have a docstring; a method that overrides a documented one of a base class in the same
package (``update``, ``on_tick``) counts as documented by its base.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import mccabe

ROOT = Path(__file__).resolve().parents[1]


def complexities(folder: Path) -> list[tuple[int, str]]:
    out = []
    for path in sorted(folder.rglob("*.py")):
        tree = compile(path.read_text(), str(path), "exec", ast.PyCF_ONLY_AST)
        visitor = mccabe.PathGraphingAstVisitor()
        visitor.preorder(tree, visitor)
        for graph in visitor.graphs.values():
            out.append((graph.complexity(), f"{path.relative_to(ROOT)}:{graph.lineno} {graph.entity}"))
    return sorted(out, reverse=True)


def docstrings(folder: Path) -> tuple[int, int, list[str]]:
    documented_names: set[str] = set()
    items: list[tuple[str, bool, str]] = []  # (name, has docstring, where)
    for path in sorted(folder.rglob("*.py")):
        if any(part.startswith("_") and part not in ("__init__.py", "__main__.py") for part in path.relative_to(folder).parts):
            continue
        tree = ast.parse(path.read_text())
        where = str(path.relative_to(ROOT))
        items.append((path.stem, ast.get_docstring(tree) is not None, where))

        def visit(node: ast.AST, prefix: str) -> None:
            for child in ast.iter_child_nodes(node):
                if isinstance(child, (ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)):
                    if child.name.startswith("_"):
                        continue
                    has = ast.get_docstring(child) is not None
                    if has:
                        documented_names.add(child.name)
                    items.append((child.name, has, f"{where}:{child.lineno} {prefix}{child.name}"))
                    if isinstance(child, ast.ClassDef):
                        visit(child, f"{child.name}.")

        visit(tree, "")
    missing = [w for name, has, w in items if not has and name not in documented_names]
    return len(items) - len(missing), len(items), missing


def main() -> int:
    folder = ROOT / (sys.argv[1] if len(sys.argv) > 1 else "bt_seek")
    cx = complexities(folder)
    print(f"McCabe complexity in {folder.relative_to(ROOT)}/: {len(cx)} functions, the most complex:")
    for c, where in cx[:8]:
        print(f"  {c:3d}  {where}")
    above = sum(1 for c, _ in cx if c > 10)
    print(f"  {above} functions above 10 (mccabe's usual limit), median {cx[len(cx) // 2][0]}")
    done, total, missing = docstrings(folder)
    print(f"docstrings: {done} of {total} public modules, classes and functions ({100 * done / total:.1f} %)")
    for w in missing[:20]:
        print(f"  missing: {w}")
    if len(missing) > 20:
        print(f"  ... and {len(missing) - 20} more")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
