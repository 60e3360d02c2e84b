"""Where the project's files are: one place for the paths the application uses."""

from __future__ import annotations

from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parent.parent
SYSTEMS_DIR = PROJECT_ROOT / "systems"
PARAMETERS_DIR = SYSTEMS_DIR / "parameters"
DOCS_DIR = PROJECT_ROOT / "docs"
FMU_BUILD_DIR = PROJECT_ROOT / "build" / "fmus"

SOURCE_FOLDERS = ("auv_core", "auv_cosim", "orchestrator", "fmus", "systems", "studies", "tests", "docs", "benchmarks",
                  "examples", ".git", ".ci", ".venv")  # fmt: skip
"""The project's own folders: never an output folder (their files go into FMUs, releases and the suite)."""


def _protect_sources() -> None:
    from orchestrator.outputs import protect

    protect(PROJECT_ROOT, exact=True)  # its new subfolders (results/ ...) are outputs; the root itself is not
    for name in SOURCE_FOLDERS:
        if (PROJECT_ROOT / name).exists():
            protect(PROJECT_ROOT / name)


_protect_sources()
