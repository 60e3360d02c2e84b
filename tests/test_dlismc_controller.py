"""DlismcController.fmu standalone through fmpy, against the DLISMC of docs/MODEL.md 7.1 computed by hand.

The hand computation below is typed from the spec's equations with numpy (J as the block matrix of R and
T of docs/MODEL.md section 1, inverted numerically; the six thrust equations of 7.1 written out), not taken
from auv_core, and follows the sampled-data semantics of docs/CONTROLLERS.md: outputs at t_n from the
inputs at t_n and the state committed at the previous step; integrators forward Euler; derivatives as
first-order filtered finite differences y_n = a y_{n-1} + (1 - a)(x_n - x_{n-1})/h, a = exp(-h/T).
"""

import math

import numpy as np
import pytest

from auv_core.control import Dlismc, controller_preset
from auv_core.params import vehicle_preset

COORDS = ["x", "y", "z", "phi", "theta", "psi"]
AXES = ["u", "v", "w", "p", "q", "r"]
TAU = [f"tau_{a}" for a in AXES]
NUD = [f"{a}_d" for a in AXES]
P = vehicle_preset("standin")
H = 0.01

# Distinct gains per coordinate and axis, so that an index mix-up shows.
GAINS = {
    **dict(zip([f"alpha1_{c}" for c in COORDS], [0.8, 1.2, 1.0, 0.9, 1.1, 1.3], strict=True)),
    **dict(zip([f"alpha2_{c}" for c in COORDS], [0.3, 0.4, 0.25, 1.0, 0.8, 1.2], strict=True)),
    **dict(zip([f"eps_{c}" for c in COORDS], [0.05, 0.07, 0.04, 0.06, 0.05, 0.08], strict=True)),
    **dict(zip([f"alpha1_{a}" for a in AXES], [1.0, 0.9, 1.1, 1.2, 0.8, 1.0], strict=True)),
    **dict(zip([f"alpha2_{a}" for a in AXES], [2.0, 2.5, 1.5, 5.0, 4.0, 6.0], strict=True)),
    **dict(zip([f"eps_{a}" for a in AXES], [0.1, 0.12, 0.08, 0.15, 0.1, 0.2], strict=True)),
}


# ------------------------------------------------------------------------------ the spec, by hand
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


def T_spec(phi, theta):
    c, s, t = math.cos, math.sin, math.tan
    return np.array(
        [[1, s(phi) * t(theta), c(phi) * t(theta)], [0, c(phi), -s(phi)], [0, s(phi) / c(theta), c(phi) / c(theta)]]
    )


def J_spec(eta):
    J = np.zeros((6, 6))
    J[:3, :3] = R_spec(*eta[3:])
    J[3:, 3:] = T_spec(eta[3], eta[4])
    return J


def sat(s):
    return np.clip(s, -1.0, 1.0)


def wrap(a):
    return (a + math.pi) % (2 * math.pi) - math.pi


def thrust_spec(a, nu, nu_dot, eta, m):
    """The six thrust equations of docs/MODEL.md 7.1 (before compensation and clipping), typed out."""
    u, v, w, p, q, r = nu
    ud, vd, wd, pd, qd, rd = nu_dot
    phi, theta = eta[3], eta[4]
    m0, zG, c = m["m0"], m["zG"], m["c_cor"]
    Ixx, Iyy, Izz = m["Ixx"], m["Iyy"], m["Izz"]
    dt1, dt2, d1, d2, g = m["dt1"], m["dt2"], m["d1"], m["d2"], m["g"]
    return np.array(
        [
            m0 * (a[0] + zG * (qd + r * p) + c * (w * q - v * r)) + (dt1 * abs(u) + dt2) * u,
            m0 * (a[1] + zG * (q * r - pd) + c * (u * r - w * p)) + (dt1 * abs(v) + dt2) * v,
            m0 * (a[2] - zG * (p**2 + q**2) + c * (v * p - u * q)) + (dt1 * abs(w) + dt2) * w,
            Ixx * a[3] - m0 * zG * (vd + u * r - w * p) + (Izz - Iyy) * q * r + (d1 * abs(p) + d2) * p
            + zG * m0 * g * math.cos(theta) * math.sin(phi),
            Iyy * a[4] + m0 * zG * (ud - v * r + w * q) + (Ixx - Izz) * r * p + (d1 * abs(q) + d2) * q
            + zG * m0 * g * math.sin(theta),
            Izz * a[5] + (Iyy - Ixx) * p * q + (d1 * abs(r) + d2) * r,
        ]
    )  # fmt: skip


class SpecDlismc:
    """docs/MODEL.md 7.1 sampled at t_n = n h; sample() returns the outputs and then commits the step h."""

    def __init__(self, params, h=H):
        self.g = params
        self.h = h
        g = params
        self.a1 = np.array([g[f"alpha1_{c}"] for c in COORDS])
        self.a2 = np.array([g[f"alpha2_{c}"] for c in COORDS])
        self.eps = np.array([g[f"eps_{c}"] for c in COORDS])
        self.a1v = np.array([g[f"alpha1_{a}"] for a in AXES])
        self.a2v = np.array([g[f"alpha2_{a}"] for a in AXES])
        self.epsv = np.array([g[f"eps_{a}"] for a in AXES])
        self.limit = np.array([g["nu_d_max_linear"]] * 3 + [g["nu_d_max_angular"]] * 3)
        self.n = 0

    def filt(self, name, x):
        """Filtered finite difference of x, state kept under ``name``."""
        T = self.g[f"{name}_filter_time"]
        a = math.exp(-self.h / T) if T > 0 else 0.0
        if self.n == 0:
            y = np.zeros(6)
        else:
            y = a * getattr(self, f"{name}_y") + (1 - a) * (x - getattr(self, f"{name}_prev")) / self.h
        return y

    def sample(self, eta, nu, eta_d, eta_d_dot):
        g = self.g
        eta, nu, eta_d, eta_d_dot = map(np.asarray, (eta, nu, eta_d, eta_d_dot))
        e = eta - eta_d
        e[3:] = [wrap(x) for x in e[3:]]
        if self.n == 0:
            self.hp = -self.a1 * e
        S = self.a1 * e + self.hp
        rate = eta_d_dot - (self.a2 * e + self.eps * sat(S)) / self.a1
        raw = np.linalg.solve(J_spec(eta), rate)
        nu_d = np.clip(raw, -self.limit, self.limit)
        nu_d_dot = self.filt("nu_d_dot", nu_d)
        nu_dot = self.filt("nu_dot", nu)
        et = nu - nu_d
        if self.n == 0:
            self.hv = -self.a1v * et
        Sv = self.a1v * et + self.hv
        a = nu_d_dot - (self.a2v * et + self.epsv * sat(Sv)) / self.a1v
        tau = thrust_spec(a, nu, nu_dot, eta, g)
        tmax = g["tau_max"]
        tau[0] = np.clip(tau[0], -tmax, tmax)
        if g["compensate_reaction_torque"]:
            assert g["reaction_torque_mode"] == "propeller"
            tau[3] -= -g["sigma"] * g["K_Q"] / g["K_T"] * g["D_p"] * tau[0]
        tau = np.clip(tau, -tmax, tmax)
        self.last = {"S": S, "Sv": Sv, "raw": raw, "tau_raw": tau, "nu_dot": nu_dot, "nu_d_dot": nu_d_dot}
        # commit
        self.hp = self.hp + self.h * self.a2 * e
        self.hv = self.hv + self.h * self.a2v * et
        self.nu_dot_prev, self.nu_dot_y = nu, nu_dot
        self.nu_d_dot_prev, self.nu_d_dot_y = nu_d, nu_d_dot
        self.n += 1
        return nu_d, tau


# ---------------------------------------------------------------------------------------- helpers
def params(**changes):
    return {**controller_preset("dlismc", "tuned"), **GAINS, **changes}


def fmu_params(p):
    """The FMU parameters that differ from the start values (the whole set would do too)."""
    start = controller_preset("dlismc", "paper")
    return {k: v for k, v in p.items() if v != start[k]}


def drive(fmu, p, samples, name="dlismc"):
    """Step the FMU through ``samples`` (eta, nu, eta_d, eta_d_dot); return nu_d and tau at each sample."""
    c = fmu("DlismcController", name)
    c.initialize(fmu_params(p))
    out = []
    for eta, nu, eta_d, eta_d_dot in samples:
        c.set(dict(zip(COORDS + AXES, list(eta) + list(nu), strict=True)))
        c.set(
            dict(
                zip(
                    [f"{k}_d" for k in COORDS] + [f"{k}_d_dot" for k in COORDS],
                    list(eta_d) + list(eta_d_dot),
                    strict=True,
                )
            )
        )
        out.append((np.array(c.get(NUD)), np.array(c.get(TAU))))
        c.step(H)
    return out


def generic_samples(n, seed=3, scale=1.0):
    """Smooth inputs (sinusoids with seeded amplitudes and phases), so finite differences stay moderate."""
    rng = np.random.default_rng(seed)
    eta0 = np.array([2.0, -1.0, 3.0, 0.1, -0.05, 0.8])
    size = scale * np.array([1, 1, 1, 0.2, 0.2, 0.5])

    def wave(amplitude):
        a = amplitude * rng.uniform(0.5, 1.0, 6) * size
        w = rng.uniform(1.0, 4.0, 6)
        ph = rng.uniform(0, 2 * np.pi, 6)
        return lambda t: a * np.sin(w * t + ph)

    eta_w, nu_w, err_w, rate_w = wave(0.5), wave(0.3), wave(0.15), wave(0.2)
    samples = []
    for k in range(n):
        t = k * H
        eta = eta0 + eta_w(t)
        samples.append((eta, nu_w(t), eta + err_w(t), rate_w(t)))
    return samples


# ------------------------------------------------------------------------------------------ tests
def test_position_loop_virtual_velocity_equals_the_law_computed_by_hand(fmu):
    p = params()
    spec = SpecDlismc(p)
    samples = generic_samples(6)
    for k, (nud, _) in enumerate(drive(fmu, p, samples)):
        expected, _ = spec.sample(*samples[k])
        assert np.all(np.abs(spec.last["raw"]) < spec.limit), "the law, not the clip, is under test"
        np.testing.assert_allclose(nud, expected, rtol=1e-12, atol=1e-14, err_msg=f"sample {k}")


def test_velocity_loop_thrust_equals_the_law_computed_by_hand(fmu):
    # Non-default model parameters (Iyy != Izz, c_cor = 2, other damping) exercise every term of 7.1.
    p = params(Izz=95.0, Ixx=45.0, zG=0.08, c_cor=2, dt1=80.0, d2=40.0)
    spec = SpecDlismc(p)
    samples = generic_samples(8)
    for k, (_, tau) in enumerate(drive(fmu, p, samples)):
        _, expected = spec.sample(*samples[k])
        assert np.all(np.abs(expected) < p["tau_max"]), "the law, not the clip, is under test"
        np.testing.assert_allclose(tau, expected, rtol=1e-11, atol=1e-11, err_msg=f"sample {k}")
        if k > 0:
            assert np.all(spec.last["nu_dot"] != 0) and np.all(spec.last["nu_d_dot"] != 0)


def test_sat_has_its_three_regions_in_both_loops(fmu):
    # Jumps between the first two samples drive S beyond +1, below -1, or keep it inside, per coordinate
    # of the position loop and per axis of the velocity loop (S ~ alpha1 times the jump in the error).
    p = params(nu_d_max_linear=50.0, nu_d_max_angular=50.0, tau_max=1e6)
    eta0, eta_d = np.array([1.0, 2.0, 3.0, 0.1, 0.05, 0.3]), np.array([1.5, 1.0, 3.2, 0.0, 0.1, 0.2])
    eta1 = eta0 + [3.0, -3.0, 0.2, 1.5, -1.5, 0.1]
    # nu_d does not depend on nu: find it at both samples, then choose nu so that e~ jumps as wanted.
    probe = SpecDlismc(p)
    nud0, _ = probe.sample(eta0, np.zeros(6), eta_d, np.zeros(6))
    nud1, _ = probe.sample(eta1, np.zeros(6), eta_d, np.zeros(6))
    a1v = np.array([GAINS[f"alpha1_{a}"] for a in AXES])
    nu1 = nud1 - nud0 + np.array([3.0, -3.0, 0.3, 2.0, -2.0, 0.2]) / a1v
    samples = [(eta0, np.zeros(6), eta_d, np.zeros(6)), (eta1, nu1, eta_d, np.zeros(6))]
    spec = SpecDlismc(p)
    out = drive(fmu, p, samples)
    for k in range(2):
        nud, tau = spec.sample(*samples[k])
        np.testing.assert_allclose(out[k][0], nud, rtol=1e-12, atol=1e-13)
        np.testing.assert_allclose(out[k][1], tau, rtol=1e-11, atol=1e-9)
    S, Sv = spec.last["S"], spec.last["Sv"]
    for s in (S, Sv):
        assert s[0] > 1 and s[1] < -1 and abs(s[2]) < 1 and s[3] > 1 and s[4] < -1 and abs(s[5]) < 1, s


def test_virtual_velocity_at_psi_90_degrees_where_the_papers_form_is_singular(fmu):
    # Eqs. 15-16 divide by cos(psi)cos(theta): nu_d = J^-1 eta_dot_r has no such singularity.
    p = params()
    eta = np.array([0.0, 0.0, 0.0, 0.2, 0.3, math.pi / 2])
    eta_d = eta + [0.4, -0.3, 0.2, 0.05, -0.05, 0.1]
    eta_d_dot = np.array([0.5, 0.3, -0.2, 0.02, 0.01, 0.1])
    ((nud, tau),) = drive(fmu, p, [(eta, np.zeros(6), eta_d, eta_d_dot)])
    spec = SpecDlismc(p)
    expected, _ = spec.sample(eta, np.zeros(6), eta_d, eta_d_dot)
    assert np.all(np.isfinite(nud)) and np.all(np.isfinite(tau))
    np.testing.assert_allclose(nud, expected, rtol=1e-12, atol=1e-14)
    # J(eta) nu_d reproduces the reference rate of the position loop (S = 0 at the first sample).
    rate = eta_d_dot - np.array([GAINS[f"alpha2_{c}"] / GAINS[f"alpha1_{c}"] for c in COORDS]) * (eta - eta_d)
    np.testing.assert_allclose(J_spec(eta) @ nud, rate, rtol=1e-12, atol=1e-14)


def test_integral_sliding_surfaces_start_at_zero(fmu):
    # With a huge eps, any S(0) != 0 would dominate: nu_d and tau at the first sample must not contain it.
    big = {f"eps_{c}": 1e3 for c in COORDS + AXES}
    p = params(**big, nu_d_max_linear=100.0, nu_d_max_angular=100.0, tau_max=1e9, compensate_reaction_torque=False)
    eta = np.array([1.0, -2.0, 0.5, 0.1, -0.1, 0.4])
    eta_d = np.array([3.0, 1.0, -1.0, -0.2, 0.1, 0.9])
    nu = np.array([0.4, -0.3, 0.2, 0.05, -0.02, 0.1])
    ((nud, tau),) = drive(fmu, p, [(eta, nu, eta_d, np.zeros(6))])
    a1 = np.array([GAINS[f"alpha1_{c}"] for c in COORDS])
    a2 = np.array([GAINS[f"alpha2_{c}"] for c in COORDS])
    expected_nud = np.linalg.solve(J_spec(eta), -a2 * (eta - eta_d) / a1)
    np.testing.assert_allclose(nud, expected_nud, rtol=1e-12)
    a1v = np.array([GAINS[f"alpha1_{a}"] for a in AXES])
    a2v = np.array([GAINS[f"alpha2_{a}"] for a in AXES])
    acc = -a2v * (nu - expected_nud) / a1v  # no sat term, no nu_d_dot, no measured acceleration yet
    np.testing.assert_allclose(tau, thrust_spec(acc, nu, np.zeros(6), eta, p), rtol=1e-10)


def test_integrators_integrate_forward_euler_under_a_constant_error(fmu):
    # Constant inputs: h_n = -alpha1 e + n h alpha2 e, so S_n = n h alpha2 e grows linearly until sat() = 1.
    p = params(nu_d_max_linear=100.0, nu_d_max_angular=100.0)
    e = np.array([2.0, -1.5, 1.0, 0.3, -0.2, 0.5])  # eta - eta_d
    c = fmu("DlismcController", "c")
    c.initialize(fmu_params(p))
    c.set(dict(zip([f"{k}_d" for k in COORDS], -e, strict=True)))
    a1 = np.array([GAINS[f"alpha1_{k}"] for k in COORDS])
    a2 = np.array([GAINS[f"alpha2_{k}"] for k in COORDS])
    eps = np.array([GAINS[f"eps_{k}"] for k in COORDS])
    for n in range(0, 2001):
        if n in (0, 1, 7, 150, 600, 2000):
            S = n * H * a2 * e
            expected = -(a2 * e + eps * sat(S)) / a1  # J = I at eta = 0
            np.testing.assert_allclose(c.get(NUD), expected, rtol=1e-9, err_msg=f"n = {n}")
        c.step(H)
    assert np.all(np.abs(2000 * H * a2 * e) > 1)  # the run went past the linear region in every coordinate


def test_velocity_integrators_integrate_under_a_constant_velocity_error(fmu):
    p = params(compensate_reaction_torque=False)
    nu = np.array([0.3, -0.2, 0.1, 0.05, -0.04, 0.06])  # eta = eta_d, eta_d_dot = 0: nu_d = 0, e~ = nu
    c = fmu("DlismcController", "c")
    c.initialize(fmu_params(p))
    c.set(dict(zip(AXES, nu, strict=True)))
    a1v = np.array([GAINS[f"alpha1_{a}"] for a in AXES])
    a2v = np.array([GAINS[f"alpha2_{a}"] for a in AXES])
    epsv = np.array([GAINS[f"eps_{a}"] for a in AXES])
    for n in range(0, 801):
        if n in (0, 1, 5, 100, 800):
            acc = -(a2v * nu + epsv * sat(n * H * a2v * nu)) / a1v
            np.testing.assert_allclose(c.get(TAU), thrust_spec(acc, nu, np.zeros(6), np.zeros(6), p), rtol=1e-9)
        c.step(H)


@pytest.mark.parametrize("T", [0.05, 0.2, 0.0])
def test_measured_acceleration_filter_has_the_configured_time_constant(fmu, T):
    # q ramps at rate c, nothing else moves: tau_u = m0 zG q_dot_filtered = m0 zG c (1 - exp(-t_n/T)).
    p = params(nu_dot_filter_time=T)
    rate = 0.2
    c = fmu("DlismcController", "c")
    c.initialize(fmu_params(p))
    for n in range(60):
        c.set({"q": rate * n * H})
        expected = rate * (1 - math.exp(-n * H / T)) if T > 0 else (rate if n > 0 else 0.0)
        assert c.get1("tau_u") == pytest.approx(P.m0 * P.zG * expected, rel=1e-9, abs=1e-12), n
        c.step(H)


@pytest.mark.parametrize("T", [0.05, 0.3])
def test_virtual_velocity_derivative_filter_has_the_configured_time_constant(fmu, T):
    # eta = eta_d with x_d_dot = c t: u_d = c t; measured u = u_d, so a_u = u_d_dot_filtered and
    # tau_u - (dt1 |u| + dt2) u = m0 c (1 - exp(-t_n/T)).
    p = params(nu_d_dot_filter_time=T)
    rate = 0.5
    c = fmu("DlismcController", "c")
    c.initialize(fmu_params(p))
    for n in range(80):
        u = rate * n * H
        c.set({"x_d_dot": u, "u": u})
        assert c.get1("u_d") == pytest.approx(u, abs=1e-15)
        damping = (P.dt1 * abs(u) + P.dt2) * u
        expected = P.m0 * rate * (1 - math.exp(-n * H / T))
        assert c.get1("tau_u") - damping == pytest.approx(expected, rel=1e-9, abs=1e-9), n
        c.step(H)


@pytest.mark.parametrize("sigma", [1.0, -1.0])
def test_compensation_adds_exactly_minus_the_modelled_reaction_torque_to_tau_p(fmu, sigma):
    samples = generic_samples(5, seed=11)
    on = drive(fmu, params(sigma=sigma, compensate_reaction_torque=True), samples, "on")
    off = drive(fmu, params(sigma=sigma, compensate_reaction_torque=False), samples, "off")
    for (_, t_on), (_, t_off) in zip(on, off, strict=True):
        t_f = -sigma * (P.K_Q / P.K_T) * P.D_p * t_off[0]  # docs/MODEL.md section 3, from the (unclipped) tau_u
        assert abs(t_off[0]) < P.tau_max and abs(t_f) > 0.1
        assert t_on[3] == pytest.approx(t_off[3] - t_f, rel=1e-13, abs=1e-12)
        np.testing.assert_array_equal(np.delete(t_on, 3), np.delete(t_off, 3))


def test_compensation_uses_the_clipped_surge_thrust(fmu):
    # Large position errors: tau_u saturates, and T_f follows the clipped value, as the plant's does.
    far = (np.array([10.0, 5.0, 10.0, 0.1, 0.0, 0.1]), np.zeros(6), np.zeros(6), np.zeros(6))
    ((_, on),) = drive(fmu, params(compensate_reaction_torque=True), [far], "on")
    ((_, off),) = drive(fmu, params(compensate_reaction_torque=False), [far], "off")
    assert abs(on[0]) == P.tau_max
    assert on[3] - off[3] == pytest.approx((P.K_Q / P.K_T) * P.D_p * on[0], rel=1e-12)


def test_saturation_holds_at_plus_minus_the_limits(fmu):
    p = params(tau_max=60.0, nu_d_max_linear=0.7, nu_d_max_angular=0.3)
    far = [(np.array([30.0, -30.0, 20.0, 1.0, -1.0, 2.0]), np.array([1.0, -1.0, 1.0, 0.5, -0.5, 0.5]),
            np.zeros(6), np.zeros(6))] * 30  # fmt: skip
    for nud, tau in drive(fmu, p, far):
        np.testing.assert_array_equal(np.abs(nud), [0.7, 0.7, 0.7, 0.3, 0.3, 0.3])
        assert np.all(np.abs(tau) <= 60.0)
        assert np.sum(np.abs(tau) == 60.0) >= 3


def test_anti_windup_freezes_the_integrators_of_clipped_outputs(fmu):
    # N steps with x far away (u_d clipped all along) then a small error: with clamping h_x stayed at
    # -alpha1 e_0; without, it integrated to about zero (N chosen so), leaving S inside the linear region.
    a1, a2, eps = GAINS["alpha1_x"], GAINS["alpha2_x"], GAINS["eps_x"]
    far, near = 8.0, 0.2
    steps = round(a1 / (H * a2))
    results = {}
    for aw in (False, True):
        c = fmu("DlismcController", f"aw{aw}")
        c.initialize(fmu_params(params(anti_windup=aw, eps_x=eps)))
        c.set({"x": far})
        c.step(H, steps)
        c.set({"x": near})
        results[aw] = c.get1("u_d")
    h_free = -a1 * far + steps * H * a2 * far
    h_frozen = -a1 * far
    for aw, h in ((False, h_free), (True, h_frozen)):
        expected = -(a2 * near + eps * float(sat(a1 * near + h))) / a1
        assert results[aw] == pytest.approx(expected, rel=1e-12), aw
    assert results[True] != results[False]


def test_core_matches_the_hand_computation_over_many_random_samples():
    # The same law through the core directly (what the orchestrator's monolithic reference will use).
    for seed, model in ((1, {}), (2, {"c_cor": 2, "Izz": 70.0, "Ixx": 55.0}), (5, {"zG": 0.0})):
        p = params(**model)
        spec = SpecDlismc(p)
        core = Dlismc(p)
        for eta, nu, eta_d, eta_d_dot in generic_samples(50, seed=seed, scale=0.5):
            reference = [*eta_d, *eta_d_dot, *np.zeros(6)]
            tau = core.output(0.0, [*eta, *nu], reference)
            core.commit(H)
            nud, expected = spec.sample(eta, nu, eta_d, eta_d_dot)
            np.testing.assert_allclose(tau, expected, rtol=1e-10, atol=1e-10)
