"""The paper's scenarios as files: which system and which parameter sets a (scene, controller, preset) runs.

One place maps a scenario to ``systems/<controller>.ssd`` with ``systems/parameters/scene<k>.ssv`` and the
controller's gain preset ``systems/parameters/<controller>_<preset>.ssv`` (the engine's naming convention
for presets, :func:`orchestrator.ssp.preset_parameter_set`). ``compare``, the verification, the report and
the sweeps' study files all go through it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from auv_core.control.registry import controllers
from auv_core.params import load_toml

from .project import SYSTEMS_DIR

# The two registries every command, figure and report reads (docs/EXTENDING.md): the controllers of
# auv_core/data/controllers.toml ([<kind>] tables, auv_core.control.registry) and the scenes of
# auv_core/data/scenes.toml ([scene.<k>] tables).
CONTROLLERS = {kind: entry.label for kind, entry in controllers().items()}
"""Every registered controller kind (system file stem) and its label in tables and figures."""
PAPER_CONTROLLERS = {kind: entry.label for kind, entry in controllers().items() if entry.report}
"""The controllers the reproduction report runs (``report = true``): the paper's DLISMC, PID and DLPID."""
COLORS = {entry.label: entry.color for entry in controllers().values() if entry.color}
"""Label -> matplotlib colour of each controller that names one."""
SCENE_TABLES: dict[int, dict[str, Any]] = {int(k): v for k, v in sorted(load_toml("scenes.toml")["scene"].items(),
                                                                         key=lambda kv: int(kv[0]))}  # fmt: skip
SCENES = tuple(SCENE_TABLES)
"""Every scene of scenes.toml, ascending."""
PAPER_SCENES = tuple(k for k, v in SCENE_TABLES.items() if v.get("report"))
"""The scenes the reproduction report runs (``report = true``): the paper's Scenes 1 and 2."""


def first_figure(scene: int) -> int:
    """The paper's number of the scene's first figure (7 for Scene 1, 14 for Scene 2); 1 for a scene the paper
    does not have."""
    return int(SCENE_TABLES.get(scene, {}).get("first_figure", 1))


def scene_description(scene: int) -> str:
    return str(SCENE_TABLES.get(scene, {}).get("description", f"Scene {scene}"))


PRESETS = ("paper", "tuned", "auto")
"""Gain presets of ``auv_core/data/controllers.toml`` that the comparison runs: the paper's Table 2, the
hand-set ``tuned`` ones (docs/MODEL.md 7.1, 7.3) and ``auto``, each controller at its best by automatic
tuning on Scene 1 (``auv-cosim tune studies/tune.toml``, docs/TUNING.md)."""


def gains_run(controller: str, preset: str) -> str:
    """The preset whose gains ``controller`` runs when a comparison asks for ``preset``: its own, else ``paper``
    (the PID has no hand-set ``tuned`` gains), as :func:`preset_file` resolves the parameter sets."""
    from auv_core.control.presets import available_presets

    return preset if preset in available_presets(controller) else "paper"


def paper_gains_note(preset: str) -> str:
    """`` (PID: paper gains)`` for a preset some controllers lack, to go into a figure's title; else ``""``."""
    lacking = [label for kind, label in PAPER_CONTROLLERS.items() if gains_run(kind, preset) != preset]
    return f" ({', '.join(lacking)}: paper gains)" if lacking else ""


def system_file(controller: str, systems_dir: Path = SYSTEMS_DIR) -> Path:
    """The closed loop of Figure 6 with this controller: ``systems/<controller>.ssd``."""
    return systems_dir / f"{controller}.ssd"


def scene_file(scene: int, systems_dir: Path = SYSTEMS_DIR) -> Path:
    return systems_dir / "parameters" / f"scene{scene}.ssv"


def preset_file(controller: str, preset: str, systems_dir: Path = SYSTEMS_DIR) -> tuple[Path, str]:
    """The controller's parameter set for ``preset`` and the preset it holds: a controller without that
    preset (PID has no ``tuned`` one) runs its ``paper`` gains, and says so."""
    from orchestrator.ssp import preset_parameter_set  # here: the command line imports this module for PRESETS

    path = preset_parameter_set(system_file(controller, systems_dir), preset)
    if path.is_file():
        return path, preset
    return preset_parameter_set(system_file(controller, systems_dir), "paper"), "paper"


@dataclass(frozen=True)
class Scenario:
    """One closed loop: a paper scene, a controller, a gain preset and ``component.variable`` overrides."""

    scene: int
    controller: str
    preset: str = "paper"
    parameters: tuple[tuple[str, Any], ...] = ()

    @property
    def name(self) -> str:
        extra = "".join(f",{k}={v}" for k, v in self.parameters)
        return f"scene{self.scene}-{self.controller}-{self.preset}{extra}"

    @property
    def label(self) -> str:
        return CONTROLLERS.get(self.controller, self.controller)

    def overrides(self, **more: Any) -> dict[str, Any]:
        return {**dict(self.parameters), **more}

    def system(self, systems_dir: Path = SYSTEMS_DIR) -> Path:
        return system_file(self.controller, systems_dir)

    def gains(self, systems_dir: Path = SYSTEMS_DIR) -> tuple[Path, str]:
        """The gain preset's parameter set and the preset it holds (see :func:`preset_file`)."""
        return preset_file(self.controller, self.preset, systems_dir)

    def parameter_sets(self, systems_dir: Path = SYSTEMS_DIR, strict: bool = True) -> list[Path]:
        """Scene, then gains; ``strict``: refuse a preset the controller does not have."""
        gains, used = self.gains(systems_dir)
        if strict and used != self.preset:
            from orchestrator.errors import ParameterError

            raise ParameterError(f"{self.controller} has no {self.preset!r} parameter set ({gains.parent})")
        return [scene_file(self.scene, systems_dir), gains]
