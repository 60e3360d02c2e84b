"""The ablation of the reproduction report: reaction torque, its compensation, model error, eps.

Three studies, each a list of co-simulations through the orchestrator (``systems/<controller>.ssd`` with
the scene's and the preset's parameter sets, then ``component.variable`` overrides). Every run of the
report treats the three controllers alike: reaction-torque compensation on (:data:`ALIKE`) unless the run
varies it.

``reaction_torque``
    The plant's ``reaction_torque_mode`` (``propeller``, ``paper``, ``off``; docs/MODEL.md section 3) with
    the controller's own model of it set to the same mode (the controller compensates what it believes the
    plant does; a mismatch would be a fourth factor), and ``compensate_reaction_torque`` on and off, for
    every controller and preset.
``model_uncertainty``
    Model error of +-20 %, for every controller: the *plant*'s parameters scaled by 0.8 and 1.2 in groups
    (:data:`MODEL_GROUPS`) while each controller keeps its nominal design (side ``plant``); and, for the
    DLISMC, the one controller with a model of its own (Eqs. 22-27 and the compensation), that model
    scaled against the nominal plant (side ``controller``).
``eps``
    The reaching-law gains the paper leaves out (docs/MODEL.md 7.1, 8.10), all scaled by
    :data:`EPS_FACTORS`, for the ``paper`` DLISMC preset.

Each run gives roll and position metrics (:data:`METRICS`), the roll error's convergence time under every
definition of :data:`auv_cosim.metrics.CONVERGENCE_GRID`, and a decimated roll error for the figures.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from auv_core.control.presets import controller_preset
from auv_core.names import AXES, COORDINATES

from ..scenarios import PAPER_CONTROLLERS as CONTROLLERS
from ..scenarios import PAPER_SCENES as SCENES
from ..scenarios import PRESETS, Scenario, gains_run
from .agreement import cosimulate

ALIKE = (("controller.compensate_reaction_torque", True),)
"""The overrides that treat the three controllers alike: each compensates the reaction torque it models
(by default only the DLISMC does)."""
REACTION_TORQUE_MODES = ("propeller", "paper", "off")
CONTROLLER_PRESETS = tuple((kind, preset) for kind in CONTROLLERS for preset in PRESETS
                           if gains_run(kind, preset) == preset)  # fmt: skip
"""Every controller with each gain preset it has (PID has no ``tuned`` one)."""
REACTION_TORQUE_CONTROLLERS = CONTROLLER_PRESETS
MODEL_GROUPS = {
    "mass and inertia (m0, Ixx, Iyy, Izz)": ("m0", "Ixx", "Iyy", "Izz"),
    "damping (dt1, dt2, d1, d2)": ("dt1", "dt2", "d1", "d2"),
    "all (m0, Ixx, Iyy, Izz, zG, dt1, dt2, d1, d2, K_Q)": ("m0", "Ixx", "Iyy", "Izz", "zG", "dt1", "dt2", "d1", "d2",
                                                           "K_Q"),
}  # fmt: skip
"""Parameter groups scaled together (K_Q: the reaction-torque coefficient, of the plant's propeller or of the
controller's compensation)."""
MODEL_FACTORS = (0.8, 1.2)
MODEL_PRESETS = ("paper", "tuned", "auto")
"""The DLISMC presets whose own model is scaled (side ``controller``)."""
EPS_FACTORS = (0.0, 1.0, 10.0)
METRICS = ("phi.rmse", "phi.final_rms", "phi.max_abs", "phi.convergence_time", "position.iae", "position.rmse",
           "position.final_rms", "position.final_max", "reaction_torque.max_abs", "saturated_fraction")  # fmt: skip
"""Recorded per run: roll error (rad), position error (m, m s), |T_f| (N m), largest saturated fraction."""
DECIMATE = 10
"""Every 10th sample of the roll error is kept for the figures."""


@dataclass(frozen=True)
class AblationRun:
    """One co-simulation of a study: the case (overrides included) and the factor levels it stands for."""

    study: str
    case: Scenario
    factors: tuple[tuple[str, Any], ...]

    @property
    def key(self) -> str:
        levels = ",".join(f"{k}={v}" for k, v in self.factors)
        return f"{self.study}:scene{self.case.scene}:{self.case.controller}:{self.case.preset}:{levels}"


def reaction_torque_runs(scenes: Sequence[int] = SCENES) -> list[AblationRun]:
    runs = []
    for scene in scenes:
        for controller, preset in REACTION_TORQUE_CONTROLLERS:
            for mode in REACTION_TORQUE_MODES:
                for compensate in (False, True):
                    params = (("plant.reaction_torque_mode", mode), ("controller.reaction_torque_mode", mode),
                              ("controller.compensate_reaction_torque", compensate))  # fmt: skip
                    runs.append(AblationRun("reaction_torque", Scenario(scene, controller, preset, params),
                                            (("mode", mode), ("compensation", compensate))))  # fmt: skip
    return runs


def _model_run(scene: int, controller: str, preset: str, side: str, group: str, factor: float,
               params: tuple = ()) -> AblationRun:  # fmt: skip
    return AblationRun("model_uncertainty", Scenario(scene, controller, preset, ALIKE + params),
                       (("side", side), ("group", group), ("factor", factor)))  # fmt: skip


def model_uncertainty_runs(scenes: Sequence[int] = SCENES) -> list[AblationRun]:
    """Side ``plant`` for every controller and preset (with one nominal run each), side ``controller`` for
    the DLISMC presets of :data:`MODEL_PRESETS` (their nominal is the plant side's)."""
    from auv_core.params import vehicle_preset

    plant = vehicle_preset().as_dict()
    runs = []
    for scene in scenes:
        for controller, preset in CONTROLLER_PRESETS:
            case = (scene, controller, preset)
            runs.append(_model_run(*case, "none", "none", 1.0))
            for group, names in MODEL_GROUPS.items():
                for factor in MODEL_FACTORS:
                    scaled = tuple((f"plant.{n}", plant[n] * factor) for n in names)
                    runs.append(_model_run(*case, "plant", group, factor, scaled))
            if controller == "dlismc" and preset in MODEL_PRESETS:
                nominal = controller_preset("dlismc", preset)
                for group, names in MODEL_GROUPS.items():
                    for factor in MODEL_FACTORS:
                        scaled = tuple((f"controller.{n}", nominal[n] * factor) for n in names)
                        runs.append(_model_run(*case, "controller", group, factor, scaled))
    return runs


def eps_runs(scenes: Sequence[int] = SCENES) -> list[AblationRun]:
    nominal = controller_preset("dlismc", "paper")
    names = [f"eps_{c}" for c in COORDINATES] + [f"eps_{a}" for a in AXES]
    runs = []
    for scene in scenes:
        for factor in EPS_FACTORS:
            params = tuple((f"controller.{n}", nominal[n] * factor) for n in names) if factor != 1.0 else ()
            runs.append(AblationRun("eps", Scenario(scene, "dlismc", "paper", params), (("factor", factor),)))
    return runs


def ablation_runs(scenes: Sequence[int] = SCENES) -> list[AblationRun]:
    """Every run of the three studies."""
    return reaction_torque_runs(scenes) + model_uncertainty_runs(scenes) + eps_runs(scenes)


def run_ablation(run: AblationRun, stop_time: float = 100.0, step_size: float = 0.01) -> dict[str, Any]:
    """One run: its :data:`METRICS` and the decimated roll error (in a worker process)."""
    from auv_cosim.metrics import convergence_grid, flatten, run_metrics, tracking_errors

    results, info = cosimulate(run.case, stop_time, step_size)
    metrics = run_metrics(results)
    flat = flatten(metrics)
    out = {name: flat[name] for name in METRICS if name in flat}
    out["saturated_fraction"] = max(metrics[f"tau_{a}"]["saturated_fraction"] for a in AXES)
    errors = tracking_errors(results)
    grid = convergence_grid(errors.time, {"phi": errors.eta["phi"]})
    return {
        "key": run.key,
        "metrics": out,
        "roll_convergence": {key: times["phi"] for key, times in grid.items()},
        "time": np.asarray(errors.time[::DECIMATE]),
        "roll_error": np.asarray(errors.eta["phi"][::DECIMATE]),
        "parameters": info.get("parameters", {}),
    }
