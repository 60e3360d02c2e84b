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
