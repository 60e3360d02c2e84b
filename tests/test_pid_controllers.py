"""PidController.fmu and DlpidController.fmu standalone through fmpy, against the discrete PID formulas.

Discrete PID (docs/CONTROLLERS.md), typed here independently of auv_core: at sample n,
    u_n = Kp e_n + I_n - Kd y_n,   I_{n+1} = I_n + h Ki e_n (I_0 = 0),
    y_n = a y_{n-1} + (1 - a) (m_n - m_{n-1}) / h,   a = exp(-h/T),   y_0 = 0,
with e the error and m the measurement (derivative on measurement).
"""

import math

import numpy as np
import pytest

from auv_core.control import controller_preset
from auv_core.params import vehicle_preset

COORDS = ["x", "y", "z", "phi", "theta", "psi"]
AXES = ["u", "v", "w", "p", "q", "r"]
TAU = [f"tau_{a}" for a in AXES]
NUD = [f"{a}_d" for a in AXES]
P = vehicle_preset("standin")
H = 0.01


def discrete_pid(errors, measurements, kp, ki, kd, T, h=H):
    out, integral, y, previous = [], 0.0, 0.0, None
    a = math.exp(-h / T) if T > 0 else 0.0
    for e, m in zip(errors, measurements, strict=True):
        if previous is not None:
            y = a * y + (1 - a) * (m - previous) / h
        out.append(kp * e + integral - kd * y)
        integral += h * ki * e
        previous = m
    return np.array(out)


def R_spec(phi, theta, psi):
    """docs/MODEL.md section 1."""
    c, s = math.cos, math.sin
    return np.array(
        [
            [
                c(psi) * c(theta),
                -s(psi) * c(phi) + c(psi) * s(theta) * s(phi),
                s(psi) * s(phi) + c(psi) * c(phi) * s(theta),
            ],
            [
                s(psi) * c(theta),
                c(psi) * c(phi) + s(psi) * s(theta) * s(phi),
                -c(psi) * s(phi) + s(psi) * s(theta) * c(phi),
            ],
            [-s(theta), c(theta) * s(phi), c(theta) * c(phi)],
        ]
    )


def J_spec(eta):
    c, s, t = math.cos, math.sin, math.tan
    phi, theta = eta[3], eta[4]
    J = np.zeros((6, 6))
    J[:3, :3] = R_spec(*eta[3:])
    J[3:, 3:] = [
        [1, s(phi) * t(theta), c(phi) * t(theta)],
        [0, c(phi), -s(phi)],
        [0, s(phi) / c(theta), c(phi) / c(theta)],
    ]
    return J


# Distinct gains per channel so that a mix-up shows.
KP = [30.0, 25.0, 40.0, 35.0, 28.0, 32.0]
KI = [8.0, 6.0, 10.0, 7.0, 9.0, 5.0]
KD = [5.0, 4.0, 6.0, 3.0, 2.0, 7.0]


def gains(names, kp=KP, ki=KI, kd=KD):
    out = {}
    for k, n in enumerate(names):
        out |= {f"Kp_{n}": kp[k], f"Ki_{n}": ki[k], f"Kd_{n}": kd[k]}
    return out


def start(kind, p):
    s = controller_preset(kind, "paper")
    return {k: v for k, v in p.items() if v != s[k]}


def make(fmu, kind, p, name="c"):
    c = fmu({"pid": "PidController", "dlpid": "DlpidController"}[kind], name)
    c.initialize(start(kind, {**controller_preset(kind, "paper"), **p}))
    return c


# ------------------------------------------------------------------------------------------- PID
@pytest.mark.parametrize("T", [0.05, 0.0])
@pytest.mark.parametrize("k", range(6), ids=COORDS)
def test_pid_step_response_of_each_channel_matches_the_discrete_pid_formula(fmu, k, T):
    # A step of the reference to E at t = 0 while the measurement ramps at c: e_n = E - c t_n, m_n = c t_n.
    c = make(fmu, "pid", {**gains(COORDS), "derivative_filter_time": T})
    E, rate, n = 0.5, 0.1, 150
    c.set({f"{COORDS[k]}_d": E})
    outputs = []
    for i in range(n):
        c.set({COORDS[k]: rate * i * H})
        outputs.append(c.get(TAU))
        c.step(H)
    outputs = np.array(outputs)
    m = rate * H * np.arange(n)
    expected = discrete_pid(E - m, m, KP[k], KI[k], KD[k], T)
    # Attitudes other than the ramped one stay zero, so R = I: channel k drives output k alone.
    np.testing.assert_allclose(outputs[:, k], expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(np.delete(outputs, k, axis=1), 0.0)
    without_integral = discrete_pid(E - m, m, KP[k], 0.0, KD[k], T)
    assert expected[-1] - without_integral[-1] > 1.0  # the integral did work


def test_pid_rotates_the_inertial_forces_into_the_body_frame_and_wraps_attitude_errors(fmu):
    c = make(fmu, "pid", gains(COORDS))
    eta = np.array([1.0, 2.0, -1.0, 0.3, -0.2, math.pi - 0.1])
    eta_d = np.array([1.5, 1.7, -0.8, 0.25, -0.1, -math.pi + 0.1])
    c.set(dict(zip(COORDS, eta, strict=True)) | dict(zip([f"{n}_d" for n in COORDS], eta_d, strict=True)))
    tau = np.array(c.get(TAU))
    e = eta_d - eta
    np.testing.assert_allclose(tau[:3], R_spec(*eta[3:]).T @ (np.array(KP[:3]) * e[:3]), rtol=1e-12)
    e_psi = 0.2  # psi_d - psi wrapped to (-pi, pi]: -2 pi + 0.2 is +0.2
    np.testing.assert_allclose(tau[3:], np.array(KP[3:]) * [e[3], e[4], e_psi], rtol=1e-12)


def test_pid_paper_preset_has_the_table_2_gains(fmu):
    p = controller_preset("pid", "paper")
    c = make(fmu, "pid", {})
    E = 0.01
    c.set({"x_d": E, "y_d": 2 * E, "z_d": 3 * E})
    c.step(H, 10)
    tau = np.array(c.get(TAU[:3]))
    # After n = 10 samples the integral is n h Ki e: only x has one (I_x = 100).
    np.testing.assert_allclose(tau, [435 * E + 10 * H * 100 * E, 1000 * 2 * E, 1000 * 3 * E], rtol=1e-12)
    assert p["Kp_phi"] == p["Kp_theta"] == p["Kp_psi"] == 10000.0
    assert p["Kd_x"] == p["Kd_y"] == 10.0 and p["Kd_z"] == 0.0


def test_pid_anti_windup_freezes_the_integral_while_its_output_is_clipped(fmu):
    big, small, n = 1.3, 0.05, 50
    out = {}
    for aw in (False, True):
        c = make(fmu, "pid", {**gains(COORDS), "anti_windup": aw, "tau_max": 20.0}, f"aw{aw}")
        c.set({"psi_d": big})  # Kp e = 41.6 N m: tau_r clipped at 20 for n steps
        c.step(H, n)
        assert c.get1("tau_r") == 20.0
        c.set({"psi_d": small})
        out[aw] = c.get1("tau_r")
    # Without clamping the integral holds n h Ki e; with it, nothing.
    assert out[False] == pytest.approx(KP[5] * small + n * H * KI[5] * big, rel=1e-12)
    assert out[True] == pytest.approx(KP[5] * small, rel=1e-12)


# ----------------------------------------------------------------------------------------- DLPID
@pytest.mark.parametrize("k", range(6), ids=COORDS)
def test_dlpid_outer_step_response_matches_the_discrete_pid_formula(fmu, k):
    c = make(fmu, "dlpid", {**gains(COORDS), "nu_d_max_linear": 100.0, "nu_d_max_angular": 100.0})
    E, rate, n = 0.5, 0.1, 120
    c.set({f"{COORDS[k]}_d": E})
    nud = []
    for i in range(n):
        c.set({COORDS[k]: rate * i * H})
        nud.append(c.get(NUD))
        c.step(H)
    nud = np.array(nud)
    m = rate * H * np.arange(n)
    # One coordinate moves, the others are zero, so row k of J^-1 picks eta_dot_r,k alone.
    np.testing.assert_allclose(nud[:, k], discrete_pid(E - m, m, KP[k], KI[k], KD[k], 0.05), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(np.delete(nud, k, axis=1), 0.0, atol=1e-15)


@pytest.mark.parametrize("j", range(6), ids=AXES)
def test_dlpid_inner_step_response_matches_the_discrete_pid_formula(fmu, j):
    kp, ki, kd = [12.0, 14.0, 16.0, 9.0, 11.0, 13.0], [3.0, 4.0, 5.0, 2.0, 6.0, 7.0], [1.0, 2.0, 3.0, 1.5, 2.5, 0.5]
    c = make(fmu, "dlpid", {**gains(COORDS), **gains(AXES, kp, ki, kd), "derivative_filter_time": 0.08})
    E, rate, n = 1.0, 0.2, 120
    tau = []
    for i in range(n):
        c.set({AXES[j]: -E + rate * i * H})  # eta = eta_d: nu_d = 0, so the inner error is -nu
        tau.append(c.get(TAU))
        c.step(H)
    tau = np.array(tau)
    m = -E + rate * H * np.arange(n)
    np.testing.assert_allclose(tau[:, j], discrete_pid(-m, m, kp[j], ki[j], kd[j], 0.08), rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(np.delete(tau, j, axis=1), 0.0)


def test_dlpid_virtual_velocity_is_j_inverse_of_the_reference_rate_and_clipped(fmu):
    c = make(fmu, "dlpid", {**gains(COORDS), "nu_d_max_linear": 100.0, "nu_d_max_angular": 100.0})
    eta = np.array([1.0, -1.0, 2.0, 0.3, -0.4, math.pi / 2])  # psi = 90 degrees: fine for J^-1
    eta_d = eta + [0.02, -0.01, 0.015, 0.01, -0.005, 0.008]
    eta_d_dot = np.array([0.3, -0.2, 0.1, 0.02, 0.03, -0.01])
    inputs = dict(zip(COORDS, eta, strict=True)) | dict(zip([f"{n}_d" for n in COORDS], eta_d, strict=True))
    inputs |= dict(zip([f"{n}_d_dot" for n in COORDS], eta_d_dot, strict=True))
    c.set(inputs)
    rate = eta_d_dot + np.array(KP) * (eta_d - eta)
    np.testing.assert_allclose(c.get(NUD), np.linalg.solve(J_spec(eta), rate), rtol=1e-12)
    clipped = make(fmu, "dlpid", {"nu_d_max_linear": 0.4, "nu_d_max_angular": 0.2}, "clipped")
    clipped.set({"x_d": 5.0, "y_d": -5.0, "z_d": 5.0, "phi_d": 1.0, "theta_d": -1.0, "psi_d": 1.0})
    np.testing.assert_array_equal(clipped.get(NUD), [0.4, -0.4, 0.4, 0.2, -0.2, 0.2])
    assert all(abs(t) <= P.tau_max for t in clipped.get(TAU))


@pytest.mark.parametrize("kind", ["pid", "dlpid"])
def test_pid_controllers_compensate_the_reaction_torque_when_asked(fmu, kind):
    inputs = {"x_d": 0.8 if kind == "pid" else 0.02, "y_d": 0.01, "phi_d": 0.002, "theta": 0.01, "psi": 0.2}
    inner = gains(AXES, [200.0] * 6, [0.0] * 6, [0.0] * 6) if kind == "dlpid" else {}
    out = {}
    for on in (False, True):
        c = make(fmu, kind, {**gains(COORDS), **inner, "compensate_reaction_torque": on}, f"{kind}{on}")
        c.set(inputs)
        out[on] = np.array(c.get(TAU))
    tau_u = out[False][0]
    assert 1.0 < abs(tau_u) < P.tau_max
    t_f = -P.sigma * (P.K_Q / P.K_T) * P.D_p * tau_u
    assert out[True][3] == pytest.approx(out[False][3] - t_f, rel=1e-12)
    np.testing.assert_array_equal(np.delete(out[True], 3), np.delete(out[False], 3))


@pytest.mark.parametrize("kind", ["pid", "dlpid"])
def test_pid_controller_outputs_saturate_at_plus_minus_tau_max(fmu, kind):
    c = make(fmu, kind, {"tau_max": 35.0})
    c.set({"x_d": 50.0, "y_d": -50.0, "z_d": 50.0, "phi_d": 1.0, "theta_d": -1.0, "psi_d": 1.0, "u": -1.0})
    for _ in range(20):
        tau = np.array(c.get(TAU))
        assert np.all(np.abs(tau) <= 35.0) and np.sum(np.abs(tau) == 35.0) >= 3
        c.step(H)
