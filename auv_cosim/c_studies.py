"""The studies on the C twins, generated from the Python ones so that the two cannot drift.

``studies/robustness_c.toml`` is ``studies/robustness.toml`` with every system and parameter set taken from
``systems/c/`` (the same closed loops on the C twins, docs/C_FMU.md) instead of ``systems/``, and its own
name (so its results file is its own); cases, draws, seed, metrics, fixed values and plots are the Python
study's, line for line, comments included. ``auv-cosim systems --refresh`` rewrites it (with the C systems
it runs), and a test fails when the committed file is not what this module makes of the Python study.

The rewriting is textual, so the file keeps the Python study's comments; it is checked by reading both
files: every value other than the study's name, description, plot title and the paths is equal.
"""

from __future__ import annotations

import re
import tomllib
from pathlib import Path
from typing import Any

from .project import PROJECT_ROOT
from .systems import C_SYSTEMS

STUDIES_DIR = PROJECT_ROOT / "studies"
C_STUDIES = {"robustness.toml": "robustness_c.toml", "robustness_wide.toml": "robustness_wide_c.toml"}
"""Python study -> its C twin, in ``studies/``."""
SUFFIX = "_c"
PYTHON_SYSTEMS = '"../systems/'
"""How a study in studies/ names a file of systems/ (relative to itself)."""


class StudyTwinError(ValueError):
    """A Python study that this module cannot turn into its C twin (it says which line)."""


def _header(source: str) -> str:
    return (f"# GENERATED from studies/{source} by `auv-cosim systems --refresh` (auv_cosim/c_studies.py): the same\n"
            "# study on the C twins (systems/c/, docs/C_FMU.md), whose closed loops equal the Python ones bit for\n"
            "# bit (tests/test_c_twins.py), so its metrics are the Python study's; it runs several times faster\n"
            "# (benchmarks/master_benchmark.py measures it). Edit the Python study, not this file.\n#\n")  # fmt: skip


def c_study_text(source: Path, target: str | None = None) -> str:
    """The C twin of the study file ``source`` (module docstring); ``target``: its file name (comments that
    name the Python study's file name it instead)."""
    text = source.read_text(encoding="utf-8")
    target = target or C_STUDIES.get(source.name, source.stem + SUFFIX + source.suffix)
    out: list[str] = []
    table = ""
    for number, line in enumerate(text.splitlines(keepends=True), 1):
        stripped = line.strip()
        if stripped.startswith("#"):
            line = line.replace(f"studies/{source.name}", f"studies/{target}")
        elif stripped.startswith("["):
            table = stripped.strip("[]")
        elif table == "study" and re.match(r'name\s*=\s*"', stripped):
            line = re.sub(r'"([^"]*)"', lambda m: f'"{m.group(1)}{SUFFIX}"', line, count=1)
        elif table == "study" and re.match(r'description\s*=\s*"', stripped):
            line = line.replace('"', '"C twins; ', 1)
        elif table == "plot" and re.match(r'title\s*=\s*"', stripped):
            line = line.replace('"', '"C twins: ', 1)
        if PYTHON_SYSTEMS in line and not stripped.startswith("#"):
            line = line.replace(PYTHON_SYSTEMS, f"{PYTHON_SYSTEMS}{C_SYSTEMS}/")
        elif "systems/" in line and not stripped.startswith("#"):
            raise StudyTwinError(f"{source}:{number}: a path into systems/ not written as {PYTHON_SYSTEMS}...")
        out.append(line)
    result = _header(source.name) + "".join(out)
    _check(tomllib.loads(text), tomllib.loads(result), source)
    return result


def _check(python: dict[str, Any], c: dict[str, Any], source: Path) -> None:
    """Every value of the two studies is equal but the name, the description, the plot title and the paths
    into systems/, which point into systems/c/ and name files that exist there."""

    def normal(node: Any, c_side: bool) -> Any:
        if isinstance(node, dict):
            return {k: normal(v, c_side) for k, v in node.items()}
        if isinstance(node, list):
            return [normal(v, c_side) for v in node]
        if c_side and isinstance(node, str) and node.startswith("../systems/"):
            if not node.startswith(f"../systems/{C_SYSTEMS}/") or not (source.parent / node).is_file():
                raise StudyTwinError(f"{source}: its C twin names {node}, which is not a file of systems/{C_SYSTEMS}/")
            return node.replace(f"/{C_SYSTEMS}/", "/", 1)
        return node

    study = c["study"]
    study["name"] = study["name"].removesuffix(SUFFIX)
    study["description"] = study.get("description", "").removeprefix("C twins; ")
    if "title" in c.get("plot", {}):
        c["plot"]["title"] = c["plot"]["title"].removeprefix("C twins: ")
    if normal(python, False) != normal(c, True):
        raise StudyTwinError(f"{source}: its C twin differs in more than the systems (a bug of c_studies.py)")


def write_c_studies(studies_dir: Path = STUDIES_DIR) -> list[Path]:
    """Write every C twin study next to its Python study; return their paths."""
    paths = []
    for source, target in C_STUDIES.items():
        path = studies_dir / target
        path.write_text(c_study_text(studies_dir / source, target), encoding="utf-8")
        paths.append(path)
    return paths
