/*
 * Kinematics of the 6-DOF vehicle: eta_dot = J(eta) nu and its inverse (paper Eqs. 1-6, docs/MODEL.md
 * section 1), as auv_core/kinematics.py computes them. Row-major 3x3 matrices as double[9].
 */
#ifndef AUV_C_CORE_KINEMATICS_H
#define AUV_C_CORE_KINEMATICS_H

#include <stddef.h>

/* A state within this distance (rad) of theta = +-pi/2, where T(eta) is singular, is an error. */
#define AUV_PITCH_SINGULARITY_MARGIN 1e-3
/* math.sin(PITCH_SINGULARITY_MARGIN) as Python computes it (hex: 0x1.0624da5218a62p-10; a test checks it). */
#define AUV_COS_MARGIN 0.0009999998333333417

/* The sines and cosines of the Euler angles that J(eta) and n(nu, eta) read, computed once per state. */
typedef struct {
    double cf, sf; /* cos, sin of phi */
    double ct, st; /* theta */
    double cp, sp; /* psi */
} AuvAttitude;

void auv_attitude(double phi, double theta, double psi, AuvAttitude *a);

/* Body-to-inertial rotation R(phi, theta, psi) (paper Eqs. 1, 4; the form consistent with Eq. 6, docs/MODEL.md 8.2). */
void auv_rotation_matrix(double phi, double theta, double psi, double R[9]);

/* T(phi, theta) mapping (p, q, r) to the Euler-angle rates (paper Eq. 5). */
void auv_attitude_transform(double phi, double theta, double T[9]);

/* eta_dot = J(eta) nu, the component form of paper Eq. 6. */
void auv_eta_dot(const double eta[6], const double nu[6], double eta_dot[6]);
void auv_eta_dot_at(const AuvAttitude *a, const double nu[6], double eta_dot[6]);

/* nu = J(eta)^-1 eta_rate (docs/MODEL.md 7.1): R^T for the linear part, the exact inverse of T for the angular. */
void auv_body_velocity(const double eta[6], const double eta_rate[6], double nu[6]);
void auv_body_velocity_at(const AuvAttitude *a, const double eta_rate[6], double nu[6]);

/*
 * auv_core.kinematics.check_pitch: AUV_SINGULAR_ATTITUDE when |cos(theta)| < sin(margin), with the
 * SingularAttitudeError text; `time` may be NULL (the Python time=None: no "at t = ..." in the text).
 */
int auv_check_pitch(double theta, const double *time, char *message, size_t size);

#endif
