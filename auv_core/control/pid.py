"""Single-loop PID on the position and attitude errors (paper Section 4.1, Table 2; docs/MODEL.md section 7.2).

Per coordinate k of eta: e = eta_dk - eta_k (angles wrapped to (-pi, pi]) and a discrete PID channel
(:class:`~auv_core.control.common.PidBank`) with the derivative on the measurement through a first-order
filter. The three linear channels are forces in the inertial frame, rotated into the body frame by R^T;
the three attitude channels are the moments tau_p, tau_q, tau_r directly. Optional reaction-torque
compensation on tau_p; every output is clipped to +-tau_max.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

from ..kinematics import rotation_matrix
from .common import (
    ANGLE,
    AXES,
    COORDINATES,
    PidBank,
    SampledController,
    check_inputs,
    coordinate_error,
    filter_coefficient,
    gain,
    limit_thrust,
    model_specs,
    option,
    ordered_inputs,
)

KIND = "pid"

REACTION_MODEL = ("tau_max", "K_T", "K_Q", "D_p", "sigma", "reaction_torque_mode")
"""The vehicle-model parameters the PID controllers carry: the thruster limit and the reaction-torque model."""


def pid_gains(names: Sequence[str], what: str) -> tuple:
    return tuple(
        spec
        for c in names
        for spec in (
            gain(f"Kp_{c}", "any", f"{what}, {c}: proportional gain"),
            gain(f"Ki_{c}", "any", f"{what}, {c}: integral gain"),
            gain(f"Kd_{c}", "any", f"{what}, {c}: derivative gain (on the filtered measurement)"),
        )
    )


COMMON_OPTIONS = (
    option("derivative_filter_time", float, "nonnegative", "time constant of the derivative filters [s]", tunable=True),
    option("anti_windup", bool, "bool", "freeze an integrator while the output it feeds is clipped"),
    option("compensate_reaction_torque", bool, "bool", "subtract the modelled reaction torque from tau_p"),
)

PARAMETERS = pid_gains(COORDINATES, "PID") + COMMON_OPTIONS + model_specs(REACTION_MODEL)
"""Every parameter of the PID controller, in FMU declaration order."""

_LINEAR = {"x", "y", "z", "x_d", "y_d", "z_d"}
_DEPS = {
    # tau_u..w = rows of R^T (the first has no phi) times the inertial forces; moments on their own error.
    "u": _LINEAR | {"theta", "psi"},
    "v": _LINEAR | {"phi", "theta", "psi"},
    "w": _LINEAR | {"phi", "theta", "psi"},
    "p": {"phi", "phi_d"},
    "q": {"theta", "theta_d"},
    "r": {"psi", "psi_d"},
}
_DEPS["p"] = _DEPS["p"] | _DEPS["u"]  # reaction-torque compensation feeds tau_u into tau_p
OUTPUT_DEPENDENCIES = {f"tau_{a}": ordered_inputs(_DEPS[a]) for a in AXES}
"""FMU output name -> the inputs it depends on at the same communication point (ModelStructure)."""


class PidSample(NamedTuple):
    """What :meth:`Pid.output` computed at a sample and :meth:`Pid.commit` advances the state from."""

    e: list[float]  # error eta_d - eta (angles wrapped)
    eta: list[float]  # measured eta (the derivative acts on it)
    y: list[float]  # filtered derivative of eta
    clipped: tuple[bool, ...] | None  # which thrust components the limit clipped (with anti-windup only)


class Pid(SampledController):
    """The single-loop PID of docs/MODEL.md 7.2 as a sampled-data controller (see :class:`Dlismc` for the API)."""

    kind = KIND

    def __init__(self, parameters: Mapping[str, Any], owner: str = "") -> None:
        p = self._configure(PARAMETERS, parameters, owner)
        self.bank = PidBank.from_parameters(p, COORDINATES, ANGLE)
        self._t_d = p["derivative_filter_time"]
        self.reset()

    def reset(self) -> None:
        self.bank.reset()
        self.h_prev = 0.0
        self._a = 0.0
        self._sample: PidSample | None = None

    def get_state(self) -> dict[str, Any]:
        return {"bank": self.bank.get_state(), "h_prev": self.h_prev}

    def set_state(self, state: Mapping[str, Any]) -> None:
        self.bank.set_state(state["bank"])
        self.h_prev = float(state["h_prev"])
        self._a = filter_coefficient(self.h_prev, self._t_d) if self.h_prev > 0.0 else 0.0
        self._sample = None

    def output(self, time: float, measured: Sequence[float], reference: Sequence[float]) -> tuple[float, ...]:
        """Thrust tau (6, clipped) for the sample at ``time`` from eta and eta_d; does not change the state."""
        check_inputs(time, measured, 6, reference, 6)
        eta = measured[:6]
        e = coordinate_error(reference, measured)
        bank = self.bank
        y = bank.derivative_estimate(eta, self.h_prev, self._a)
        f = bank.evaluate(e, y)
        R = rotation_matrix(eta[3], eta[4], eta[5])
        tau = [
            R[0] * f[0] + R[3] * f[1] + R[6] * f[2],  # R^T: body-frame force from the inertial one
            R[1] * f[0] + R[4] * f[1] + R[7] * f[2],
            R[2] * f[0] + R[5] * f[1] + R[8] * f[2],
            f[3],
            f[4],
            f[5],
        ]
        out, clipped, _ = limit_thrust(tau, self.model, self.compensate, self.anti_windup)
        self._sample = PidSample(e, eta, y, clipped)
        return out

    def commit(self, h: float) -> None:
        """Advance the integrals (forward Euler) and the derivative filters over the step h."""
        e, eta, y, clipped = self._take_sample()
        self.bank.commit(h, e, eta, y, clipped if self.anti_windup else None)
        if h != self.h_prev:
            self.h_prev = h
            self._a = filter_coefficient(h, self._t_d)
