"""The shape of the code: modules, the longest functions and the largest classes.

``python scripts/house.py [PACKAGE_DIR]`` (default ``swarmphys``). Lengths are
source lines from ``def``/``class`` to the last line of the body (``ast``'s
``end_lineno - lineno + 1``), docstrings and comments included.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path


def measure(root: Path) -> dict:
    functions, classes, modules = [], [], []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root.parent).as_posix()
        tree = ast.parse(path.read_text(encoding="utf-8"))
        modules.append((rel, len(path.read_text(encoding="utf-8").splitlines())))
        for node in ast.walk(tree):
            span = getattr(node, "end_lineno", 0) - getattr(node, "lineno", 0) + 1
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                functions.append((span, f"{rel}:{node.lineno} {node.name}"))
            elif isinstance(node, ast.ClassDef):
                classes.append((span, f"{rel}:{node.lineno} {node.name}"))
    return {"modules": modules, "functions": sorted(functions, reverse=True),
            "classes": sorted(classes, reverse=True)}


def main(argv: list[str]) -> int:
    root = Path(argv[0] if argv else "swarmphys")
    m = measure(root)
    print(f"{len(m['modules'])} modules, {sum(n for _, n in m['modules'])} lines")
    print("longest functions:")
    for span, where in m["functions"][:5]:
        print(f"  {span:>4}  {where}")
    print("largest classes:")
    for span, where in m["classes"][:5]:
        print(f"  {span:>4}  {where}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
