"""The folder layout is the layer diagram of docs/architecture.md ("Layers"): a module imports
only its own layer and the layers below, and no two modules import each other, directly or
round a loop.  The imports are read from the source (every ``import`` statement, also the
ones inside functions), so a lazy import cannot hide an upward edge."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "gearcore"

#: Top to bottom; a module belongs to the first (longest) prefix that names it.  The same
#: list, in the same order, is the diagram of docs/architecture.md.
LAYERS = [
    ("commands", ["gearcore.__main__", "gearcore.app"]),
    ("sweeps", ["gearcore.dataset"]),
    ("scenarios", ["gearcore.scenario"]),
    ("fmus", ["gearcore.fmi"]),
    ("dynamics", ["gearcore.dynamics"]),
    ("stiffness", ["gearcore.stiffness"]),
    ("geometry and signals", ["gearcore.geometry", "gearcore.signals"]),
    ("base", ["gearcore.base", "gearcore"]),
]


def module_name(path: Path) -> str:
    parts = list(path.relative_to(REPO).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def layer_of(module: str) -> int:
    best = None
    for rank, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            if module == prefix or module.startswith(prefix + "."):
                if best is None or len(prefix) > best[1]:
                    best = (rank, len(prefix))
    if best is None:
        raise AssertionError(f"{module} has no layer: add its folder to LAYERS and to the "
                             "diagram of docs/architecture.md")
    return best[0]


def imports(path: Path, modules: set) -> list:
    """``(line, imported gearcore module)`` of every import statement of ``path``.

    ``from pkg import name`` imports the module ``pkg.name`` when that is a module, else
    ``pkg``; a relative import is resolved against the file's package."""
    me = module_name(path)
    package = me if path.name == "__init__.py" else me.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names if a.name.split(".")[0] == "gearcore"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[:len(package.split(".")) - node.level + 1]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            if source.split(".")[0] != "gearcore":
                continue
            for alias in node.names:
                full = f"{source}.{alias.name}"
                found.append((node.lineno, full if full in modules else source))
    return found


def graph(root: Path = PACKAGE) -> dict:
    """module -> list of (file, line, imported module), over every module under ``root``."""
    files = {module_name(p): p for p in sorted(root.rglob("*.py"))}
    edges = {}
    for name, path in files.items():
        edges[name] = [(path.relative_to(REPO), line, target)
                       for line, target in imports(path, set(files))
                       if target != name and target in files]
    return edges


def upward_imports(edges: dict) -> list:
    bad = []
    for name, out in edges.items():
        for path, line, target in out:
            if name == "gearcore" or target == "gearcore":
                continue  # the package root holds only __version__ and imports nothing (below)
            if layer_of(target) < layer_of(name):
                bad.append(f"{path}:{line}: {name} ({LAYERS[layer_of(name)][0]}) imports {target} "
                           f"({LAYERS[layer_of(target)][0]}, a layer above)")
    return bad


def cycles(edges: dict) -> list:
    """Every import loop, as the chain of imports that closes it.

    A package's ``__init__`` that imports its own submodules is not a loop with a submodule
    importing a sibling through the package (``from . import x``): the target is ``x``."""
    loops, state, stack = [], {}, []

    def visit(name):
        state[name] = "open"
        for path, line, target in edges.get(name, ()):
            stack.append(f"{path}:{line}: {name} imports {target}")
            if state.get(target) == "open":
                start = next(i for i, s in enumerate(stack) if s.split(": ")[1].startswith(target + " "))
                loops.append(" -> ".join(stack[start:]))
            elif target not in state:
                visit(target)
            stack.pop()
        state[name] = "done"

    for name in sorted(edges):
        if name not in state:
            visit(name)
    return loops


def missing_imports(root: Path = PACKAGE, others=()) -> list:
    """Every import of a gearcore module that no file provides (a lazy import inside a
    function fails only when it runs, so a module moved without its callers shows here)."""
    files = {module_name(p) for p in sorted(root.rglob("*.py"))}
    bad = []
    for path in [*sorted(root.rglob("*.py")), *others]:
        for line, target in imports(path, files):
            if target not in files:
                bad.append(f"{path.relative_to(REPO)}:{line}: imports {target}, which no file provides")
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            # the package root holds only __version__: any other name from it is a lost module
            if isinstance(node, ast.ImportFrom) and node.module == "gearcore" and not node.level:
                for alias in node.names:
                    if alias.name != "__version__" and f"gearcore.{alias.name}" not in files:
                        bad.append(f"{path.relative_to(REPO)}:{node.lineno}: imports gearcore.{alias.name}, "
                                   "which no file provides")
    return bad


def test_every_imported_gearcore_module_exists():
    others = [p for d in ("tests", "benchmarks", "examples", "system_models")
              for p in sorted((REPO / d).rglob("*.py"))]
    bad = missing_imports(others=others)
    assert not bad, "imports of modules that do not exist:\n" + "\n".join(bad)


def _top_level_imports(path: Path) -> set:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and not node.level:
            names.add(node.module.split(".")[0])
    return names


def test_the_fmu_bootstrap_needs_only_the_standard_library():
    """The module an FMU's entry script imports first runs before gearcore is importable and
    before the host's packages are known (docs/architecture.md, "pythonfmu workarounds"): the
    standard library only.  The slave scripts take their framework and physics from gearcore
    (numpy inside a guarded import), never from a top-level module a host could shadow."""
    import sys

    slaves = PACKAGE / "fmi" / "slaves"
    boot = _top_level_imports(slaves / "bootstrap.py")
    assert boot <= set(sys.stdlib_module_names), f"bootstrap.py imports {sorted(boot - set(sys.stdlib_module_names))}"
    for script in sorted(slaves.glob("Gearcore*.py")):
        other = _top_level_imports(script) - set(sys.stdlib_module_names) - {"gearcore", "numpy"}
        assert not other, f"{script.name} imports {sorted(other)}"


def test_every_module_has_a_layer():
    for name in graph():
        layer_of(name)


def test_no_module_imports_a_layer_above():
    bad = upward_imports(graph())
    assert not bad, "upward imports:\n" + "\n".join(bad)


def test_no_import_cycle():
    loops = cycles(graph())
    assert not loops, "import cycles:\n" + "\n".join(loops)


def test_the_package_root_imports_nothing():
    # every layer may read gearcore.__version__ because the root imports no layer
    assert not imports(PACKAGE / "__init__.py", set()), "gearcore/__init__.py must import nothing"


def test_the_diagram_names_every_layer_folder():
    text = (REPO / "docs" / "architecture.md").read_text()
    diagram = text.split("## Layers", 1)[1].split("```")[1]
    shown = re.findall(r"gearcore/[\w/]+(?:\.py)?", diagram)
    for _, prefixes in LAYERS:
        for prefix in prefixes:
            if prefix == "gearcore":
                continue
            path = prefix.replace(".", "/")
            assert any(s.rstrip("/") in (path, path + ".py") for s in shown), \
                f"docs/architecture.md's layer diagram does not show {path}"
    # and top to bottom in the order of LAYERS
    order = [min(diagram.find(p.replace(".", "/")) for p in prefixes if p != "gearcore")
             for _, prefixes in LAYERS[:-1]]
    assert order == sorted(order), "the diagram lists the layers in another order than LAYERS"


@pytest.mark.parametrize("case", ["upward", "cycle"])
def test_the_check_names_the_offending_import(tmp_path, case):
    """A scratch copy of two modules: an upward import and a loop are named by file and line."""
    pkg = tmp_path / "gearcore"
    for sub in ("base", "app", "signals"):
        (pkg / sub).mkdir(parents=True)
        (pkg / sub / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "app" / "cli.py").write_text("from ..base import errors\n")
    if case == "upward":
        (pkg / "base" / "errors.py").write_text("import os\nfrom ..app.cli import main\n")
    else:
        (pkg / "base" / "errors.py").write_text("")
        (pkg / "signals" / "a.py").write_text("from . import b\n")
        (pkg / "signals" / "b.py").write_text("def f():\n    from .a import x\n")
    global REPO
    saved, REPO = REPO, tmp_path
    try:
        edges = graph(pkg)
        if case == "upward":
            assert upward_imports(edges) == [
                f"{Path('gearcore/base/errors.py')}:2: gearcore.base.errors (base) imports "
                "gearcore.app.cli (commands, a layer above)"]
        else:
            assert upward_imports(edges) == []
            assert cycles(edges) == [
                f"{Path('gearcore/signals/a.py')}:1: gearcore.signals.a imports gearcore.signals.b -> "
                f"{Path('gearcore/signals/b.py')}:2: gearcore.signals.b imports gearcore.signals.a"]
    finally:
        REPO = saved
