/*
 * Messages spelled as Python spells them, the parameter tables and the vehicle parameters with their
 * validation (params.h; auv_core/params.py).
 */
#include "params.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "internal.h"

/* ---------------------------------------------------------------------------------- messages */

/*
 * The shortest decimal digits that read back as x, and where the point goes (x = 0.digits * 10^decpt):
 * what Python's repr chooses (David Gay's shortest mode). At each precision the correctly rounded
 * decimal is the nearest candidate; when it does not read back, its neighbour on the other side of x
 * may (at a power of two the interval that reads back is lopsided), and no other can.
 */
static int shortest_digits(double x, char digits[24], int *decpt) {
    char text[48];
    for (int precision = 1; precision <= 17; precision++) {
        snprintf(text, sizeof text, "%.*e", precision - 1, fabs(x));
        unsigned long long mantissa = 0;
        const char *c = text;
        for (; *c != 'e'; c++) {
            if (*c != '.') mantissa = 10 * mantissa + (unsigned long long)(*c - '0');
        }
        const int exponent = atoi(c + 1) - (precision - 1); /* |x| ~ mantissa * 10^exponent */
        const unsigned long long candidates[3] = {mantissa, mantissa + 1, mantissa - 1};
        for (int i = 0; i < 3; i++) {
            snprintf(text, sizeof text, "%llue%d", candidates[i], exponent);
            if (strtod(text, NULL) == fabs(x)) {
                int n = snprintf(digits, 24, "%llu", candidates[i]);
                *decpt = n + exponent;
                while (n > 1 && digits[n - 1] == '0') digits[--n] = '\0';
                return n;
            }
        }
    }
    return snprintf(digits, 24, "0"); /* not reached: 17 digits always read back */
}

void auv_format_repr(double x, char *buf, size_t size) {
    if (size == 0) return;
    if (isnan(x) || isinf(x)) {
        snprintf(buf, size, "%s", isnan(x) ? "nan" : x > 0 ? "inf" : "-inf");
        return;
    }
    char digits[24];
    int decpt = 1;
    const int n = x == 0.0 ? snprintf(digits, sizeof digits, "0") : shortest_digits(x, digits, &decpt);
    const int negative = signbit(x) != 0;

    /* Python's float_repr_style 'short': positional for -4 < decpt <= 16, else exponent notation. */
    char out[48];
    size_t j = 0;
    if (negative) out[j++] = '-';
    if (decpt > -4 && decpt <= 16) {
        if (decpt <= 0) {
            out[j++] = '0';
            out[j++] = '.';
            for (int k = 0; k < -decpt; k++) out[j++] = '0';
            for (int k = 0; k < n; k++) out[j++] = digits[k];
        } else {
            for (int k = 0; k < n || k < decpt; k++) {
                if (k == decpt) out[j++] = '.';
                out[j++] = k < n ? digits[k] : '0';
            }
            if (decpt >= n) {
                out[j++] = '.';
                out[j++] = '0';
            }
        }
        out[j] = '\0';
    } else {
        out[j++] = digits[0];
        if (n > 1) {
            out[j++] = '.';
            for (int k = 1; k < n; k++) out[j++] = digits[k];
        }
        snprintf(out + j, sizeof out - j, "e%+03d", decpt - 1);
    }
    snprintf(buf, size, "%s", out);
}

void auv_format_g(double x, int precision, char *buf, size_t size) {
    if (size == 0) return;
    if (isnan(x)) {
        snprintf(buf, size, "nan");
        return;
    }
    snprintf(buf, size, "%.*g", precision, x);
}

/* repr() of a str for ASCII text: quotes and escapes as Python chooses them; other bytes copied as they are. */
static void format_string_repr(const char *s, char *buf, size_t size) {
    if (s == NULL) s = "";
    char quote = (strchr(s, '\'') != NULL && strchr(s, '"') == NULL) ? '"' : '\'';
    char out[AUV_MESSAGE_SIZE];
    size_t j = 0;
    out[j++] = quote;
    for (const unsigned char *c = (const unsigned char *)s; *c != '\0' && j + 6 < sizeof out; c++) {
        if (*c == '\\' || *c == (unsigned char)quote) {
            out[j++] = '\\';
            out[j++] = (char)*c;
        } else if (*c == '\t' || *c == '\n' || *c == '\r') {
            out[j++] = '\\';
            out[j++] = *c == '\t' ? 't' : *c == '\n' ? 'n' : 'r';
        } else if (*c < 0x20 || *c == 0x7f) {
            j += (size_t)snprintf(out + j, 5, "\\x%02x", *c);
        } else {
            out[j++] = (char)*c;
        }
    }
    out[j++] = quote;
    out[j] = '\0';
    snprintf(buf, size, "%s", out);
}

int auv_fail(char *message, size_t size, int status, const char *format, ...) {
    if (message != NULL && size > 0) {
        va_list args;
        va_start(args, format);
        vsnprintf(message, size, format, args);
        va_end(args);
    }
    return status;
}

int auv_fail_real(char *message, size_t size, const char *name, double value, const char *reason) {
    char text[40];
    auv_format_repr(value, text, sizeof text);
    return auv_fail(message, size, AUV_PARAMETER_ERROR, "parameter %s = %s %s", name, text, reason);
}

int auv_fail_int(char *message, size_t size, const char *name, int value, const char *reason) {
    return auv_fail(message, size, AUV_PARAMETER_ERROR, "parameter %s = %d %s", name, value, reason);
}

int auv_fail_string(char *message, size_t size, const char *name, const char *value, const char *reason) {
    char text[AUV_MESSAGE_SIZE / 2];
    format_string_repr(value, text, sizeof text);
    return auv_fail(message, size, AUV_PARAMETER_ERROR, "parameter %s = %s %s", name, text, reason);
}

int auv_fail_domain(char *message, size_t size) {
    return auv_fail(message, size, AUV_DOMAIN_ERROR, "math domain error");
}

int auv_fail_no_sample(char *message, size_t size) {
    return auv_fail(message, size, AUV_NO_SAMPLE,
                    "commit() without a sample: call output() at this communication point first");
}

void auv_copy(double *to, const double *from, int n) { memcpy(to, from, (size_t)n * sizeof *to); }

/* --------------------------------------------------------------------------- parameter tables */

const AuvParameter *auv_parameter_find(const AuvParameterTable *table, const char *name) {
    for (size_t i = 0; i < table->count; i++) {
        if (strcmp(table->parameters[i].name, name) == 0) return &table->parameters[i];
    }
    return NULL;
}

int auv_check_parameter_rules(const AuvParameterTable *table, const void *params, char *message, size_t size) {
    for (size_t i = 0; i < table->count; i++) {
        const AuvParameter *spec = &table->parameters[i];
        if (spec->kind != AUV_REAL) continue;
        double value = *(const double *)((const char *)params + spec->offset);
        if (!isfinite(value)) return auv_fail_real(message, size, spec->name, value, "is not a finite number");
        if (spec->rule == AUV_RULE_NONZERO && value == 0.0)
            return auv_fail_real(message, size, spec->name, value, "must be non-zero (it divides the control law)");
        if (spec->rule == AUV_RULE_NONNEGATIVE && value < 0.0)
            return auv_fail_real(message, size, spec->name, value, "must be >= 0");
        if (spec->rule == AUV_RULE_POSITIVE && !(value > 0.0))
            return auv_fail_real(message, size, spec->name, value, "must be > 0");
    }
    return AUV_OK;
}

#define AUV_TABLE_TYPE AuvVehicleParams
AUV_PARAMETER_TABLE(vehicle, AUV_VEHICLE_PARAMETERS)

/* ------------------------------------------------------------------------- vehicle parameters */

static const char *const REACTION_TORQUE_MODES[] = {"propeller", "paper", "off"};

int auv_reaction_torque_mode_from_name(const char *name, AuvReactionTorqueMode *mode) {
    for (int i = 0; i < 3; i++) {
        if (name != NULL && strcmp(name, REACTION_TORQUE_MODES[i]) == 0) {
            *mode = (AuvReactionTorqueMode)i;
            return 1;
        }
    }
    return 0;
}

/* The rules of VehicleParams.validate, one message each. */
static int require_positive(const char *name, double value, char *message, size_t size) {
    return value > 0.0 ? AUV_OK : auv_fail_real(message, size, name, value, "must be > 0");
}

static int require_nonnegative(const char *name, double value, char *message, size_t size) {
    return value < 0.0 ? auv_fail_real(message, size, name, value, "must be >= 0") : AUV_OK;
}

static int require_handedness(double sigma, char *message, size_t size) {
    return sigma == 1.0 || sigma == -1.0
               ? AUV_OK
               : auv_fail_real(message, size, "sigma", sigma, "must be +1 or -1 (propeller handedness)");
}

static int require_mode(const char *mode, char *message, size_t size) {
    AuvReactionTorqueMode parsed;
    return auv_reaction_torque_mode_from_name(mode, &parsed)
               ? AUV_OK
               : auv_fail_string(message, size, "reaction_torque_mode", mode, "is not one of propeller, paper, off");
}

int auv_vehicle_check(const AuvVehicleParams *p, char *message, size_t size) {
    int status = auv_check_parameter_rules(&auv_vehicle_parameter_table, p, message, size); /* finite */
    if (status) return status;
    const struct {
        const char *name;
        double value;
    } positive[] = {{"m0", p->m0},   {"Ixx", p->Ixx}, {"Iyy", p->Iyy}, {"Izz", p->Izz},        {"K_T", p->K_T},
                    {"D_p", p->D_p}, {"rho", p->rho}, {"g", p->g},     {"tau_max", p->tau_max}},
      nonnegative[] = {{"dt1", p->dt1}, {"dt2", p->dt2}, {"d1", p->d1}, {"d2", p->d2}, {"K_Q", p->K_Q}};
    for (size_t i = 0; i < sizeof positive / sizeof positive[0]; i++) {
        if ((status = require_positive(positive[i].name, positive[i].value, message, size))) return status;
    }
    for (size_t i = 0; i < sizeof nonnegative / sizeof nonnegative[0]; i++) {
        if ((status = require_nonnegative(nonnegative[i].name, nonnegative[i].value, message, size))) return status;
    }
    if ((status = require_handedness(p->sigma, message, size))) return status;
    if (p->c_cor != 1 && p->c_cor != 2)
        return auv_fail_int(message, size, "c_cor", p->c_cor, "must be 1 (physical) or 2 (paper's literal factor)");
    if ((status = require_mode(p->reaction_torque_mode, message, size))) return status;
    /* M of docs/MODEL.md section 2 is positive definite iff both 2x2 blocks (u,q) and (v,p) are. */
    double coupling = p->m0 * pow(p->zG, 2.0); /* self.m0 * self.zG**2: CPython's ** calls pow() */
    char reason[128], text[40];
    auv_format_g(coupling, 6, text, sizeof text);
    snprintf(reason, sizeof reason, "must exceed m0*zG^2 = %s for a positive-definite inertia matrix M", text);
    if (!(p->Ixx > coupling)) return auv_fail_real(message, size, "Ixx", p->Ixx, reason);
    if (!(p->Iyy > coupling)) return auv_fail_real(message, size, "Iyy", p->Iyy, reason);
    return AUV_OK;
}

static void derive_thruster(AuvThruster *t, double tau_max, double K_T, double K_Q, double D_p, double sigma,
                            AuvReactionTorqueMode mode) {
    t->tau_max = tau_max;
    t->torque_ratio = K_Q / K_T;
    t->propeller_factor = -sigma * t->torque_ratio * D_p;
    t->mode = mode;
}

int auv_vehicle_init(AuvVehicle *vehicle, const AuvVehicleParams *p, char *message, size_t size) {
    int status = auv_vehicle_check(p, message, size);
    if (status) return status;
    AuvVehicle v;
    v.m0 = p->m0;
    v.Ixx = p->Ixx;
    v.Iyy = p->Iyy;
    v.Izz = p->Izz;
    v.zG = p->zG;
    v.dt1 = p->dt1;
    v.dt2 = p->dt2;
    v.d1 = p->d1;
    v.d2 = p->d2;
    v.g = p->g;
    v.c_cor = (double)p->c_cor;
    v.mzg = p->m0 * p->zG;
    v.wzg = v.mzg * p->g;
    v.Izz_minus_Iyy = p->Izz - p->Iyy;
    v.Ixx_minus_Izz = p->Ixx - p->Izz;
    v.Iyy_minus_Ixx = p->Iyy - p->Ixx;
    v.det_uq = p->m0 * p->Iyy - v.mzg * v.mzg;
    v.det_vp = p->m0 * p->Ixx - v.mzg * v.mzg;
    AuvReactionTorqueMode mode = AUV_REACTION_PROPELLER;
    auv_reaction_torque_mode_from_name(p->reaction_torque_mode, &mode);
    derive_thruster(&v.thruster, p->tau_max, p->K_T, p->K_Q, p->D_p, p->sigma, mode);
    *vehicle = v;
    return AUV_OK;
}

int auv_thruster_init(AuvThruster *thruster, double tau_max, double K_T, double K_Q, double D_p, double sigma,
                      const char *reaction_torque_mode, char *message, size_t size) {
    int status;
    if ((status = require_positive("K_T", K_T, message, size))) return status;
    if ((status = require_positive("D_p", D_p, message, size))) return status;
    if ((status = require_positive("tau_max", tau_max, message, size))) return status;
    if ((status = require_nonnegative("K_Q", K_Q, message, size))) return status;
    if ((status = require_handedness(sigma, message, size))) return status;
    if ((status = require_mode(reaction_torque_mode, message, size))) return status;
    AuvReactionTorqueMode mode = AUV_REACTION_PROPELLER;
    auv_reaction_torque_mode_from_name(reaction_torque_mode, &mode);
    derive_thruster(thruster, tau_max, K_T, K_Q, D_p, sigma, mode);
    return AUV_OK;
}
