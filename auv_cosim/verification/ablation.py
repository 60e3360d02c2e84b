"""The ablation of the reproduction report: reaction torque, its compensation, model uncertainty, eps.

Three studies, each a list of co-simulations through the orchestrator (``systems/<controller>.ssd`` with
the scene's and the preset's parameter sets, then ``component.variable`` overrides):

``reaction_torque``
    The plant's ``reaction_torque_mode`` (``propeller``, ``paper``, ``off``; docs/MODEL.md section 3) with the
    controller's own model of it set to the same mode (the controller compensates what it believes the
    plant does; a mismatch would be a fourth factor), and ``compensate_reaction_torque`` on and off, for
    every controller and preset.
``model_uncertainty``
    The DLISMC's model parameters (the ones it uses in Eqs. 22-27 and in the compensation) scaled by 0.8
    and 1.2 against the plant, which keeps its nominal values: the paper's robustness claim. Groups:
    :data:`MODEL_GROUPS`.
``eps``
    The reaching-law gains the paper leaves out (docs/MODEL.md 7.1, 8.10), all scaled by :data:`EPS_FACTORS`,
    for the ``paper`` DLISMC preset.

Each run gives roll and position metrics (:data:`METRICS`) and a decimated roll error for the figures.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from auv_core.control.presets import controller_preset
from auv_core.names import AXES, COORDINATES

from ..scenarios import SCENES, Scenario
from .agreement import cosimulate

REACTION_TORQUE_MODES = ("propeller", "paper", "off")
REACTION_TORQUE_CONTROLLERS = (("dlismc", "paper"), ("dlismc", "tuned"), ("pid", "paper"), ("dlpid", "paper"),
                               ("dlpid", "tuned"))  # fmt: skip
MODEL_GROUPS = {
    "mass and inertia (m0, Ixx, Iyy, Izz)": ("m0", "Ixx", "Iyy", "Izz"),
    "damping (dt1, dt2, d1, d2)": ("dt1", "dt2", "d1", "d2"),
    "all (m0, Ixx, Iyy, Izz, zG, dt1, dt2, d1, d2, K_Q)": ("m0", "Ixx", "Iyy", "Izz", "zG", "dt1", "dt2", "d1", "d2",
                                                           "K_Q"),
}  # fmt: skip
"""Controller-model parameter groups scaled together (K_Q: the reaction-torque coefficient of its compensation)."""
MODEL_FACTORS = (0.8, 1.2)
MODEL_PRESETS = ("paper", "tuned")
EPS_FACTORS = (0.0, 1.0, 10.0)
METRICS = ("phi.rmse", "phi.final_rms", "phi.max_abs", "phi.convergence_time", "position.iae", "position.rmse",
           "position.final_rms", "reaction_torque.max_abs", "saturated_fraction")  # fmt: skip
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


def model_uncertainty_runs(scenes: Sequence[int] = SCENES) -> list[AblationRun]:
    runs = []
    for scene in scenes:
        for preset in MODEL_PRESETS:
            nominal = controller_preset("dlismc", preset)
            runs.append(
                AblationRun(
                    "model_uncertainty", Scenario(scene, "dlismc", preset), (("group", "none"), ("factor", 1.0))
                )
            )
            for group, names in MODEL_GROUPS.items():
                for factor in MODEL_FACTORS:
                    params = tuple((f"controller.{n}", nominal[n] * factor) for n in names)
                    runs.append(AblationRun("model_uncertainty", Scenario(scene, "dlismc", preset, params),
                                            (("group", group), ("factor", factor))))  # fmt: skip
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
    from auv_cosim.metrics import run_metrics, tracking_errors

    results, info = cosimulate(run.case, stop_time, step_size)
    metrics = run_metrics(results)
    flat = {f"{g}.{k}": v for g, values in metrics.items() for k, v in values.items()}
    out = {name: flat[name] for name in METRICS if name in flat}
    out["saturated_fraction"] = max(metrics[f"tau_{a}"]["saturated_fraction"] for a in AXES)
    errors = tracking_errors(results)
    return {
        "key": run.key,
        "metrics": out,
        "time": np.asarray(errors.time[::DECIMATE]),
        "roll_error": np.asarray(errors.eta["phi"][::DECIMATE]),
        "parameters": info.get("parameters", {}),
    }
