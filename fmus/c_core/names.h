/*
 * The names every block shares, one definition each (auv_core/names.py, auv_core/params.py STATE_NAMES,
 * auv_core/control/common.py MEASURED and REFERENCE).
 *
 * eta = (x, y, z, phi, theta, psi): position and Euler angles in the inertial NED frame (m, rad);
 * nu = (u, v, w, p, q, r): body-frame velocities (m/s, rad/s), also the six thrust axes tau_u ... tau_r.
 */
#ifndef AUV_C_CORE_NAMES_H
#define AUV_C_CORE_NAMES_H

#define AUV_N_DOF 6        /* length of eta, nu and tau */
#define AUV_N_STATES 12    /* the plant's state (eta, nu) = a controller's measured inputs */
#define AUV_N_REFERENCE 18 /* (eta_d, eta_d_dot, eta_d_ddot): a controller's reference inputs */

extern const char *const AUV_COORDINATES[AUV_N_DOF];       /* "x" ... "psi" */
extern const char *const AUV_STATE_NAMES[AUV_N_STATES];    /* eta then nu: the measured inputs */
extern const char *const AUV_REFERENCE_NAMES[AUV_N_REFERENCE]; /* "x_d" ... "psi_d_ddot" */

#endif
