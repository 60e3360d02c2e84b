/*
 * The AUV plant (plant.h): auv_core/plant.py operation for operation, with the parameter checks of the
 * AuvPlant FMU (fmus/auv_plant/auv_plant_fmu.py initialize_model). docs/MODEL.md sections 2-3;
 * docs/DECISIONS.md "Plant" (held inputs, pitch singularity, substeps).
 */
#include "plant.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "internal.h"
#include "kinematics.h"
#include "names.h"
#include "reaction_torque.h"

#define AUV_TABLE_TYPE AuvPlantParams
AUV_PARAMETER_TABLE(plant, AUV_PLANT_PARAMETERS)

static AuvVehicleParams vehicle_params(const AuvPlantParams *params) {
    AuvVehicleParams vehicle;
    AUV_VEHICLE_PARAMETERS(AUV_COPY_VEHICLE_FIELD)
    return vehicle;
}

static void initial_state(const AuvPlantParams *p, double state0[12]) {
    const double s[12] = {p->x0, p->y0, p->z0, p->phi0, p->theta0, p->psi0,
                          p->u0, p->v0, p->w0, p->p0,   p->q0,     p->r0};
    auv_copy(state0, s, 12);
}

/* The plant's own checks, after the vehicle's (auv_vehicle_check). */
static int check_plant_parameters(const AuvPlantParams *p, char *message, size_t size) {
    if (p->substeps < 1) return auv_fail_int(message, size, "substeps", p->substeps, "must be >= 1");
    double state0[12];
    initial_state(p, state0);
    for (int i = 0; i < 12; i++) {
        if (!isfinite(state0[i])) {
            char name[16];
            snprintf(name, sizeof name, "%s0", AUV_STATE_NAMES[i]);
            return auv_fail_real(message, size, name, state0[i], "is not a finite number");
        }
    }
    char why[AUV_MESSAGE_SIZE];
    if (auv_check_pitch(p->theta0, NULL, why, sizeof why)) return auv_fail_real(message, size, "theta0", p->theta0, why);
    return AUV_OK;
}

int auv_plant_check(const AuvPlantParams *p, char *message, size_t size) {
    AuvVehicleParams vehicle = vehicle_params(p);
    int status = auv_vehicle_check(&vehicle, message, size);
    return status ? status : check_plant_parameters(p, message, size);
}

int auv_plant_init(AuvPlant *plant, const AuvPlantParams *p, char *message, size_t size) {
    /* auv_plant_check's checks once: auv_vehicle_init runs auv_vehicle_check (*plant stays untouched on error). */
    AuvVehicleParams vehicle = vehicle_params(p);
    AuvPlant fresh;
    memset(&fresh, 0, sizeof fresh);
    int status = auv_vehicle_init(&fresh.vehicle, &vehicle, message, size);
    if (status || (status = check_plant_parameters(p, message, size))) return status;
    fresh.substeps = p->substeps;
    initial_state(p, fresh.state.eta_nu);
    *plant = fresh;
    return AUV_OK;
}

double auv_clip(double value, double limit) { return value > limit ? limit : value < -limit ? -limit : value; }

int auv_state_derivative(const double state[12], const double force[6], const AuvVehicle *v, double derivative[12]) {
    /* Python's math.cos and math.sin raise on an infinity (NaN passes, and is caught after the step). */
    if (isinf(state[3]) || isinf(state[4]) || isinf(state[5])) return AUV_DOMAIN_ERROR;
    const double *nu = state + 6;
    AuvAttitude a;
    auv_attitude(state[3], state[4], state[5], &a);
    double n[6], rhs[6];
    auv_nonlinear_terms_at(&a, nu, v, n);
    for (int i = 0; i < 6; i++) rhs[i] = force[i] - n[i];
    auv_eta_dot_at(&a, nu, derivative);
    auv_solve_mass(rhs, v, derivative + 6);
    return AUV_OK;
}

int auv_rk4_step(const double state[12], const double force[6], double h, const AuvVehicle *v, double next[12]) {
    const double half = 0.5 * h;
    double k1[12], k2[12], k3[12], k4[12], x[12];
    if (auv_state_derivative(state, force, v, k1)) return AUV_DOMAIN_ERROR;
    for (int i = 0; i < 12; i++) x[i] = state[i] + half * k1[i];
    if (auv_state_derivative(x, force, v, k2)) return AUV_DOMAIN_ERROR;
    for (int i = 0; i < 12; i++) x[i] = state[i] + half * k2[i];
    if (auv_state_derivative(x, force, v, k3)) return AUV_DOMAIN_ERROR;
    for (int i = 0; i < 12; i++) x[i] = state[i] + h * k3[i];
    if (auv_state_derivative(x, force, v, k4)) return AUV_DOMAIN_ERROR;
    const double h6 = h / 6.0;
    for (int i = 0; i < 12; i++) next[i] = state[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    return AUV_OK;
}

int auv_check_finite(const double state[12], double time, char *message, size_t size) {
    for (int i = 0; i < 12; i++) {
        if (!isfinite(state[i])) {
            char value[40], t[40];
            auv_format_repr(state[i], value, sizeof value);
            auv_format_g(time, 6, t, sizeof t);
            return auv_fail(message, size, AUV_NONFINITE_STATE, "state %s became %s at t = %s s: the run diverged",
                            AUV_STATE_NAMES[i], value, t);
        }
    }
    return AUV_OK;
}

int auv_plant_step(AuvPlant *plant, double time, double h, const double tau_cmd[6], const double tau_d[6],
                   char *message, size_t size) {
    const AuvVehicle *v = &plant->vehicle;
    const double limit = v->thruster.tau_max;
    double applied[6], force[6];
    for (int i = 0; i < 6; i++) applied[i] = auv_clip(tau_cmd[i], limit);
    const double t_f = auv_reaction_torque(applied[0], applied[3], &v->thruster);
    for (int i = 0; i < 6; i++) force[i] = applied[i] + tau_d[i];
    force[3] += t_f;
    const double dt = h / (double)plant->substeps;
    double state[12];
    auv_copy(state, plant->state.eta_nu, 12);
    for (int n = 0; n < plant->substeps; n++) {
        if (auv_rk4_step(state, force, dt, v, state)) return auv_fail_domain(message, size);
    }
    const double end = time + h;
    /* Checked before committing, so a failed step leaves the plant at its last good state. */
    int status = auv_check_finite(state, end, message, size);
    if (status) return status;
    if ((status = auv_check_pitch(state[4], &end, message, size))) return status;
    auv_copy(plant->state.eta_nu, state, 12);
    auv_copy(plant->state.tau_applied, applied, 6);
    plant->state.reaction_torque = t_f;
    return AUV_OK;
}
