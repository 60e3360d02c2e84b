"""Dual-loop integral sliding-mode controller, DLISMC (paper Section 3, Eqs. 11-27; docs/MODEL.md section 7.1).

Position loop, per coordinate k of eta (Eqs. 11-13): e = eta_k - eta_dk (angles wrapped to (-pi, pi]),
S = alpha1 e + h, h_dot = alpha2 e, h(0) = -alpha1 e(0); the reaching law S_dot = -eps sat(S) gives the
reference rate eta_dot_r = eta_dot_d - (alpha2 e + eps sat(S)) / alpha1, and the virtual velocities are
nu_d = J(eta)^-1 eta_dot_r (:func:`auv_core.kinematics.body_velocity`; the paper's Eqs. 14-19 are the
same equations solved one at a time, singular at psi = 90 degrees, docs/MODEL.md 8.7), clipped.

Velocity loop, per axis j (Eqs. 20-21): e~ = nu_j - nu_dj, S_nu = alpha1nu e~ + h_nu, h_nu_dot = alpha2nu e~,
h_nu(0) = -alpha1nu e~(0), commanded acceleration a = nu_dot_d - (alpha2nu e~ + eps_nu sat(S_nu)) / alpha1nu,
and the model-based thrust of Eqs. 22-27 (as cleaned in docs/MODEL.md 7.1), which is exactly

    tau = diag(M) a + offdiag(M) nu_dot_measured + n(nu, eta)

with the plant's own :func:`auv_core.dynamics.nonlinear_terms` and :func:`~auv_core.dynamics.inertia_terms`
evaluated on the controller's model parameters. nu_dot_measured and nu_dot_d are first-order filtered
finite differences of nu and nu_d. tau_p optionally compensates the modelled reaction torque; every
output is clipped to +-tau_max.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

from ..dynamics import inertia_terms, nonlinear_terms
from ..kinematics import body_velocity
from ..params import VehicleParams
from .common import (
    AXES,
    COORDINATES,
    VIRTUAL_VELOCITY_DEPENDENCIES,
    SampledController,
    check_inputs,
    clip,
    coordinate_error,
    filter_coefficient,
    gain,
    limit_thrust,
    model_specs,
    option,
    ordered_inputs,
    sat,
)

KIND = "dlismc"


PARAMETERS = (
    tuple(
        spec
        for c in COORDINATES
        for spec in (
            gain(f"alpha1_{c}", "nonzero", f"position loop, {c}: sliding-surface weight alpha1 of the error (Eq. 11)"),
            gain(f"alpha2_{c}", "any", f"position loop, {c}: integral gain alpha2, h_dot = alpha2 e (Eq. 11)"),
            gain(f"eps_{c}", "nonnegative", f"position loop, {c}: reaching-law gain eps (Eq. 12)"),
        )
    )
    + tuple(
        spec
        for a in AXES
        for spec in (
            gain(f"alpha1_{a}", "nonzero", f"velocity loop, {a}: sliding-surface weight alpha1 (Eq. 20)"),
            gain(f"alpha2_{a}", "any", f"velocity loop, {a}: integral gain alpha2 (Eq. 20)"),
            gain(f"eps_{a}", "nonnegative", f"velocity loop, {a}: reaching-law gain eps (Eq. 21)"),
        )
    )
    + (
        option("nu_d_max_linear", float, "positive", "limit of u_d, v_d, w_d [m/s]", tunable=True),
        option("nu_d_max_angular", float, "positive", "limit of p_d, q_d, r_d [rad/s]", tunable=True),
        option(
            "nu_dot_filter_time", float, "nonnegative", "time constant of the measured-acceleration filter [s]", True
        ),
        option("nu_d_dot_filter_time", float, "nonnegative", "time constant of the nu_d derivative filter [s]", True),
        option("anti_windup", bool, "bool", "freeze an integrator while the output it feeds is clipped"),
        option("compensate_reaction_torque", bool, "bool", "subtract the modelled reaction torque from tau_p"),
    )
    + model_specs(tuple(VehicleParams.__dataclass_fields__))
)
"""Every parameter of the DLISMC, in FMU declaration order."""


_ALL_NU = set(AXES)
_MODEL_DEPENDENCIES = {
    # diag(M) a_j (own axis), offdiag(M) nu_dot_measured (current nu) and n(nu, eta) of dynamics.py.
    "u": {"u"} | {"q"} | _ALL_NU,
    "v": {"v"} | {"p"} | _ALL_NU,
    "w": {"w"} | {"u", "v", "w", "p", "q"},
    "p": {"p"} | {"v"} | _ALL_NU | {"phi", "theta"},
    "q": {"q"} | {"u"} | _ALL_NU | {"theta"},
    "r": {"r"} | {"p", "q", "r"},
}


def _thrust_dependencies() -> dict[str, tuple[str, ...]]:
    deps = {a: VIRTUAL_VELOCITY_DEPENDENCIES[a] | _MODEL_DEPENDENCIES[a] for a in AXES}
    deps["p"] = deps["p"] | deps["u"]  # reaction-torque compensation feeds tau_u into tau_p
    return {f"tau_{a}": ordered_inputs(deps[a]) for a in AXES}


OUTPUT_DEPENDENCIES = _thrust_dependencies() | {
    f"{a}_d": ordered_inputs(VIRTUAL_VELOCITY_DEPENDENCIES[a]) for a in AXES
}
"""FMU output name -> the inputs it depends on at the same communication point (ModelStructure)."""


class DlismcSample(NamedTuple):
    """What :meth:`Dlismc.output` computed at a sample and :meth:`Dlismc.commit` advances the state from."""

    e: list[float]  # position/attitude error eta - eta_d (angles wrapped)
    h_pos: list[float]  # position-loop integrals h at the sample (Eq. 11)
    e_vel: list[float]  # velocity error nu - nu_d
    h_vel: list[float]  # velocity-loop integrals h_nu at the sample (Eq. 20)
    nu_d: list[float]  # virtual velocity, clipped
    nu_d_dot: list[float]  # its filtered derivative
    nu: list[float]  # measured velocity
    nu_dot: list[float]  # filtered measured acceleration
    frozen_pos: tuple[bool, ...] | None  # which nu_d components the clip limited (with anti-windup only)
    frozen_vel: tuple[bool, ...] | None  # which thrust components the limit clipped (with anti-windup only)


class Dlismc(SampledController):
    """The DLISMC of docs/MODEL.md 7.1 as a sampled-data controller.

    Parameters
    ----------
    parameters : mapping
        A complete parameter set (:data:`PARAMETERS`; e.g. ``controller_preset("dlismc", "paper")``).
    owner : str
        Prefix for parameter error messages.

    Use :meth:`output` at each sample t_n (pure), then :meth:`commit` for the step to t_{n+1}.
    """

    kind = KIND

    def __init__(self, parameters: Mapping[str, Any], owner: str = "") -> None:
        p = self._configure(PARAMETERS, parameters, owner)
        model = self.model
        a1 = [p[f"alpha1_{c}"] for c in COORDINATES]
        a1v = [p[f"alpha1_{a}"] for a in AXES]
        self._a1 = tuple(a1)
        self._a2 = tuple(p[f"alpha2_{c}"] for c in COORDINATES)
        self._k2 = tuple(p[f"alpha2_{c}"] / p[f"alpha1_{c}"] for c in COORDINATES)
        self._ke = tuple(p[f"eps_{c}"] / p[f"alpha1_{c}"] for c in COORDINATES)
        self._a1v = tuple(a1v)
        self._a2v = tuple(p[f"alpha2_{a}"] for a in AXES)
        self._k2v = tuple(p[f"alpha2_{a}"] / p[f"alpha1_{a}"] for a in AXES)
        self._kev = tuple(p[f"eps_{a}"] / p[f"alpha1_{a}"] for a in AXES)
        lin, ang = p["nu_d_max_linear"], p["nu_d_max_angular"]
        self._nud_limit = (lin, lin, lin, ang, ang, ang)
        self._t_nu = p["nu_dot_filter_time"]
        self._t_nud = p["nu_d_dot_filter_time"]
        self._diag, self._mzg = inertia_terms(model)
        self.reset()

    # ------------------------------------------------------------------------------------- state
    def reset(self) -> None:
        """Back to the state before the first sample."""
        self.started = False
        self.h_pos = [0.0] * 6  # position-loop integrals h (Eq. 11)
        self.h_vel = [0.0] * 6  # velocity-loop integrals h_nu (Eq. 20)
        self.nu_prev = [0.0] * 6  # nu at the last committed sample
        self.nu_dot = [0.0] * 6  # filtered measured acceleration there
        self.nu_d_prev = [0.0] * 6
        self.nu_d_dot = [0.0] * 6
        self.h_prev = 0.0  # size of the last committed step
        self._coefficients()
        self._sample: DlismcSample | None = None

    def _coefficients(self) -> None:
        h = self.h_prev
        self._a_nu = filter_coefficient(h, self._t_nu) if h > 0.0 else 0.0
        self._a_nud = filter_coefficient(h, self._t_nud) if h > 0.0 else 0.0

    def get_state(self) -> dict[str, Any]:
        """The dynamic state as a JSON-able dict (floats, lists, bools)."""
        return {
            "started": self.started,
            "h_pos": list(self.h_pos),
            "h_vel": list(self.h_vel),
            "nu_prev": list(self.nu_prev),
            "nu_dot": list(self.nu_dot),
            "nu_d_prev": list(self.nu_d_prev),
            "nu_d_dot": list(self.nu_d_dot),
            "h_prev": self.h_prev,
        }

    def set_state(self, state: Mapping[str, Any]) -> None:
        """Inverse of :meth:`get_state`."""
        self.started = bool(state["started"])
        for key in ("h_pos", "h_vel", "nu_prev", "nu_dot", "nu_d_prev", "nu_d_dot"):
            setattr(self, key, [float(v) for v in state[key]])
        self.h_prev = float(state["h_prev"])
        self._coefficients()
        self._sample = None

    # ----------------------------------------------------------------------------------- sampling
    def output(self, time: float, measured: Sequence[float], reference: Sequence[float]) -> tuple[float, ...]:
        """Thrust tau (6, N and N*m, clipped) for the sample at ``time``; does not change the state.

        ``measured`` is (x, y, z, phi, theta, psi, u, v, w, p, q, r); ``reference`` is (eta_d, eta_d_dot,
        eta_d_ddot), 18 values, of which eta_d_ddot is not used (nu_dot_d is a filtered derivative).
        The sample's intermediate values are kept for :meth:`commit`.
        """
        check_inputs(time, measured, 12, reference, 12)
        eta = measured[:6]
        nu = measured[6:12]
        started = self.started

        # Position loop (Eqs. 11-13), then nu_d = J^-1 eta_dot_r (docs/MODEL.md 7.1).
        e = coordinate_error(measured, reference)
        a1, k2, ke = self._a1, self._k2, self._ke
        hp = self.h_pos if started else [-a1[k] * e[k] for k in range(6)]
        rate = [reference[6 + k] - k2[k] * e[k] - ke[k] * sat(a1[k] * e[k] + hp[k]) for k in range(6)]
        raw = body_velocity(eta, rate)
        lim = self._nud_limit
        nud = [clip(raw[k], lim[k]) for k in range(6)]

        # Filtered finite differences: nu_dot_d from nu_d, the measured acceleration from nu.
        h_prev = self.h_prev
        if started and h_prev > 0.0:
            a = self._a_nud
            b = (1.0 - a) / h_prev
            prev, y = self.nu_d_prev, self.nu_d_dot
            nud_dot = [a * y[j] + b * (nud[j] - prev[j]) for j in range(6)]
            a = self._a_nu
            b = (1.0 - a) / h_prev
            prev, y = self.nu_prev, self.nu_dot
            nu_dot = [a * y[j] + b * (nu[j] - prev[j]) for j in range(6)]
        else:
            nud_dot = [0.0] * 6
            nu_dot = [0.0] * 6

        # Velocity loop (Eqs. 20-21): commanded acceleration a.
        et = [nu[j] - nud[j] for j in range(6)]
        a1v, k2v, kev = self._a1v, self._k2v, self._kev
        hv = self.h_vel if started else [-a1v[j] * et[j] for j in range(6)]
        acc = [nud_dot[j] - k2v[j] * et[j] - kev[j] * sat(a1v[j] * et[j] + hv[j]) for j in range(6)]

        # Eqs. 22-27 = diag(M) a + offdiag(M) nu_dot + n(nu, eta) (M15 = M51 = m0 zG, M24 = M42 = -m0 zG).
        n = nonlinear_terms(eta, nu, self.model)
        d, mzg = self._diag, self._mzg
        tau = [
            d[0] * acc[0] + mzg * nu_dot[4] + n[0],
            d[1] * acc[1] - mzg * nu_dot[3] + n[1],
            d[2] * acc[2] + n[2],
            d[3] * acc[3] - mzg * nu_dot[1] + n[3],
            d[4] * acc[4] + mzg * nu_dot[0] + n[4],
            d[5] * acc[5] + n[5],
        ]
        out, clipped, _ = limit_thrust(tau, self.model, self.compensate, self.anti_windup)
        frozen_pos = tuple([raw[k] != nud[k] for k in range(6)]) if self.anti_windup else None
        self._sample = DlismcSample(e, hp, et, hv, nud, nud_dot, nu, nu_dot, frozen_pos, clipped)
        return out

    def commit(self, h: float) -> None:
        """Advance the state over the step h from the last sample (forward Euler; filters to that sample)."""
        e, hp, et, hv, nud, nud_dot, nu, nu_dot, frozen_pos, frozen_vel = self._take_sample()
        a2, a2v = self._a2, self._a2v
        if self.anti_windup:  # an integrator feeding a clipped output keeps its value
            self.h_pos = [hp[k] if frozen_pos[k] else hp[k] + h * a2[k] * e[k] for k in range(6)]
            self.h_vel = [hv[j] if frozen_vel[j] else hv[j] + h * a2v[j] * et[j] for j in range(6)]
        else:
            self.h_pos = [hp[k] + h * a2[k] * e[k] for k in range(6)]
            self.h_vel = [hv[j] + h * a2v[j] * et[j] for j in range(6)]
        self.nu_prev = list(nu)
        self.nu_dot = nu_dot
        self.nu_d_prev = nud
        self.nu_d_dot = nud_dot
        if h != self.h_prev:
            self.h_prev = h
            self._coefficients()
        self.started = True
