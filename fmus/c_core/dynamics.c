/*
 * Rigid-body dynamics, M nu_dot + n(nu, eta) = tau (dynamics.h; paper Eq. 10, docs/MODEL.md section 2):
 * auv_core/dynamics.py operation for operation, on the constants AuvVehicle holds.
 */
#include "dynamics.h"

#include <math.h>

void auv_nonlinear_terms_at(const AuvAttitude *a, const double nu[6], const AuvVehicle *b, double n[6]) {
    const double u = nu[0], v = nu[1], w = nu[2], p = nu[3], q = nu[4], r = nu[5];
    const double m0 = b->m0, zG = b->zG, c = b->c_cor, dt1 = b->dt1, dt2 = b->dt2, d1 = b->d1, d2 = b->d2;
    const double mzg = b->mzg, wzg = b->wzg;
    /* Coriolis/centripetal (factor c_cor), damping dt1|.|+dt2 (u, v, w) and d1|.|+d2 (p, q, r), restoring. */
    n[0] = m0 * (zG * r * p + c * (w * q - v * r)) + (dt1 * fabs(u) + dt2) * u;
    n[1] = m0 * (zG * q * r + c * (u * r - w * p)) + (dt1 * fabs(v) + dt2) * v;
    n[2] = m0 * (-zG * (p * p + q * q) + c * (v * p - u * q)) + (dt1 * fabs(w) + dt2) * w;
    n[3] = -mzg * (u * r - w * p) + b->Izz_minus_Iyy * q * r + (d1 * fabs(p) + d2) * p + wzg * a->ct * a->sf;
    n[4] = mzg * (w * q - v * r) + b->Ixx_minus_Izz * r * p + (d1 * fabs(q) + d2) * q + wzg * a->st;
    n[5] = b->Iyy_minus_Ixx * p * q + (d1 * fabs(r) + d2) * r;
}

void auv_nonlinear_terms(const double eta[6], const double nu[6], const AuvVehicle *b, double n[6]) {
    AuvAttitude a;
    auv_attitude(eta[3], eta[4], eta[5], &a);
    auv_nonlinear_terms_at(&a, nu, b, n);
}

void auv_inertia_diagonal(const AuvVehicle *b, double diagonal[6]) {
    diagonal[0] = diagonal[1] = diagonal[2] = b->m0;
    diagonal[3] = b->Ixx;
    diagonal[4] = b->Iyy;
    diagonal[5] = b->Izz;
}

void auv_mass_matrix(const AuvVehicle *b, double M[36]) {
    double diagonal[6];
    auv_inertia_diagonal(b, diagonal);
    for (int i = 0; i < 36; i++) M[i] = 0.0;
    for (int i = 0; i < 6; i++) M[6 * i + i] = diagonal[i];
    M[0 * 6 + 4] = M[4 * 6 + 0] = b->mzg;
    M[1 * 6 + 3] = M[3 * 6 + 1] = -b->mzg;
}

void auv_solve_mass(const double rhs[6], const AuvVehicle *b, double nu_dot[6]) {
    const double fu = rhs[0], fv = rhs[1], fw = rhs[2], fp = rhs[3], fq = rhs[4], fr = rhs[5];
    const double m0 = b->m0, mzg = b->mzg;
    nu_dot[0] = (b->Iyy * fu - mzg * fq) / b->det_uq;
    nu_dot[1] = (b->Ixx * fv + mzg * fp) / b->det_vp;
    nu_dot[2] = fw / m0;
    nu_dot[3] = (m0 * fp + mzg * fv) / b->det_vp;
    nu_dot[4] = (m0 * fq - mzg * fu) / b->det_uq;
    nu_dot[5] = fr / b->Izz;
}

void auv_accelerations(const double eta[6], const double nu[6], const double tau[6], const AuvVehicle *b,
                       double nu_dot[6]) {
    double n[6], rhs[6];
    auv_nonlinear_terms(eta, nu, b, n);
    for (int i = 0; i < 6; i++) rhs[i] = tau[i] - n[i];
    auv_solve_mass(rhs, b, nu_dot);
}

double auv_mechanical_energy(const double eta[6], const double nu[6], const AuvVehicle *b) {
    const double u = nu[0], v = nu[1], p = nu[3], q = nu[4];
    double diagonal[6], sum = 0.0;
    auv_inertia_diagonal(b, diagonal);
    for (int i = 0; i < 6; i++) sum += diagonal[i] * nu[i] * nu[i];
    double kinetic = 0.5 * sum + b->mzg * (u * q - v * p);
    /* weight_zG = zG * m0 * g: the same double as m0 * zG * g = wzg. */
    double potential = b->wzg * (1.0 - cos(eta[4]) * cos(eta[3]));
    return kinetic + potential;
}
