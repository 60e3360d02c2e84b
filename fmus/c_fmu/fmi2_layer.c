/*
 * The generic FMI 2.0 co-simulation layer of the C twins: every fmi2* function of fmi2Functions.h, once.
 * A block adds its model through the hooks of fmi2_layer.h and the variable table that fmus/build_c.py
 * generates from its Python twin (fmu_table.h, fmu_table.c); this file knows no block by name.
 *
 * It follows the Python twins' adapter (fmus/auvfmu.py, AuvSlave) step for step, so that the two FMUs of a
 * block behave alike: parameters are validated when initialization ends, outputs read in initialization
 * mode follow the parameters and inputs set so far, feedthrough outputs are recomputed from the inputs
 * before they are read, a change of a tunable parameter rebuilds the model and keeps its dynamic state,
 * and the communication point is checked against the FMU's own clock.
 *
 * Where it differs, it is on the side of the host: every error is fmi2Error, never fmi2Fatal, logged
 * (category logStatusError, whatever the logging settings) as
 *     <model> instance '<name>' at t = <t> s: <fmi2 function>: <what>
 * after which the instance is in the FMI error state: value getters, fmi2SetFMUstate, fmi2Reset and
 * fmi2FreeInstance work, everything else is refused, and freeing it is always allowed.
 *
 * All state lives in the instance (no global mutable data): instances in one process are independent.
 * Plain C99 and libm; memory from malloc/free (canNotUseMemoryManagementFunctions="true").
 */

#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2_layer.h"
#include "params.h" /* auv_format_repr: numbers in messages as Python writes them */

#define MESSAGE_SIZE 1024

/* Lifecycle states as bit flags, so that each function names the states it may be called in. */
enum {
    MODE_INSTANTIATED = 1,
    MODE_INITIALIZATION = 2,
    MODE_STEP = 4,
    MODE_TERMINATED = 8,
    ANY_MODE = 15,
    ALSO_IN_ERROR = 16 /* the function may also be called after an earlier fmi2Error */
};

enum { CATEGORY_WARNING = 0, CATEGORY_ERROR, CATEGORY_CALLS, N_CATEGORIES };
static const char *const CATEGORY_NAMES[N_CATEGORIES] = {"logStatusWarning", "logStatusError", "logCalls"};

static const char *const TYPE_NAMES[] = {"Real", "Integer", "Boolean", "String"};

/* The lifecycle part of an FMU state (the values and the model's state follow it). */
typedef struct {
    double time;
    int32_t mode, stale, params_changed, reserved; /* reserved = 0: no padding bytes of unknown value */
} Clock;

/* An fmi2FMUstate: a tagged copy of the values, the clock and model_state_size bytes of model state. */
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

static void send(fmi2CallbackLogger logger, fmi2ComponentEnvironment environment, const char *instance,
                 fmi2Status status, const char *category, const char *text) {
    /* The logger treats the message as a printf format: escape '%'. */
    char escaped[2 * MESSAGE_SIZE];
    size_t j = 0;
    for (size_t i = 0; text[i] != '\0' && j + 2 < sizeof escaped; i++) {
        if (text[i] == '%') escaped[j++] = '%';
        escaped[j++] = text[i];
    }
    escaped[j] = '\0';
    if (logger != NULL) logger(environment, instance, status, category, escaped);
}

/* Log an error naming the instance, the function and the FMU's time; enter the error state. */
static fmi2Status fail(Fmu *fmu, const char *function, const char *format, ...) {
    char detail[MESSAGE_SIZE], time[32], text[MESSAGE_SIZE + 256];
    va_list args;
    va_start(args, format);
    vsnprintf(detail, sizeof detail, format, args);
    va_end(args);
    snprintf(time, sizeof time, "%.9g", fmu->time);
    snprintf(text, sizeof text, "%s instance '%s' at t = %s s: %s: %s", FMU_MODEL_NAME, fmu->name, time, function,
             detail);
    send(fmu->logger, fmu->environment, fmu->name, fmi2Error, CATEGORY_NAMES[CATEGORY_ERROR], text);
    fmu->in_error = 1;
    return fmi2Error;
}

void fmu_trace(const Fmu *fmu, const char *format, ...) {
    if (!fmu->category_on[CATEGORY_CALLS]) return;
    char detail[MESSAGE_SIZE], text[MESSAGE_SIZE + 128];
    va_list args;
    va_start(args, format);
    vsnprintf(detail, sizeof detail, format, args);
    va_end(args);
    snprintf(text, sizeof text, "%s instance '%s': %s", FMU_MODEL_NAME, fmu->name, detail);
    send(fmu->logger, fmu->environment, fmu->name, fmi2OK, CATEGORY_NAMES[CATEGORY_CALLS], text);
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
        case MODE_INSTANTIATED: return "instantiated";
        case MODE_INITIALIZATION: return "initialization mode";
        case MODE_STEP: return "step mode";
        case MODE_TERMINATED: return "terminated";
        default: return "an unknown state";
    }
}

/* Whether `function` may be called now; if not, log why and enter the error state. */
static int allowed(Fmu *fmu, const char *function, int modes) {
    if (fmu->in_error && !(modes & ALSO_IN_ERROR)) {
        fail(fmu, function, "the instance is in the error state after an earlier error; "
                            "only fmi2Reset, fmi2SetFMUstate or fmi2FreeInstance can continue");
        return 0;
    }
    if (!(fmu->mode & modes)) {
        fail(fmu, function, "not allowed when the instance is %s", mode_name(fmu->mode));
        return 0;
    }
    return 1;
}

static const char *variable_name(fmi2ValueReference vr) {
    return vr < FMU_N_VARIABLES ? fmu_variables[vr].name : "no such variable";
}

/* ------------------------------------------------------------------------------------- model */

/* A hook's failure as an fmi2Error of `function`, its reason prefixed by `context`. */
static fmi2Status hook_failed(Fmu *fmu, const char *function, const char *context, const char *why) {
    return fail(fmu, function, "%s%s", context, why[0] ? why : "(no reason given)");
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
static fmi2Status refresh(Fmu *fmu, const char *function, const char *context) {
    char why[MESSAGE_SIZE / 2] = "";
    if (fmu->mode == MODE_INSTANTIATED) return fmi2OK;
    if (fmu->params_changed) {
        int failed = (fmu->mode == MODE_INITIALIZATION) ? model_build(fmu, why, sizeof why) : retune(fmu, why, sizeof why);
        if (failed) return hook_failed(fmu, function, context, why);
        fmu->params_changed = 0;
    }
    if (FMU_FEEDTHROUGH && model_outputs(fmu, why, sizeof why)) return hook_failed(fmu, function, context, why);
    fmu->stale = 0;
    return fmi2OK;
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
    fmu->mode = MODE_INSTANTIATED;
    fmu->stale = 1;
    fmu->params_changed = 1;
    memset(fmu->model_state, 0, model_state_size);
}

/* --------------------------------------------------------------------------- common functions */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    Fmu *fmu = c;
    if (fmu == NULL) return fmi2Error;
    if (!allowed(fmu, "fmi2SetDebugLogging", ANY_MODE | ALSO_IN_ERROR)) return fmi2Error;
    if (nCategories > 0 && categories == NULL) return fail(fmu, "fmi2SetDebugLogging", "categories is NULL");
    for (size_t i = 0; i < nCategories; i++) {
        int found = 0;
        for (int k = 0; k < N_CATEGORIES; k++)
            found |= categories[i] != NULL && strcmp(categories[i], CATEGORY_NAMES[k]) == 0;
        if (!found)
            return fail(fmu, "fmi2SetDebugLogging", "unknown log category '%s' (have logStatusWarning, "
                        "logStatusError, logCalls)", categories[i] ? categories[i] : "(null)");
    }
    for (int k = 0; k < N_CATEGORIES; k++) {
        int named = nCategories == 0;
        for (size_t i = 0; i < nCategories; i++) named |= strcmp(categories[i], CATEGORY_NAMES[k]) == 0;
        if (named) fmu->category_on[k] = loggingOn ? 1 : 0;
    }
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL) return NULL;
    fmi2CallbackLogger logger = functions->logger;
    const char *name = instanceName != NULL ? instanceName : "";
    char text[MESSAGE_SIZE];
    const char *error = NULL;
    if (name[0] == '\0') error = "the instance name is empty";
    else if (fmuType != fmi2CoSimulation) error = "this FMU supports co-simulation only (fmuType must be fmi2CoSimulation)";
    else if (fmuGUID == NULL || strcmp(fmuGUID, FMU_GUID) != 0) error = "GUID mismatch: the modelDescription.xml is not the one this binary was built with";
    Fmu *fmu = error ? NULL : calloc(1, sizeof *fmu);
    if (fmu != NULL) {
        fmu->name = malloc(strlen(name) + 1);
        fmu->model_state = calloc(1, model_state_size > 0 ? model_state_size : 1);
        if (fmu->name == NULL || fmu->model_state == NULL) {
            free(fmu->name);
            free(fmu->model_state);
            free(fmu);
            fmu = NULL;
        }
    }
    if (error == NULL && fmu == NULL) error = "out of memory";
    if (error != NULL) {
        snprintf(text, sizeof text, "%s instance '%s': fmi2Instantiate: %s (GUID given %s, built %s)", FMU_MODEL_NAME,
                 name, error, fmuGUID ? fmuGUID : "(null)", FMU_GUID);
        send(logger, functions->componentEnvironment, name, fmi2Error, CATEGORY_NAMES[CATEGORY_ERROR], text);
        return NULL;
    }
    memcpy(fmu->name, name, strlen(name) + 1);
    fmu->logger = logger;
    fmu->environment = functions->componentEnvironment;
    /* Errors are always logged (fail() reads no switch); the others follow loggingOn until fmi2SetDebugLogging. */
    fmu->category_on[CATEGORY_WARNING] = loggingOn ? 1 : 0;
    fmu->category_on[CATEGORY_CALLS] = loggingOn ? 1 : 0;
    set_start_values(fmu);
    fmu_trace(fmu, "instantiated");
    return fmu;
}

void fmi2FreeInstance(fmi2Component c) {
    Fmu *fmu = c;
    if (fmu == NULL) return;
    fmu_trace(fmu, "freed");
    model_free(fmu);
    free(fmu->model_state);
    free(fmu->name);
    free(fmu);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    /* No variable-step solver inside (the tolerance is unused); the models are defined for any t. */
    (void)toleranceDefined;
    (void)tolerance;
    (void)stopTimeDefined;
    (void)stopTime;
    Fmu *fmu = c;
    if (fmu == NULL) return fmi2Error;
    if (!allowed(fmu, "fmi2SetupExperiment", MODE_INSTANTIATED)) return fmi2Error;
    if (!isfinite(startTime)) return fail(fmu, "fmi2SetupExperiment", "start time %g is not finite", startTime);
    fmu->time = startTime;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Fmu *fmu = c;
    if (fmu == NULL) return fmi2Error;
    if (!allowed(fmu, "fmi2EnterInitializationMode", MODE_INSTANTIATED)) return fmi2Error;
    fmu->mode = MODE_INITIALIZATION;
    fmu->params_changed = 1;
    fmu_trace(fmu, "entered initialization mode");
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Fmu *fmu = c;
    const char *function = "fmi2ExitInitializationMode";
    if (fmu == NULL) return fmi2Error;
    if (!allowed(fmu, function, MODE_INITIALIZATION)) return fmi2Error;
    /* Built afresh whatever happened in initialization mode, so that a bad parameter fails this call. */
    fmu->params_changed = 1;
    if (refresh(fmu, function, "initialization failed: ") != fmi2OK) return fmi2Error;
    fmu->mode = MODE_STEP;
    fmu->stale = FMU_FEEDTHROUGH;
    fmu_trace(fmu, "initialized");
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    Fmu *fmu = c;
    if (fmu == NULL) return fmi2Error;
    if (!allowed(fmu, "fmi2Terminate", MODE_STEP)) return fmi2Error;
    fmu->mode = MODE_TERMINATED;
    fmu_trace(fmu, "terminated");
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    Fmu *fmu = c;
    if (fmu == NULL) return fmi2Error;
    model_free(fmu);
    set_start_values(fmu);
    fmu->in_error = 0;
    fmu_trace(fmu, "reset");
    return fmi2OK;
}

/* ------------------------------------------------------------------------------ get and set */

static fmi2Status check_arrays(Fmu *fmu, const char *function, size_t nvr, const void *vr, const void *value) {
    if (nvr > 0 && (vr == NULL || value == NULL)) return fail(fmu, function, "NULL array for %zu values", nvr);
    return fmi2OK;
}

/* Every reference of vr[] is a variable of `type`; outputs among them are brought up to date. */
static fmi2Status check_get(Fmu *fmu, const char *function, const fmi2ValueReference vr[], size_t nvr, int type) {
    int outputs = 0;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= FMU_N_VARIABLES || fmu_variables[vr[i]].type != type)
            return fail(fmu, function, "value reference %u (%s) is not %s %s variable", (unsigned)vr[i],
                        variable_name(vr[i]), type == FMU_INTEGER ? "an" : "a", TYPE_NAMES[type]);
        outputs |= fmu_variables[vr[i]].causality == FMU_OUTPUT;
    }
    if (!outputs) return fmi2OK;
    if (fmu->mode == MODE_INSTANTIATED) {
        for (size_t i = 0; i < nvr; i++)
            if (fmu_variables[vr[i]].causality == FMU_OUTPUT)
                return fail(fmu, function, "output %s is not available before fmi2EnterInitializationMode",
                            fmu_variables[vr[i]].name);
    }
    if (fmu->in_error) return fmi2OK; /* the values as they were: no model call on a failed instance */
    if (fmu->stale || fmu->params_changed) return refresh(fmu, function, "");
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    Fmu *fmu = c;
    const char *function = "fmi2GetReal";
    if (fmu == NULL) return fmi2Error;
    if (!allowed(fmu, function, ANY_MODE | ALSO_IN_ERROR)) return fmi2Error;
    if (check_arrays(fmu, function, nvr, vr, value) != fmi2OK) return fmi2Error;
    if (check_get(fmu, function, vr, nvr, FMU_REAL) != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) value[i] = fmu->v.real[vr[i]];
    return fmi2OK;
}

static fmi2Status get_integers(Fmu *fmu, const char *function, const fmi2ValueReference vr[], size_t nvr,
                               fmi2Integer value[], int type) {
    if (fmu == NULL) return fmi2Error;
    if (!allowed(fmu, function, ANY_MODE | ALSO_IN_ERROR)) return fmi2Error;
    if (check_arrays(fmu, function, nvr, vr, value) != fmi2OK) return fmi2Error;
    if (check_get(fmu, function, vr, nvr, type) != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) value[i] = fmu->v.integer[vr[i]];
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    return get_integers(c, "fmi2GetInteger", vr, nvr, value, FMU_INTEGER);
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    return get_integers(c, "fmi2GetBoolean", vr, nvr, value, FMU_BOOLEAN);
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    Fmu *fmu = c;
    const char *function = "fmi2GetString";
    if (fmu == NULL) return fmi2Error;
    if (!allowed(fmu, function, ANY_MODE | ALSO_IN_ERROR)) return fmi2Error;
    if (check_arrays(fmu, function, nvr, vr, value) != fmi2OK) return fmi2Error;
    if (check_get(fmu, function, vr, nvr, FMU_STRING) != fmi2OK) return fmi2Error;
    /* The pointers stay valid until the variable is set again or the instance is reset or freed. */
    for (size_t i = 0; i < nvr; i++) value[i] = fmu->v.string[fmu_variables[vr[i]].slot];
    return fmi2OK;
}

/* Whether variable vr of `type` may be set now; checked for every reference before anything is written. */
static fmi2Status check_settable(Fmu *fmu, const char *function, fmi2ValueReference vr, int type) {
    if (vr >= FMU_N_VARIABLES || fmu_variables[vr].type != type)
        return fail(fmu, function, "value reference %u (%s) is not %s %s variable", (unsigned)vr, variable_name(vr),
                    type == FMU_INTEGER ? "an" : "a", TYPE_NAMES[type]);
    const FmuVariable *var = &fmu_variables[vr];
    if (var->causality == FMU_OUTPUT) return fail(fmu, function, "%s is an output and cannot be set", var->name);
    if (fmu->mode == MODE_TERMINATED)
        return fail(fmu, function, "%s cannot be set after fmi2Terminate", var->name);
    if (var->causality == FMU_PARAMETER && var->variability == FMU_FIXED && fmu->mode == MODE_STEP)
        return fail(fmu, function, "parameter %s is fixed and cannot change after initialization", var->name);
    return fmi2OK;
}

/* After values were written: what must be recomputed before the next read or step. */
static void changed(Fmu *fmu, const fmi2ValueReference vr[], size_t nvr) {
    for (size_t i = 0; i < nvr; i++) {
        if (fmu_variables[vr[i]].causality == FMU_PARAMETER) fmu->params_changed = 1;
        else if (FMU_FEEDTHROUGH) fmu->stale = 1;
    }
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    Fmu *fmu = c;
    const char *function = "fmi2SetReal";
    if (fmu == NULL) return fmi2Error;
    if (!allowed(fmu, function, ANY_MODE)) return fmi2Error;
    if (check_arrays(fmu, function, nvr, vr, value) != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < nvr; i++)
        if (check_settable(fmu, function, vr[i], FMU_REAL) != fmi2OK) return fmi2Error;
    /* Any value is accepted here; the model validates the parameters as a set when it is built. */
    for (size_t i = 0; i < nvr; i++) fmu->v.real[vr[i]] = value[i];
    changed(fmu, vr, nvr);
    return fmi2OK;
}

static fmi2Status set_integers(Fmu *fmu, const char *function, const fmi2ValueReference vr[], size_t nvr,
                               const fmi2Integer value[], int type) {
    if (fmu == NULL) return fmi2Error;
    if (!allowed(fmu, function, ANY_MODE)) return fmi2Error;
    if (check_arrays(fmu, function, nvr, vr, value) != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < nvr; i++)
        if (check_settable(fmu, function, vr[i], type) != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) fmu->v.integer[vr[i]] = type == FMU_BOOLEAN ? (value[i] != fmi2False) : value[i];
    changed(fmu, vr, nvr);
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    return set_integers(c, "fmi2SetInteger", vr, nvr, value, FMU_INTEGER);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    return set_integers(c, "fmi2SetBoolean", vr, nvr, value, FMU_BOOLEAN);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    Fmu *fmu = c;
    const char *function = "fmi2SetString";
    if (fmu == NULL) return fmi2Error;
    if (!allowed(fmu, function, ANY_MODE)) return fmi2Error;
    if (check_arrays(fmu, function, nvr, vr, value) != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) {
        if (check_settable(fmu, function, vr[i], FMU_STRING) != fmi2OK) return fmi2Error;
        if (value[i] == NULL) return fail(fmu, function, "the value of %s is NULL", fmu_variables[vr[i]].name);
        size_t length = strlen(value[i]);
        if (length >= FMU_STRING_SIZE)
            return fail(fmu, function, "the value of %s is %zu characters long; at most %d are kept",
                        fmu_variables[vr[i]].name, length, FMU_STRING_SIZE - 1);
    }
    for (size_t i = 0; i < nvr; i++) {
        char *slot = fmu->v.string[fmu_variables[vr[i]].slot];
        memmove(slot, value[i], strlen(value[i]) + 1); /* memmove: value may be a string got from this FMU */
    }
    changed(fmu, vr, nvr);
    return fmi2OK;
}

/* --------------------------------------------------------------------------------- FMU state */

static Snapshot *new_snapshot(void) {
    Snapshot *snapshot = calloc(1, sizeof *snapshot + model_state_size);
    if (snapshot != NULL) snapshot->magic = SNAPSHOT_MAGIC;
    return snapshot;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Fmu *fmu = c;
    const char *function = "fmi2GetFMUstate";
    if (fmu == NULL) return fmi2Error;
    if (!allowed(fmu, function, ANY_MODE)) return fmi2Error;
    if (FMUstate == NULL) return fail(fmu, function, "FMUstate is NULL");
    Snapshot *snapshot = *FMUstate;
    if (snapshot == NULL) {
        snapshot = new_snapshot();
        if (snapshot == NULL) return fail(fmu, function, "out of memory");
    } else if (snapshot->magic != SNAPSHOT_MAGIC) {
        return fail(fmu, function, "the FMU state to update was not made by this FMU");
    }
    snapshot->v = fmu->v;
    snapshot->clock = (Clock){fmu->time, fmu->mode, fmu->stale, fmu->params_changed, 0};
    memcpy(snapshot->model_state, fmu->model_state, model_state_size);
    *FMUstate = snapshot;
    return fmi2OK;
}

/* Make a snapshot's content the instance's state (AuvSlave._set_fmu_state). */
static fmi2Status restore(Fmu *fmu, const char *function, const Snapshot *snapshot) {
    char why[MESSAGE_SIZE / 2] = "";
    fmu->v = snapshot->v;
    fmu->time = snapshot->clock.time;
    fmu->mode = snapshot->clock.mode;
    fmu->stale = snapshot->clock.stale;
    fmu->params_changed = snapshot->clock.params_changed;
    fmu->in_error = 0;
    memcpy(fmu->model_state, snapshot->model_state, model_state_size);
    model_free(fmu);
    if (fmu->mode == MODE_INSTANTIATED || fmu->mode == MODE_INITIALIZATION) {
        fmu->params_changed = 1; /* built from the restored parameters when next needed */
        return fmi2OK;
    }
    /* Rebuilt from the restored parameters (tunables may have changed since), the dynamic state on top, the
       values last (building may have written the outputs of the initial state). */
    if (model_build(fmu, why, sizeof why)) return hook_failed(fmu, function, "the restored state is invalid: ", why);
    memcpy(fmu->model_state, snapshot->model_state, model_state_size);
    if (model_restored(fmu, why, sizeof why)) return hook_failed(fmu, function, "the restored state is invalid: ", why);
    fmu->v = snapshot->v;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    Fmu *fmu = c;
    const char *function = "fmi2SetFMUstate";
    if (fmu == NULL) return fmi2Error;
    if (!allowed(fmu, function, ANY_MODE | ALSO_IN_ERROR)) return fmi2Error;
    const Snapshot *snapshot = FMUstate;
    if (snapshot == NULL || snapshot->magic != SNAPSHOT_MAGIC)
        return fail(fmu, function, "the FMU state is NULL or was not made by this FMU");
    if (restore(fmu, function, snapshot) != fmi2OK) return fmi2Error;
    fmu_trace(fmu, "FMU state restored (t = %.17g)", fmu->time);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    Fmu *fmu = c;
    if (fmu == NULL) return fmi2Error;
    if (FMUstate == NULL || *FMUstate == NULL) return fmi2OK;
    Snapshot *snapshot = *FMUstate;
    if (snapshot->magic != SNAPSHOT_MAGIC) return fail(fmu, "fmi2FreeFMUstate", "the FMU state was not made by this FMU");
    snapshot->magic = 0;
    free(snapshot);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    Fmu *fmu = c;
    const char *function = "fmi2SerializedFMUstateSize";
    if (fmu == NULL) return fmi2Error;
    if (!allowed(fmu, function, ANY_MODE | ALSO_IN_ERROR)) return fmi2Error;
    const Snapshot *snapshot = FMUstate;
    if (snapshot == NULL || snapshot->magic != SNAPSHOT_MAGIC || size == NULL)
        return fail(fmu, function, "the FMU state is NULL or was not made by this FMU, or size is NULL");
    *size = serial_size();
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    Fmu *fmu = c;
    const char *function = "fmi2SerializeFMUstate";
    if (fmu == NULL) return fmi2Error;
    if (!allowed(fmu, function, ANY_MODE | ALSO_IN_ERROR)) return fmi2Error;
    const Snapshot *snapshot = FMUstate;
    if (snapshot == NULL || snapshot->magic != SNAPSHOT_MAGIC)
        return fail(fmu, function, "the FMU state is NULL or was not made by this FMU");
    if (serializedState == NULL || size < serial_size())
        return fail(fmu, function, "buffer of %zu bytes is too small for %zu", size, serial_size());
    char guid[SERIAL_GUID_SIZE] = {0};
    strncpy(guid, FMU_GUID, sizeof guid - 1);
    unsigned char *p = (unsigned char *)serializedState;
    memcpy(p, SERIAL_MAGIC, sizeof SERIAL_MAGIC);
    memcpy(p + sizeof SERIAL_MAGIC, guid, sizeof guid);
    p += SERIAL_HEAD;
    memcpy(p, &snapshot->v, sizeof snapshot->v);
    memcpy(p + sizeof snapshot->v, &snapshot->clock, sizeof snapshot->clock);
    memcpy(p + sizeof snapshot->v + sizeof snapshot->clock, snapshot->model_state, model_state_size);
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    Fmu *fmu = c;
    const char *function = "fmi2DeSerializeFMUstate";
    if (fmu == NULL) return fmi2Error;
    if (!allowed(fmu, function, ANY_MODE | ALSO_IN_ERROR)) return fmi2Error;
    if (FMUstate == NULL) return fail(fmu, function, "FMUstate is NULL");
    char guid[SERIAL_GUID_SIZE] = {0};
    strncpy(guid, FMU_GUID, sizeof guid - 1);
    const unsigned char *p = (const unsigned char *)serializedState;
    if (p == NULL || size != serial_size() || memcmp(p, SERIAL_MAGIC, sizeof SERIAL_MAGIC) != 0)
        return fail(fmu, function, "%zu bytes are not a serialized %s state (expected %zu)", size, FMU_MODEL_NAME,
                    serial_size());
    if (memcmp(p + sizeof SERIAL_MAGIC, guid, sizeof guid) != 0)
        return fail(fmu, function, "the serialized state comes from another build of %s (GUID differs)",
                    FMU_MODEL_NAME);
    Clock clock;
    p += SERIAL_HEAD;
    memcpy(&clock, p + sizeof(FmuValues), sizeof clock);
    if (clock.mode != MODE_INSTANTIATED && clock.mode != MODE_INITIALIZATION && clock.mode != MODE_STEP &&
        clock.mode != MODE_TERMINATED)
        return fail(fmu, function, "the serialized state has an invalid mode %d", (int)clock.mode);
    Snapshot *snapshot = *FMUstate;
    if (snapshot != NULL && snapshot->magic != SNAPSHOT_MAGIC)
        return fail(fmu, function, "the FMU state to reuse was not made by this FMU");
    if (snapshot == NULL) {
        snapshot = new_snapshot();
        if (snapshot == NULL) return fail(fmu, function, "out of memory");
    }
    memcpy(&snapshot->v, p, sizeof snapshot->v);
    for (int k = 0; k < FMU_N_STRING_SLOTS; k++) snapshot->v.string[k][FMU_STRING_SIZE - 1] = '\0';
    snapshot->clock = clock;
    memcpy(snapshot->model_state, p + sizeof(FmuValues) + sizeof clock, model_state_size);
    *FMUstate = snapshot;
    return fmi2OK;
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    Fmu *fmu = c;
    if (fmu == NULL) return fmi2Error;
    return fail(fmu, "fmi2GetDirectionalDerivative", "not provided (providesDirectionalDerivative=\"false\")");
}

/* ------------------------------------------------------------- model exchange: not supported */

static fmi2Status not_model_exchange(fmi2Component c, const char *function) {
    Fmu *fmu = c;
    if (fmu == NULL) return fmi2Error;
    return fail(fmu, function, "%s is a co-simulation FMU; model exchange functions are not supported",
                FMU_MODEL_NAME);
}

fmi2Status fmi2EnterEventMode(fmi2Component c) { return not_model_exchange(c, "fmi2EnterEventMode"); }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *fmi2eventInfo) {
    (void)fmi2eventInfo;
    return not_model_exchange(c, "fmi2NewDiscreteStates");
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    return not_model_exchange(c, "fmi2EnterContinuousTimeMode");
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    return not_model_exchange(c, "fmi2CompletedIntegratorStep");
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    (void)time;
    return not_model_exchange(c, "fmi2SetTime");
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    (void)x, (void)nx;
    return not_model_exchange(c, "fmi2SetContinuousStates");
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    (void)derivatives, (void)nx;
    return not_model_exchange(c, "fmi2GetDerivatives");
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    (void)eventIndicators, (void)ni;
    return not_model_exchange(c, "fmi2GetEventIndicators");
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    (void)x, (void)nx;
    return not_model_exchange(c, "fmi2GetContinuousStates");
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    (void)x_nominal, (void)nx;
    return not_model_exchange(c, "fmi2GetNominalsOfContinuousStates");
}

/* ------------------------------------------------------------------------------ co-simulation */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)order, (void)value;
    Fmu *fmu = c;
    const char *function = "fmi2SetRealInputDerivatives";
    if (fmu == NULL) return fmi2Error;
    if (!allowed(fmu, function, MODE_INITIALIZATION | MODE_STEP)) return fmi2Error;
    if (nvr > 0)
        return fail(fmu, function, "value reference %u (%s): input derivatives are not used "
                    "(canInterpolateInputs=\"false\"; inputs are held over a step)",
                    vr ? (unsigned)vr[0] : 0u, vr ? variable_name(vr[0]) : "?");
    return fmi2OK;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)order, (void)value;
    Fmu *fmu = c;
    if (fmu == NULL) return fmi2Error;
    if (!allowed(fmu, "fmi2GetRealOutputDerivatives", MODE_STEP | MODE_TERMINATED | ALSO_IN_ERROR)) return fmi2Error;
    if (nvr > 0) return fail(fmu, "fmi2GetRealOutputDerivatives", "not provided (maxOutputDerivativeOrder is 0)");
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    Fmu *fmu = c;
    const char *function = "fmi2DoStep";
    if (fmu == NULL) return fmi2Error;
    if (!allowed(fmu, function, MODE_STEP)) return fmi2Error;
    double t = currentCommunicationPoint, h = communicationStepSize, own = fmu->time;
    /* A master computing t = t0 + n*h lands within an ulp or two of our own t_prev + h; anything farther
       is a skipped or repeated step (FMU_CLOCK_TOLERANCE relative, absolute below FMU_CLOCK_FLOOR). */
    if (!(fabs(t - own) <= FMU_CLOCK_TOLERANCE * fmax(fmax(fabs(t), fabs(own)), FMU_CLOCK_FLOOR))) {
        char given[40], expected[40];
        fmu_format_double(given, sizeof given, t);
        fmu_format_double(expected, sizeof expected, own);
        return fail(fmu, function, "communication point %s does not match this FMU's time %s (a step was skipped "
                    "or repeated; compute t = n*h)", given, expected);
    }
    if (!(h > 0.0 && isfinite(h))) {
        char step[40];
        fmu_format_double(step, sizeof step, h);
        return fail(fmu, function, "communication step %s must be a finite number > 0", step);
    }
    if ((fmu->stale || fmu->params_changed) && refresh(fmu, function, "") != fmi2OK) return fmi2Error;
    char why[MESSAGE_SIZE / 2] = "";
    /* Like the Python twin: the model advances from the master's t, and t + h becomes this FMU's time. */
    if (model_step(fmu, t, h, why, sizeof why)) return hook_failed(fmu, function, "", why);
    fmu->time = t + h;
    fmu->stale = FMU_FEEDTHROUGH; /* the state moved on: feedthrough outputs follow at the next read */
    return fmi2OK;
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    Fmu *fmu = c;
    if (fmu == NULL) return fmi2Error;
    return fail(fmu, "fmi2CancelStep", "no asynchronous step to cancel (fmi2DoStep never returns fmi2Pending)");
}

/* The step is always complete when fmi2DoStep returns: only the last successful time and the terminate
   flag carry information; the other status queries return fmi2Discard. */
static fmi2Status no_status(Fmu *fmu, const char *function, fmi2StatusKind s) {
    if (fmu->category_on[CATEGORY_WARNING]) {
        char text[MESSAGE_SIZE];
        snprintf(text, sizeof text, "%s instance '%s': %s: status kind %d is not available (no asynchronous steps)",
                 FMU_MODEL_NAME, fmu->name, function, (int)s);
        send(fmu->logger, fmu->environment, fmu->name, fmi2Discard, CATEGORY_NAMES[CATEGORY_WARNING], text);
    }
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    Fmu *fmu = c;
    if (fmu == NULL) return fmi2Error;
    (void)value;
    return no_status(fmu, "fmi2GetStatus", s);
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    Fmu *fmu = c;
    if (fmu == NULL) return fmi2Error;
    if (s != fmi2LastSuccessfulTime || value == NULL) return no_status(fmu, "fmi2GetRealStatus", s);
    *value = fmu->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    Fmu *fmu = c;
    if (fmu == NULL) return fmi2Error;
    (void)value;
    return no_status(fmu, "fmi2GetIntegerStatus", s);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    Fmu *fmu = c;
    if (fmu == NULL) return fmi2Error;
    if (s != fmi2Terminated || value == NULL) return no_status(fmu, "fmi2GetBooleanStatus", s);
    *value = fmi2False; /* the FMU never asks to stop: a failure is an fmi2Error of fmi2DoStep */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    Fmu *fmu = c;
    if (fmu == NULL) return fmi2Error;
    (void)value;
    return no_status(fmu, "fmi2GetStringStatus", s);
}
