/*
 * Building blocks of the sampled-data controllers (control_common.h): auv_core/control/common.py
 * operation for operation. docs/MODEL.md section 7; docs/CONTROLLERS.md "Sampled-data semantics".
 */
#include "control_common.h"

#include <math.h>

#include "internal.h"
#include "names.h"
#include "plant.h"
#include "reaction_torque.h"

#define PI 3.141592653589793          /* math.pi */
#define TWO_PI (2.0 * 3.141592653589793) /* 2.0 * math.pi, exactly as Python computes it */

double auv_sat(double s) { return s > 1.0 ? 1.0 : s < -1.0 ? -1.0 : s; }

double auv_wrap_angle(double a) {
    const double r = remainder(a, TWO_PI);
    return r == -PI ? PI : r;
}

double auv_filter_coefficient(double h, double time_constant) {
    return time_constant > 0.0 ? exp(-h / time_constant) : 0.0;
}

AuvFilter auv_filter(double h_prev, double time_constant) {
    AuvFilter f = {0.0, 0.0};
    if (h_prev > 0.0) {
        f.a = auv_filter_coefficient(h_prev, time_constant);
        f.b = (1.0 - f.a) / h_prev;
    }
    return f;
}

void auv_limit_thrust(double tau[6], const AuvThruster *model, int compensate, double out[6], int clipped[6]) {
    const double limit = model->tau_max;
    if (compensate) tau[3] -= auv_reaction_torque(auv_clip(tau[0], limit), tau[3], model);
    for (int j = 0; j < 6; j++) {
        out[j] = auv_clip(tau[j], limit);
        clipped[j] = out[j] != tau[j];
    }
}

static int nonfinite_input(const char *name, double value, double time, char *message, size_t size) {
    char v[40], t[40];
    auv_format_repr(value, v, sizeof v);
    auv_format_g(time, 9, t, sizeof t);
    return auv_fail(message, size, AUV_NONFINITE_INPUT, "input %s = %s at t = %s s is not a finite number", name, v, t);
}

int auv_check_inputs(double time, const double measured[12], int n_measured, const double reference[18],
                     int n_reference, char *message, size_t size) {
    /* Python sums the values and searches only when the sum is not finite: the same verdict and culprit. */
    for (int i = 0; i < n_measured; i++) {
        if (!isfinite(measured[i])) return nonfinite_input(AUV_STATE_NAMES[i], measured[i], time, message, size);
    }
    for (int i = 0; i < n_reference; i++) {
        if (!isfinite(reference[i])) return nonfinite_input(AUV_REFERENCE_NAMES[i], reference[i], time, message, size);
    }
    return AUV_OK;
}

static const void *field(const AuvParameterTable *table, const void *params, const char *name) {
    return (const char *)params + auv_parameter_find(table, name)->offset;
}

int auv_configure_reaction_model(const AuvParameterTable *table, const void *params, AuvThruster *model,
                                 char *message, size_t size) {
    int status = auv_check_parameter_rules(table, params, message, size);
    if (status) return status;
#define REAL(name) (*(const double *)field(table, params, #name))
    const char *mode = *(const char *const *)field(table, params, "reaction_torque_mode");
    return auv_thruster_init(model, REAL(tau_max), REAL(K_T), REAL(K_Q), REAL(D_p), REAL(sigma), mode, message, size);
#undef REAL
}

int auv_pid_bank_derivative(const AuvPidBank *bank, const AuvPidBankState *s, const double measurement[6],
                            double h_prev, AuvFilter filter, double y[6]) {
    if (h_prev <= 0.0) {
        for (int k = 0; k < 6; k++) y[k] = 0.0;
        return AUV_OK;
    }
    const double a = filter.a, b = filter.b;
    for (int k = 0; k < 6; k++) {
        double dm = measurement[k] - s->previous[k];
        if (bank->angle[k]) {
            if (isinf(dm)) return AUV_DOMAIN_ERROR; /* math.remainder(inf, 2 pi) raises */
            dm = auv_wrap_angle(dm);
        }
        y[k] = a * s->derivative[k] + b * dm;
    }
    return AUV_OK;
}

void auv_pid_bank_evaluate(const AuvPidBank *bank, const AuvPidBankState *s, const double error[6],
                           const double derivative[6], double u[6]) {
    for (int k = 0; k < 6; k++) u[k] = bank->kp[k] * error[k] + s->integral[k] - bank->kd[k] * derivative[k];
}

void auv_pid_bank_commit(const AuvPidBank *bank, AuvPidBankState *s, double h, const double error[6],
                         const double measurement[6], const double derivative[6], const int *frozen) {
    for (int k = 0; k < 6; k++) {
        if (frozen == NULL || !frozen[k]) s->integral[k] += h * bank->ki[k] * error[k];
    }
    auv_copy(s->previous, measurement, 6);
    auv_copy(s->derivative, derivative, 6);
}
