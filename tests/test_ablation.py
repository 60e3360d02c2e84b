"""The ablation of the reproduction report (verification/ablation.py) changes what it says it changes."""

from __future__ import annotations

import pytest

from auv_core.control.presets import controller_preset
from auv_cosim.metrics import CONVERGENCE_GRID
from auv_cosim.verification.ablation import (
    ALIKE,
    CONTROLLER_PRESETS,
    EPS_FACTORS,
    MODEL_FACTORS,
    MODEL_GROUPS,
    MODEL_PRESETS,
    REACTION_TORQUE_CONTROLLERS,
    REACTION_TORQUE_MODES,
    eps_runs,
    model_uncertainty_runs,
    reaction_torque_runs,
    run_ablation,
)

SHORT = 5.0


def test_each_reaction_torque_run_gives_the_controller_the_plants_mode():
    runs = reaction_torque_runs()
    assert len(runs) == 2 * len(REACTION_TORQUE_CONTROLLERS) * len(REACTION_TORQUE_MODES) * 2
    assert len({r.key for r in runs}) == len(runs)
    for run in runs:
        p = dict(run.case.parameters)
        f = dict(run.factors)
        assert p["plant.reaction_torque_mode"] == p["controller.reaction_torque_mode"] == f["mode"]
        assert p["controller.compensate_reaction_torque"] is f["compensation"]


def test_model_error_scales_the_plant_for_every_controller_and_the_dlismcs_own_model_against_the_plant():
    from auv_core.params import vehicle_preset

    runs = model_uncertainty_runs()
    plant = vehicle_preset().as_dict()
    assert len({r.key for r in runs}) == len(runs)
    for side, controllers in (("plant", CONTROLLER_PRESETS), ("controller", [("dlismc", p) for p in MODEL_PRESETS])):
        perturbed = [r for r in runs if dict(r.factors)["side"] == side]
        assert len(perturbed) == 2 * len(controllers) * len(MODEL_GROUPS) * len(MODEL_FACTORS)
        assert {(r.case.controller, r.case.preset) for r in perturbed} == set(controllers)
        for run in perturbed:
            f = dict(run.factors)
            scaled = {k: v for k, v in run.case.parameters if k not in dict(ALIKE)}
            assert {k.split(".")[0] for k in scaled} == {side}  # the other side keeps its nominal values
            names = {k.split(".")[1] for k in scaled}
            assert names == set(MODEL_GROUPS[f["group"]])
            nominal = plant if side == "plant" else controller_preset("dlismc", run.case.preset)
            for name in names:
                assert scaled[f"{side}.{name}"] == pytest.approx(nominal[name] * f["factor"], rel=1e-15)
    # One nominal run per controller, preset and scene; every run treats the three controllers alike.
    assert sum(dict(r.factors)["side"] == "none" for r in runs) == 2 * len(CONTROLLER_PRESETS)
    assert all(dict(r.case.parameters)["controller.compensate_reaction_torque"] is True for r in runs)


def test_eps_runs_scale_every_reaching_gain():
    for run in eps_runs():
        factor = dict(run.factors)["factor"]
        assert factor in EPS_FACTORS
        values = dict(run.case.parameters)
        if factor == 1.0:
            assert values == {}
            continue
        assert len(values) == 12 and all(k.startswith("controller.eps_") for k in values)
        nominal = controller_preset("dlismc", "paper")
        assert all(v == nominal[k.removeprefix("controller.")] * factor for k, v in values.items())


def _one(runs, **levels):
    return next(r for r in runs if all(dict(r.factors)[k] == v for k, v in levels.items()))


def test_the_overrides_reach_the_cosimulation_and_change_the_run(fmu_paths):
    scene1 = [r for r in reaction_torque_runs((1,)) if r.case.controller == "dlismc" and r.case.preset == "tuned"]
    off_on = run_ablation(_one(scene1, mode="off", compensation=True), SHORT)
    off_off = run_ablation(_one(scene1, mode="off", compensation=False), SHORT)
    prop_on = run_ablation(_one(scene1, mode="propeller", compensation=True), SHORT)
    prop_off = run_ablation(_one(scene1, mode="propeller", compensation=False), SHORT)
    # The master applied the overrides (run.json's parameters).
    assert prop_on["parameters"]["plant"]["reaction_torque_mode"] == "propeller"
    assert prop_on["parameters"]["controller"]["compensate_reaction_torque"] is True
    # Compensating a reaction torque the model says is zero changes nothing, bit for bit ...
    assert off_on["metrics"] == off_off["metrics"]
    assert (off_on["roll_error"] == off_off["roll_error"]).all()
    # ... while with the propeller's torque the plant sees T_f and compensation changes the roll.
    assert off_off["metrics"]["reaction_torque.max_abs"] == 0.0
    assert prop_off["metrics"]["reaction_torque.max_abs"] > 1.0
    assert prop_on["metrics"]["phi.rmse"] != prop_off["metrics"]["phi.rmse"]
    # A model error of the controller changes the run; the plant is untouched.
    mu = [r for r in model_uncertainty_runs((1,)) if r.case.preset == "tuned" and r.case.controller == "dlismc"]
    nominal = run_ablation(_one(mu, group="none"), SHORT)
    heavy = run_ablation(_one(mu, side="controller", group=next(iter(MODEL_GROUPS)), factor=1.2), SHORT)
    assert heavy["parameters"]["controller"]["m0"] == pytest.approx(1.2 * 215.0)
    assert "m0" not in heavy["parameters"].get("plant", {})
    assert heavy["metrics"]["position.iae"] != nominal["metrics"]["position.iae"]
    light = run_ablation(_one(mu, side="plant", group=next(iter(MODEL_GROUPS)), factor=0.8), SHORT)
    assert light["parameters"]["plant"]["m0"] == pytest.approx(0.8 * 215.0)
    assert light["parameters"]["controller"]["m0"] == 215.0
    assert light["metrics"]["position.iae"] != nominal["metrics"]["position.iae"]
    assert set(nominal["roll_convergence"]) == {d.key for d in CONVERGENCE_GRID}
