"""The import picture of docs/reference/layout.md: each layer imports only layers
below it, and pygame only in ``viz``. Read from the source with ``ast``, lazy
imports inside functions included, annotation-only imports (``if TYPE_CHECKING:``)
left out."""

import ast
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "swarmphys"

LEVELS = [
    ("errors", "core.jit"),   # core.jit: numba only; every layer declares kernels with it
    ("output.files",),
    ("spec",),
    ("sensing",),
    ("core",),
    ("swarmphys",),
    ("output",),
    ("experiments", "viz"),
    ("envs",),
    ("tools",),
    ("cli",),
    ("__main__",),
]
"""Bottom to top, as in docs/reference/layout.md. ``swarmphys`` is the package's
``__init__`` (the top-level names); a unit names a module or a folder, the longest
match wins. A unit may import any unit on a lower level, none on its own or above."""

LEVEL = {unit: n for n, units in enumerate(LEVELS) for unit in units}


def unit_of(module: str) -> str:
    """Layer unit of ``swarmphys.a.b...``: the longest listed prefix after ``swarmphys.``."""
    parts = module.split(".")[1:]
    for k in range(len(parts), 0, -1):
        name = ".".join(parts[:k])
        if name in LEVEL:
            return name
    return "swarmphys"


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or \
        (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(tree: ast.AST):
    """Import nodes at run time: every one but those under ``if TYPE_CHECKING:``."""
    todo = [tree]
    while todo:
        node = todo.pop()
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child):
                todo.extend(child.orelse)
                continue
            if isinstance(child, (ast.Import, ast.ImportFrom)):
                yield child
            todo.append(child)


def imported_modules(path: Path) -> list[tuple[int, str]]:
    """(line, module) for every swarmphys module ``path`` imports at run time;
    ``from package import name`` counts as the module ``package.name`` when that
    is a module file."""
    me = module_name(path)
    package = me.split(".") if path.name == "__init__.py" else me.split(".")[:-1]
    out = []
    for node in _imports(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names]
            continue
        base = package[:len(package) - node.level + 1] if node.level else []
        target = ".".join(base + ([node.module] if node.module else []))
        for alias in node.names:
            sub = f"{target}.{alias.name}"
            is_module = (PACKAGE.parent / Path(*sub.split("."))).with_suffix(".py").is_file() \
                or (PACKAGE.parent / Path(*sub.split(".")) / "__init__.py").is_file()
            out.append((node.lineno, sub if is_module else target))
    return out


SOURCES = sorted(PACKAGE.rglob("*.py"))


def test_every_module_has_a_layer():
    for path in SOURCES:
        name = module_name(path)
        assert name == "swarmphys" or unit_of(name) != "swarmphys", name


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: module_name(p))
def test_each_layer_imports_only_layers_below_it(path):
    me = unit_of(module_name(path))
    wrong = []
    for line, module in imported_modules(path):
        if module != "swarmphys" and not module.startswith("swarmphys."):
            continue
        them = unit_of(module)
        if them != me and LEVEL[them] >= LEVEL[me]:
            where = path.relative_to(PACKAGE.parent)
            wrong.append(f"{where}:{line} ({me}) imports {module} ({them})")
    assert not wrong, "\n".join(wrong)


def test_pygame_only_in_viz():
    """Neither ``import pygame`` nor ``import_module("pygame")`` outside viz/."""
    wrong = []
    for path in SOURCES:
        if unit_of(module_name(path)) == "viz":
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for line, module in imported_modules(path):
            if module.split(".")[0] == "pygame":
                wrong.append(f"{path}:{line}")
        for node in ast.walk(tree):
            if isinstance(node, ast.Constant) and node.value == "pygame":
                wrong.append(f"{path}:{node.lineno} names pygame")
    assert not wrong, wrong


def test_the_checker_sees_a_wrong_import(tmp_path, monkeypatch):
    """A core module importing viz, lazily inside a function, is caught; the same
    import under ``if TYPE_CHECKING:`` is not, and a sibling layer is refused."""
    pkg = tmp_path / "swarmphys"
    for folder in ("core", "viz", "experiments"):
        (pkg / folder).mkdir(parents=True)
        (pkg / folder / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "viz" / "draw.py").write_text("")
    (pkg / "experiments" / "plot.py").write_text("from ..viz import draw\n")
    (pkg / "core" / "world.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from ..viz.draw import x\n"
        "def f():\n    from ..viz import draw\n")
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", pkg)
    assert imported_modules(pkg / "core" / "world.py") == [(1, "typing"), (5, "swarmphys.viz.draw")]
    with pytest.raises(AssertionError, match=r"world.py:5 \(core\) imports swarmphys.viz.draw"):
        test_each_layer_imports_only_layers_below_it(pkg / "core" / "world.py")
    with pytest.raises(AssertionError,
                       match=r"\(experiments\) imports swarmphys.viz.draw \(viz\)"):
        test_each_layer_imports_only_layers_below_it(pkg / "experiments" / "plot.py")
