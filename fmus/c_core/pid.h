/*
 * Single-loop PID on the position and attitude errors (paper Section 4.1, Table 2; docs/MODEL.md section 7.2;
 * docs/CONTROLLERS.md): auv_core/control/pid.py as a sampled-data controller.
 *
 * Per coordinate k: e = eta_dk - eta_k (angles wrapped), u = Kp e + I - Kd y (derivative on the filtered
 * measurement); (tau_u, tau_v, tau_w) = R^T (u_x, u_y, u_z), (tau_p, tau_q, tau_r) = (u_phi, u_theta,
 * u_psi); compensated and clipped.
 */
#ifndef AUV_C_CORE_PID_H
#define AUV_C_CORE_PID_H

#include <stddef.h>

#include "control_common.h"
#include "params.h"

/* Kp_<c> Ki_<c> Kd_<c> for c in x y z phi theta psi (pid.pid_gains(COORDINATES, ...)). */
#define AUV_PID_POSITION_GAINS(X)                                                                      \
    X(REAL, Kp_x, ANY) X(REAL, Ki_x, ANY) X(REAL, Kd_x, ANY)                                           \
    X(REAL, Kp_y, ANY) X(REAL, Ki_y, ANY) X(REAL, Kd_y, ANY)                                           \
    X(REAL, Kp_z, ANY) X(REAL, Ki_z, ANY) X(REAL, Kd_z, ANY)                                           \
    X(REAL, Kp_phi, ANY) X(REAL, Ki_phi, ANY) X(REAL, Kd_phi, ANY)                                     \
    X(REAL, Kp_theta, ANY) X(REAL, Ki_theta, ANY) X(REAL, Kd_theta, ANY)                               \
    X(REAL, Kp_psi, ANY) X(REAL, Ki_psi, ANY) X(REAL, Kd_psi, ANY)

/* pid.COMMON_OPTIONS */
#define AUV_PID_COMMON_OPTIONS(X)                                                                      \
    X(REAL, derivative_filter_time, NONNEGATIVE)                                                       \
    X(BOOLEAN, anti_windup, BOOL) X(BOOLEAN, compensate_reaction_torque, BOOL)

/* pid.REACTION_MODEL: the vehicle-model parameters the PID controllers carry. */
#define AUV_REACTION_MODEL_PARAMETERS(X)                                                               \
    X(REAL, tau_max, MODEL) X(REAL, K_T, MODEL) X(REAL, K_Q, MODEL) X(REAL, D_p, MODEL)                \
    X(REAL, sigma, MODEL) X(STRING, reaction_torque_mode, MODEL)

/* The PidController FMU's parameters in declaration order (pid.PARAMETERS). */
#define AUV_PID_PARAMETERS(X) AUV_PID_POSITION_GAINS(X) AUV_PID_COMMON_OPTIONS(X) AUV_REACTION_MODEL_PARAMETERS(X)

typedef struct {
    AUV_PID_PARAMETERS(AUV_FIELD)
} AuvPidParams;

extern const AuvParameterTable auv_pid_parameter_table;

/* The complete dynamic state (Pid.get_state). */
typedef struct {
    AuvPidBankState bank;
    double h_prev; /* size of the last committed step (0 before the first) */
} AuvPidState;

typedef struct {
    double e[6], eta[6], y[6];
    int clipped[6];
} AuvPidSample;

typedef struct {
    AuvThruster model;
    AuvPidBank bank;
    double derivative_filter_time;
    int anti_windup, compensate;
    AuvFilter filter; /* for state.h_prev */
    AuvPidState state;
    AuvPidSample sample;
    int pending;
} AuvPid;

int auv_pid_check(const AuvPidParams *p, char *message, size_t size);
int auv_pid_init(AuvPid *c, const AuvPidParams *p, char *message, size_t size);
void auv_pid_reset(AuvPid *c);
/* measured: eta then nu (nu unused); reference: only eta_d is used. */
int auv_pid_output(AuvPid *c, double time, const double measured[12], const double reference[18], double tau[6],
                   char *message, size_t size);
int auv_pid_commit(AuvPid *c, double h, char *message, size_t size);
int auv_pid_pending(const AuvPid *c);
void auv_pid_get_state(const AuvPid *c, AuvPidState *state);
void auv_pid_set_state(AuvPid *c, const AuvPidState *state);

#endif
