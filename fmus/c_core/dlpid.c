/*
 * The dual-loop PID (dlpid.h; paper Section 4.1, Table 2; docs/MODEL.md 7.3; docs/CONTROLLERS.md):
 * auv_core/control/dlpid.py operation for operation.
 */
#include "dlpid.h"

#include <math.h>
#include <string.h>

#include "internal.h"
#include "kinematics.h"
#include "plant.h"

#define AUV_TABLE_TYPE AuvDlpidParams
AUV_PARAMETER_TABLE(dlpid, AUV_DLPID_PARAMETERS)

int auv_dlpid_check(const AuvDlpidParams *p, char *message, size_t size) {
    AuvThruster model;
    return auv_configure_reaction_model(&auv_dlpid_parameter_table, p, &model, message, size);
}

int auv_dlpid_init(AuvDlpid *c, const AuvDlpidParams *p, char *message, size_t size) {
    AuvDlpid fresh;
    memset(&fresh, 0, sizeof fresh);
    /* auv_dlpid_check's one pass, into the fresh model: *c stays untouched on error. */
    int status = auv_configure_reaction_model(&auv_dlpid_parameter_table, p, &fresh.model, message, size);
    if (status) return status;
    const AuvPidBank outer = {{p->Kp_x, p->Kp_y, p->Kp_z, p->Kp_phi, p->Kp_theta, p->Kp_psi},
                              {p->Ki_x, p->Ki_y, p->Ki_z, p->Ki_phi, p->Ki_theta, p->Ki_psi},
                              {p->Kd_x, p->Kd_y, p->Kd_z, p->Kd_phi, p->Kd_theta, p->Kd_psi},
                              {0, 0, 0, 1, 1, 1}}; /* phi, theta, psi are angles */
    const AuvPidBank inner = {{p->Kp_u, p->Kp_v, p->Kp_w, p->Kp_p, p->Kp_q, p->Kp_r},
                              {p->Ki_u, p->Ki_v, p->Ki_w, p->Ki_p, p->Ki_q, p->Ki_r},
                              {p->Kd_u, p->Kd_v, p->Kd_w, p->Kd_p, p->Kd_q, p->Kd_r},
                              {0, 0, 0, 0, 0, 0}};
    fresh.outer = outer;
    fresh.inner = inner;
    const double lin = p->nu_d_max_linear, ang = p->nu_d_max_angular;
    const double limit[6] = {lin, lin, lin, ang, ang, ang};
    auv_copy(fresh.nu_d_limit, limit, 6);
    fresh.derivative_filter_time = p->derivative_filter_time;
    fresh.anti_windup = p->anti_windup != 0;
    fresh.compensate = p->compensate_reaction_torque != 0;
    *c = fresh;
    auv_dlpid_reset(c);
    return AUV_OK;
}

void auv_dlpid_reset(AuvDlpid *c) {
    memset(&c->state, 0, sizeof c->state);
    c->filter = auv_filter(0.0, c->derivative_filter_time);
    c->pending = 0;
}

int auv_dlpid_output(AuvDlpid *c, double time, const double measured[12], const double reference[18],
                     double tau[6], double nu_d[6], char *message, size_t size) {
    int status = auv_check_inputs(time, measured, 12, reference, 12, message, size);
    if (status) return status;
    const double *eta = measured, *nu = measured + 6;
    const AuvDlpidState *s = &c->state;
    AuvDlpidSample x;
    for (int k = 0; k < 6; k++) x.e[k] = reference[k] - measured[k];
    for (int k = 3; k < 6; k++) {
        if (isinf(x.e[k])) return auv_fail_domain(message, size);
        x.e[k] = auv_wrap_angle(x.e[k]);
    }
    /* Outer loop: eta_dot_r = eta_dot_d + PID(e), nu_d = J^-1 eta_dot_r, clipped. */
    double pid[6], rate[6], raw[6], command[6];
    if (auv_pid_bank_derivative(&c->outer, &s->outer, eta, s->h_prev, c->filter, x.y_eta))
        return auv_fail_domain(message, size);
    auv_pid_bank_evaluate(&c->outer, &s->outer, x.e, x.y_eta, pid);
    for (int k = 0; k < 6; k++) rate[k] = reference[6 + k] + pid[k];
    auv_body_velocity(eta, rate, raw);
    for (int k = 0; k < 6; k++) {
        x.nu_d[k] = auv_clip(raw[k], c->nu_d_limit[k]);
        x.frozen_outer[k] = raw[k] != x.nu_d[k];
    }
    /* Inner loop: tau = PID(nu_d - nu). */
    for (int j = 0; j < 6; j++) x.e_nu[j] = x.nu_d[j] - nu[j];
    auv_pid_bank_derivative(&c->inner, &s->inner, nu, s->h_prev, c->filter, x.y_nu); /* no angles: cannot fail */
    auv_pid_bank_evaluate(&c->inner, &s->inner, x.e_nu, x.y_nu, command);
    auv_limit_thrust(command, &c->model, c->compensate, tau, x.clipped);
    auv_copy(x.eta, eta, 6);
    auv_copy(x.nu, nu, 6);
    c->sample = x;
    c->pending = 1;
    if (nu_d != NULL) auv_copy(nu_d, x.nu_d, 6);
    return AUV_OK;
}

int auv_dlpid_commit(AuvDlpid *c, double h, char *message, size_t size) {
    if (!c->pending) return auv_fail_no_sample(message, size);
    const AuvDlpidSample *x = &c->sample;
    const int aw = c->anti_windup;
    c->pending = 0;
    auv_pid_bank_commit(&c->outer, &c->state.outer, h, x->e, x->eta, x->y_eta, aw ? x->frozen_outer : NULL);
    auv_pid_bank_commit(&c->inner, &c->state.inner, h, x->e_nu, x->nu, x->y_nu, aw ? x->clipped : NULL);
    if (h != c->state.h_prev) {
        c->state.h_prev = h;
        c->filter = auv_filter(h, c->derivative_filter_time);
    }
    return AUV_OK;
}

int auv_dlpid_pending(const AuvDlpid *c) { return c->pending; }

void auv_dlpid_get_state(const AuvDlpid *c, AuvDlpidState *state) { memcpy(state, &c->state, sizeof *state); }

void auv_dlpid_set_state(AuvDlpid *c, const AuvDlpidState *state) {
    memcpy(&c->state, state, sizeof *state);
    c->filter = auv_filter(c->state.h_prev, c->derivative_filter_time);
    c->pending = 0;
}
