/*
 * The glue of the three controller C twins (DlismcControllerC, PidControllerC, DlpidControllerC): a
 * sampled-data controller core of fmus/c_core/ on the generic FMI layer, as the Python twins'
 * fmus/auvfmu.py ControllerSlave does it over auv_core.control.
 *
 * The controller samples at the communication points: its outputs at t_n follow from the inputs set at
 * t_n and the state committed by the previous DoStep (direct feedthrough, FMU_FEEDTHROUGH), and are
 * held over [t_n, t_n + h); DoStep commits the core's state from the sample at t_n, computing the
 * sample first when none is pending (e.g. right after an FMU state was restored).
 *
 * A controller's file defines the names below and includes this one (the cores share one API, so the
 * glue is written once):
 *     CONTROLLER         the core object type (AuvDlismc)       CONTROLLER_PARAMS  its parameter struct
 *     CONTROLLER_STATE   its state type                         CONTROLLER_TABLE   its parameter table
 *     CONTROLLER_INIT, _OUTPUT, _COMMIT, _PENDING, _GET_STATE, _SET_STATE   the core's functions
 *     CONTROLLER_HAS_NU_D  1 if it outputs virtual velocities u_d ... r_d (and _OUTPUT takes nu_d)
 * The builder checks the layout used here: inputs x ... r then x_d ... psi_d_ddot, outputs tau_u ... tau_r
 * and u_d ... r_d, each consecutive.
 */

#include <string.h>

#include "core_glue.h"
#include "fmu_layer.h"

const size_t model_state_size = sizeof(CONTROLLER_STATE);

void model_free(Fmu *fmu) { fmu_free_model(fmu); }

/* The core's state into the FMU's (the layer copies that one for FMU states). */
static void keep_state(Fmu *fmu) {
    CONTROLLER_STATE state;
    CONTROLLER_GET_STATE((CONTROLLER *)fmu->model, &state);
    memcpy(fmu->model_state, &state, sizeof state);
}

int model_build(Fmu *fmu, char *why, size_t size) {
    CONTROLLER_PARAMS p;
    if (fmu_core_parameters(fmu, &CONTROLLER_TABLE, &p, why, size)) return 1;
    CONTROLLER *c = fmu_model(fmu, sizeof(CONTROLLER), why, size);
    if (c == NULL) return 1;
    if (CONTROLLER_INIT(c, &p, why, size) != AUV_OK) return 1;
    keep_state(fmu);
    return 0;
}

int model_restored(Fmu *fmu, char *why, size_t size) {
    (void)why, (void)size;
    CONTROLLER_STATE state;
    memcpy(&state, fmu->model_state, sizeof state);
    CONTROLLER_SET_STATE((CONTROLLER *)fmu->model, &state);
    return 0;
}

int model_outputs(Fmu *fmu, char *why, size_t size) {
    double *v = fmu->v.real;
#if CONTROLLER_HAS_NU_D
    return CONTROLLER_OUTPUT((CONTROLLER *)fmu->model, fmu->time, &v[VR_x], &v[VR_x_d], &v[VR_tau_u], &v[VR_u_d],
                             why, size) != AUV_OK;
#else
    return CONTROLLER_OUTPUT((CONTROLLER *)fmu->model, fmu->time, &v[VR_x], &v[VR_x_d], &v[VR_tau_u], why, size) !=
           AUV_OK;
#endif
}

int model_step(Fmu *fmu, double t, double h, char *why, size_t size) {
    (void)t;
    CONTROLLER *c = fmu->model;
    if (!CONTROLLER_PENDING(c) && model_outputs(fmu, why, size)) return 1;
    if (CONTROLLER_COMMIT(c, h, why, size) != AUV_OK) return 1;
    keep_state(fmu);
    return 0;
}
