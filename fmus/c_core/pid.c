/*
 * The single-loop PID (pid.h; paper Section 4.1, Table 2; docs/MODEL.md 7.2; docs/CONTROLLERS.md):
 * auv_core/control/pid.py operation for operation.
 */
#include "pid.h"

#include <math.h>
#include <string.h>

#include "internal.h"
#include "kinematics.h"

#define AUV_TABLE_TYPE AuvPidParams
AUV_PARAMETER_TABLE(pid, AUV_PID_PARAMETERS)

static const int ANGLE[6] = {0, 0, 0, 1, 1, 1}; /* common.ANGLE: phi, theta, psi are angles */

int auv_pid_check(const AuvPidParams *p, char *message, size_t size) {
    AuvThruster model;
    return auv_configure_reaction_model(&auv_pid_parameter_table, p, &model, message, size);
}

int auv_pid_init(AuvPid *c, const AuvPidParams *p, char *message, size_t size) {
    AuvPid fresh;
    memset(&fresh, 0, sizeof fresh);
    /* auv_pid_check's one pass, into the fresh model: *c stays untouched on error. */
    int status = auv_configure_reaction_model(&auv_pid_parameter_table, p, &fresh.model, message, size);
    if (status) return status;
    const AuvPidBank bank = {{p->Kp_x, p->Kp_y, p->Kp_z, p->Kp_phi, p->Kp_theta, p->Kp_psi},
                             {p->Ki_x, p->Ki_y, p->Ki_z, p->Ki_phi, p->Ki_theta, p->Ki_psi},
                             {p->Kd_x, p->Kd_y, p->Kd_z, p->Kd_phi, p->Kd_theta, p->Kd_psi},
                             {ANGLE[0], ANGLE[1], ANGLE[2], ANGLE[3], ANGLE[4], ANGLE[5]}};
    fresh.bank = bank;
    fresh.derivative_filter_time = p->derivative_filter_time;
    fresh.anti_windup = p->anti_windup != 0;
    fresh.compensate = p->compensate_reaction_torque != 0;
    *c = fresh;
    auv_pid_reset(c);
    return AUV_OK;
}

void auv_pid_reset(AuvPid *c) {
    memset(&c->state, 0, sizeof c->state);
    c->filter = auv_filter(0.0, c->derivative_filter_time);
    c->pending = 0;
}

int auv_pid_output(AuvPid *c, double time, const double measured[12], const double reference[18], double tau[6],
                   char *message, size_t size) {
    int status = auv_check_inputs(time, measured, 6, reference, 6, message, size);
    if (status) return status;
    const double *eta = measured;
    AuvPidSample x;
    for (int k = 0; k < 6; k++) x.e[k] = reference[k] - measured[k];
    for (int k = 3; k < 6; k++) {
        if (isinf(x.e[k])) return auv_fail_domain(message, size);
        x.e[k] = auv_wrap_angle(x.e[k]);
    }
    if (auv_pid_bank_derivative(&c->bank, &c->state.bank, eta, c->state.h_prev, c->filter, x.y))
        return auv_fail_domain(message, size);
    double f[6], R[9], command[6];
    auv_pid_bank_evaluate(&c->bank, &c->state.bank, x.e, x.y, f);
    auv_rotation_matrix(eta[3], eta[4], eta[5], R);
    command[0] = R[0] * f[0] + R[3] * f[1] + R[6] * f[2]; /* R^T: body-frame force from the inertial one */
    command[1] = R[1] * f[0] + R[4] * f[1] + R[7] * f[2];
    command[2] = R[2] * f[0] + R[5] * f[1] + R[8] * f[2];
    command[3] = f[3];
    command[4] = f[4];
    command[5] = f[5];
    auv_limit_thrust(command, &c->model, c->compensate, tau, x.clipped);
    auv_copy(x.eta, eta, 6);
    c->sample = x;
    c->pending = 1;
    return AUV_OK;
}

int auv_pid_commit(AuvPid *c, double h, char *message, size_t size) {
    if (!c->pending) return auv_fail_no_sample(message, size);
    const AuvPidSample *x = &c->sample;
    c->pending = 0;
    auv_pid_bank_commit(&c->bank, &c->state.bank, h, x->e, x->eta, x->y, c->anti_windup ? x->clipped : NULL);
    if (h != c->state.h_prev) {
        c->state.h_prev = h;
        c->filter = auv_filter(h, c->derivative_filter_time);
    }
    return AUV_OK;
}

int auv_pid_pending(const AuvPid *c) { return c->pending; }

void auv_pid_get_state(const AuvPid *c, AuvPidState *state) { memcpy(state, &c->state, sizeof *state); }

void auv_pid_set_state(AuvPid *c, const AuvPidState *state) {
    memcpy(&c->state, state, sizeof *state);
    c->filter = auv_filter(c->state.h_prev, c->derivative_filter_time);
    c->pending = 0;
}
