"""Kinematics J(eta) of paper Eqs. 1-6 and its inverse (docs/MODEL.md sections 1 and 7.1)."""

import math

import numpy as np
import pytest

from auv_core.kinematics import (
    SingularAttitudeError,
    attitude_transform,
    body_velocity,
    check_pitch,
    eta_dot,
    rotation_matrix,
)

rng = np.random.default_rng(1)
ATTITUDES = [tuple(a) for a in rng.uniform([-1, -1.3, -math.pi], [1, 1.3, math.pi], size=(20, 3))]


def rx(a):
    return np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])


def ry(a):
    return np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])


def rz(a):
    return np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])


@pytest.mark.parametrize("phi,theta,psi", ATTITUDES)
def test_rotation_matrix_is_the_zyx_euler_product(phi, theta, psi):
    R = np.array(rotation_matrix(phi, theta, psi)).reshape(3, 3)
    np.testing.assert_allclose(R, rz(psi) @ ry(theta) @ rx(phi), atol=1e-15)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-15)
    assert np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)


@pytest.mark.parametrize("phi,theta,psi", ATTITUDES)
def test_attitude_transform_maps_body_rates_to_euler_rates(phi, theta, psi):
    # Independent construction: omega_body = Rx^T [phi_dot,0,0] + (Ry Rx)^T [0,theta_dot,0] + (Rz Ry Rx)^T...
    # i.e. the body rates of a ZYX Euler sequence; T must be the inverse of that linear map.
    E = np.column_stack(
        [
            np.array([1.0, 0, 0]),
            rx(phi).T @ np.array([0, 1.0, 0]),
            (ry(theta) @ rx(phi)).T @ np.array([0, 0, 1.0]),
        ]
    )
    T = np.array(attitude_transform(phi, theta)).reshape(3, 3)
    np.testing.assert_allclose(T @ E, np.eye(3), atol=1e-12)


@pytest.mark.parametrize("phi,theta,psi", ATTITUDES)
def test_body_velocity_inverts_eta_dot(phi, theta, psi):
    eta = (1.0, -2.0, 3.0, phi, theta, psi)
    nu = tuple(rng.normal(size=6))
    np.testing.assert_allclose(body_velocity(eta, eta_dot(eta, nu)), nu, atol=1e-12)


def test_virtual_velocity_has_no_singularity_at_yaw_90_degrees():
    # The paper's Eqs. 15-16 divide by cos(psi)cos(theta) and vanish-denominator at psi = 90 deg
    # (docs/MODEL.md 8.7); J^-1 is regular there.
    eta = (0.0, 0.0, 0.0, 0.0, 0.0, math.pi / 2)
    nu = body_velocity(eta, (1.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    np.testing.assert_allclose(nu, (0.0, -1.0, 0.0, 0.0, 0.0, 0.0), atol=1e-15)


def test_pitch_near_ninety_degrees_is_rejected_with_its_time():
    check_pitch(math.pi / 2 - 2e-3)
    with pytest.raises(SingularAttitudeError, match=r"theta = .* at t = 12\.5 s"):
        check_pitch(math.pi / 2 - 0.5e-3, time=12.5)
    with pytest.raises(SingularAttitudeError):
        check_pitch(-math.pi / 2 + 0.5e-3)
