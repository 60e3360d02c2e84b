"""The controller registry: every controller kind the project knows, read from the ``[<kind>]`` tables of
``auv_core/data/controllers.toml`` (docs/EXTENDING.md).

One entry says where the core is (class ``core`` of ``auv_core/control/<kind>.py``), its FMU's model
identifier, its label and colour in tables and figures, whether it has a C twin and whether the
reproduction report runs it. Commands, figures, systems and builders ask this module, so a new controller
is its core module, its FMU slave and its table in controllers.toml.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from functools import cache
from typing import Any

from ..data_files import load_toml

DATA_FILE = "controllers.toml"
KEYS = {"label": str, "core": str, "fmu": str, "color": str, "c_twin": bool, "report": bool}
"""The registry keys of a ``[<kind>]`` table and their types (its sub-tables are the presets)."""
REQUIRED = ("label", "core", "fmu")


@dataclass(frozen=True)
class Controller:
    """One registered controller kind."""

    kind: str
    label: str
    core: str
    fmu: str
    color: str = ""
    c_twin: bool = False
    report: bool = False

    @property
    def module(self) -> Any:
        """``auv_core.control.<kind>``: ``PARAMETERS``, ``OUTPUT_DEPENDENCIES`` and the core class."""
        return importlib.import_module(f"{__package__}.{self.kind}")

    @property
    def core_class(self) -> type:
        module = self.module
        if not hasattr(module, self.core):
            raise KeyError(f"{DATA_FILE} [{self.kind}]: core = {self.core!r}, but {module.__name__} has no such class")
        return getattr(module, self.core)

    @property
    def fmu_file(self) -> str:
        return f"{self.fmu}.fmu"


@cache
def controllers() -> dict[str, Controller]:
    """Every registered controller, by kind, in the file's order."""
    out = {}
    for kind, table in load_toml(DATA_FILE).items():
        if not isinstance(table, dict):
            continue
        entry = {k: v for k, v in table.items() if not isinstance(v, dict)}
        where = f"{DATA_FILE} [{kind}]"
        missing = [k for k in REQUIRED if k not in entry]
        if missing:
            raise KeyError(f"{where}: no {', '.join(missing)} (a controller's table needs {', '.join(REQUIRED)})")
        for key, value in entry.items():
            if key not in KEYS:
                raise KeyError(f"{where}: unknown key {key!r} (known: {', '.join(KEYS)})")
            if not isinstance(value, KEYS[key]):
                raise KeyError(f"{where}: {key} = {value!r} is not a {KEYS[key].__name__}")
        out[kind] = Controller(kind, **entry)
    return out


def controller(kind: str) -> Controller:
    """The registered controller ``kind``; ``KeyError`` naming the known ones."""
    known = controllers()
    if kind not in known:
        raise KeyError(f"no controller kind {kind!r} in {DATA_FILE} (have: {', '.join(known)})")
    return known[kind]
