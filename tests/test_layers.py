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

LAZY_UPWARD = {
    ("swarmphys.core.simulation", "swarmphys.output.report"):
        "Simulation.report(): the dict --report writes, built by output's one report code",
    ("swarmphys.core.simulation", "swarmphys.viz.render"):
        "Simulation.render(mode): the viewer's drawing, pygame loaded on the first call",
    ("swarmphys.core.whole_run", "swarmphys.output.report"):
        "run_batch(): each run's report, built by the same report code",
}
"""The only imports of a higher layer, each inside a method (never at module level),
so that the core's import picture stays as the table says: ``import swarmphys`` loads
neither (tests/test_layers.py checks that in a fresh interpreter)."""


def lazy_lines(path: Path) -> set[int]:
    """Lines of the imports inside a function or method of ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return {node.lineno for fn in ast.walk(tree)
            if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef))
            for node in ast.walk(fn) if isinstance(node, (ast.Import, ast.ImportFrom))}


def test_every_module_has_a_layer():
    for path in SOURCES:
        name = module_name(path)
        assert name == "swarmphys" or unit_of(name) != "swarmphys", name


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: module_name(p))
def test_each_layer_imports_only_layers_below_it(path):
    me = unit_of(module_name(path))
    wrong = []
    lazy = lazy_lines(path)
    for line, module in imported_modules(path):
        if module != "swarmphys" and not module.startswith("swarmphys."):
            continue
        if (module_name(path), module) in LAZY_UPWARD and line in lazy:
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


def test_the_lazy_upward_imports_are_lazy_and_listed(tmp_path, monkeypatch):
    """A listed upward import at module level is still refused."""
    pkg = tmp_path / "swarmphys"
    for folder in ("core", "output"):
        (pkg / folder).mkdir(parents=True)
        (pkg / folder / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "output" / "report.py").write_text("")
    (pkg / "core" / "simulation.py").write_text(
        "from ..output.report import build_report\n"
        "def report():\n    from ..output.report import build_report\n")
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", pkg)
    with pytest.raises(AssertionError, match=r"simulation.py:1 \(core\) imports") as e:
        test_each_layer_imports_only_layers_below_it(pkg / "core" / "simulation.py")
    assert "simulation.py:3" not in str(e.value)


def test_importing_the_package_loads_neither_viz_nor_the_report_nor_pygame():
    """Stepping a Simulation needs neither; report() and render() load them."""
    import subprocess

    code = (
        "import sys, os\n"
        "os.environ['SDL_VIDEODRIVER'] = 'dummy'\n"
        "import swarmphys\n"
        "sim = swarmphys.Simulation(swarmphys.load_scenario('square9', ['max_steps=3']))\n"
        "sim.run()\n"
        "bad = [m for m in ('swarmphys.viz', 'swarmphys.output.report', 'pygame')"
        " if m in sys.modules]\n"
        "assert not bad, bad\n"
        "sim.report()\n"
        "assert 'swarmphys.output.report' in sys.modules\n"
        "assert 'pygame' not in sys.modules\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
