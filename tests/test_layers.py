"""The layers point one way (README.md, Layout): ``auv_core`` and the engine ``orchestrator`` import nothing
of the application ``auv_cosim``; the engine knows nothing about AUVs (no ``auv_core``, no ``fmus``); ``fmus``
imports only ``auv_core`` of the project. Every import counts, also one inside a function."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("auv_core", "orchestrator", "auv_cosim", "fmus")
FORBIDDEN = {
    "auv_core": {"orchestrator", "auv_cosim", "fmus"},
    "orchestrator": {"auv_core", "auv_cosim", "fmus"},
    "fmus": {"orchestrator", "auv_cosim"},
    "auv_cosim": set(),
}


def project_imports(path: Path, package: str) -> set[str]:
    """The top-level project packages a module imports (relative imports resolved against its package)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name.split(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                names.add(package)  # a relative import stays inside its own package
            elif node.module:
                names.add(node.module.split(".")[0])
    return names & set(PACKAGES)


def modules(package: str) -> list[Path]:
    return sorted(p for p in (ROOT / package).rglob("*.py") if "__pycache__" not in p.parts)


@pytest.mark.parametrize("package", PACKAGES)
def test_a_layer_imports_only_the_layers_below_it(package):
    offending = {
        str(path.relative_to(ROOT)): sorted(project_imports(path, package) & FORBIDDEN[package])
        for path in modules(package)
    }
    assert {k: v for k, v in offending.items() if v} == {}


def test_the_import_scanner_sees_imports_inside_functions(tmp_path):
    module = tmp_path / "m.py"
    module.write_text("import os\n\ndef f():\n    from orchestrator.execution import simulate\n    import fmus.build\n")
    assert project_imports(module, "auv_core") == {"orchestrator", "fmus"}
    # and the application does depend on the engine and the core (the check is not vacuous)
    used = set().union(*(project_imports(p, "auv_cosim") for p in modules("auv_cosim")))
    assert {"orchestrator", "auv_core", "fmus"} <= used


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def module_imports(path: Path, known: set[str] = frozenset()) -> set[str]:
    """The modules a module imports at run time (inside functions too; not under ``if TYPE_CHECKING``), as
    dotted names; ``from . import x`` is an import of the submodule ``x`` when ``x`` is one of ``known``, not of
    the package (which Python imports first whatever its content: a package is no dependency of its parts)."""
    tree = ast.parse(path.read_text(), filename=str(path))
    typing_only = {
        id(n)
        for node in ast.walk(tree)
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test)
        for n in ast.walk(node)
    }
    name = module_name(path)
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    names: set[str] = set()
    for node in ast.walk(tree):
        if id(node) in typing_only:
            continue
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            module = ".".join([*base, *([node.module] if node.module else [])])
            for alias in node.names:
                names.add(f"{module}.{alias.name}" if f"{module}.{alias.name}" in known else module)
    return names


def import_cycles(package: str) -> list[list[str]]:
    """The strongly connected components of more than one module in ``package``'s import graph (Tarjan)."""
    paths = {module_name(p): p for p in modules(package)}
    graph = {m: sorted(n for n in module_imports(p, set(paths)) if n in paths and n != m) for m, p in paths.items()}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    cycles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in graph:
        if v not in index:
            visit(v)
    return cycles


@pytest.mark.parametrize("package", PACKAGES)
def test_no_package_has_an_import_cycle(package):
    assert import_cycles(package) == []


def test_the_cycle_finder_finds_a_cycle_through_an_import_inside_a_function(tmp_path, monkeypatch):
    pkg = tmp_path / "cyc"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from .b import f\n")
    (pkg / "b.py").write_text("def f():\n    from . import c\n")
    (pkg / "c.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .b import f\n"
                              "import cyc.a\n")  # fmt: skip
    (pkg / "d.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .a import x\n")
    monkeypatch.setattr(__import__(__name__), "ROOT", tmp_path)
    assert import_cycles("cyc") == [["cyc.a", "cyc.b", "cyc.c"]]


def test_ssp_reads_files_without_the_fmu_layer_or_the_algorithms():
    imported = module_imports(ROOT / "orchestrator" / "ssp.py")
    engine = {"orchestrator.fmu", "orchestrator.algorithms", "orchestrator.wiring", "orchestrator.exchange"}
    assert not imported & engine
