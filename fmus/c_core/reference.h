/*
 * Reference trajectories eta_d(t) with analytic first and second derivatives (paper Sections 4.2-4.3,
 * docs/MODEL.md section 5): auv_core/reference.py, with the parameter checks of the Reference FMU
 * (fmus/reference/reference_fmu.py initialize_model).
 *
 * Every coordinate c follows c_d(t) = offset + rate t + amplitude sin(omega t + phase). Scenes are data:
 * this core holds none. The caller passes the scenes of auv_core/data/scenes.toml as a table of
 * parameter sets (generated at build time by fmus/build_c.py), so `scene` = 1 or 2 selects one of
 * them and `scene` = 0 takes the coefficient parameters.
 */
#ifndef AUV_C_CORE_REFERENCE_H
#define AUV_C_CORE_REFERENCE_H

#include <stddef.h>

#include "params.h"

/* The Reference FMU's parameters in its declaration order; names <c>_d_<coefficient>. */
#define AUV_REFERENCE_PARAMETERS(X)                                                                    \
    X(INTEGER, scene, ANY)                                                                             \
    X(REAL, x_d_offset, ANY) X(REAL, x_d_rate, ANY) X(REAL, x_d_amplitude, ANY)                        \
    X(REAL, x_d_omega, ANY) X(REAL, x_d_phase, ANY)                                                    \
    X(REAL, y_d_offset, ANY) X(REAL, y_d_rate, ANY) X(REAL, y_d_amplitude, ANY)                        \
    X(REAL, y_d_omega, ANY) X(REAL, y_d_phase, ANY)                                                    \
    X(REAL, z_d_offset, ANY) X(REAL, z_d_rate, ANY) X(REAL, z_d_amplitude, ANY)                        \
    X(REAL, z_d_omega, ANY) X(REAL, z_d_phase, ANY)                                                    \
    X(REAL, phi_d_offset, ANY) X(REAL, phi_d_rate, ANY) X(REAL, phi_d_amplitude, ANY)                  \
    X(REAL, phi_d_omega, ANY) X(REAL, phi_d_phase, ANY)                                                \
    X(REAL, theta_d_offset, ANY) X(REAL, theta_d_rate, ANY) X(REAL, theta_d_amplitude, ANY)            \
    X(REAL, theta_d_omega, ANY) X(REAL, theta_d_phase, ANY)                                            \
    X(REAL, psi_d_offset, ANY) X(REAL, psi_d_rate, ANY) X(REAL, psi_d_amplitude, ANY)                  \
    X(REAL, psi_d_omega, ANY) X(REAL, psi_d_phase, ANY)

typedef struct {
    AUV_REFERENCE_PARAMETERS(AUV_FIELD)
} AuvReferenceParams;

extern const AuvParameterTable auv_reference_parameter_table;

/* The coefficients' start values are those of this scene (the FMU's `default = core.scene(1)`). */
#define AUV_REFERENCE_DEFAULT_SCENE 1

/* The built-in scenes: entry i has .scene = its number and its coefficients. */
typedef struct {
    size_t count;
    const AuvReferenceParams *scenes;
} AuvSceneTable;

/* One coordinate's (offset, rate, amplitude, omega, phase): a row of auv_core.reference.Trajectory. */
typedef struct {
    double offset, rate, amplitude, omega, phase;
} AuvCoordinate;

/* The reference path; it has no dynamic state (eta_d is a function of time). */
typedef struct {
    AuvCoordinate coordinates[6];
} AuvReference;

/*
 * The Reference FMU's checks: scene is 0 or a scene of the table (else "parameter scene = 3 is not 0
 * (custom) or a scene of scenes.toml [1, 2]"); for a built-in scene no coefficient differs from its start
 * value; for scene 0 every coefficient is finite.
 */
int auv_reference_check(const AuvReferenceParams *p, const AuvSceneTable *scenes, char *message, size_t size);

/* Check p and set the path (the selected scene's or p's coefficients); on error *ref is left unchanged. */
int auv_reference_init(AuvReference *ref, const AuvReferenceParams *p, const AuvSceneTable *scenes, char *message,
                       size_t size);

/*
 * (eta_d, eta_d_dot, eta_d_ddot) at time t. AUV_DOMAIN_ERROR if a sine's argument omega t + phase is
 * infinite (Python's math.sin raises there).
 */
int auv_reference_evaluate(const AuvReference *ref, double t, double eta_d[6], double eta_d_dot[6],
                           double eta_d_ddot[6], char *message, size_t size);

#endif
