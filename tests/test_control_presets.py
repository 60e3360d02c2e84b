"""Controller presets (auv_core/data/controllers.toml) against docs/MODEL.md 7.1-7.3, and the small shared blocks."""

import math

import pytest

from auv_core.control import controller_preset, make_controller
from auv_core.control.common import filter_coefficient, sat, wrap_angle
from auv_core.control.presets import available_presets, parameter_specs
from auv_core.params import ParameterError, vehicle_preset

COORDS = ["x", "y", "z", "phi", "theta", "psi"]
AXES = ["u", "v", "w", "p", "q", "r"]


def test_every_preset_is_complete_and_valid():
    for kind in ("dlismc", "pid", "dlpid"):
        names = available_presets(kind)
        assert "paper" in names
        for name in names:
            preset = controller_preset(kind, name)
            assert set(preset) == {s.name for s in parameter_specs(kind)}
            make_controller(kind, preset)  # validates
    assert available_presets("dlismc") == ["paper", "tuned", "auto"] == available_presets("dlpid")
    assert available_presets("pid") == ["paper", "auto"]  # auto: written by auv-cosim tune (docs/TUNING.md)


def test_dlismc_paper_preset_is_table_2_with_the_prescribed_eps():
    p = controller_preset("dlismc", "paper")
    table2 = {
        "alpha1_x": 1e-5, "alpha1_y": 1e-5, "alpha1_z": 1e-4, "alpha2_x": 1e5, "alpha2_y": 1e5, "alpha2_z": 1e5,
        "alpha1_phi": 0.01, "alpha1_theta": 0.01, "alpha2_phi": 5, "alpha2_theta": 5, "alpha1_psi": 0.0099,
        "alpha2_psi": 1.2, "alpha1_u": 0.001, "alpha1_v": 0.001, "alpha1_w": 0.001, "alpha2_u": 1, "alpha2_v": 1,
        "alpha2_w": 1, "alpha1_p": 0.01, "alpha2_p": 0.5, "alpha1_q": 1, "alpha2_q": 1, "alpha1_r": 0.099,
        "alpha2_r": 3,
    }  # fmt: skip
    for key, value in table2.items():
        assert p[key] == value, key
    for c in COORDS:
        assert p[f"eps_{c}"] == 1e-6
    # eps_vel = 2 alpha1nu T_M / I (docs/MODEL.md 7.1), T_M the paper's disturbance amplitudes, I the inertias.
    v = vehicle_preset("standin")
    amplitude = dict(zip(AXES, [10, 9, 3, 4, 2, 6], strict=True))
    inertia = dict(zip(AXES, [v.m0, v.m0, v.m0, v.Ixx, v.Iyy, v.Izz], strict=True))
    for a in AXES:
        assert p[f"eps_{a}"] == pytest.approx(2 * p[f"alpha1_{a}"] * amplitude[a] / inertia[a], rel=1e-15), a
        # ... which satisfies the Lyapunov condition eps > alpha1 (T_M + T_fM) / I without T_fM.
        assert p[f"eps_{a}"] > p[f"alpha1_{a}"] * amplitude[a] / inertia[a]
    assert p["anti_windup"] is False and p["compensate_reaction_torque"] is True
    assert p["nu_d_max_linear"] == 1.5 and p["nu_d_max_angular"] == 1.0
    assert p["nu_dot_filter_time"] == p["nu_d_dot_filter_time"] == 0.05


def test_dlismc_tuned_preset_is_the_one_of_model_md():
    p = controller_preset("dlismc", "tuned")
    for c in COORDS:
        assert p[f"alpha1_{c}"] == 1.0 and p[f"eps_{c}"] == 0.05
        assert p[f"alpha2_{c}"] == (0.3 if c in "xyz" else 1.0)
    for a in AXES:
        assert p[f"alpha1_{a}"] == 1.0 and p[f"eps_{a}"] == 0.1
        assert p[f"alpha2_{a}"] == (2.0 if a in "uvw" else 5.0)


def test_pid_and_dlpid_presets_are_table_2_and_model_md():
    pid = controller_preset("pid", "paper")
    nonzero = {"Kp_x": 435, "Ki_x": 100, "Kd_x": 10, "Kp_y": 1000, "Kd_y": 10, "Kp_z": 1000,
               "Kp_phi": 10000, "Kp_theta": 10000, "Kp_psi": 10000}  # fmt: skip
    for c in COORDS:
        for g in ("Kp", "Ki", "Kd"):
            assert pid[f"{g}_{c}"] == nonzero.get(f"{g}_{c}", 0.0), f"{g}_{c}"
    dlpid = controller_preset("dlpid", "paper")
    nonzero = {
        "Kp_x": 800, "Kp_y": 800, "Kp_z": 50, "Ki_z": 1, "Kp_phi": 200, "Ki_phi": 10, "Kd_phi": 10, "Kp_theta": 100,
        "Ki_theta": 10, "Kp_psi": 130, "Ki_psi": 10, "Kp_u": 3, "Ki_u": 0.005, "Kp_v": 800, "Ki_v": 1, "Kp_w": 50,
        "Ki_w": 5, "Kp_p": 5, "Ki_p": 10, "Kd_p": 2, "Kp_q": 500, "Ki_q": 10, "Kp_r": 20, "Ki_r": 10,
    }  # fmt: skip
    for n in COORDS + AXES:
        for g in ("Kp", "Ki", "Kd"):
            assert dlpid[f"{g}_{n}"] == nonzero.get(f"{g}_{n}", 0.0), f"{g}_{n}"
    tuned = controller_preset("dlpid", "tuned")
    for c in COORDS:
        assert tuned[f"Kp_{c}"] == (0.5 if c in "xyz" else 2.0) and tuned[f"Ki_{c}"] == (0.01 if c in "xyz" else 0.0)
    for a, kp, ki in zip(AXES, [800, 800, 800, 200, 400, 400], [100, 100, 100, 20, 40, 40], strict=True):
        assert (tuned[f"Kp_{a}"], tuned[f"Ki_{a}"]) == (kp, ki)
    assert all(tuned[f"Kd_{n}"] == 0.0 for n in COORDS + AXES)
    for p in (pid, dlpid, tuned):
        assert p["anti_windup"] is False and p["compensate_reaction_torque"] is False


def test_presets_carry_the_vehicle_model_of_the_named_vehicle():
    p = controller_preset("dlismc", "paper")
    assert {k: p[k] for k in vehicle_preset("standin").as_dict()} == vehicle_preset("standin").as_dict()
    pid = controller_preset("pid", "paper")
    assert pid["tau_max"] == 200.0 and "m0" not in pid  # the PID controllers carry only what they use


def test_unknown_kind_or_preset_is_a_clear_error():
    with pytest.raises(KeyError, match="no dlismc preset 'fast'.*have: paper, tuned"):
        controller_preset("dlismc", "fast")
    with pytest.raises(KeyError, match="no controller kind 'lqr'"):
        controller_preset("lqr", "paper")


def test_controller_parameters_are_validated_naming_the_parameter():
    p = controller_preset("dlismc", "tuned")
    for key, value, reason in [
        ("alpha1_q", 0.0, "must be non-zero"),
        ("eps_theta", -1.0, "must be >= 0"),
        ("nu_d_max_angular", 0.0, "must be > 0"),
        ("alpha2_w", math.nan, "is not a finite number"),
        ("anti_windup", 1.0, "must be a Boolean"),
    ]:
        with pytest.raises(ParameterError, match=f"parameter {key} = .* {reason}"):
            make_controller("dlismc", {**p, key: value})
    with pytest.raises(ParameterError, match="parameter gain_x = 1.0 is not a parameter"):
        make_controller("dlismc", {**p, "gain_x": 1.0})
    missing = dict(p)
    del missing["eps_r"]
    with pytest.raises(ParameterError, match="parameter eps_r = None is missing"):
        make_controller("dlismc", missing)


def test_sat_is_linear_inside_and_the_sign_outside():
    assert [sat(s) for s in (-3.0, -1.0, -0.25, 0.0, 0.7, 1.0, 2.5)] == [-1.0, -1.0, -0.25, 0.0, 0.7, 1.0, 1.0]
    assert math.isnan(sat(math.nan))  # a NaN is not masked as +-1


def test_angles_wrap_to_minus_pi_exclusive_pi_inclusive():
    assert wrap_angle(math.pi) == math.pi and wrap_angle(-math.pi) == math.pi
    assert wrap_angle(3 * math.pi) == math.pi
    assert wrap_angle(2 * math.pi - 0.2) == pytest.approx(-0.2, abs=1e-15)
    assert wrap_angle(-7.0) == pytest.approx(-7.0 + 2 * math.pi, abs=1e-15)
    assert wrap_angle(0.3) == 0.3


def test_filter_pole_is_the_exact_discretisation():
    assert filter_coefficient(0.01, 0.05) == math.exp(-0.2)
    assert filter_coefficient(0.01, 0.0) == 0.0
