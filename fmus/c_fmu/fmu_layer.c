/*
 * The co-simulation engine of the C twins, shared by their FMI 2.0 and FMI 3.0 APIs (fmi2_layer.c,
 * fmi3_layer.c): the lifecycle, the values, the clock, FMU state and the messages. A block adds its model
 * through the hooks of fmu_layer.h and the variable table that fmus/build_c.py generates from its Python
 * twin (fmu_table.h, fmu_table.c); this file knows no block by name and no FMI type.
 *
 * It follows the Python twins' adapter (fmus/auvfmu.py, AuvSlave) step for step, so that the FMUs of a
 * block behave alike: parameters are validated when initialization ends, outputs read in initialization
 * mode follow the parameters and inputs set so far, feedthrough outputs are recomputed from the inputs
 * before they are read, a change of a tunable parameter rebuilds the model and keeps its dynamic state,
 * and the communication point is checked against the FMU's own clock.
 *
 * Where it differs, it is on the side of the host: every error is an Error status, never Fatal, logged
 * (category logStatusError, whatever the logging settings) as
 *     <model> instance '<name>' at t = <t> s: <FMI function>: <what>
 * after which the instance is in the FMI error state: value getters, setting an FMU state, reset and
 * freeing the instance work, everything else is refused, and freeing it is always allowed.
 *
 * All state lives in the instance (no global mutable data): instances in one process are independent.
 * Plain C99 and libm; memory from malloc/free.
 */

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmu_layer.h"
#include "params.h" /* auv_format_repr: numbers in messages as Python writes them */

#define MESSAGE_SIZE 1024

const char *const fmu_category_names[FMU_N_CATEGORIES] = {"logStatusWarning", "logStatusError", "logCalls"};

/* The lifecycle part of an FMU state (the values and the model's state follow it). */
typedef struct {
    double time;
    int32_t mode, stale, params_changed, reserved; /* reserved = 0: no padding bytes of unknown value */
} Clock;

/* An FMU state: a tagged copy of the values, the clock and model_state_size bytes of model state. */
#define SNAPSHOT_MAGIC UINT64_C(0x464d55437631534e) /* "NS1vCUMF" */
typedef struct {
    uint64_t magic;
    FmuValues v;
    Clock clock;
    unsigned char model_state[]; /* model_state_size bytes */
} Snapshot;

/* Serialized layout: magic, GUID, the values, the clock, the model state (native byte order). */
static const char SERIAL_MAGIC[8] = {'A', 'U', 'V', 'C', 'F', 'M', 'U', '1'};
#define SERIAL_GUID_SIZE 48
#define SERIAL_HEAD (sizeof SERIAL_MAGIC + SERIAL_GUID_SIZE)
static size_t serial_size(void) { return SERIAL_HEAD + sizeof(FmuValues) + sizeof(Clock) + model_state_size; }

/* ----------------------------------------------------------------------------------- messages */

void fmu_format_double(char *buf, size_t size, double x) { auv_format_repr(x, buf, size); }

/* Log an error naming the instance, the function and the FMU's time; enter the error state. */
FmuStatus fmu_fail(Fmu *fmu, const char *function, const char *format, ...) {
    char detail[MESSAGE_SIZE], time[32], text[MESSAGE_SIZE + 256];
    va_list args;
    va_start(args, format);
    vsnprintf(detail, sizeof detail, format, args);
    va_end(args);
    snprintf(time, sizeof time, "%.9g", fmu->time);
    snprintf(text, sizeof text, "%s instance '%s' at t = %s s: %s: %s", FMU_MODEL_NAME, fmu->name, time, function,
             detail);
    fmu_send(fmu->logger, fmu->environment, fmu->name, FMU_ERROR, fmu_category_names[FMU_CATEGORY_ERROR], text);
    fmu->in_error = 1;
    return FMU_ERROR;
}

void fmu_trace(const Fmu *fmu, const char *format, ...) {
    if (!fmu->category_on[FMU_CATEGORY_CALLS]) return;
    char detail[MESSAGE_SIZE], text[MESSAGE_SIZE + 128];
    va_list args;
    va_start(args, format);
    vsnprintf(detail, sizeof detail, format, args);
    va_end(args);
    snprintf(text, sizeof text, "%s instance '%s': %s", FMU_MODEL_NAME, fmu->name, detail);
    fmu_send(fmu->logger, fmu->environment, fmu->name, FMU_OK, fmu_category_names[FMU_CATEGORY_CALLS], text);
}

void *fmu_model(Fmu *fmu, size_t size, char *why, size_t why_size) {
    if (fmu->model == NULL) fmu->model = calloc(1, size);
    if (fmu->model == NULL) snprintf(why, why_size, "out of memory");
    return fmu->model;
}

void fmu_free_model(Fmu *fmu) {
    free(fmu->model);
    fmu->model = NULL;
}

static const char *mode_name(int mode) {
    switch (mode) {
        case FMU_MODE_INSTANTIATED: return "instantiated";
        case FMU_MODE_INITIALIZATION: return "initialization mode";
        case FMU_MODE_STEP: return "step mode";
        case FMU_MODE_TERMINATED: return "terminated";
        default: return "an unknown state";
    }
}

int fmu_allowed(Fmu *fmu, const char *function, int modes) {
    if (fmu->in_error && !(modes & FMU_ALSO_IN_ERROR)) {
        fmu_fail(fmu, function, "the instance is in the error state after an earlier error; only %s, %s or %s can "
                 "continue", fmu_api_names.reset, fmu_api_names.set_state, fmu_api_names.free_instance);
        return 0;
    }
    if (!(fmu->mode & modes)) {
        fmu_fail(fmu, function, "not allowed when the instance is %s", mode_name(fmu->mode));
        return 0;
    }
    return 1;
}

const char *fmu_variable_name(uint32_t vr) {
    return vr < FMU_N_VARIABLES ? fmu_variables[vr].name : "no such variable";
}

/* "a Real", "an Integer", "an Int32", "a Float64" ... */
static const char *article(int type) {
    char first = fmu_api_names.type[type][0];
    return (first == 'I' || first == 'A' || first == 'E') ? "an" : "a";
}

/* ------------------------------------------------------------------------------------- model */

/* A hook's failure as an error of `function`, its reason prefixed by `context`. */
static FmuStatus hook_failed(Fmu *fmu, const char *function, const char *context, const char *why) {
    return fmu_fail(fmu, function, "%s%s", context, why[0] ? why : "(no reason given)");
}

/* The Python twin's tunables_changed: rebuild from the parameters, keep the dynamic state. */
static int retune(Fmu *fmu, char *why, size_t size) {
    void *kept = malloc(model_state_size > 0 ? model_state_size : 1);
    if (kept == NULL) {
        snprintf(why, size, "out of memory");
        return 1;
    }
    memcpy(kept, fmu->model_state, model_state_size);
    int failed = model_build(fmu, why, size);
    if (!failed) {
        memcpy(fmu->model_state, kept, model_state_size);
        failed = model_restored(fmu, why, size);
    }
    free(kept);
    return failed;
}

/* Bring the model and the outputs up to date with the parameters and inputs set so far (AuvSlave._refresh). */
static FmuStatus refresh(Fmu *fmu, const char *function, const char *context) {
    char why[MESSAGE_SIZE / 2] = "";
    if (fmu->mode == FMU_MODE_INSTANTIATED) return FMU_OK;
    if (fmu->params_changed) {
        int failed = (fmu->mode == FMU_MODE_INITIALIZATION) ? model_build(fmu, why, sizeof why)
                                                            : retune(fmu, why, sizeof why);
        if (failed) return hook_failed(fmu, function, context, why);
        fmu->params_changed = 0;
    }
    if (FMU_FEEDTHROUGH && model_outputs(fmu, why, sizeof why)) return hook_failed(fmu, function, context, why);
    fmu->stale = 0;
    return FMU_OK;
}

static void set_start_values(Fmu *fmu) {
    memset(&fmu->v, 0, sizeof fmu->v);
    memcpy(fmu->v.real, fmu_real_start, sizeof fmu->v.real);
    memcpy(fmu->v.integer, fmu_integer_start, sizeof fmu->v.integer);
    for (int k = 0; k < FMU_N_STRING_SLOTS; k++) {
        strncpy(fmu->v.string[k], fmu_string_start[k], FMU_STRING_SIZE - 1);
        fmu->v.string[k][FMU_STRING_SIZE - 1] = '\0';
    }
    fmu->time = 0.0;
    fmu->mode = FMU_MODE_INSTANTIATED;
    fmu->stale = 1;
    fmu->params_changed = 1;
    memset(fmu->model_state, 0, model_state_size);
}

/* ------------------------------------------------------------------------------------ lifecycle */

Fmu *fmu_new(const char *name, FmuHostLogger logger, void *environment, int logging_on) {
    Fmu *fmu = calloc(1, sizeof *fmu);
    if (fmu == NULL) return NULL;
    fmu->name = malloc(strlen(name) + 1);
    fmu->model_state = calloc(1, model_state_size > 0 ? model_state_size : 1);
    if (fmu->name == NULL || fmu->model_state == NULL) {
        free(fmu->name);
        free(fmu->model_state);
        free(fmu);
        return NULL;
    }
    memcpy(fmu->name, name, strlen(name) + 1);
    fmu->logger = logger;
    fmu->environment = environment;
    /* Errors are always logged (fmu_fail reads no switch); the others follow loggingOn until SetDebugLogging. */
    fmu->category_on[FMU_CATEGORY_WARNING] = logging_on ? 1 : 0;
    fmu->category_on[FMU_CATEGORY_CALLS] = logging_on ? 1 : 0;
    set_start_values(fmu);
    fmu_trace(fmu, "instantiated");
    return fmu;
}

void fmu_free(Fmu *fmu) {
    fmu_trace(fmu, "freed");
    model_free(fmu);
    free(fmu->model_state);
    free(fmu->name);
    free(fmu);
}

FmuStatus fmu_set_debug_logging(Fmu *fmu, const char *function, int logging_on, size_t n,
                                const char *const categories[]) {
    if (!fmu_allowed(fmu, function, FMU_ANY_MODE | FMU_ALSO_IN_ERROR)) return FMU_ERROR;
    if (n > 0 && categories == NULL) return fmu_fail(fmu, function, "categories is NULL");
    for (size_t i = 0; i < n; i++) {
        int found = 0;
        for (int k = 0; k < FMU_N_CATEGORIES; k++)
            found |= categories[i] != NULL && strcmp(categories[i], fmu_category_names[k]) == 0;
        if (!found)
            return fmu_fail(fmu, function, "unknown log category '%s' (have logStatusWarning, logStatusError, "
                            "logCalls)", categories[i] ? categories[i] : "(null)");
    }
    for (int k = 0; k < FMU_N_CATEGORIES; k++) {
        int named = n == 0;
        for (size_t i = 0; i < n; i++) named |= strcmp(categories[i], fmu_category_names[k]) == 0;
        if (named) fmu->category_on[k] = logging_on ? 1 : 0;
    }
    return FMU_OK;
}

FmuStatus fmu_set_start_time(Fmu *fmu, const char *function, double start_time) {
    /* No variable-step solver inside (a tolerance is unused); the models are defined for any t. */
    if (!fmu_allowed(fmu, function, FMU_MODE_INSTANTIATED)) return FMU_ERROR;
    if (!isfinite(start_time)) return fmu_fail(fmu, function, "start time %g is not finite", start_time);
    fmu->time = start_time;
    return FMU_OK;
}

FmuStatus fmu_enter_initialization(Fmu *fmu, const char *function) {
    if (!fmu_allowed(fmu, function, FMU_MODE_INSTANTIATED)) return FMU_ERROR;
    fmu->mode = FMU_MODE_INITIALIZATION;
    fmu->params_changed = 1;
    fmu_trace(fmu, "entered initialization mode");
    return FMU_OK;
}

FmuStatus fmu_exit_initialization(Fmu *fmu, const char *function) {
    if (!fmu_allowed(fmu, function, FMU_MODE_INITIALIZATION)) return FMU_ERROR;
    /* Built afresh whatever happened in initialization mode, so that a bad parameter fails this call. */
    fmu->params_changed = 1;
    if (refresh(fmu, function, "initialization failed: ") != FMU_OK) return FMU_ERROR;
    fmu->mode = FMU_MODE_STEP;
    fmu->stale = FMU_FEEDTHROUGH;
    fmu_trace(fmu, "initialized");
    return FMU_OK;
}

FmuStatus fmu_terminate(Fmu *fmu, const char *function) {
    if (!fmu_allowed(fmu, function, FMU_MODE_STEP)) return FMU_ERROR;
    fmu->mode = FMU_MODE_TERMINATED;
    fmu_trace(fmu, "terminated");
    return FMU_OK;
}

FmuStatus fmu_reset(Fmu *fmu) {
    model_free(fmu);
    set_start_values(fmu);
    fmu->in_error = 0;
    fmu_trace(fmu, "reset");
    return FMU_OK;
}

/* ------------------------------------------------------------------------------ get and set */

static FmuStatus check_arrays(Fmu *fmu, const char *function, size_t nvr, const void *vr, const void *value) {
    if (nvr > 0 && (vr == NULL || value == NULL)) return fmu_fail(fmu, function, "NULL array for %zu values", nvr);
    return FMU_OK;
}

FmuStatus fmu_check_get(Fmu *fmu, const char *function, const uint32_t vr[], size_t nvr, const void *values,
                        int type) {
    if (!fmu_allowed(fmu, function, FMU_ANY_MODE | FMU_ALSO_IN_ERROR)) return FMU_ERROR;
    if (check_arrays(fmu, function, nvr, vr, values) != FMU_OK) return FMU_ERROR;
    int outputs = 0;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= FMU_N_VARIABLES || fmu_variables[vr[i]].type != type)
            return fmu_fail(fmu, function, "value reference %u (%s) is not %s %s variable", (unsigned)vr[i],
                            fmu_variable_name(vr[i]), article(type), fmu_api_names.type[type]);
        outputs |= fmu_variables[vr[i]].causality == FMU_OUTPUT;
    }
    if (!outputs) return FMU_OK;
    if (fmu->mode == FMU_MODE_INSTANTIATED) {
        for (size_t i = 0; i < nvr; i++)
            if (fmu_variables[vr[i]].causality == FMU_OUTPUT)
                return fmu_fail(fmu, function, "output %s is not available before %s", fmu_variables[vr[i]].name,
                                fmu_api_names.enter_initialization);
    }
    if (fmu->in_error) return FMU_OK; /* the values as they were: no model call on a failed instance */
    if (fmu->stale || fmu->params_changed) return refresh(fmu, function, "");
    return FMU_OK;
}

/* Whether variable vr of `type` may be set now. */
static FmuStatus check_settable(Fmu *fmu, const char *function, uint32_t vr, int type) {
    if (vr >= FMU_N_VARIABLES || fmu_variables[vr].type != type)
        return fmu_fail(fmu, function, "value reference %u (%s) is not %s %s variable", (unsigned)vr,
                        fmu_variable_name(vr), article(type), fmu_api_names.type[type]);
    const FmuVariable *var = &fmu_variables[vr];
    if (var->causality == FMU_OUTPUT) return fmu_fail(fmu, function, "%s is an output and cannot be set", var->name);
    if (fmu->mode == FMU_MODE_TERMINATED)
        return fmu_fail(fmu, function, "%s cannot be set after %s", var->name, fmu_api_names.terminate);
    if (var->causality == FMU_PARAMETER && var->variability == FMU_FIXED && fmu->mode == FMU_MODE_STEP)
        return fmu_fail(fmu, function, "parameter %s is fixed and cannot change after initialization", var->name);
    return FMU_OK;
}

FmuStatus fmu_check_set(Fmu *fmu, const char *function, const uint32_t vr[], size_t nvr, const void *values,
                        int type) {
    if (!fmu_allowed(fmu, function, FMU_ANY_MODE)) return FMU_ERROR;
    if (check_arrays(fmu, function, nvr, vr, values) != FMU_OK) return FMU_ERROR;
    /* Any value is accepted here; the model validates the parameters as a set when it is built. */
    for (size_t i = 0; i < nvr; i++)
        if (check_settable(fmu, function, vr[i], type) != FMU_OK) return FMU_ERROR;
    return FMU_OK;
}

void fmu_changed(Fmu *fmu, const uint32_t vr[], size_t nvr) {
    for (size_t i = 0; i < nvr; i++) {
        if (fmu_variables[vr[i]].causality == FMU_PARAMETER) fmu->params_changed = 1;
        else if (FMU_FEEDTHROUGH) fmu->stale = 1;
    }
}

FmuStatus fmu_set_strings(Fmu *fmu, const char *function, const uint32_t vr[], size_t nvr,
                          const char *const values[]) {
    if (fmu_check_set(fmu, function, vr, nvr, values, FMU_STRING) != FMU_OK) return FMU_ERROR;
    for (size_t i = 0; i < nvr; i++) {
        if (values[i] == NULL) return fmu_fail(fmu, function, "the value of %s is NULL", fmu_variables[vr[i]].name);
        size_t length = strlen(values[i]);
        if (length >= FMU_STRING_SIZE)
            return fmu_fail(fmu, function, "the value of %s is %zu characters long; at most %d are kept",
                            fmu_variables[vr[i]].name, length, FMU_STRING_SIZE - 1);
    }
    for (size_t i = 0; i < nvr; i++) {
        char *slot = fmu->v.string[fmu_variables[vr[i]].slot];
        memmove(slot, values[i], strlen(values[i]) + 1); /* memmove: the value may be a string got from here */
    }
    fmu_changed(fmu, vr, nvr);
    return FMU_OK;
}

/* --------------------------------------------------------------------------------- FMU state */

static Snapshot *new_snapshot(void) {
    Snapshot *snapshot = calloc(1, sizeof *snapshot + model_state_size);
    if (snapshot != NULL) snapshot->magic = SNAPSHOT_MAGIC;
    return snapshot;
}

FmuStatus fmu_get_state(Fmu *fmu, const char *function, void **state) {
    if (!fmu_allowed(fmu, function, FMU_ANY_MODE)) return FMU_ERROR;
    if (state == NULL) return fmu_fail(fmu, function, "FMUstate is NULL");
    Snapshot *snapshot = *state;
    if (snapshot == NULL) {
        snapshot = new_snapshot();
        if (snapshot == NULL) return fmu_fail(fmu, function, "out of memory");
    } else if (snapshot->magic != SNAPSHOT_MAGIC) {
        return fmu_fail(fmu, function, "the FMU state to update was not made by this FMU");
    }
    snapshot->v = fmu->v;
    snapshot->clock = (Clock){fmu->time, fmu->mode, fmu->stale, fmu->params_changed, 0};
    memcpy(snapshot->model_state, fmu->model_state, model_state_size);
    *state = snapshot;
    return FMU_OK;
}

/* Make a snapshot's content the instance's state (AuvSlave._set_fmu_state). */
static FmuStatus restore(Fmu *fmu, const char *function, const Snapshot *snapshot) {
    char why[MESSAGE_SIZE / 2] = "";
    fmu->v = snapshot->v;
    fmu->time = snapshot->clock.time;
    fmu->mode = snapshot->clock.mode;
    fmu->stale = snapshot->clock.stale;
    fmu->params_changed = snapshot->clock.params_changed;
    fmu->in_error = 0;
    memcpy(fmu->model_state, snapshot->model_state, model_state_size);
    model_free(fmu);
    if (fmu->mode == FMU_MODE_INSTANTIATED || fmu->mode == FMU_MODE_INITIALIZATION) {
        fmu->params_changed = 1; /* built from the restored parameters when next needed */
        return FMU_OK;
    }
    /* Rebuilt from the restored parameters (tunables may have changed since), the dynamic state on top, the
       values last (building may have written the outputs of the initial state). */
    if (model_build(fmu, why, sizeof why)) return hook_failed(fmu, function, "the restored state is invalid: ", why);
    memcpy(fmu->model_state, snapshot->model_state, model_state_size);
    if (model_restored(fmu, why, sizeof why)) return hook_failed(fmu, function, "the restored state is invalid: ", why);
    fmu->v = snapshot->v;
    return FMU_OK;
}

FmuStatus fmu_set_state(Fmu *fmu, const char *function, const void *state) {
    if (!fmu_allowed(fmu, function, FMU_ANY_MODE | FMU_ALSO_IN_ERROR)) return FMU_ERROR;
    const Snapshot *snapshot = state;
    if (snapshot == NULL || snapshot->magic != SNAPSHOT_MAGIC)
        return fmu_fail(fmu, function, "the FMU state is NULL or was not made by this FMU");
    if (restore(fmu, function, snapshot) != FMU_OK) return FMU_ERROR;
    fmu_trace(fmu, "FMU state restored (t = %.17g)", fmu->time);
    return FMU_OK;
}

FmuStatus fmu_free_state(Fmu *fmu, const char *function, void **state) {
    if (state == NULL || *state == NULL) return FMU_OK;
    Snapshot *snapshot = *state;
    if (snapshot->magic != SNAPSHOT_MAGIC) return fmu_fail(fmu, function, "the FMU state was not made by this FMU");
    snapshot->magic = 0;
    free(snapshot);
    *state = NULL;
    return FMU_OK;
}

FmuStatus fmu_serialized_size(Fmu *fmu, const char *function, const void *state, size_t *size) {
    if (!fmu_allowed(fmu, function, FMU_ANY_MODE | FMU_ALSO_IN_ERROR)) return FMU_ERROR;
    const Snapshot *snapshot = state;
    if (snapshot == NULL || snapshot->magic != SNAPSHOT_MAGIC || size == NULL)
        return fmu_fail(fmu, function, "the FMU state is NULL or was not made by this FMU, or size is NULL");
    *size = serial_size();
    return FMU_OK;
}

FmuStatus fmu_serialize(Fmu *fmu, const char *function, const void *state, unsigned char *bytes, size_t size) {
    if (!fmu_allowed(fmu, function, FMU_ANY_MODE | FMU_ALSO_IN_ERROR)) return FMU_ERROR;
    const Snapshot *snapshot = state;
    if (snapshot == NULL || snapshot->magic != SNAPSHOT_MAGIC)
        return fmu_fail(fmu, function, "the FMU state is NULL or was not made by this FMU");
    if (bytes == NULL || size < serial_size())
        return fmu_fail(fmu, function, "buffer of %zu bytes is too small for %zu", size, serial_size());
    char guid[SERIAL_GUID_SIZE] = {0};
    strncpy(guid, FMU_GUID, sizeof guid - 1);
    unsigned char *p = bytes;
    memcpy(p, SERIAL_MAGIC, sizeof SERIAL_MAGIC);
    memcpy(p + sizeof SERIAL_MAGIC, guid, sizeof guid);
    p += SERIAL_HEAD;
    memcpy(p, &snapshot->v, sizeof snapshot->v);
    memcpy(p + sizeof snapshot->v, &snapshot->clock, sizeof snapshot->clock);
    memcpy(p + sizeof snapshot->v + sizeof snapshot->clock, snapshot->model_state, model_state_size);
    return FMU_OK;
}

FmuStatus fmu_deserialize(Fmu *fmu, const char *function, const unsigned char *bytes, size_t size, void **state) {
    if (!fmu_allowed(fmu, function, FMU_ANY_MODE | FMU_ALSO_IN_ERROR)) return FMU_ERROR;
    if (state == NULL) return fmu_fail(fmu, function, "FMUstate is NULL");
    char guid[SERIAL_GUID_SIZE] = {0};
    strncpy(guid, FMU_GUID, sizeof guid - 1);
    const unsigned char *p = bytes;
    if (p == NULL || size != serial_size() || memcmp(p, SERIAL_MAGIC, sizeof SERIAL_MAGIC) != 0)
        return fmu_fail(fmu, function, "%zu bytes are not a serialized %s state (expected %zu)", size,
                        FMU_MODEL_NAME, serial_size());
    if (memcmp(p + sizeof SERIAL_MAGIC, guid, sizeof guid) != 0)
        return fmu_fail(fmu, function, "the serialized state comes from another build of %s (GUID differs)",
                        FMU_MODEL_NAME);
    Clock clock;
    p += SERIAL_HEAD;
    memcpy(&clock, p + sizeof(FmuValues), sizeof clock);
    if (clock.mode != FMU_MODE_INSTANTIATED && clock.mode != FMU_MODE_INITIALIZATION && clock.mode != FMU_MODE_STEP &&
        clock.mode != FMU_MODE_TERMINATED)
        return fmu_fail(fmu, function, "the serialized state has an invalid mode %d", (int)clock.mode);
    Snapshot *snapshot = *state;
    if (snapshot != NULL && snapshot->magic != SNAPSHOT_MAGIC)
        return fmu_fail(fmu, function, "the FMU state to reuse was not made by this FMU");
    if (snapshot == NULL) {
        snapshot = new_snapshot();
        if (snapshot == NULL) return fmu_fail(fmu, function, "out of memory");
    }
    memcpy(&snapshot->v, p, sizeof snapshot->v);
    for (int k = 0; k < FMU_N_STRING_SLOTS; k++) snapshot->v.string[k][FMU_STRING_SIZE - 1] = '\0';
    snapshot->clock = clock;
    memcpy(snapshot->model_state, p + sizeof(FmuValues) + sizeof clock, model_state_size);
    *state = snapshot;
    return FMU_OK;
}

/* ------------------------------------------------------------------------------ co-simulation */

FmuStatus fmu_do_step(Fmu *fmu, const char *function, double t, double h) {
    if (!fmu_allowed(fmu, function, FMU_MODE_STEP)) return FMU_ERROR;
    double own = fmu->time;
    /* A master computing t = t0 + n*h lands within an ulp or two of our own t_prev + h; anything farther
       is a skipped or repeated step (FMU_CLOCK_TOLERANCE relative, absolute below FMU_CLOCK_FLOOR). */
    if (!(fabs(t - own) <= FMU_CLOCK_TOLERANCE * fmax(fmax(fabs(t), fabs(own)), FMU_CLOCK_FLOOR))) {
        char given[40], expected[40];
        fmu_format_double(given, sizeof given, t);
        fmu_format_double(expected, sizeof expected, own);
        return fmu_fail(fmu, function, "communication point %s does not match this FMU's time %s (a step was "
                        "skipped or repeated; compute t = n*h)", given, expected);
    }
    if (!(h > 0.0 && isfinite(h))) {
        char step[40];
        fmu_format_double(step, sizeof step, h);
        return fmu_fail(fmu, function, "communication step %s must be a finite number > 0", step);
    }
    if ((fmu->stale || fmu->params_changed) && refresh(fmu, function, "") != FMU_OK) return FMU_ERROR;
    char why[MESSAGE_SIZE / 2] = "";
    /* Like the Python twin: the model advances from the master's t, and t + h becomes this FMU's time. */
    if (model_step(fmu, t, h, why, sizeof why)) return hook_failed(fmu, function, "", why);
    fmu->time = t + h;
    fmu->stale = FMU_FEEDTHROUGH; /* the state moved on: feedthrough outputs follow at the next read */
    return FMU_OK;
}
