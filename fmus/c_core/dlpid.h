/*
 * Dual-loop PID, DLPID (paper Section 4.1, Table 2; docs/MODEL.md section 7.3; docs/CONTROLLERS.md):
 * auv_core/control/dlpid.py as a sampled-data controller.
 *
 * Outer loop per coordinate k: e = eta_dk - eta_k (angles wrapped), eta_dot_r = eta_dot_d + PID(e),
 * nu_d = J(eta)^-1 eta_dot_r clipped; inner loop per axis j: tau_j = PID(nu_dj - nu_j); compensated and
 * clipped. One derivative filter time for both loops.
 */
#ifndef AUV_C_CORE_DLPID_H
#define AUV_C_CORE_DLPID_H

#include <stddef.h>

#include "control_common.h"
#include "params.h"
#include "pid.h"

/* Kp_<a> Ki_<a> Kd_<a> for a in u v w p q r (pid.pid_gains(AXES, ...)). */
#define AUV_PID_VELOCITY_GAINS(X)                                                                      \
    X(REAL, Kp_u, ANY) X(REAL, Ki_u, ANY) X(REAL, Kd_u, ANY)                                           \
    X(REAL, Kp_v, ANY) X(REAL, Ki_v, ANY) X(REAL, Kd_v, ANY)                                           \
    X(REAL, Kp_w, ANY) X(REAL, Ki_w, ANY) X(REAL, Kd_w, ANY)                                           \
    X(REAL, Kp_p, ANY) X(REAL, Ki_p, ANY) X(REAL, Kd_p, ANY)                                           \
    X(REAL, Kp_q, ANY) X(REAL, Ki_q, ANY) X(REAL, Kd_q, ANY)                                           \
    X(REAL, Kp_r, ANY) X(REAL, Ki_r, ANY) X(REAL, Kd_r, ANY)

/* The DlpidController FMU's parameters in declaration order (dlpid.PARAMETERS). */
#define AUV_DLPID_PARAMETERS(X)                                                                        \
    AUV_PID_POSITION_GAINS(X) AUV_PID_VELOCITY_GAINS(X)                                                \
    X(REAL, nu_d_max_linear, POSITIVE) X(REAL, nu_d_max_angular, POSITIVE)                             \
    AUV_PID_COMMON_OPTIONS(X) AUV_REACTION_MODEL_PARAMETERS(X)

typedef struct {
    AUV_DLPID_PARAMETERS(AUV_FIELD)
} AuvDlpidParams;

extern const AuvParameterTable auv_dlpid_parameter_table;

/* The complete dynamic state (Dlpid.get_state). */
typedef struct {
    AuvPidBankState outer, inner;
    double h_prev;
} AuvDlpidState;

typedef struct {
    double e[6], eta[6], y_eta[6], e_nu[6], nu[6], y_nu[6], nu_d[6];
    int frozen_outer[6], clipped[6];
} AuvDlpidSample;

typedef struct {
    AuvThruster model;
    AuvPidBank outer, inner;
    double nu_d_limit[6];
    double derivative_filter_time;
    int anti_windup, compensate;
    AuvFilter filter; /* for state.h_prev */
    AuvDlpidState state;
    AuvDlpidSample sample;
    int pending;
} AuvDlpid;

int auv_dlpid_check(const AuvDlpidParams *p, char *message, size_t size);
int auv_dlpid_init(AuvDlpid *c, const AuvDlpidParams *p, char *message, size_t size);
void auv_dlpid_reset(AuvDlpid *c);
/* As auv_dlismc_output: tau and the clipped virtual velocities nu_d (may be NULL); eta_d_ddot unused. */
int auv_dlpid_output(AuvDlpid *c, double time, const double measured[12], const double reference[18],
                     double tau[6], double nu_d[6], char *message, size_t size);
int auv_dlpid_commit(AuvDlpid *c, double h, char *message, size_t size);
int auv_dlpid_pending(const AuvDlpid *c);
void auv_dlpid_get_state(const AuvDlpid *c, AuvDlpidState *state);
void auv_dlpid_set_state(AuvDlpid *c, const AuvDlpidState *state);

#endif
