"""Kinematics of the 6-DOF vehicle: eta_dot = J(eta) nu and its inverse (paper Eqs. 1-6, docs/MODEL.md section 1).

eta = (x, y, z, phi, theta, psi) in the inertial NED frame (z down), nu = (u, v, w, p, q, r) in the body
frame. Everything is scalar ``math`` on tuples: on 3- and 6-vectors that is several times faster than
numpy, and these functions run in every integration stage and every controller sample.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

PITCH_SINGULARITY_MARGIN = 1e-3
"""A state within this distance (rad) of theta = +-pi/2, where T(eta) is singular, is an error."""

_COS_MARGIN = math.sin(PITCH_SINGULARITY_MARGIN)


class SingularAttitudeError(ArithmeticError):
    """Pitch within PITCH_SINGULARITY_MARGIN of +-90 degrees, where Euler angles are singular."""

    def __init__(self, theta: float, time: float | None = None) -> None:
        self.theta = theta
        self.time = time
        when = f" at t = {time:.6g} s" if time is not None else ""
        super().__init__(
            f"theta = {theta:.6g} rad is within {PITCH_SINGULARITY_MARGIN} rad of +-pi/2{when}: "
            "the Euler-angle transform T(eta) is singular there (docs/MODEL.md section 1)"
        )


def check_pitch(theta: float, time: float | None = None) -> None:
    """Raise :class:`SingularAttitudeError` when theta is too close to +-pi/2."""
    if abs(math.cos(theta)) < _COS_MARGIN:
        raise SingularAttitudeError(theta, time)


def rotation_matrix(phi: float, theta: float, psi: float) -> tuple[float, ...]:
    """Body-to-inertial rotation R(phi, theta, psi), row-major 9-tuple (paper Eqs. 1, 4; docs/MODEL.md section 1).

    The paper's printed R swaps s(phi)/c(phi) in entries (1,3), (2,3), (3,2) (docs/MODEL.md 8.2); this is
    the form consistent with its Eq. 6.
    """
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return (
        cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st,
        sp * ct, cp * cf + sp * st * sf, -cp * sf + sp * st * cf,
        -st, ct * sf, ct * cf,
    )  # fmt: skip


def attitude_transform(phi: float, theta: float) -> tuple[float, ...]:
    """T(phi, theta) mapping (p, q, r) to Euler-angle rates, row-major 9-tuple (paper Eq. 5)."""
    cf, sf = math.cos(phi), math.sin(phi)
    ct, tt = math.cos(theta), math.tan(theta)
    return (
        1.0, sf * tt, cf * tt,
        0.0, cf, -sf,
        0.0, sf / ct, cf / ct,
    )  # fmt: skip


def eta_dot(eta: Sequence[float], nu: Sequence[float]) -> tuple[float, ...]:
    """eta_dot = J(eta) nu, component form of paper Eq. 6."""
    phi, theta, psi = eta[3], eta[4], eta[5]
    u, v, w, p, q, r = nu
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    qr = q * sf + r * cf
    return (
        u * cp * ct + v * (-sp * cf + cp * st * sf) + w * (sp * sf + cp * cf * st),
        u * sp * ct + v * (cp * cf + sp * st * sf) + w * (-cp * sf + sp * st * cf),
        -u * st + v * ct * sf + w * ct * cf,
        p + qr * st / ct,
        q * cf - r * sf,
        qr / ct,
    )


def body_velocity(eta: Sequence[float], eta_rate: Sequence[float]) -> tuple[float, ...]:
    """nu = J(eta)^-1 eta_rate (docs/MODEL.md 7.1).

    The linear part is R^T; the angular part is the exact inverse of T,
    p = phi_dot - s(theta) psi_dot, q = c(phi) theta_dot + s(phi)c(theta) psi_dot,
    r = -s(phi) theta_dot + c(phi)c(theta) psi_dot, which has no singularity in psi (unlike the paper's
    Eqs. 14-19, docs/MODEL.md 8.7) and none in theta either.
    """
    phi, theta, psi = eta[3], eta[4], eta[5]
    xd, yd, zd, phid, thetad, psid = eta_rate
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return (
        cp * ct * xd + sp * ct * yd - st * zd,
        (-sp * cf + cp * st * sf) * xd + (cp * cf + sp * st * sf) * yd + ct * sf * zd,
        (sp * sf + cp * cf * st) * xd + (-cp * sf + sp * st * cf) * yd + ct * cf * zd,
        phid - st * psid,
        cf * thetad + sf * ct * psid,
        -sf * thetad + cf * ct * psid,
    )
