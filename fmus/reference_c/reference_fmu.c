/*
 * ReferenceC.fmu: the reference path eta_d(t) with its analytic first and second derivatives (paper
 * Sections 4.2-4.3, docs/MODEL.md section 5), the C core of fmus/c_core/reference.h on the generic FMI
 * layer (fmus/c_fmu/fmu_layer.c); the C twin of the pythonfmu Reference.fmu.
 *
 * scene = 1 or 2 selects the paper's scenes, which fmus/build_c.py generates from auv_core/data/scenes.toml
 * into fmu_table.c (fmu_scene_table); scene = 0 builds the path from the coefficient parameters. The core
 * checks the parameters as the Python twin does (a coefficient changed while a built-in scene is selected
 * is an error). The builder checks the layout used here: the 18 outputs from VR_x_d (eta_d, eta_d_dot,
 * eta_d_ddot), consecutive. eta_d is a function of time: the model has no dynamic state.
 */

#include "core_glue.h"
#include "fmu_layer.h"
#include "reference.h"

FMU_STATELESS_HOOKS

static int publish(Fmu *fmu, double t, char *why, size_t size) {
    double *eta_d = &fmu->v.real[VR_x_d];
    return auv_reference_evaluate(fmu->model, t, eta_d, eta_d + 6, eta_d + 12, why, size) != AUV_OK;
}

void model_free(Fmu *fmu) { fmu_free_model(fmu); }

int model_build(Fmu *fmu, char *why, size_t size) {
    AuvReferenceParams p;
    if (fmu_core_parameters(fmu, &auv_reference_parameter_table, &p, why, size)) return 1;
    if (fmu_model(fmu, sizeof(AuvReference), why, size) == NULL) return 1;
    if (auv_reference_init(fmu->model, &p, &fmu_scene_table, why, size) != AUV_OK) return 1;
    return publish(fmu, fmu->time, why, size);
}

int model_step(Fmu *fmu, double t, double h, char *why, size_t size) {
    return publish(fmu, t + h, why, size); /* like the Python twin: outputs at the master's t + h */
}
