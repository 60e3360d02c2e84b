"""The sensitivity study of the reproduction report: where the DLISMC's advantage comes from.

The DLISMC's velocity loop inverts the plant's nominal model (Eqs. 22-27); PID and DLPID have no model
feedforward. And the roll claims rest on a small reaction torque ((K_Q/K_T) D_p tau_max = 4.29 N m) against
a restoring moment zG m0 g = 105.5 N m/rad. So each controller with its ``auto`` gains (each at its best;
at these gains the verdicts do not move with the step, see :mod:`.steps`) runs both scenes on the C twins
with one change at a time (:data:`VARIATIONS`):

* the DLISMC's own model off by -20 % and +20 % against the nominal plant (the controllers without a
  model run their nominal case there);
* the nu_d clip (1.5 m/s, 1 rad/s; not in the paper) off for both dual-loop controllers;
* the vehicle's zG halved and doubled, the propeller diameter D_p doubled and five times (plant and every
  controller's model of it together: a different vehicle, not a model error), and the Coriolis factor 2 as
  the paper prints it (docs/MODEL.md 2);
* D_p five times without compensation (the reaction torque as the paper lets the DLPID meet it).

Every run compensates the reaction torque as the matrix does, unless the variation says otherwise.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from auv_core.control.presets import controller_preset
from auv_core.params import vehicle_preset
from auv_cosim.scenarios import PAPER_CONTROLLERS as CONTROLLERS
from auv_cosim.scenarios import PAPER_SCENES as SCENES
from auv_cosim.scenarios import Scenario

from .ablation import ALIKE
from .steps import C_SYSTEMS_DIR, RECORD

PRESET = "auto"
MODEL = ("m0", "Ixx", "Iyy", "Izz", "zG", "dt1", "dt2", "d1", "d2", "K_Q")
"""The DLISMC's model parameters scaled together for its model error (as the ablation's group ``all``)."""
OFF = 1e6
"""A nu_d limit no virtual velocity reaches: the clip off."""
VARIATIONS = (
    "nominal", "DLISMC model x0.8", "DLISMC model x1.2", "nu_d clip off", "zG x0.5", "zG x2", "D_p x2", "D_p x5",
    "Coriolis factor 2", "D_p x5, no compensation",
)  # fmt: skip
METRICS = ("position.final_rms", "position.iae", "phi.rmse", "phi.final_rms", "phi.max_abs",
           "reaction_torque.max_abs")  # fmt: skip


def overrides(variation: str, kind: str) -> tuple[tuple[str, Any], ...] | None:
    """The ``component.variable`` overrides of ``variation`` for ``kind`` (with the matrix's compensation);
    None when the variation does not apply to it (a model error of a controller without a model, the clip of
    one without nu_d)."""
    plant = vehicle_preset().as_dict()
    own = controller_preset(kind, PRESET)
    compensate = (("controller.compensate_reaction_torque", True),)
    if variation == "nominal":
        return ALIKE
    if variation.startswith("DLISMC model"):
        if kind != "dlismc":
            return None
        f = float(variation.rsplit("x", 1)[1])
        return ALIKE + tuple((f"controller.{n}", own[n] * f) for n in MODEL)
    if variation == "nu_d clip off":
        if "nu_d_max_linear" not in own:
            return None
        return ALIKE + (("controller.nu_d_max_linear", OFF), ("controller.nu_d_max_angular", OFF))
    if variation.startswith(("zG", "D_p")):
        name, _, rest = variation.partition(" x")
        f = float(rest.split(",")[0])
        out = [(f"plant.{name}", plant[name] * f)]
        if name in own:
            out.append((f"controller.{name}", own[name] * f))
        if variation.endswith("no compensation"):
            compensate = (("controller.compensate_reaction_torque", False),)
        return compensate + tuple(out)
    if variation == "Coriolis factor 2":
        return ALIKE + (("plant.c_cor", 2),) + ((("controller.c_cor", 2),) if "c_cor" in own else ())
    raise ValueError(f"unknown sensitivity variation {variation!r}")


@dataclass(frozen=True)
class SensitivityRun:
    variation: str
    case: Scenario


def sensitivity_runs(scenes: Sequence[int] = SCENES) -> list[SensitivityRun]:
    runs = []
    for variation in VARIATIONS:
        for scene in scenes:
            for kind in CONTROLLERS:
                params = overrides(variation, kind)
                if params is not None:
                    runs.append(SensitivityRun(variation, Scenario(scene, kind, PRESET, params)))
    return runs


def run_sensitivity(run: SensitivityRun, stop_time: float = 100.0, step_size: float = 0.01) -> dict[str, Any]:
    """One run on the C twins (in a worker process): its metrics and whether its roll converges."""
    from auv_cosim.metrics import DEFAULT_CONVERGENCE, convergence_time, flatten, run_metrics, tracking_errors
    from orchestrator.execution import RunSettings, run_system

    case = run.case
    outcome = run_system(case.system(C_SYSTEMS_DIR),
                         settings=RunSettings(stop_time=stop_time, step_size=step_size, record=RECORD),
                         parameter_sets=case.parameter_sets(C_SYSTEMS_DIR), parameters=case.overrides())  # fmt: skip
    if outcome.error is not None:
        raise outcome.error
    flat = flatten(run_metrics(outcome.results))
    e = tracking_errors(outcome.results)
    d = DEFAULT_CONVERGENCE
    roll = convergence_time(e.time, e.eta["phi"], d.band_of("phi"), d.dwell, d.entry)
    return {"variation": run.variation, "scene": case.scene, "controller": case.controller, "preset": case.preset,
            "parameters": dict(case.parameters), "metrics": {k: flat[k] for k in METRICS if k in flat},
            "roll_convergence": roll}  # fmt: skip


def evaluate(entries: Sequence[Mapping[str, Any]] | None) -> dict[str, Any]:
    """Per variation and scene: each controller's final-20 s RMS position error and roll RMS, and the
    DLISMC's final error over the best baseline's (below 1: its edge survives)."""
    if not entries:
        return {"present": False, "rows": []}
    by = {(e["variation"], e["scene"], e["controller"]): e for e in entries}
    rows = []
    for variation in VARIATIONS:
        for scene in sorted({e["scene"] for e in entries}):
            nominal = {k: by.get(("nominal", scene, k)) for k in CONTROLLERS}
            runs = {k: by.get((variation, scene, k)) or nominal[k] for k in CONTROLLERS}
            if any(r is None for r in runs.values()):
                continue
            final = {k: r["metrics"]["position.final_rms"] for k, r in runs.items()}
            best = min(final[k] for k in CONTROLLERS if k != "dlismc")
            rows.append({
                "variation": variation, "scene": scene,
                "applies": {k: (variation, scene, k) in by for k in CONTROLLERS},
                "final_rms": final, "roll_rms": {k: r["metrics"]["phi.rmse"] for k, r in runs.items()},
                "roll_final_rms": {k: r["metrics"]["phi.final_rms"] for k, r in runs.items()},
                "roll_converges": {k: r["roll_convergence"] is not None for k, r in runs.items()},
                "reaction_torque_max": {k: r["metrics"].get("reaction_torque.max_abs") for k, r in runs.items()},
                "edge": final["dlismc"] / best if best > 0 else None,
            })  # fmt: skip
    return {"present": True, "preset": PRESET, "rows": rows}
