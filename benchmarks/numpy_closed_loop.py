#!/usr/bin/env python3
"""The closed loop of Scene 1 under the DLISMC as a user would write it without a co-simulation: one numpy
script (issue 17, section 2).

This is the baseline the co-simulation is measured against (``benchmarks/master_benchmark.py``), written
the way a marine-control engineer writes a simulation in the style of Fossen's Python Vehicle Simulator:
numpy vectors and matrices, the textbook helpers (``Rzyx``, ``Tzyx``, ``Smtrx``, ``m2c``), the rigid-body
model M nu_dot + C(nu) nu + D(nu) nu + g(eta) = tau, fixed-step RK4 in the loop and every signal logged
into a preallocated array (saved as .npy at the end). It shares no code with the project: only the data
files (``auv_core/data/*.toml``: the vehicle, the gains, the scene, the disturbance), so the benchmark can
check that it computes the same closed loop. The equations are those of docs/MODEL.md (paper Eqs. 1-27):

- plant: eta_dot = J(eta) nu, M nu_dot = tau + T_f e4 + tau_d - C(nu) nu - D(nu) nu - g(eta), with the
  thrust clipped to +-tau_max and the propeller reaction torque T_f = -sigma (K_Q/K_T) D_p tau_u;
- DLISMC, sampled every h: position loop S = alpha1 e + h_e (h_e_dot = alpha2 e), eta_dot_r = eta_dot_d -
  (alpha2 e + eps sat(S)) / alpha1, nu_d = J(eta)^-1 eta_dot_r clipped; velocity loop on nu - nu_d the
  same way; tau = diag(M) a + offdiag(M) nu_dot + C(nu) nu + D(nu) nu + g(eta), the derivatives
  first-order filtered finite differences; reaction-torque compensation on tau_p.

Usage: ``python benchmarks/numpy_closed_loop.py [--stop-time 100] [--step 0.01] [--preset tuned] [--out log.npy]``
"""

import argparse
import math
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parent.parent / "auv_core" / "data"

# Columns of the log, in the order they are stored (56 values per sample).
COLUMNS = (
    ["time", "x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r"]
    + [f"tau_applied_{a}" for a in "uvwpqr"]
    + ["reaction_torque"]
    + [f"tau_d_{a}" for a in "uvwpqr"]
    + [f"{c}_d" for c in ("x", "y", "z", "phi", "theta", "psi")]
    + [f"{c}_d_dot" for c in ("x", "y", "z", "phi", "theta", "psi")]
    + [f"{c}_d_ddot" for c in ("x", "y", "z", "phi", "theta", "psi")]
    + [f"tau_{a}" for a in "uvwpqr"]
    + [f"{a}_d" for a in "uvwpqr"]
)


def load(name):
    with open(DATA / name, "rb") as f:
        return tomllib.load(f)


# ------------------------------------------------------------------------------------------ GNC helpers
def ssa(angle):
    """Smallest signed angle, in [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def sat(x):
    """Saturation of the sliding surface, elementwise: x inside [-1, 1], sign(x) outside."""
    return np.clip(x, -1.0, 1.0)


def Smtrx(a):
    """Skew-symmetric matrix S(a), a x b = S(a) b."""
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


def Rzyx(phi, theta, psi):
    """Rotation matrix from the body frame to NED, zyx Euler angles."""
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    cpsi, spsi = math.cos(psi), math.sin(psi)
    return np.array([
        [cpsi * cth, -spsi * cphi + cpsi * sth * sphi, spsi * sphi + cpsi * cphi * sth],
        [spsi * cth, cpsi * cphi + sphi * sth * spsi, -cpsi * sphi + sth * spsi * cphi],
        [-sth, cth * sphi, cth * cphi],
    ])  # fmt: skip


def Tzyx(phi, theta):
    """Transformation of the body angular velocity to Euler-angle rates."""
    cphi, sphi = math.cos(phi), math.sin(phi)
    cth, sth = math.cos(theta), math.sin(theta)
    return np.array([
        [1, sphi * sth / cth, cphi * sth / cth],
        [0, cphi, -sphi],
        [0, sphi / cth, cphi / cth],
    ])  # fmt: skip


def m2c(M, nu):
    """Coriolis and centripetal matrix C(nu) from the mass matrix M (Fossen 2021, Ch. 3)."""
    M = 0.5 * (M + M.T)
    dt_dnu1 = M[0:3, 0:3] @ nu[0:3] + M[0:3, 3:6] @ nu[3:6]
    dt_dnu2 = M[3:6, 0:3] @ nu[0:3] + M[3:6, 3:6] @ nu[3:6]
    C = np.zeros((6, 6))
    C[0:3, 3:6] = -Smtrx(dt_dnu1)
    C[3:6, 0:3] = -Smtrx(dt_dnu1)
    C[3:6, 3:6] = -Smtrx(dt_dnu2)
    return C


# ------------------------------------------------------------------------------------------- the vehicle
class Auv:
    """The 6-DOF vehicle: rigid-body mass matrix with the CG zG below the origin, quadratic plus linear
    damping, restoring moments (weight = buoyancy), thrusters limited to +-tau_max."""

    def __init__(self, p):
        self.p = p
        m, zG = p["m0"], p["zG"]
        self.M = np.diag([m, m, m, p["Ixx"], p["Iyy"], p["Izz"]])
        self.M[0:3, 3:6] = -m * Smtrx([0, 0, zG])
        self.M[3:6, 0:3] = m * Smtrx([0, 0, zG])
        self.Minv = np.linalg.inv(self.M)
        self.W = m * p["g"]
        self.zG = zG
        self.d_quad = np.array([p["dt1"]] * 3 + [p["d1"]] * 3)
        self.d_lin = np.array([p["dt2"]] * 3 + [p["d2"]] * 3)
        self.torque_ratio = p["K_Q"] / p["K_T"]

    def n(self, eta, nu):
        """C(nu) nu + D(nu) nu + g(eta): everything but M nu_dot."""
        C = m2c(self.M, nu)
        D = np.diag(self.d_quad * np.abs(nu) + self.d_lin)
        g = np.array([0, 0, 0,
                      self.zG * self.W * math.cos(eta[4]) * math.sin(eta[3]),
                      self.zG * self.W * math.sin(eta[4]), 0])  # fmt: skip
        return C @ nu + D @ nu + g

    def reaction_torque(self, tau_u):
        """Roll moment of the main propeller's shaft torque."""
        p = self.p
        return -p["sigma"] * self.torque_ratio * p["D_p"] * tau_u

    def dynamics(self, x, tau):
        """x_dot = (J(eta) nu, M^-1 (tau - n(nu, eta))) for the state x = (eta, nu)."""
        eta, nu = x[0:6], x[6:12]
        eta_dot = np.concatenate((Rzyx(eta[3], eta[4], eta[5]) @ nu[0:3], Tzyx(eta[3], eta[4]) @ nu[3:6]))
        nu_dot = self.Minv @ (tau - self.n(eta, nu))
        return np.concatenate((eta_dot, nu_dot))

    def rk4(self, x, tau, h):
        k1 = self.dynamics(x, tau)
        k2 = self.dynamics(x + h / 2 * k1, tau)
        k3 = self.dynamics(x + h / 2 * k2, tau)
        k4 = self.dynamics(x + h * k3, tau)
        return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


# ---------------------------------------------------------------------------------- reference, disturbance
def reference(scene, t):
    """eta_d, eta_d_dot, eta_d_ddot of c(t) = offset + rate t + amplitude sin(omega t + phase)."""
    c = scene
    s = np.sin(c["omega"] * t + c["phase"])
    co = np.cos(c["omega"] * t + c["phase"])
    pos = c["offset"] + c["rate"] * t + c["amplitude"] * s
    vel = c["rate"] + c["amplitude"] * c["omega"] * co
    acc = -c["amplitude"] * c["omega"] ** 2 * s
    return pos, vel, acc


def disturbance(d, t):
    """tau_d = bias + amplitude sin(omega t + phase) on each axis (no noise in the paper's preset)."""
    return d["bias"] + d["amplitude"] * np.sin(d["omega"] * t + d["phase"])


# ------------------------------------------------------------------------------------------ the DLISMC
class Dlismc:
    """Dual-loop integral sliding-mode controller (paper Section 3), sampled every h."""

    def __init__(self, gains, vehicle, h):
        g = gains
        self.a1 = np.array([g[f"alpha1_{c}"] for c in ("x", "y", "z", "phi", "theta", "psi")])
        self.a2 = np.array([g[f"alpha2_{c}"] for c in ("x", "y", "z", "phi", "theta", "psi")])
        self.eps = np.array([g[f"eps_{c}"] for c in ("x", "y", "z", "phi", "theta", "psi")])
        self.a1v = np.array([g[f"alpha1_{a}"] for a in "uvwpqr"])
        self.a2v = np.array([g[f"alpha2_{a}"] for a in "uvwpqr"])
        self.epsv = np.array([g[f"eps_{a}"] for a in "uvwpqr"])
        self.nu_d_max = np.array([g["nu_d_max_linear"]] * 3 + [g["nu_d_max_angular"]] * 3)
        self.a_nu = math.exp(-h / g["nu_dot_filter_time"])
        self.a_nud = math.exp(-h / g["nu_d_dot_filter_time"])
        self.compensate = g["compensate_reaction_torque"]
        self.vehicle = vehicle
        self.h = h
        self.first = True

    def control(self, eta, nu, eta_d, eta_d_dot):
        e = eta - eta_d
        e[3:6] = [ssa(a) for a in e[3:6]]
        if self.first:
            self.h_e = -self.a1 * e
        S = self.a1 * e + self.h_e
        rate = eta_d_dot - (self.a2 * e + self.eps * sat(S)) / self.a1
        # nu_d = J(eta)^-1 eta_dot_r: R^T for the linear part, T^-1 for the angular one
        nu_d = np.concatenate((Rzyx(eta[3], eta[4], eta[5]).T @ rate[0:3],
                               np.linalg.solve(Tzyx(eta[3], eta[4]), rate[3:6])))  # fmt: skip
        nu_d = np.clip(nu_d, -self.nu_d_max, self.nu_d_max)
        if self.first:
            nu_d_dot, nu_dot = np.zeros(6), np.zeros(6)
        else:
            nu_d_dot = self.a_nud * self.nu_d_dot + (1 - self.a_nud) * (nu_d - self.nu_d_prev) / self.h
            nu_dot = self.a_nu * self.nu_dot + (1 - self.a_nu) * (nu - self.nu_prev) / self.h
        e_nu = nu - nu_d
        if self.first:
            self.h_nu = -self.a1v * e_nu
        S_nu = self.a1v * e_nu + self.h_nu
        a = nu_d_dot - (self.a2v * e_nu + self.epsv * sat(S_nu)) / self.a1v
        M = self.vehicle.M
        tau = np.diag(M) * a + (M - np.diag(np.diag(M))) @ nu_dot + self.vehicle.n(eta, nu)
        tau_max = self.vehicle.p["tau_max"]
        if self.compensate:
            tau[3] -= self.vehicle.reaction_torque(np.clip(tau[0], -tau_max, tau_max))
        tau = np.clip(tau, -tau_max, tau_max)
        # integrators and filters move on to this sample (forward Euler)
        self.h_e = self.h_e + self.h * self.a2 * e
        self.h_nu = self.h_nu + self.h * self.a2v * e_nu
        self.nu_d_prev, self.nu_d_dot, self.nu_prev, self.nu_dot = nu_d, nu_d_dot, nu.copy(), nu_dot
        self.first = False
        return tau, nu_d


# ------------------------------------------------------------------------------------------- main loop
def simulate(N, h, preset="tuned", scene_number=1):
    """The closed loop for N steps of h; returns the log, one row of COLUMNS per sample."""
    vehicle_data = load("vehicles.toml")["standin"]
    controllers = load("controllers.toml")["dlismc"]
    gains = {**controllers["defaults"], **controllers[preset]}
    if gains.get("anti_windup"):
        raise SystemExit("this script does not implement anti-windup")
    scenes = load("scenes.toml")
    names = ("x", "y", "z", "phi", "theta", "psi")
    coef = ("offset", "rate", "amplitude", "omega", "phase")
    scene = {k: np.array([scenes["scene"][str(scene_number)][c].get(k, 0.0) for c in names]) for k in coef}
    dist_data = load("disturbances.toml")["paper"]
    if any(dist_data[a].get("noise_rms", 0.0) for a in "uvwpqr" if a in dist_data):
        raise SystemExit("this script does not implement the disturbance noise")
    dist = {k: np.array([dist_data.get(a, {}).get(k, 0.0) for a in "uvwpqr"])
            for k in ("amplitude", "omega", "phase", "bias")}  # fmt: skip

    auv = Auv(vehicle_data)
    controller = Dlismc(gains, auv, h)
    init = scenes["initial_state"]
    x = np.array([init[f"{n}0"] for n in (*names, "u", "v", "w", "p", "q", "r")], float)
    tau_max = vehicle_data["tau_max"]
    applied, t_f = np.zeros(6), 0.0

    simData = np.empty((N + 1, len(COLUMNS)))
    for i in range(N + 1):
        t = i * h
        eta_d, eta_d_dot, eta_d_ddot = reference(scene, t)
        tau_d = disturbance(dist, t)
        tau, nu_d = controller.control(x[0:6], x[6:12], eta_d, eta_d_dot)
        simData[i] = np.concatenate(([t], x, applied, [t_f], tau_d, eta_d, eta_d_dot, eta_d_ddot, tau, nu_d))
        if i == N:
            break
        # thrusters limited, reaction torque of the applied surge thrust, disturbance held over the step
        applied = np.clip(tau, -tau_max, tau_max)
        t_f = auv.reaction_torque(applied[0])
        force = applied + tau_d
        force[3] += t_f
        x = auv.rk4(x, force, h)
    return simData


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop-time", type=float, default=100.0)
    parser.add_argument("--step", type=float, default=0.01)
    parser.add_argument("--preset", default="tuned", help="DLISMC gains from controllers.toml (default tuned)")
    parser.add_argument("--scene", type=int, default=1)
    parser.add_argument("--out", help="save the log here (.npy; the column names in COLUMNS)")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    N = round(args.stop_time / args.step)
    simData = simulate(N, args.step, args.preset, args.scene)
    if args.out:
        np.save(args.out, simData)
    print(f"{N} steps in {time.perf_counter() - t0:.3f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
