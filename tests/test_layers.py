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
    ("errors", "jit", "interrupts"),   # jit: numba only; every layer declares kernels with it
    ("output.files", "core.physics.substeps"),  # the substep rules: the scenario's too
    ("spec",),
    ("sensing",),
    ("behaviors",),
    ("core.swarm",),
    ("core.physics",),
    ("core.records",),
    ("core.paths",),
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
    ("swarmphys.core.paths.whole_run", "swarmphys.output.report"):
        "run_batch() and reports_of(): each run's report, built by the same report code",
    ("swarmphys.core.paths.whole_run", "swarmphys.core.simulation"):
        "run_batch(): a run the compiled path does not model goes to Simulation",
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


# --- lazy import cycles ---------------------------------------------------------------------

KNOWN_CYCLES = {
    # new with the compiled path (issue 22): whole_run falls back to Simulation (lazily);
    # since the top-level names are imported on first use (issue 24), the package and
    # output's report are no longer part of it; the compiled step (compiled_step.py) calls
    # whole_run's kernels and Simulation steps through it, so it is part of it too, and
    # so is stepped_worlds, the compiled step's Python side
    frozenset({"swarmphys.core.paths.compiled_step", "swarmphys.core.simulation",
               "swarmphys.core.paths.stepped_worlds", "swarmphys.core.paths.whole_run"}),
    # new with the scoring rule (issue 21): fit and scoring call each other, lazily
    frozenset({"swarmphys.experiments.reproduce.fit", "swarmphys.experiments.reproduce.scoring"}),
}
"""The import cycles allowed today, each through an import inside a function: issue 25
item 3 removes them by cutting the files along their jobs (``core/physics/world.py`` ↔
``core/physics/contacts.py`` went when the World class moved to ``core/physics/bodies.py``;
``spec/scenario.py`` ↔ ``spec/behaviors.py`` when the limits moved to
``spec/limits.py``). Fixing one means removing it here (the test below fails on a stale
entry)."""


def import_graph(package: Path) -> dict[str, set[str]]:
    """Module → the swarmphys modules it imports at run time, lazily or not."""
    sources = sorted(package.rglob("*.py"))
    names = {module_name(p) for p in sources}
    return {module_name(p): {m for _, m in imported_modules(p)
                             if m in names and m != module_name(p)} for p in sources}


def cycles(graph: dict[str, set[str]]) -> set[frozenset[str]]:
    """The modules that import each other, directly or through others: the strongly
    connected components of more than one module (Tarjan's algorithm, iteratively)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: set[frozenset[str]] = set()
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            v, children = work[-1]
            w = next(children, None)
            if w is not None:
                if w not in index:
                    index[w] = low[w] = len(index)
                    stack.append(w)
                    on_stack.add(w)
                    work.append((w, iter(sorted(graph[w]))))
                elif w in on_stack:
                    low[v] = min(low[v], index[w])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[v])
            if low[v] == index[v]:
                component = set()
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    component.add(w)
                    if w == v:
                        break
                if len(component) > 1:
                    found.add(frozenset(component))
    return found


def test_no_import_cycles_but_the_known_ones():
    found = cycles(import_graph(PACKAGE))
    new = [sorted(c) for c in found - KNOWN_CYCLES]
    gone = [sorted(c) for c in KNOWN_CYCLES - found]
    assert not new, f"import cycles (lazy imports inside functions included): {new}"
    assert not gone, f"no longer cycles, remove them from KNOWN_CYCLES: {gone}"


def test_the_cycle_finder_sees_a_lazy_cycle_and_a_long_one(tmp_path, monkeypatch):
    pkg = tmp_path / "swarmphys"
    (pkg / "core").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "core" / "__init__.py").write_text("")
    (pkg / "core" / "a.py").write_text("from . import b\n")
    (pkg / "core" / "b.py").write_text("def f():\n    from .a import x\n")    # a ↔ b, lazily
    (pkg / "core" / "c.py").write_text("from .d import y\n")
    (pkg / "core" / "d.py").write_text("from typing import TYPE_CHECKING\n"
                                       "if TYPE_CHECKING:\n    from .c import z\n"
                                       "from .e import w\n")
    (pkg / "core" / "e.py").write_text("def g():\n    from swarmphys.core import c\n")
    (pkg / "core" / "f.py").write_text("from . import a\n")                  # not in a cycle
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", pkg)
    assert cycles(import_graph(pkg)) == {
        frozenset({"swarmphys.core.a", "swarmphys.core.b"}),
        frozenset({"swarmphys.core.c", "swarmphys.core.d", "swarmphys.core.e"})}
    (pkg / "core" / "e.py").write_text("")
    assert cycles(import_graph(pkg)) == {frozenset({"swarmphys.core.a", "swarmphys.core.b"})}


# --- docs/reference/layout.md lists every module --------------------------------------------

LAYOUT = PACKAGE.parent / "docs" / "reference" / "layout.md"


def listed_modules(text: str) -> set[str]:
    """The module paths (``core/physics/world.py``) that open a row of layout.md's "Every module"
    table."""
    import re

    section = text.split("## Every module", 1)[1].split("\n## ", 1)[0]
    return set(re.findall(r"^\| `([\w/]+\.py)` \|", section, flags=re.M))


def test_layout_lists_every_module():
    actual = {p.relative_to(PACKAGE).as_posix() for p in SOURCES}
    listed = listed_modules(LAYOUT.read_text(encoding="utf-8"))
    assert not actual - listed, f"modules missing from {LAYOUT.name}: {sorted(actual - listed)}"
    assert not listed - actual, f"{LAYOUT.name} lists modules that do not exist: " \
                                f"{sorted(listed - actual)}"


def test_the_built_in_behaviors_are_behaviors_modules():
    """The behavior registry (spec) finds the built-in behaviors by module name, as it
    finds the sensors: each is a module of the behaviors layer, and every built-in
    behavior is defined in one."""
    from swarmphys.spec.behaviors import BUILTIN_BEHAVIORS, registered_behaviors

    assert BUILTIN_BEHAVIORS
    for module in BUILTIN_BEHAVIORS:
        assert unit_of(module) == "behaviors", module
    trusted = {e.fn.__module__ for e in registered_behaviors().values() if e.trusted}
    assert trusted == set(BUILTIN_BEHAVIORS)


def test_the_kept_controller_name_is_the_controller_module():
    """``swarmphys.core.controller`` (the examples' import) is the module itself."""
    import importlib

    kept = importlib.import_module("swarmphys.core.controller")
    from swarmphys.core.swarm import controller

    assert kept is controller and kept.Controller is controller.Controller


def test_the_built_in_sensors_are_sensing_modules():
    """The sensor registry (spec) finds the built-in sensors by module name, as plugins
    (docs/reference/layout.md): each is a module of the sensing layer, which imports the
    registry, never the other way."""
    from swarmphys.spec.sensors import BUILTIN_SENSORS, registered_sensors

    assert BUILTIN_SENSORS
    for module in BUILTIN_SENSORS:
        assert unit_of(module) == "sensing", module
    homes = {entry.cls.__module__ for entry in registered_sensors().values()}
    assert set(BUILTIN_SENSORS) <= homes


def test_the_kernel_digest_reads_every_kernel_file():
    """Every kernel's cache key holds a digest of the kernel files (``jit.kernel_digest``);
    a file it could not find would count as empty, and its edits would leave stale
    machine code in the cache. The digest is the SHA-256 of every name of
    ``jit.KERNEL_MODULES`` and its file's text, each file found in the package."""
    import hashlib

    from swarmphys import jit

    h = hashlib.sha256()
    for name in jit.KERNEL_MODULES:
        path = PACKAGE.joinpath(*name.split(".")).with_suffix(".py")
        assert path.is_file(), name
        h.update(name.encode())
        h.update(path.read_bytes())
    assert jit.kernel_digest() == h.hexdigest()
