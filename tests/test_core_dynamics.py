"""Dynamics of paper Eq. 10 (docs/MODEL.md section 2) and the reaction torque of section 3, without FMI."""

import math

import numpy as np
import pytest

from auv_core.dynamics import accelerations, mass_matrix, nonlinear_terms, solve_mass
from auv_core.kinematics import body_velocity
from auv_core.params import ParameterError, vehicle_preset
from auv_core.reaction_torque import reaction_torque
from auv_core.reference import scene

P = vehicle_preset("standin")
rng = np.random.default_rng(7)


def spec_mass_matrix(p):
    """M written out from docs/MODEL.md section 2, independently of auv_core.dynamics."""
    M = np.diag([p.m0, p.m0, p.m0, p.Ixx, p.Iyy, p.Izz])
    M[0, 4] = M[4, 0] = p.m0 * p.zG
    M[1, 3] = M[3, 1] = -p.m0 * p.zG
    return M


def test_mass_matrix_is_the_specs_symmetric_positive_definite_matrix():
    M = np.array(mass_matrix(P))
    np.testing.assert_array_equal(M, spec_mass_matrix(P))
    assert np.all(np.linalg.eigvalsh(M) > 0)


def test_structured_solve_equals_dense_inverse():
    M = spec_mass_matrix(P)
    for _ in range(10):
        rhs = rng.normal(size=6) * 50
        np.testing.assert_allclose(solve_mass(rhs, P), np.linalg.solve(M, rhs), rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("c_cor", [1, 2])
def test_accelerations_satisfy_equation_10_component_by_component(c_cor):
    p = P.replace(c_cor=c_cor)
    for _ in range(10):
        eta = rng.normal(size=6) * 0.5
        nu = rng.normal(size=6)
        tau = rng.normal(size=6) * 100
        a = accelerations(eta, nu, tau, p)
        ud, vd, wd, pd, qd, rd = a
        u, v, w, pr, q, r = nu
        phi, th = eta[3], eta[4]
        m0, zG, g = p.m0, p.zG, p.g
        # docs/MODEL.md section 2, typed term by term.
        lhs = [
            m0 * (ud + zG * (qd + r * pr) + c_cor * (w * q - v * r)) + (p.dt1 * abs(u) + p.dt2) * u,
            m0 * (vd + zG * (q * r - pd) + c_cor * (u * r - w * pr)) + (p.dt1 * abs(v) + p.dt2) * v,
            m0 * (wd - zG * (pr**2 + q**2) + c_cor * (v * pr - u * q)) + (p.dt1 * abs(w) + p.dt2) * w,
            p.Ixx * pd - m0 * zG * (vd + u * r - w * pr) + (p.Izz - p.Iyy) * q * r + (p.d1 * abs(pr) + p.d2) * pr
            + zG * m0 * g * math.cos(th) * math.sin(phi),
            p.Iyy * qd + m0 * zG * (ud - v * r + w * q) + (p.Ixx - p.Izz) * r * pr + (p.d1 * abs(q) + p.d2) * q
            + zG * m0 * g * math.sin(th),
            p.Izz * rd + (p.Iyy - p.Ixx) * pr * q + (p.d1 * abs(r) + p.d2) * r,
        ]  # fmt: skip
        np.testing.assert_allclose(lhs, tau, rtol=1e-11, atol=1e-9)


@pytest.mark.parametrize("c_cor", [1, 2])
def test_coriolis_terms_do_no_work(c_cor):
    # With damping and restoring off, nu . n(nu) = 0: the Coriolis/centripetal forces are workless.
    p = P.replace(c_cor=c_cor, dt1=0.0, dt2=0.0, d1=0.0, d2=0.0, zG=0.05, g=0.0)
    for _ in range(20):
        nu = rng.normal(size=6)
        n = nonlinear_terms(np.zeros(6), nu, p)
        assert abs(np.dot(nu, n)) < 1e-12 * (1 + np.abs(n).sum())


def test_holding_scene_1_needs_the_thrust_of_the_specs_feasibility_check():
    # docs/MODEL.md section 6: holding Scene 1 exactly needs up to |tau| = [126, 117, 56 N; 4.6, 32.7, 4.3 N m]
    # (the roll moment including the cancellation of the propeller reaction torque). Inverse dynamics
    # along the reference: nu = J^-1 eta_d_dot, nu_dot by central differences.
    trajectory = scene(1)
    M = spec_mass_matrix(P)
    h = 1e-4
    peak = np.zeros(6)
    for t in np.arange(0.0, 100.0, 0.05):

        def nu_at(s):
            eta_d, eta_d_dot, _ = trajectory(s)
            return np.array(body_velocity(eta_d, eta_d_dot))

        eta = trajectory(t)[0]
        nu = nu_at(t)
        nu_dot = (nu_at(t + h) - nu_at(t - h)) / (2 * h)
        tau = M @ nu_dot + np.array(nonlinear_terms(eta, nu, P))
        tau[3] -= reaction_torque(tau[0], tau[3], P)
        peak = np.maximum(peak, np.abs(tau))
    np.testing.assert_allclose(peak, [126, 117, 56, 4.6, 32.7, 4.3], rtol=0.012, atol=0.06)


def test_reaction_torque_modes_follow_section_3():
    k = P.K_Q / P.K_T
    assert reaction_torque(100.0, 7.0, P, "propeller") == pytest.approx(-P.sigma * k * P.D_p * 100.0, rel=1e-15)
    assert reaction_torque(100.0, 7.0, P.replace(sigma=-1.0), "propeller") == pytest.approx(k * P.D_p * 100.0)
    assert reaction_torque(100.0, 7.0, P, "paper") == pytest.approx(k * 7.0, rel=1e-15)
    assert reaction_torque(100.0, 7.0, P, "off") == 0.0
    with pytest.raises(ValueError, match="bogus"):
        reaction_torque(1.0, 1.0, P, "bogus")


@pytest.mark.parametrize(
    "change,name",
    [
        ({"m0": 0.0}, "m0"),
        ({"m0": -5.0}, "m0"),
        ({"Ixx": 0.5}, "Ixx"),  # m0 zG^2 = 0.5375 > 0.5: M not positive definite
        ({"Iyy": 0.1}, "Iyy"),
        ({"zG": float("nan")}, "zG"),
        ({"dt1": -1.0}, "dt1"),
        ({"sigma": 0.5}, "sigma"),
        ({"c_cor": 3}, "c_cor"),
        ({"reaction_torque_mode": "bogus"}, "reaction_torque_mode"),
        ({"tau_max": float("inf")}, "tau_max"),
    ],
)
def test_non_physical_parameters_are_rejected_by_name(change, name):
    with pytest.raises(ParameterError) as info:
        P.replace(**change).validate()
    assert info.value.name == name
    assert name in str(info.value)
