"""The shape of the code: modules, the longest functions and the largest classes.

``python scripts/house.py [PACKAGE_DIR]`` (default ``swarmphys``). Two lengths
each: ``span``, source lines from ``def``/``class`` to the last line of the
body (``ast``'s ``end_lineno - lineno + 1``), docstrings and comments
included; and ``code``, the lines of that span that hold code, without
docstrings, comments and blank lines.
"""

from __future__ import annotations

import ast
import io
import sys
import tokenize
from pathlib import Path


def _code_lines(text: str, tree: ast.AST) -> set[int]:
    """Lines holding a token of code (not a comment, not blank), less the lines of
    docstrings (string-constant expression statements)."""
    skip = {tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT,
            tokenize.DEDENT, tokenize.ENCODING, tokenize.ENDMARKER}
    lines = set()
    for tok in tokenize.generate_tokens(io.StringIO(text).readline):
        if tok.type not in skip:
            lines.update(range(tok.start[0], tok.end[0] + 1))
    for node in ast.walk(tree):
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant) \
                and isinstance(node.value.value, str):
            lines.difference_update(range(node.lineno, node.end_lineno + 1))
    return lines


def measure(root: Path) -> dict:
    functions, classes, modules = [], [], []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root.parent).as_posix()
        text = path.read_text(encoding="utf-8")
        tree = ast.parse(text)
        code = _code_lines(text, tree)
        modules.append((rel, len(text.splitlines())))
        for node in ast.walk(tree):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
                span = node.end_lineno - node.lineno + 1
                n = len(code & set(range(node.lineno, node.end_lineno + 1)))
                row = (span, n, f"{rel}:{node.lineno} {node.name}")
                (classes if isinstance(node, ast.ClassDef) else functions).append(row)
    return {"modules": modules, "functions": functions, "classes": classes}


def main(argv: list[str]) -> int:
    root = Path(argv[0] if argv else "swarmphys")
    m = measure(root)
    print(f"{len(m['modules'])} modules, {sum(n for _, n in m['modules'])} lines")
    for title, rows in (("functions", m["functions"]), ("classes", m["classes"])):
        for key, label in ((0, "span"), (1, "code")):
            print(f"longest {title} by {label} lines (span / code):")
            for row in sorted(rows, key=lambda r: r[key], reverse=True)[:5]:
                print(f"  {row[0]:>4} / {row[1]:>4}  {row[2]}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
