/*
 * ReferenceC.fmu: the reference path eta_d(t) with its analytic first and second derivatives (paper
 * Sections 4.2-4.3, docs/MODEL.md section 5), the block's model on the generic FMI 2.0 layer
 * (fmus/c_fmu/fmi2_layer.c); the C twin of the pythonfmu Reference.fmu.
 *
 * scene = 1 or 2 selects the paper's scenes, whose coefficients fmus/build_c.py generates from
 * auv_core/data/scenes.toml into fmu_table.c (fmu_scenes); scene = 0 builds the path from the coefficient
 * parameters <c>_d_offset + <c>_d_rate t + <c>_d_amplitude sin(<c>_d_omega t + <c>_d_phase). Changing a
 * coefficient while a built-in scene is selected is an error, as in the Python twin. The builder checks
 * the layout used here: the 30 coefficients from VR_x_d_offset in the order (offset, rate, amplitude,
 * omega, phase) per coordinate, and the 18 outputs from VR_x_d (eta_d, eta_d_dot, eta_d_ddot).
 */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_layer.h"

#define N_COORDINATES 6

enum { OFFSET, RATE, AMPLITUDE, OMEGA, PHASE, N_COEFFICIENTS };

static const char *const COEFFICIENT_NAMES[N_COEFFICIENTS] = {"offset", "rate", "amplitude", "omega", "phase"};
static const char *const COORDINATE_NAMES[N_COORDINATES] = {"x", "y", "z", "phi", "theta", "psi"};

/* The path the outputs follow: coefficients per coordinate. No dynamic state (a function of time). */
typedef struct {
    double c[N_COORDINATES][N_COEFFICIENTS];
} Path;

const size_t model_state_size = 0;

static Path *path_of(Fmu *fmu) { return fmu->model; }

/* c = offset + rate t + a sin(w t + phase) and its derivatives: auv_core.reference._evaluate, operation
   for operation. */
static void publish(Fmu *fmu, double t) {
    const Path *path = path_of(fmu);
    double *pos = &fmu->v.real[VR_x_d], *vel = pos + N_COORDINATES, *acc = vel + N_COORDINATES;
    for (int k = 0; k < N_COORDINATES; k++) {
        const double *row = path->c[k];
        double a = row[AMPLITUDE], w = row[OMEGA];
        double arg = w * t + row[PHASE];
        double s = sin(arg);
        pos[k] = row[OFFSET] + row[RATE] * t + a * s;
        vel[k] = row[RATE] + a * w * cos(arg);
        acc[k] = -a * w * w * s;
    }
}

static fmi2ValueReference coefficient_vr(int coordinate, int key) {
    return VR_x_d_offset + N_COEFFICIENTS * coordinate + key;
}

/* The Python twin's initialize_model: the custom path (checked finite) or a built-in scene (whose
   coefficient parameters must be at their start values). */
static int choose_path(Fmu *fmu, Path *path, char *why, size_t size) {
    char value[40];
    int scene = fmu->v.integer[VR_scene];
    if (scene == 0) {
        for (int k = 0; k < N_COORDINATES; k++) {
            for (int key = 0; key < N_COEFFICIENTS; key++) {
                double x = fmu->v.real[coefficient_vr(k, key)];
                if (!isfinite(x)) {
                    fmu_format_double(value, sizeof value, x);
                    snprintf(why, size, "parameter %s_d_%s = %s is not a finite number", COORDINATE_NAMES[k],
                             COEFFICIENT_NAMES[key], value);
                    return 1;
                }
                path->c[k][key] = x;
            }
        }
        return 0;
    }
    int found = -1;
    for (int s = 0; s < FMU_N_SCENES; s++)
        if (fmu_scene_numbers[s] == scene) found = s;
    if (found < 0) {
        snprintf(why, size, "parameter scene = %d is not 0 (custom) or a scene of scenes.toml %s", scene,
                 FMU_SCENE_LIST);
        return 1;
    }
    for (int k = 0; k < N_COORDINATES; k++) {
        for (int key = 0; key < N_COEFFICIENTS; key++) {
            fmi2ValueReference vr = coefficient_vr(k, key);
            if (fmu->v.real[vr] != fmu_real_start[vr]) {
                fmu_format_double(value, sizeof value, fmu->v.real[vr]);
                snprintf(why, size, "parameter %s = %s was changed but scene = %d selects a built-in scene; set "
                         "scene = 0 to use the coefficient parameters", fmu_variables[vr].name, value, scene);
                return 1;
            }
        }
    }
    memcpy(path->c, fmu_scenes[found], sizeof path->c);
    return 0;
}

void model_free(Fmu *fmu) {
    free(fmu->model);
    fmu->model = NULL;
}

int model_build(Fmu *fmu, char *why, size_t size) {
    Path path;
    if (choose_path(fmu, &path, why, size)) return 1;
    if (fmu->model == NULL) fmu->model = malloc(sizeof(Path));
    if (fmu->model == NULL) {
        snprintf(why, size, "out of memory");
        return 1;
    }
    *path_of(fmu) = path;
    publish(fmu, fmu->time);
    return 0;
}

int model_restored(Fmu *fmu, char *why, size_t size) {
    (void)fmu, (void)why, (void)size;
    return 0; /* no dynamic state: model_build wrote the outputs at the restored time */
}

int model_outputs(Fmu *fmu, char *why, size_t size) {
    (void)fmu, (void)why, (void)size;
    return 0; /* no inputs */
}

int model_step(Fmu *fmu, double t, double h, char *why, size_t size) {
    (void)why, (void)size;
    publish(fmu, t + h);
    return 0;
}
