"""Reference.fmu standalone: the paper's scenes, their analytic derivatives, and custom paths."""

import math

import numpy as np
import pytest

COORDS = ["x", "y", "z", "phi", "theta", "psi"]
W = 0.025 * math.pi


def scene1(t):
    """Paper Section 4.2, typed from the text."""
    return (
        [10 * math.sin(W * t), 10 * math.cos(W * t), 0.25 * t + 1, 0.0, math.atan(1 / math.pi), W * t],
        [10 * W * math.cos(W * t), -10 * W * math.sin(W * t), 0.25, 0.0, 0.0, W],
        [-10 * W**2 * math.sin(W * t), -10 * W**2 * math.cos(W * t), 0.0, 0.0, 0.0, 0.0],
    )


def scene2(t):
    """Paper Section 4.3."""
    return (
        [0.25 * t, 10 * math.sin(W * t), 0.0, 0.0, 0.0, math.cos(W * t)],
        [0.25, 10 * W * math.cos(W * t), 0.0, 0.0, 0.0, -W * math.sin(W * t)],
        [0.0, -10 * W**2 * math.sin(W * t), 0.0, 0.0, 0.0, -(W**2) * math.cos(W * t)],
    )


def sample(ref, h, n):
    names = [f"{c}_d{s}" for s in ("", "_dot", "_ddot") for c in COORDS]
    rows = [ref.get(names)]
    for _ in range(n):
        ref.step(h)
        rows.append(ref.get(names))
    return np.array(rows)


@pytest.mark.parametrize("number,formula", [(1, scene1), (2, scene2)])
def test_scene_outputs_and_derivatives_match_the_papers_formulas(fmu, number, formula):
    ref = fmu("Reference", "reference")
    ref.initialize({"scene": number})
    h = 0.25
    rows = sample(ref, h, 400)  # 0..100 s
    expected = np.array([sum(formula(k * h), []) for k in range(401)])
    np.testing.assert_allclose(rows, expected, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("number", [1, 2])
def test_derivatives_agree_with_finite_differences_of_the_outputs(fmu, number):
    ref = fmu("Reference", "reference")
    ref.initialize({"scene": number})
    h = 1e-3
    rows = sample(ref, h, 2000)
    pos, vel, acc = rows[:, :6], rows[:, 6:12], rows[:, 12:]
    fd_vel = (pos[2:] - pos[:-2]) / (2 * h)
    fd_acc = (vel[2:] - vel[:-2]) / (2 * h)
    np.testing.assert_allclose(fd_vel, vel[1:-1], atol=1e-6)
    np.testing.assert_allclose(fd_acc, acc[1:-1], atol=1e-6)


def test_scene_zero_takes_the_coefficient_parameters(fmu):
    ref = fmu("Reference", "reference")
    custom = {
        "scene": 0,
        **{"x_d_offset": 2.0, "x_d_rate": 0.5, "x_d_amplitude": 3.0, "x_d_omega": 0.2, "x_d_phase": 0.1},
        **{"y_d_amplitude": 0.0, "y_d_omega": 0.0, "y_d_phase": 0.0, "z_d_offset": -4.0, "z_d_rate": 0.0},
        **{"theta_d_offset": 0.0, "psi_d_rate": 0.0, "psi_d_amplitude": 0.7, "psi_d_omega": 1.5},
    }
    ref.initialize(custom)
    ref.step(0.5, 20)
    t = 10.0
    assert ref.get(["x_d", "x_d_dot", "x_d_ddot"]) == pytest.approx(
        [
            2 + 0.5 * t + 3 * math.sin(0.2 * t + 0.1),
            0.5 + 0.6 * math.cos(0.2 * t + 0.1),
            -0.12 * math.sin(0.2 * t + 0.1),
        ],
        rel=1e-13,
    )
    assert ref.get(["y_d", "z_d", "theta_d"]) == [0.0, -4.0, 0.0]
    assert ref.get1("psi_d_ddot") == pytest.approx(-0.7 * 1.5**2 * math.sin(1.5 * t), rel=1e-12)


def test_changing_a_coefficient_of_a_built_in_scene_is_an_error_not_ignored(fmu):
    from fmpy.fmi1 import FMICallException

    ref = fmu("Reference", "reference")
    ref.set({"scene": 2, "x_d_rate": 0.9})
    ref.slave.setupExperiment(startTime=0.0)
    ref.slave.enterInitializationMode()
    with pytest.raises(FMICallException):
        ref.slave.exitInitializationMode()
    assert "x_d_rate" in ref.log_text and "scene = 0" in ref.log_text
