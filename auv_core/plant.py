"""The AUV plant: the 12 states of eta and nu integrated by fixed-step RK4 under held inputs.

This is the model the ``AuvPlant`` FMU wraps. Over one communication step the commanded thrust and the
disturbance are held (zero-order hold, as a co-simulation master delivers them); the thrust is clipped to
the thruster limit and the reaction torque follows from the clipped thrust (docs/MODEL.md sections 2-3).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from .dynamics import nonlinear_terms, solve_mass
from .kinematics import check_pitch, eta_dot
from .params import STATE_NAMES, VehicleParams
from .reaction_torque import reaction_torque


class NonFiniteStateError(ArithmeticError):
    """A state of the plant became NaN or infinite."""

    def __init__(self, name: str, value: float, time: float) -> None:
        self.name = name
        self.value = value
        self.time = time
        super().__init__(f"state {name} became {value!r} at t = {time:.6g} s: the run diverged")


def clip(value: float, limit: float) -> float:
    """value clipped to [-limit, limit] (the thruster limit of docs/MODEL.md section 2)."""
    return limit if value > limit else -limit if value < -limit else value


def state_derivative(state: Sequence[float], force: Sequence[float], params: VehicleParams) -> tuple[float, ...]:
    """d/dt (eta, nu) = (J(eta) nu, M^-1 (force - n(nu, eta))) for a held total force (paper Eqs. 6, 10)."""
    nu = state[6:]
    n = nonlinear_terms(state, nu, params)  # reads only the angles state[3], state[4] of eta
    rhs = (force[0] - n[0], force[1] - n[1], force[2] - n[2], force[3] - n[3], force[4] - n[4], force[5] - n[5])
    return eta_dot(state, nu) + solve_mass(rhs, params)


def _stage(x: Sequence[float], a: float, k: Sequence[float]) -> list[float]:
    """x + a k for the 12 states: an RK4 stage's argument, written out (a comprehension costs twice as much)."""
    return [
        x[0] + a * k[0], x[1] + a * k[1], x[2] + a * k[2], x[3] + a * k[3], x[4] + a * k[4], x[5] + a * k[5],
        x[6] + a * k[6], x[7] + a * k[7], x[8] + a * k[8], x[9] + a * k[9], x[10] + a * k[10], x[11] + a * k[11],
    ]  # fmt: skip


def rk4_step(state: Sequence[float], force: Sequence[float], h: float, params: VehicleParams) -> list[float]:
    """One classical fourth-order Runge-Kutta step of :func:`state_derivative` (autonomous under a held force)."""
    half = 0.5 * h
    k1 = state_derivative(state, force, params)
    k2 = state_derivative(_stage(state, half, k1), force, params)
    k3 = state_derivative(_stage(state, half, k2), force, params)
    k4 = state_derivative(_stage(state, h, k3), force, params)
    h6 = h / 6.0
    return [x + h6 * (a + 2.0 * (b + c) + d) for x, a, b, c, d in zip(state, k1, k2, k3, k4, strict=True)]


class Plant:
    """The vehicle's state and its advance over one communication step.

    Parameters
    ----------
    params : VehicleParams
        Validated vehicle parameters.
    state0 : sequence of 12 floats
        Initial (x, y, z, phi, theta, psi, u, v, w, p, q, r) in m, rad, m/s, rad/s.
    substeps : int
        RK4 steps per communication step.
    """

    def __init__(self, params: VehicleParams, state0: Sequence[float], substeps: int = 1) -> None:
        if substeps < 1:
            raise ValueError(f"substeps = {substeps} must be >= 1")
        self.params = params
        self.substeps = int(substeps)
        self.state = [float(s) for s in state0]
        self.tau_applied = [0.0] * 6
        self.reaction_torque = 0.0
        check_finite(self.state, 0.0)
        check_pitch(self.state[4], 0.0)

    def applied_force(self, tau_cmd: Sequence[float]) -> tuple[list[float], float]:
        """Clip the commanded thrust to +-tau_max and compute the reaction torque it causes."""
        limit = self.params.tau_max
        applied = [clip(t, limit) for t in tau_cmd]
        return applied, reaction_torque(applied[0], applied[3], self.params)

    def step(self, time: float, h: float, tau_cmd: Sequence[float], tau_d: Sequence[float]) -> None:
        """Advance from ``time`` by ``h`` with the thrust ``tau_cmd`` and disturbance ``tau_d`` held."""
        applied, t_f = self.applied_force(tau_cmd)
        force = [applied[i] + tau_d[i] for i in range(6)]
        force[3] += t_f
        dt = h / self.substeps
        state = self.state
        for _ in range(self.substeps):
            state = rk4_step(state, force, dt, self.params)
        end = time + h
        # Checked before committing, so a failed step leaves the plant at its last good state.
        check_finite(state, end)
        check_pitch(state[4], end)
        self.state = state
        self.tau_applied = applied
        self.reaction_torque = t_f


def check_finite(state: Sequence[float], time: float) -> None:
    """Raise :class:`NonFiniteStateError` naming the first NaN or infinite state.

    One sum detects it (a NaN or an infinity makes the sum non-finite); the culprit is searched only then.
    """
    if math.isfinite(sum(state)):
        return
    for name, value in zip(STATE_NAMES, state, strict=True):
        if not math.isfinite(value):
            raise NonFiniteStateError(name, value, time)
