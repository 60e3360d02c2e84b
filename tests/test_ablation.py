"""The ablation of the reproduction report (verification/ablation.py) changes what it says it changes."""

from __future__ import annotations

import pytest

from auv_core.control.presets import controller_preset
from auv_cosim.verification.ablation import (
    EPS_FACTORS,
    MODEL_FACTORS,
    MODEL_GROUPS,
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


def test_model_uncertainty_scales_only_the_controllers_model_by_the_factor():
    runs = model_uncertainty_runs()
    perturbed = [r for r in runs if dict(r.factors)["group"] != "none"]
    assert len(perturbed) == 2 * 2 * len(MODEL_GROUPS) * len(MODEL_FACTORS)
    for run in perturbed:
        f = dict(run.factors)
        nominal = controller_preset("dlismc", run.case.preset)
        scaled = {k.removeprefix("controller."): v for k, v in run.case.parameters}
        assert all(not k.startswith("plant.") for k, _ in run.case.parameters)
        assert set(scaled) == set(MODEL_GROUPS[f["group"]])
        for name, value in scaled.items():
            assert value == pytest.approx(nominal[name] * f["factor"], rel=1e-15)
            assert value != nominal[name]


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
    mu = [r for r in model_uncertainty_runs((1,)) if r.case.preset == "tuned"]
    nominal = run_ablation(_one(mu, group="none"), SHORT)
    heavy = run_ablation(_one(mu, group=next(iter(MODEL_GROUPS)), factor=1.2), SHORT)
    assert heavy["parameters"]["controller"]["m0"] == pytest.approx(1.2 * 215.0)
    assert "m0" not in heavy["parameters"].get("plant", {})
    assert heavy["metrics"]["position.iae"] != nominal["metrics"]["position.iae"]
