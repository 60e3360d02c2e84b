"""The sensitivity study (auv_cosim/verification/sensitivity.py): which overrides each variation makes for
each controller, and that the vehicle changes reach the plant and every controller's model of it."""

from __future__ import annotations

import pytest

from auv_core.params import vehicle_preset
from auv_cosim.verification import sensitivity as S


def test_a_model_error_of_the_dlismc_touches_only_its_own_model():
    params = dict(S.overrides("DLISMC model x0.8", "dlismc"))
    assert all(k.startswith("controller.") for k in params if k != "controller.compensate_reaction_torque")
    assert S.overrides("DLISMC model x0.8", "pid") is None and S.overrides("DLISMC model x1.2", "dlpid") is None


def test_the_vehicle_changes_reach_the_plant_and_the_controllers_models():
    v = vehicle_preset()
    d_p = dict(S.overrides("D_p x5", "dlpid"))
    assert d_p["plant.D_p"] == pytest.approx(5 * v.D_p) and d_p["controller.D_p"] == pytest.approx(5 * v.D_p)
    assert d_p["controller.compensate_reaction_torque"] is True
    assert dict(S.overrides("D_p x5, no compensation", "pid"))["controller.compensate_reaction_torque"] is False
    assert "controller.zG" not in dict(S.overrides("zG x2", "pid"))  # PID has no model of zG
    assert dict(S.overrides("zG x2", "dlismc"))["controller.zG"] == pytest.approx(2 * v.zG)
    assert S.overrides("nu_d clip off", "pid") is None
    assert dict(S.overrides("nu_d clip off", "dlpid"))["controller.nu_d_max_angular"] == S.OFF


def test_every_variation_has_runs_in_both_scenes():
    runs = S.sensitivity_runs()
    assert {r.variation for r in runs} == set(S.VARIATIONS)
    assert all({r.case.scene for r in runs if r.variation == v} == {1, 2} for v in S.VARIATIONS)
