"""Where the project's files are: one place for the paths the application uses."""

from __future__ import annotations

from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parent.parent
SYSTEMS_DIR = PROJECT_ROOT / "systems"
PARAMETERS_DIR = SYSTEMS_DIR / "parameters"
DOCS_DIR = PROJECT_ROOT / "docs"
FMU_BUILD_DIR = PROJECT_ROOT / "build" / "fmus"
