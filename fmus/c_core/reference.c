/*
 * Reference trajectories (reference.h; paper Sections 4.2-4.3, docs/MODEL.md section 5): auv_core/reference.py
 * operation for operation, with the checks of the Reference FMU (fmus/reference/reference_fmu.py).
 */
#include "reference.h"

#include <math.h>
#include <stdio.h>

#include "internal.h"
#include "names.h"

#define AUV_TABLE_TYPE AuvReferenceParams
AUV_PARAMETER_TABLE(reference, AUV_REFERENCE_PARAMETERS)

static const char *const COEFFICIENTS[5] = {"offset", "rate", "amplitude", "omega", "phase"};

/* The 30 coefficients of p in parameter order (coordinate-major), read through the table. */
static void coefficients(const AuvReferenceParams *p, double c[30]) {
    for (int i = 0; i < 30; i++)
        c[i] = *(const double *)((const char *)p + auv_reference_parameter_table.parameters[1 + i].offset);
}

static const AuvReferenceParams *find_scene(const AuvSceneTable *scenes, int number) {
    for (size_t i = 0; i < scenes->count; i++) {
        if (scenes->scenes[i].scene == number) return &scenes->scenes[i];
    }
    return NULL;
}

/* "[1, 2]": the scene numbers in ascending order, as Python prints available_scenes(). */
static void scene_list(const AuvSceneTable *scenes, char *buf, size_t size) {
    size_t j = (size_t)snprintf(buf, size, "[");
    int have_previous = 0, previous = 0;
    for (;;) { /* print the smallest number above the previous one, until there is none */
        int found = 0, next = 0;
        for (size_t i = 0; i < scenes->count; i++) {
            const int n = scenes->scenes[i].scene;
            if ((!have_previous || n > previous) && (!found || n < next)) found = 1, next = n;
        }
        if (!found) break;
        if (j < size) j += (size_t)snprintf(buf + j, size - j, have_previous ? ", %d" : "%d", next);
        have_previous = 1, previous = next;
    }
    if (j < size) snprintf(buf + j, size - j, "]");
}

int auv_reference_check(const AuvReferenceParams *p, const AuvSceneTable *scenes, char *message, size_t size) {
    double c[30];
    coefficients(p, c);
    if (p->scene == 0) { /* Trajectory.validate */
        for (int i = 0; i < 30; i++) {
            if (!isfinite(c[i])) {
                char name[32];
                snprintf(name, sizeof name, "%s_d_%s", AUV_COORDINATES[i / 5], COEFFICIENTS[i % 5]);
                return auv_fail_real(message, size, name, c[i], "is not a finite number");
            }
        }
        return AUV_OK;
    }
    if (find_scene(scenes, p->scene) == NULL) {
        char list[128], reason[192];
        scene_list(scenes, list, sizeof list);
        snprintf(reason, sizeof reason, "is not 0 (custom) or a scene of scenes.toml %s", list);
        return auv_fail_int(message, size, "scene", p->scene, reason);
    }
    const AuvReferenceParams *start = find_scene(scenes, AUV_REFERENCE_DEFAULT_SCENE);
    if (start == NULL)
        return auv_fail(message, size, AUV_PARAMETER_ERROR, "the scene table has no scene %d, the start values",
                        AUV_REFERENCE_DEFAULT_SCENE);
    double s[30];
    coefficients(start, s);
    for (int i = 0; i < 30; i++) {
        if (c[i] != s[i]) {
            char reason[192];
            snprintf(reason, sizeof reason,
                     "was changed but scene = %d selects a built-in scene; set scene = 0 to use the coefficient "
                     "parameters",
                     p->scene);
            return auv_fail_real(message, size, auv_reference_parameter_table.parameters[1 + i].name, c[i], reason);
        }
    }
    return AUV_OK;
}

int auv_reference_init(AuvReference *ref, const AuvReferenceParams *p, const AuvSceneTable *scenes, char *message,
                       size_t size) {
    int status = auv_reference_check(p, scenes, message, size);
    if (status) return status;
    double c[30];
    coefficients(p->scene == 0 ? p : find_scene(scenes, p->scene), c);
    for (int k = 0; k < 6; k++) {
        AuvCoordinate *row = &ref->coordinates[k];
        row->offset = c[5 * k];
        row->rate = c[5 * k + 1];
        row->amplitude = c[5 * k + 2];
        row->omega = c[5 * k + 3];
        row->phase = c[5 * k + 4];
    }
    return AUV_OK;
}

int auv_reference_evaluate(const AuvReference *ref, double t, double eta_d[6], double eta_d_dot[6],
                           double eta_d_ddot[6], char *message, size_t size) {
    for (int k = 0; k < 6; k++) {
        const AuvCoordinate *c = &ref->coordinates[k];
        const double a = c->amplitude, w = c->omega;
        const double arg = w * t + c->phase;
        if (isinf(arg)) return auv_fail_domain(message, size); /* math.sin(inf) raises */
        const double s = sin(arg);
        eta_d[k] = c->offset + c->rate * t + a * s;
        eta_d_dot[k] = c->rate + a * w * cos(arg);
        eta_d_ddot[k] = -a * w * w * s;
    }
    return AUV_OK;
}
