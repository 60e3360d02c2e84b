"""Rigid-body dynamics of the 6-DOF vehicle, M nu_dot + n(nu, eta) = tau (paper Eq. 10, docs/MODEL.md section 2).

The paper writes the equations component by component; docs/MODEL.md section 2 gives them cleaned. Split as

    M nu_dot + n(nu, eta) = tau_applied + T_f e4 + tau_d

with M = diag(m0, m0, m0, Ixx, Iyy, Izz) plus M15 = M51 = m0 zG and M24 = M42 = -m0 zG, and n the
Coriolis, damping and restoring terms. The plant integrates this; the model-based controllers use the
same :func:`nonlinear_terms` and the same M entries (:func:`inertia_terms`), so there is one source of
truth for every term of Eq. 10.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from .params import VehicleParams


def nonlinear_terms(eta: Sequence[float], nu: Sequence[float], params: VehicleParams) -> tuple[float, ...]:
    """n(nu, eta): everything in paper Eq. 10 except M nu_dot (docs/MODEL.md section 2).

    Returns the six generalised forces (N, N*m) of Coriolis/centripetal (factor ``c_cor`` on the
    m0(wq - vr)-type terms), hydrodynamic damping (dt1|.|+dt2 on u, v, w; d1|.|+d2 on p, q, r) and
    restoring moments (weight = buoyancy, CG a distance zG below the origin).
    """
    u, v, w, p, q, r = nu
    phi, theta = eta[3], eta[4]
    m0, zG, c, dt1, dt2, d1, d2, mzg, wzg, izz_iyy, ixx_izz, iyy_ixx = params.nonlinear_coefficients
    return (
        m0 * (zG * r * p + c * (w * q - v * r)) + (dt1 * abs(u) + dt2) * u,
        m0 * (zG * q * r + c * (u * r - w * p)) + (dt1 * abs(v) + dt2) * v,
        m0 * (-zG * (p * p + q * q) + c * (v * p - u * q)) + (dt1 * abs(w) + dt2) * w,
        -mzg * (u * r - w * p) + izz_iyy * q * r + (d1 * abs(p) + d2) * p + wzg * math.cos(theta) * math.sin(phi),
        mzg * (w * q - v * r) + ixx_izz * r * p + (d1 * abs(q) + d2) * q + wzg * math.sin(theta),
        iyy_ixx * p * q + (d1 * abs(r) + d2) * r,
    )


def inertia_terms(params: VehicleParams) -> tuple[tuple[float, ...], float]:
    """The diagonal of M and the coupling m0*zG (M15 = M51 = m0 zG, M24 = M42 = -m0 zG)."""
    return (params.m0, params.m0, params.m0, params.Ixx, params.Iyy, params.Izz), params.m0 * params.zG


def mass_matrix(params: VehicleParams) -> list[list[float]]:
    """M of docs/MODEL.md section 2 as a 6x6 nested list (symmetric, positive definite when validated)."""
    diag, mzg = inertia_terms(params)
    M = [[0.0] * 6 for _ in range(6)]
    for i in range(6):
        M[i][i] = diag[i]
    M[0][4] = M[4][0] = mzg
    M[1][3] = M[3][1] = -mzg
    return M


def solve_mass(rhs: Sequence[float], params: VehicleParams) -> tuple[float, ...]:
    """nu_dot = M^-1 rhs, using M's structure: two 2x2 blocks, (u, q) and (v, p), and w, r alone."""
    m0, Ixx, Iyy, Izz, mzg, det_uq, det_vp = params.mass_coefficients
    fu, fv, fw, fp, fq, fr = rhs
    return (
        (Iyy * fu - mzg * fq) / det_uq,
        (Ixx * fv + mzg * fp) / det_vp,
        fw / m0,
        (m0 * fp + mzg * fv) / det_vp,
        (m0 * fq - mzg * fu) / det_uq,
        fr / Izz,
    )


def accelerations(
    eta: Sequence[float], nu: Sequence[float], tau: Sequence[float], params: VehicleParams
) -> tuple[float, ...]:
    """nu_dot = M^-1 (tau - n(nu, eta)) for the total generalised force ``tau`` (paper Eq. 10)."""
    n = nonlinear_terms(eta, nu, params)
    return solve_mass([tau[i] - n[i] for i in range(6)], params)


def mechanical_energy(eta: Sequence[float], nu: Sequence[float], params: VehicleParams) -> float:
    """Kinetic energy 1/2 nu^T M nu plus the restoring potential m0 g zG (1 - cos(theta) cos(phi)) (J).

    Conserved by Eq. 10 when damping and all external forces are zero: the Coriolis terms do no work and
    the restoring moments of Eq. 10 are the gradient of this potential in the body frame.
    """
    u, v, w, p, q, r = nu
    diag, mzg = inertia_terms(params)
    kinetic = 0.5 * sum(d * x * x for d, x in zip(diag, nu, strict=True)) + mzg * (u * q - v * p)
    potential = params.weight_zG * (1.0 - math.cos(eta[4]) * math.cos(eta[3]))
    return kinetic + potential
