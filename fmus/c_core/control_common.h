/*
 * Building blocks shared by the sampled-data controllers (auv_core/control/common.py, docs/MODEL.md
 * section 7, docs/CONTROLLERS.md): sat(), angle wrapping, the exactly discretised first-order derivative
 * filter, a bank of six discrete PID channels, thrust limiting with reaction-torque compensation, and the
 * finite-input check.
 *
 * Sampled-data semantics: a controller samples at t_n; output(t_n, measured, reference) gives the thrust
 * at once (direct feedthrough) and changes no state, keeping its intermediate values as the "sample";
 * commit(h) consumes the sample and advances the state over the step (integrators forward Euler, filters
 * and previous samples to t_n). output may be called any number of times at one communication point.
 */
#ifndef AUV_C_CORE_CONTROL_COMMON_H
#define AUV_C_CORE_CONTROL_COMMON_H

#include <stddef.h>

#include "params.h"

/* Saturation of paper Eq. 13 (docs/MODEL.md 7.1, 8.6): s for |s| <= 1, sign(s) otherwise; NaN passes. */
double auv_sat(double s);

/* The angle a wrapped to (-pi, pi] (rad). remainder() is exact, like Python's math.remainder; an infinite
   a gives NaN where Python raises "math domain error" (the callers report that). */
double auv_wrap_angle(double a);

/* Pole a = exp(-h/T) of the first-order low pass y_n = a y_{n-1} + (1 - a) x_n; 0 (no filter) for T = 0. */
double auv_filter_coefficient(double h, double time_constant);

/*
 * The derivative filter's coefficients for the previous step h_prev: a = filter_coefficient(h_prev, T)
 * and b = (1 - a) / h_prev, as PidBank.derivative_estimate and the DLISMC compute them at every sample;
 * here once per change of the step. h_prev <= 0 (before the first committed step): a = b = 0.
 */
typedef struct {
    double a, b;
} AuvFilter;

AuvFilter auv_filter(double h_prev, double time_constant);

/*
 * Clip a commanded thrust to +-tau_max with optional static reaction-torque compensation (docs/MODEL.md 3,
 * 7.1): tau_u is clipped first, T^_f = reaction_torque(clip(tau_u), tau_p) is subtracted from tau[3] (in
 * place, as in Python), then every component is clipped into out; clipped[j] = (out[j] != tau[j]).
 */
void auv_limit_thrust(double tau[6], const AuvThruster *model, int compensate, double out[6], int clipped[6]);

/*
 * auv_core.control.common.check_inputs: AUV_NONFINITE_INPUT naming the first NaN or infinite value among
 * the first n_measured measured and the first n_reference reference inputs
 * ("input x_d = nan at t = 0.5 s is not a finite number").
 */
int auv_check_inputs(double time, const double measured[12], int n_measured, const double reference[18],
                     int n_reference, char *message, size_t size);

/*
 * SampledController._configure of the PID controllers: validate_parameters over `table` (the Reals in
 * order, finite and by rule), then the reaction model they carry (pid.REACTION_MODEL: the fields tau_max,
 * K_T, K_Q, D_p, sigma, reaction_torque_mode of `params`) as VehicleParams.validate checks it; `model`
 * is written only when everything is valid.
 */
int auv_configure_reaction_model(const AuvParameterTable *table, const void *params, AuvThruster *model,
                                 char *message, size_t size);

/* ----------------------------------------------------------------------------------- PID bank */

/*
 * Six discrete PID channels, u_n = Kp e_n + I_n - Kd y_n (docs/MODEL.md 7.2, 7.3; common.PidBank). I is the
 * integral term itself (Ki applied), I_{n+1} = I_n + h Ki e_n; y is the filtered finite difference of the
 * measurement (derivative on measurement), differences of angle channels wrapped.
 */
typedef struct {
    double kp[6], ki[6], kd[6];
    int angle[6]; /* whether channel k is an angle */
} AuvPidBank;

typedef struct {
    double integral[6];   /* I */
    double previous[6];   /* the measurement at the last committed sample */
    double derivative[6]; /* its filtered derivative y there */
} AuvPidBankState;

/* Filtered derivative y_n of the measurement (h_prev <= 0: the first sample, y = 0). AUV_DOMAIN_ERROR if an
   angle channel's difference is infinite (math.remainder raises there); then y is not meaningful. */
int auv_pid_bank_derivative(const AuvPidBank *bank, const AuvPidBankState *s, const double measurement[6],
                            double h_prev, AuvFilter filter, double y[6]);

/* u = Kp e + I - Kd y. */
void auv_pid_bank_evaluate(const AuvPidBank *bank, const AuvPidBankState *s, const double error[6],
                           const double derivative[6], double u[6]);

/* Advance over a step h from the sample (error, measurement, derivative); channels with frozen[k] keep I
   (frozen may be NULL: none). */
void auv_pid_bank_commit(const AuvPidBank *bank, AuvPidBankState *s, double h, const double error[6],
                         const double measurement[6], const double derivative[6], const int *frozen);

#endif
