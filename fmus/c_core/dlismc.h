/*
 * Dual-loop integral sliding-mode controller, DLISMC (paper Section 3, Eqs. 11-27; docs/MODEL.md section 7.1;
 * docs/CONTROLLERS.md): auv_core/control/dlismc.py as a sampled-data controller.
 *
 * Position loop per coordinate k: e = eta_k - eta_dk (angles wrapped), S = alpha1 e + h,
 * eta_dot_r = eta_dot_d - (alpha2 e + eps sat(S)) / alpha1, nu_d = J(eta)^-1 eta_dot_r clipped. Velocity
 * loop per axis j: e~ = nu_j - nu_dj, a = nu_dot_d - (alpha2nu e~ + eps_nu sat(S_nu)) / alpha1nu, and
 * tau = diag(M) a + offdiag(M) nu_dot_measured + n(nu, eta), compensated and clipped.
 */
#ifndef AUV_C_CORE_DLISMC_H
#define AUV_C_CORE_DLISMC_H

#include <stddef.h>

#include "control_common.h"
#include "params.h"

/* The DlismcController FMU's parameters in declaration order (dlismc.PARAMETERS). */
#define AUV_DLISMC_PARAMETERS(X)                                                                       \
    X(REAL, alpha1_x, NONZERO) X(REAL, alpha2_x, ANY) X(REAL, eps_x, NONNEGATIVE)                      \
    X(REAL, alpha1_y, NONZERO) X(REAL, alpha2_y, ANY) X(REAL, eps_y, NONNEGATIVE)                      \
    X(REAL, alpha1_z, NONZERO) X(REAL, alpha2_z, ANY) X(REAL, eps_z, NONNEGATIVE)                      \
    X(REAL, alpha1_phi, NONZERO) X(REAL, alpha2_phi, ANY) X(REAL, eps_phi, NONNEGATIVE)                \
    X(REAL, alpha1_theta, NONZERO) X(REAL, alpha2_theta, ANY) X(REAL, eps_theta, NONNEGATIVE)          \
    X(REAL, alpha1_psi, NONZERO) X(REAL, alpha2_psi, ANY) X(REAL, eps_psi, NONNEGATIVE)                \
    X(REAL, alpha1_u, NONZERO) X(REAL, alpha2_u, ANY) X(REAL, eps_u, NONNEGATIVE)                      \
    X(REAL, alpha1_v, NONZERO) X(REAL, alpha2_v, ANY) X(REAL, eps_v, NONNEGATIVE)                      \
    X(REAL, alpha1_w, NONZERO) X(REAL, alpha2_w, ANY) X(REAL, eps_w, NONNEGATIVE)                      \
    X(REAL, alpha1_p, NONZERO) X(REAL, alpha2_p, ANY) X(REAL, eps_p, NONNEGATIVE)                      \
    X(REAL, alpha1_q, NONZERO) X(REAL, alpha2_q, ANY) X(REAL, eps_q, NONNEGATIVE)                      \
    X(REAL, alpha1_r, NONZERO) X(REAL, alpha2_r, ANY) X(REAL, eps_r, NONNEGATIVE)                      \
    X(REAL, nu_d_max_linear, POSITIVE) X(REAL, nu_d_max_angular, POSITIVE)                             \
    X(REAL, nu_dot_filter_time, NONNEGATIVE) X(REAL, nu_d_dot_filter_time, NONNEGATIVE)                \
    X(BOOLEAN, anti_windup, BOOL) X(BOOLEAN, compensate_reaction_torque, BOOL)                         \
    AUV_VEHICLE_PARAMETERS(X)

typedef struct {
    AUV_DLISMC_PARAMETERS(AUV_FIELD)
} AuvDlismcParams;

extern const AuvParameterTable auv_dlismc_parameter_table;

/* The complete dynamic state (Dlismc.get_state). */
typedef struct {
    double h_pos[6];     /* position-loop integrals h (Eq. 11) */
    double h_vel[6];     /* velocity-loop integrals h_nu (Eq. 20) */
    double nu_prev[6];   /* nu at the last committed sample */
    double nu_dot[6];    /* its filtered derivative there */
    double nu_d_prev[6]; /* nu_d at the last committed sample */
    double nu_d_dot[6];  /* its filtered derivative there */
    double h_prev;       /* size of the last committed step (0 before the first) */
    int started;         /* a step has been committed */
} AuvDlismcState;

/* What output() computes and commit() consumes (Dlismc._sample). */
typedef struct {
    double e[6], hp[6], et[6], hv[6], nu_d[6], nu_d_dot[6], nu[6], nu_dot[6];
    int frozen_pos[6], frozen_vel[6];
} AuvDlismcSample;

typedef struct {
    /* From the parameters (Dlismc.__init__). */
    AuvVehicle model;
    double a1[6], a2[6], k2[6], ke[6];     /* position loop: alpha1, alpha2, alpha2/alpha1, eps/alpha1 */
    double a1v[6], a2v[6], k2v[6], kev[6]; /* velocity loop */
    double nu_d_limit[6];
    double diagonal[6]; /* of M */
    double nu_dot_filter_time, nu_d_dot_filter_time;
    int anti_windup, compensate;
    /* From the parameters and state.h_prev (Dlismc._coefficients). */
    AuvFilter filter_nu, filter_nu_d;
    AuvDlismcState state;
    AuvDlismcSample sample;
    int pending; /* a sample awaits commit */
} AuvDlismc;

/* validate_parameters then the model's VehicleParams.validate, in Python's order. */
int auv_dlismc_check(const AuvDlismcParams *p, char *message, size_t size);

/* Check p, build the controller and reset it; on error *c is left unchanged. */
int auv_dlismc_init(AuvDlismc *c, const AuvDlismcParams *p, char *message, size_t size);

/* Back to the state before the first sample (no sample pending). */
void auv_dlismc_reset(AuvDlismc *c);

/*
 * Thrust tau (clipped) and the clipped virtual velocities nu_d (may be NULL) for the sample at `time`
 * from measured (eta, nu) and reference (eta_d, eta_d_dot, eta_d_ddot; the last six unused); changes no
 * state, keeps the sample for commit. AUV_NONFINITE_INPUT or AUV_DOMAIN_ERROR leave no sample.
 */
int auv_dlismc_output(AuvDlismc *c, double time, const double measured[12], const double reference[18],
                      double tau[6], double nu_d[6], char *message, size_t size);

/* Advance the state over the step h from the pending sample; AUV_NO_SAMPLE if there is none. */
int auv_dlismc_commit(AuvDlismc *c, double h, char *message, size_t size);

int auv_dlismc_pending(const AuvDlismc *c);

/* The state as a plain copy; set_state puts one back (Dlismc.set_state: coefficients rederived from the
   current parameters, no sample pending). Serialising the state is writing its bytes. */
void auv_dlismc_get_state(const AuvDlismc *c, AuvDlismcState *state);
void auv_dlismc_set_state(AuvDlismc *c, const AuvDlismcState *state);

#endif
