/*
 * The DLISMC (dlismc.h; paper Section 3, Eqs. 11-27; docs/MODEL.md 7.1; docs/CONTROLLERS.md):
 * auv_core/control/dlismc.py operation for operation.
 */
#include "dlismc.h"

#include <math.h>
#include <string.h>

#include "dynamics.h"
#include "internal.h"
#include "kinematics.h"
#include "plant.h"

#define AUV_TABLE_TYPE AuvDlismcParams
AUV_PARAMETER_TABLE(dlismc, AUV_DLISMC_PARAMETERS)

/* The controller's vehicle model: the plant's parameters under the same names (docs/MODEL.md 7.1). */
static AuvVehicleParams model_params(const AuvDlismcParams *params) {
    AuvVehicleParams vehicle;
    AUV_VEHICLE_PARAMETERS(AUV_COPY_VEHICLE_FIELD)
    return vehicle;
}

int auv_dlismc_check(const AuvDlismcParams *p, char *message, size_t size) {
    int status = auv_check_parameter_rules(&auv_dlismc_parameter_table, p, message, size);
    if (status) return status;
    AuvVehicleParams model = model_params(p);
    return auv_vehicle_check(&model, message, size);
}

/* Dlismc._coefficients: the filters of the measured nu and of nu_d for the last committed step. */
static void coefficients(AuvDlismc *c) {
    c->filter_nu = auv_filter(c->state.h_prev, c->nu_dot_filter_time);
    c->filter_nu_d = auv_filter(c->state.h_prev, c->nu_d_dot_filter_time);
}

int auv_dlismc_init(AuvDlismc *c, const AuvDlismcParams *p, char *message, size_t size) {
    /* auv_dlismc_check's checks once: auv_vehicle_init runs auv_vehicle_check (*c stays untouched on error). */
    int status = auv_check_parameter_rules(&auv_dlismc_parameter_table, p, message, size);
    if (status) return status;
    AuvDlismc fresh;
    memset(&fresh, 0, sizeof fresh);
    AuvVehicleParams model = model_params(p);
    if ((status = auv_vehicle_init(&fresh.model, &model, message, size))) return status;
    const double a1[6] = {p->alpha1_x, p->alpha1_y, p->alpha1_z, p->alpha1_phi, p->alpha1_theta, p->alpha1_psi};
    const double a2[6] = {p->alpha2_x, p->alpha2_y, p->alpha2_z, p->alpha2_phi, p->alpha2_theta, p->alpha2_psi};
    const double eps[6] = {p->eps_x, p->eps_y, p->eps_z, p->eps_phi, p->eps_theta, p->eps_psi};
    const double a1v[6] = {p->alpha1_u, p->alpha1_v, p->alpha1_w, p->alpha1_p, p->alpha1_q, p->alpha1_r};
    const double a2v[6] = {p->alpha2_u, p->alpha2_v, p->alpha2_w, p->alpha2_p, p->alpha2_q, p->alpha2_r};
    const double epsv[6] = {p->eps_u, p->eps_v, p->eps_w, p->eps_p, p->eps_q, p->eps_r};
    const double lin = p->nu_d_max_linear, ang = p->nu_d_max_angular;
    const double limit[6] = {lin, lin, lin, ang, ang, ang};
    for (int k = 0; k < 6; k++) {
        fresh.a1[k] = a1[k];
        fresh.a2[k] = a2[k];
        fresh.k2[k] = a2[k] / a1[k];
        fresh.ke[k] = eps[k] / a1[k];
        fresh.a1v[k] = a1v[k];
        fresh.a2v[k] = a2v[k];
        fresh.k2v[k] = a2v[k] / a1v[k];
        fresh.kev[k] = epsv[k] / a1v[k];
        fresh.nu_d_limit[k] = limit[k];
    }
    auv_inertia_diagonal(&fresh.model, fresh.diagonal);
    fresh.nu_dot_filter_time = p->nu_dot_filter_time;
    fresh.nu_d_dot_filter_time = p->nu_d_dot_filter_time;
    fresh.anti_windup = p->anti_windup != 0;
    fresh.compensate = p->compensate_reaction_torque != 0;
    *c = fresh;
    auv_dlismc_reset(c);
    return AUV_OK;
}

void auv_dlismc_reset(AuvDlismc *c) {
    memset(&c->state, 0, sizeof c->state); /* started = 0, integrals, filters and h_prev = 0 */
    coefficients(c);
    c->pending = 0;
}

int auv_dlismc_output(AuvDlismc *c, double time, const double measured[12], const double reference[18],
                      double tau[6], double nu_d[6], char *message, size_t size) {
    int status = auv_check_inputs(time, measured, 12, reference, 12, message, size);
    if (status) return status;
    const double *eta = measured, *nu = measured + 6;
    const AuvDlismcState *s = &c->state;
    const int started = s->started;
    AuvDlismcSample x;

    /* Position loop (Eqs. 11-13), then nu_d = J^-1 eta_dot_r (docs/MODEL.md 7.1). */
    for (int k = 0; k < 6; k++) x.e[k] = measured[k] - reference[k];
    for (int k = 3; k < 6; k++) {
        if (isinf(x.e[k])) return auv_fail_domain(message, size);
        x.e[k] = auv_wrap_angle(x.e[k]);
    }
    double rate[6], raw[6];
    for (int k = 0; k < 6; k++) {
        x.hp[k] = started ? s->h_pos[k] : -c->a1[k] * x.e[k];
        rate[k] = reference[6 + k] - c->k2[k] * x.e[k] - c->ke[k] * auv_sat(c->a1[k] * x.e[k] + x.hp[k]);
    }
    AuvAttitude attitude; /* of eta, for J^-1 here and n(nu, eta) below */
    auv_attitude(eta[3], eta[4], eta[5], &attitude);
    auv_body_velocity_at(&attitude, rate, raw);
    for (int k = 0; k < 6; k++) {
        x.nu_d[k] = auv_clip(raw[k], c->nu_d_limit[k]);
        x.frozen_pos[k] = raw[k] != x.nu_d[k];
    }

    /* Filtered finite differences: nu_dot_d from nu_d, the measured acceleration from nu. */
    if (started && s->h_prev > 0.0) {
        const AuvFilter fd = c->filter_nu_d, fm = c->filter_nu;
        for (int j = 0; j < 6; j++) x.nu_d_dot[j] = fd.a * s->nu_d_dot[j] + fd.b * (x.nu_d[j] - s->nu_d_prev[j]);
        for (int j = 0; j < 6; j++) x.nu_dot[j] = fm.a * s->nu_dot[j] + fm.b * (nu[j] - s->nu_prev[j]);
    } else {
        for (int j = 0; j < 6; j++) x.nu_d_dot[j] = x.nu_dot[j] = 0.0;
    }

    /* Velocity loop (Eqs. 20-21): commanded acceleration a. */
    double acc[6];
    for (int j = 0; j < 6; j++) {
        x.et[j] = nu[j] - x.nu_d[j];
        x.hv[j] = started ? s->h_vel[j] : -c->a1v[j] * x.et[j];
        acc[j] = x.nu_d_dot[j] - c->k2v[j] * x.et[j] - c->kev[j] * auv_sat(c->a1v[j] * x.et[j] + x.hv[j]);
    }

    /* Eqs. 22-27 = diag(M) a + offdiag(M) nu_dot + n(nu, eta) (M15 = M51 = m0 zG, M24 = M42 = -m0 zG). */
    double n[6], command[6];
    auv_nonlinear_terms_at(&attitude, nu, &c->model, n);
    const double *d = c->diagonal, *nd = x.nu_dot, mzg = c->model.mzg;
    command[0] = d[0] * acc[0] + mzg * nd[4] + n[0];
    command[1] = d[1] * acc[1] - mzg * nd[3] + n[1];
    command[2] = d[2] * acc[2] + n[2];
    command[3] = d[3] * acc[3] - mzg * nd[1] + n[3];
    command[4] = d[4] * acc[4] + mzg * nd[0] + n[4];
    command[5] = d[5] * acc[5] + n[5];
    auv_limit_thrust(command, &c->model.thruster, c->compensate, tau, x.frozen_vel);

    auv_copy(x.nu, nu, 6);
    c->sample = x;
    c->pending = 1;
    if (nu_d != NULL) auv_copy(nu_d, x.nu_d, 6);
    return AUV_OK;
}

int auv_dlismc_commit(AuvDlismc *c, double h, char *message, size_t size) {
    if (!c->pending) return auv_fail_no_sample(message, size);
    const AuvDlismcSample *x = &c->sample;
    AuvDlismcState *s = &c->state;
    const int aw = c->anti_windup;
    c->pending = 0;
    for (int k = 0; k < 6; k++) s->h_pos[k] = aw && x->frozen_pos[k] ? x->hp[k] : x->hp[k] + h * c->a2[k] * x->e[k];
    for (int j = 0; j < 6; j++)
        s->h_vel[j] = aw && x->frozen_vel[j] ? x->hv[j] : x->hv[j] + h * c->a2v[j] * x->et[j];
    auv_copy(s->nu_prev, x->nu, 6);
    auv_copy(s->nu_dot, x->nu_dot, 6);
    auv_copy(s->nu_d_prev, x->nu_d, 6);
    auv_copy(s->nu_d_dot, x->nu_d_dot, 6);
    if (h != s->h_prev) {
        s->h_prev = h;
        coefficients(c);
    }
    s->started = 1;
    return AUV_OK;
}

int auv_dlismc_pending(const AuvDlismc *c) { return c->pending; }

void auv_dlismc_get_state(const AuvDlismc *c, AuvDlismcState *state) { memcpy(state, &c->state, sizeof *state); }

void auv_dlismc_set_state(AuvDlismc *c, const AuvDlismcState *state) {
    memcpy(&c->state, state, sizeof *state);
    coefficients(c);
    c->pending = 0;
}
