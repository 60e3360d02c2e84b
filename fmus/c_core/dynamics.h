/*
 * Rigid-body dynamics of the 6-DOF vehicle, M nu_dot + n(nu, eta) = tau (paper Eq. 10, docs/MODEL.md
 * section 2), as auv_core/dynamics.py computes it, on the constants of an AuvVehicle (params.h).
 */
#ifndef AUV_C_CORE_DYNAMICS_H
#define AUV_C_CORE_DYNAMICS_H

#include "kinematics.h"
#include "params.h"

/* n(nu, eta): Coriolis, damping and restoring terms, everything in Eq. 10 but M nu_dot (N, N m). */
void auv_nonlinear_terms(const double eta[6], const double nu[6], const AuvVehicle *v, double n[6]);
void auv_nonlinear_terms_at(const AuvAttitude *a, const double nu[6], const AuvVehicle *v, double n[6]);

/* The diagonal of M (m0, m0, m0, Ixx, Iyy, Izz); the coupling m0 zG is v->mzg (auv_core inertia_terms). */
void auv_inertia_diagonal(const AuvVehicle *v, double diagonal[6]);

/* M of docs/MODEL.md section 2, row-major 6x6. */
void auv_mass_matrix(const AuvVehicle *v, double M[36]);

/* nu_dot = M^-1 rhs through M's two 2x2 blocks (u, q) and (v, p). */
void auv_solve_mass(const double rhs[6], const AuvVehicle *v, double nu_dot[6]);

/* nu_dot = M^-1 (tau - n(nu, eta)) for a total generalised force tau. */
void auv_accelerations(const double eta[6], const double nu[6], const double tau[6], const AuvVehicle *v,
                       double nu_dot[6]);

/* 1/2 nu^T M nu + m0 g zG (1 - cos(theta) cos(phi)) (J), summed left to right as Python 3.11's sum(). */
double auv_mechanical_energy(const double eta[6], const double nu[6], const AuvVehicle *v);

#endif
