"""The bundled data files (``auv_core/data/*.toml``: vehicles, scenes, disturbances, controllers), read once.

A module of its own that imports nothing of ``auv_core``, so that every module can read the data (the
parameters, the names' units, the controllers' registry) without an import cycle.
"""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Any

DATA_DIR = Path(__file__).resolve().parent / "data"


def _read_data_files() -> dict[str, dict[str, Any]]:
    tables = {}
    for path in sorted(DATA_DIR.glob("*.toml")):
        with path.open("rb") as f:
            try:
                tables[path.name] = tomllib.load(f)
            except tomllib.TOMLDecodeError as exc:
                raise ValueError(f"{path}: {exc}") from exc
    return tables


# Read once, at import: inside an FMU this package is imported from an extraction folder that the
# importer may delete once that instance is freed, while other FMUs of the process still use the module.
_DATA = _read_data_files()


def load_toml(filename: str) -> dict[str, Any]:
    """One of the bundled data files (``auv_core/data/<filename>``), as a fresh copy."""
    if filename not in _DATA:
        raise FileNotFoundError(f"{DATA_DIR / filename}: no such data file (have: {', '.join(_DATA)})")
    return copy.deepcopy(_DATA[filename])
