/*
 * Test-only glue for tests/test_c_cores.py: struct sizes for ctypes, one controller type over the three
 * cores, and the closed loop of plant + controller in C (the sampled-data loop of
 * tests/test_control_closed_loop.py: sample at t_n = n h, thrust and disturbance held over the step).
 */
#include <string.h>

#include "auv_core.h"

size_t shim_sizeof(const char *type) {
#define SIZE(T) \
    if (strcmp(type, #T) == 0) return sizeof(T);
    SIZE(AuvVehicle) SIZE(AuvThruster) SIZE(AuvPlant) SIZE(AuvPlantState) SIZE(AuvReference)
    SIZE(AuvDlismc) SIZE(AuvDlismcState) SIZE(AuvPid) SIZE(AuvPidState) SIZE(AuvDlpid) SIZE(AuvDlpidState)
#undef SIZE
    return 0;
}

double shim_cos_margin(void) { return AUV_COS_MARGIN; }

AuvPlantState *shim_plant_state(AuvPlant *plant) { return &plant->state; }
const AuvThruster *shim_vehicle_thruster(const AuvVehicle *vehicle) { return &vehicle->thruster; }

enum { DLISMC, PID, DLPID };

typedef struct {
    int kind;
    union {
        AuvDlismc dlismc;
        AuvPid pid;
        AuvDlpid dlpid;
    } core;
} Controller;

size_t shim_controller_size(void) { return sizeof(Controller); }

int shim_controller_init(Controller *c, int kind, const void *params, char *message, size_t size) {
    c->kind = kind;
    switch (kind) {
        case DLISMC: return auv_dlismc_init(&c->core.dlismc, params, message, size);
        case PID: return auv_pid_init(&c->core.pid, params, message, size);
        default: return auv_dlpid_init(&c->core.dlpid, params, message, size);
    }
}

int shim_controller_output(Controller *c, double t, const double measured[12], const double reference[18],
                           double tau[6], double nu_d[6], char *message, size_t size) {
    switch (c->kind) {
        case DLISMC: return auv_dlismc_output(&c->core.dlismc, t, measured, reference, tau, nu_d, message, size);
        case PID:
            memset(nu_d, 0, 6 * sizeof *nu_d);
            return auv_pid_output(&c->core.pid, t, measured, reference, tau, message, size);
        default: return auv_dlpid_output(&c->core.dlpid, t, measured, reference, tau, nu_d, message, size);
    }
}

int shim_controller_commit(Controller *c, double h, char *message, size_t size) {
    switch (c->kind) {
        case DLISMC: return auv_dlismc_commit(&c->core.dlismc, h, message, size);
        case PID: return auv_pid_commit(&c->core.pid, h, message, size);
        default: return auv_dlpid_commit(&c->core.dlpid, h, message, size);
    }
}

int shim_controller_pending(const Controller *c) {
    switch (c->kind) {
        case DLISMC: return auv_dlismc_pending(&c->core.dlismc);
        case PID: return auv_pid_pending(&c->core.pid);
        default: return auv_dlpid_pending(&c->core.dlpid);
    }
}

size_t shim_controller_state_size(int kind) {
    return kind == DLISMC ? sizeof(AuvDlismcState) : kind == PID ? sizeof(AuvPidState) : sizeof(AuvDlpidState);
}

void shim_controller_get_state(const Controller *c, void *state) {
    switch (c->kind) {
        case DLISMC: auv_dlismc_get_state(&c->core.dlismc, state); break;
        case PID: auv_pid_get_state(&c->core.pid, state); break;
        default: auv_dlpid_get_state(&c->core.dlpid, state); break;
    }
}

void shim_controller_set_state(Controller *c, const void *state) {
    switch (c->kind) {
        case DLISMC: auv_dlismc_set_state(&c->core.dlismc, state); break;
        case PID: auv_pid_set_state(&c->core.pid, state); break;
        default: auv_dlpid_set_state(&c->core.dlpid, state); break;
    }
}

/*
 * Steps n0 .. n1-1 of the closed loop at t = n h, tau_d[6 n ...] the disturbance at t_n. Row n - n0 of
 * log: the plant state at t_n (12), the thrust (6) and nu_d (6; 0 for the PID) sampled at t_n.
 */
int shim_closed_loop(AuvPlant *plant, const AuvReference *ref, Controller *c, long n0, long n1, double h,
                     const double *tau_d, double *log, char *message, size_t size) {
    double reference[18];
    for (long n = n0; n < n1; n++) {
        const double t = (double)n * h;
        double *row = log + 24 * (n - n0);
        int status = auv_reference_evaluate(ref, t, reference, reference + 6, reference + 12, message, size);
        if (status) return status;
        memcpy(row, plant->state.eta_nu, 12 * sizeof *row);
        if ((status = shim_controller_output(c, t, plant->state.eta_nu, reference, row + 12, row + 18, message, size)))
            return status;
        if ((status = shim_controller_commit(c, h, message, size))) return status;
        if ((status = auv_plant_step(plant, t, h, row + 12, tau_d + 6 * n, message, size))) return status;
    }
    return AUV_OK;
}
