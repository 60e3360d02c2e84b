/*
 * The AUV plant: the 12 states of eta and nu integrated by fixed-step RK4 under held inputs, the
 * thrust clipped to the thruster limit and the reaction torque following from the clipped thrust
 * (docs/MODEL.md sections 2-3): auv_core/plant.py, with the parameter checks of the AuvPlant FMU
 * (fmus/auv_plant/auv_plant_fmu.py initialize_model).
 */
#ifndef AUV_C_CORE_PLANT_H
#define AUV_C_CORE_PLANT_H

#include <stddef.h>

#include "dynamics.h"
#include "params.h"

/* The AuvPlant FMU's parameters, in its declaration order: the vehicle, the initial state, substeps. */
#define AUV_PLANT_PARAMETERS(X)                                                                        \
    AUV_VEHICLE_PARAMETERS(X)                                                                          \
    X(REAL, x0, ANY) X(REAL, y0, ANY) X(REAL, z0, ANY)                                                 \
    X(REAL, phi0, ANY) X(REAL, theta0, ANY) X(REAL, psi0, ANY)                                         \
    X(REAL, u0, ANY) X(REAL, v0, ANY) X(REAL, w0, ANY)                                                 \
    X(REAL, p0, ANY) X(REAL, q0, ANY) X(REAL, r0, ANY)                                                 \
    X(INTEGER, substeps, POSITIVE)

typedef struct {
    AUV_PLANT_PARAMETERS(AUV_FIELD)
} AuvPlantParams;

extern const AuvParameterTable auv_plant_parameter_table;

/* The plant's complete dynamic state (auv_core.plant.Plant.state, tau_applied, reaction_torque). */
typedef struct {
    double eta_nu[12];      /* (x, y, z, phi, theta, psi, u, v, w, p, q, r): m, rad, m/s, rad/s */
    double tau_applied[6];  /* the clipped thrust applied over the last step (0 before the first) */
    double reaction_torque; /* T_f applied over the last step (N m) */
} AuvPlantState;

typedef struct {
    AuvVehicle vehicle;
    int substeps;
    AuvPlantState state;
} AuvPlant;

/*
 * The AuvPlant FMU's checks in its order: the vehicle (VehicleParams.validate), substeps >= 1, the
 * initial state finite, theta0 away from +-pi/2 (ParameterError "parameter theta0 = ... theta = ...").
 */
int auv_plant_check(const AuvPlantParams *p, char *message, size_t size);

/* Check p, derive the vehicle and set the initial state; on error *plant is left unchanged. */
int auv_plant_init(AuvPlant *plant, const AuvPlantParams *p, char *message, size_t size);

/*
 * Advance from `time` by h with the thrust tau_cmd (clipped to +-tau_max) and the disturbance tau_d held
 * (Plant.step): `substeps` RK4 steps of h / substeps. A state that is not finite
 * (AUV_NONFINITE_STATE) or too close to theta = +-pi/2 (AUV_SINGULAR_ATTITUDE) at time + h, or an
 * infinite angle inside a stage (AUV_DOMAIN_ERROR, Python's math.cos(inf)), is an error and leaves the
 * state as it was.
 */
int auv_plant_step(AuvPlant *plant, double time, double h, const double tau_cmd[6], const double tau_d[6],
                   char *message, size_t size);

/* value clipped to [-limit, limit]; NaN passes (auv_core.plant.clip). */
double auv_clip(double value, double limit);

/*
 * d/dt (eta, nu) = (J(eta) nu, M^-1 (force - n(nu, eta))) for a held total force (paper Eqs. 6, 10).
 * Returns AUV_DOMAIN_ERROR (nothing written) if an angle is infinite, where Python's math.cos raises.
 */
int auv_state_derivative(const double state[12], const double force[6], const AuvVehicle *v, double derivative[12]);

/* One classical RK4 step of auv_state_derivative; AUV_DOMAIN_ERROR as there. */
int auv_rk4_step(const double state[12], const double force[6], double h, const AuvVehicle *v, double next[12]);

/* auv_core.plant.check_finite: AUV_NONFINITE_STATE naming the first NaN or infinite state and the time. */
int auv_check_finite(const double state[12], double time, char *message, size_t size);

#endif
