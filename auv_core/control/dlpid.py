"""Dual-loop PID, DLPID (paper Section 4.1, Table 2; docs/MODEL.md section 7.3).

Outer loop, per coordinate k of eta: a discrete PID channel on e = eta_dk - eta_k (angles wrapped to
(-pi, pi], derivative on the filtered measurement) gives the reference rate eta_dot_r = eta_dot_d + PID(e),
mapped to the virtual velocities nu_d = J(eta)^-1 eta_dot_r (the same map as the DLISMC's, docs/MODEL.md 7.1)
and clipped. Inner loop, per axis j: a discrete PID channel on nu_dj - nu_j (derivative on the filtered
measured nu_j) gives tau_j. Optional reaction-torque compensation on tau_p; every output clipped to
+-tau_max.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

from ..kinematics import body_velocity
from .common import (
    ANGLE,
    AXES,
    COORDINATES,
    VIRTUAL_VELOCITY_DEPENDENCIES,
    PidBank,
    SampledController,
    check_inputs,
    clip,
    coordinate_error,
    filter_coefficient,
    limit_thrust,
    model_specs,
    option,
    ordered_inputs,
)
from .pid import COMMON_OPTIONS, REACTION_MODEL, pid_gains

KIND = "dlpid"

PARAMETERS = (
    pid_gains(COORDINATES, "outer (position) loop")
    + pid_gains(AXES, "inner (velocity) loop")
    + (
        option("nu_d_max_linear", float, "positive", "limit of u_d, v_d, w_d [m/s]", tunable=True),
        option("nu_d_max_angular", float, "positive", "limit of p_d, q_d, r_d [rad/s]", tunable=True),
    )
    + COMMON_OPTIONS
    + model_specs(REACTION_MODEL)
)
"""Every parameter of the DLPID controller, in FMU declaration order."""


def _thrust_dependencies() -> dict[str, tuple[str, ...]]:
    deps = {a: VIRTUAL_VELOCITY_DEPENDENCIES[a] | {a} for a in AXES}
    deps["p"] = deps["p"] | deps["u"]  # reaction-torque compensation feeds tau_u into tau_p
    return {f"tau_{a}": ordered_inputs(deps[a]) for a in AXES}


OUTPUT_DEPENDENCIES = _thrust_dependencies() | {
    f"{a}_d": ordered_inputs(VIRTUAL_VELOCITY_DEPENDENCIES[a]) for a in AXES
}
"""FMU output name -> the inputs it depends on at the same communication point (ModelStructure)."""


class DlpidSample(NamedTuple):
    """What :meth:`Dlpid.output` computed at a sample and :meth:`Dlpid.commit` advances both loops from."""

    e: list[float]  # outer-loop error eta_d - eta (angles wrapped)
    eta: list[float]  # measured eta (the outer loop's derivative acts on it)
    y_eta: list[float]  # outer-loop filtered derivative of eta
    e_nu: list[float]  # inner-loop error nu_d - nu
    nu: list[float]  # measured nu
    y_nu: list[float]  # inner-loop filtered derivative of nu
    nu_d: list[float]  # virtual velocity, clipped
    frozen_outer: tuple[bool, ...] | None  # which nu_d components the clip limited (with anti-windup only)
    clipped: tuple[bool, ...] | None  # which thrust components the limit clipped (with anti-windup only)


class Dlpid(SampledController):
    """The DLPID of docs/MODEL.md 7.3 as a sampled-data controller (see :class:`Dlismc` for the API)."""

    kind = KIND

    def __init__(self, parameters: Mapping[str, Any], owner: str = "") -> None:
        p = self._configure(PARAMETERS, parameters, owner)
        self.outer = PidBank.from_parameters(p, COORDINATES, ANGLE)
        self.inner = PidBank.from_parameters(p, AXES)
        lin, ang = p["nu_d_max_linear"], p["nu_d_max_angular"]
        self._nud_limit = (lin, lin, lin, ang, ang, ang)
        self._t_d = p["derivative_filter_time"]
        self.reset()

    def reset(self) -> None:
        self.outer.reset()
        self.inner.reset()
        self.h_prev = 0.0
        self._a = 0.0
        self._sample: DlpidSample | None = None

    def get_state(self) -> dict[str, Any]:
        return {"outer": self.outer.get_state(), "inner": self.inner.get_state(), "h_prev": self.h_prev}

    def set_state(self, state: Mapping[str, Any]) -> None:
        self.outer.set_state(state["outer"])
        self.inner.set_state(state["inner"])
        self.h_prev = float(state["h_prev"])
        self._a = filter_coefficient(self.h_prev, self._t_d) if self.h_prev > 0.0 else 0.0
        self._sample = None

    def output(self, time: float, measured: Sequence[float], reference: Sequence[float]) -> tuple[float, ...]:
        """Thrust tau (6, clipped) for the sample at ``time``; does not change the state."""
        check_inputs(time, measured, 12, reference, 12)
        eta = measured[:6]
        nu = measured[6:12]
        e = coordinate_error(reference, measured)
        h_prev, a = self.h_prev, self._a
        outer, inner = self.outer, self.inner
        y_eta = outer.derivative_estimate(eta, h_prev, a)
        pid = outer.evaluate(e, y_eta)
        raw = body_velocity(eta, [reference[6 + k] + pid[k] for k in range(6)])
        lim = self._nud_limit
        nud = [clip(raw[k], lim[k]) for k in range(6)]
        e_nu = [nud[j] - nu[j] for j in range(6)]
        y_nu = inner.derivative_estimate(nu, h_prev, a)
        out, clipped, _ = limit_thrust(inner.evaluate(e_nu, y_nu), self.model, self.compensate, self.anti_windup)
        frozen_outer = tuple([raw[k] != nud[k] for k in range(6)]) if self.anti_windup else None
        self._sample = DlpidSample(e, eta, y_eta, e_nu, nu, y_nu, nud, frozen_outer, clipped)
        return out

    def commit(self, h: float) -> None:
        """Advance both loops' integrals (forward Euler) and derivative filters over the step h."""
        e, eta, y_eta, e_nu, nu, y_nu, _, frozen_outer, clipped = self._take_sample()
        aw = self.anti_windup
        self.outer.commit(h, e, eta, y_eta, frozen_outer if aw else None)
        self.inner.commit(h, e_nu, nu, y_nu, clipped if aw else None)
        if h != self.h_prev:
            self.h_prev = h
            self._a = filter_coefficient(h, self._t_d)
