/*
 * AuvPlantC.fmu: the 6-DOF AUV (paper Eqs. 1-10, docs/MODEL.md sections 1-3), the C core of
 * fmus/c_core/plant.h on the generic FMI layer (fmus/c_fmu/fmu_layer.c); the C twin of the pythonfmu
 * AuvPlant.fmu (fmus/auv_plant/auv_plant_fmu.py), which it follows call for call.
 *
 * Fixed-step RK4 inside each DoStep with `substeps` internal steps; the commanded thrust clipped to
 * +-tau_max and held with the disturbance over the step. No output depends on an input at the same
 * instant: tau_applied_* and reaction_torque report what was applied over the step that ended at the
 * current communication point (zero before the first step). The builder checks the layout used here:
 * inputs tau_u ... tau_r and tau_d_u ... tau_d_r, outputs x ... r then tau_applied_u ... tau_applied_r,
 * each consecutive.
 */

#include <string.h>

#include "core_glue.h"
#include "fmu_layer.h"
#include "plant.h"

const size_t model_state_size = sizeof(AuvPlantState);

static void publish(Fmu *fmu) {
    const AuvPlant *plant = fmu->model;
    memcpy(&fmu->v.real[VR_x], plant->state.eta_nu, sizeof plant->state.eta_nu);
    memcpy(&fmu->v.real[VR_tau_applied_u], plant->state.tau_applied, sizeof plant->state.tau_applied);
    fmu->v.real[VR_reaction_torque] = plant->state.reaction_torque;
}

void model_free(Fmu *fmu) { fmu_free_model(fmu); }

int model_build(Fmu *fmu, char *why, size_t size) {
    AuvPlantParams p;
    if (fmu_core_parameters(fmu, &auv_plant_parameter_table, &p, why, size)) return 1;
    AuvPlant *plant = fmu_model(fmu, sizeof(AuvPlant), why, size);
    if (plant == NULL) return 1;
    if (auv_plant_init(plant, &p, why, size) != AUV_OK) return 1;
    memcpy(fmu->model_state, &plant->state, sizeof plant->state);
    publish(fmu);
    return 0;
}

int model_restored(Fmu *fmu, char *why, size_t size) {
    (void)why, (void)size;
    AuvPlant *plant = fmu->model;
    memcpy(&plant->state, fmu->model_state, sizeof plant->state);
    publish(fmu);
    return 0;
}

int model_outputs(Fmu *fmu, char *why, size_t size) {
    (void)fmu, (void)why, (void)size;
    return 0; /* no direct feedthrough */
}

int model_step(Fmu *fmu, double t, double h, char *why, size_t size) {
    AuvPlant *plant = fmu->model;
    if (auv_plant_step(plant, t, h, &fmu->v.real[VR_tau_u], &fmu->v.real[VR_tau_d_u], why, size) != AUV_OK) return 1;
    memcpy(fmu->model_state, &plant->state, sizeof plant->state);
    publish(fmu);
    return 0;
}
