/*
 * The FMI 2.0 co-simulation API of the C twins: every fmi2* function of fmi2Functions.h, once, each a thin
 * mapping onto the engine of fmu_layer.c (lifecycle, values, clock, FMU state, messages), which the FMI 3.0
 * API (fmi3_layer.c) shares. An FMU is compiled with one of the two.
 *
 * Errors are fmi2Error, never fmi2Fatal; model exchange functions are refused (co-simulation only); memory
 * comes from malloc/free (canNotUseMemoryManagementFunctions="true").
 */

#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmu_layer.h"

const FmuApiNames fmu_api_names = {
    "fmi2Reset", "fmi2SetFMUstate", "fmi2FreeInstance", "fmi2EnterInitializationMode", "fmi2Terminate",
    {"Real", "Integer", "Boolean", "String"},
};

void fmu_send(FmuHostLogger logger, void *environment, const char *instance, FmuStatus status,
              const char *category, const char *text) {
    /* fmi2CallbackLogger treats the message as a printf format: escape '%'. */
    char escaped[2048];
    size_t j = 0;
    for (size_t i = 0; text[i] != '\0' && j + 2 < sizeof escaped; i++) {
        if (text[i] == '%') escaped[j++] = '%';
        escaped[j++] = text[i];
    }
    escaped[j] = '\0';
    if (logger != NULL) ((fmi2CallbackLogger)logger)(environment, instance, (fmi2Status)status, category, escaped);
}

#define INSTANCE                    \
    Fmu *fmu = c;                   \
    if (fmu == NULL) return fmi2Error

/* --------------------------------------------------------------------------- common functions */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    INSTANCE;
    return (fmi2Status)fmu_set_debug_logging(fmu, "fmi2SetDebugLogging", loggingOn, nCategories, categories);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)fmuResourceLocation;
    (void)visible;
    if (functions == NULL) return NULL;
    FmuHostLogger logger = (FmuHostLogger)functions->logger;
    const char *name = instanceName != NULL ? instanceName : "";
    const char *error = NULL;
    if (name[0] == '\0') error = "the instance name is empty";
    else if (fmuType != fmi2CoSimulation) error = "this FMU supports co-simulation only (fmuType must be fmi2CoSimulation)";
    else if (fmuGUID == NULL || strcmp(fmuGUID, FMU_GUID) != 0) error = "GUID mismatch: the modelDescription.xml is not the one this binary was built with";
    Fmu *fmu = error ? NULL : fmu_new(name, logger, functions->componentEnvironment, loggingOn);
    if (error == NULL && fmu == NULL) error = "out of memory";
    if (error != NULL) {
        char text[1024];
        snprintf(text, sizeof text, "%s instance '%s': fmi2Instantiate: %s (GUID given %s, built %s)", FMU_MODEL_NAME,
                 name, error, fmuGUID ? fmuGUID : "(null)", FMU_GUID);
        fmu_send(logger, functions->componentEnvironment, name, FMU_ERROR, fmu_category_names[FMU_CATEGORY_ERROR], text);
        return NULL;
    }
    return fmu;
}

void fmi2FreeInstance(fmi2Component c) {
    if (c != NULL) fmu_free(c);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    INSTANCE;
    return (fmi2Status)fmu_set_start_time(fmu, "fmi2SetupExperiment", startTime);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    INSTANCE;
    return (fmi2Status)fmu_enter_initialization(fmu, "fmi2EnterInitializationMode");
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    INSTANCE;
    return (fmi2Status)fmu_exit_initialization(fmu, "fmi2ExitInitializationMode");
}

fmi2Status fmi2Terminate(fmi2Component c) {
    INSTANCE;
    return (fmi2Status)fmu_terminate(fmu, "fmi2Terminate");
}

fmi2Status fmi2Reset(fmi2Component c) {
    INSTANCE;
    return (fmi2Status)fmu_reset(fmu);
}

/* ------------------------------------------------------------------------------ get and set */

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    INSTANCE;
    if (fmu_check_get(fmu, "fmi2GetReal", vr, nvr, value, FMU_REAL) != FMU_OK) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) value[i] = fmu->v.real[vr[i]];
    return fmi2OK;
}

static fmi2Status get_integers(Fmu *fmu, const char *function, const fmi2ValueReference vr[], size_t nvr,
                               fmi2Integer value[], int type) {
    if (fmu == NULL) return fmi2Error;
    if (fmu_check_get(fmu, function, vr, nvr, value, type) != FMU_OK) return fmi2Error;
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
    INSTANCE;
    if (fmu_check_get(fmu, "fmi2GetString", vr, nvr, value, FMU_STRING) != FMU_OK) return fmi2Error;
    /* The pointers stay valid until the variable is set again or the instance is reset or freed. */
    for (size_t i = 0; i < nvr; i++) value[i] = fmu->v.string[fmu_variables[vr[i]].slot];
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    INSTANCE;
    if (fmu_check_set(fmu, "fmi2SetReal", vr, nvr, value, FMU_REAL) != FMU_OK) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) fmu->v.real[vr[i]] = value[i];
    fmu_changed(fmu, vr, nvr);
    return fmi2OK;
}

static fmi2Status set_integers(Fmu *fmu, const char *function, const fmi2ValueReference vr[], size_t nvr,
                               const fmi2Integer value[], int type) {
    if (fmu == NULL) return fmi2Error;
    if (fmu_check_set(fmu, function, vr, nvr, value, type) != FMU_OK) return fmi2Error;
    for (size_t i = 0; i < nvr; i++) fmu->v.integer[vr[i]] = type == FMU_BOOLEAN ? (value[i] != fmi2False) : value[i];
    fmu_changed(fmu, vr, nvr);
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    return set_integers(c, "fmi2SetInteger", vr, nvr, value, FMU_INTEGER);
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    return set_integers(c, "fmi2SetBoolean", vr, nvr, value, FMU_BOOLEAN);
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    INSTANCE;
    return (fmi2Status)fmu_set_strings(fmu, "fmi2SetString", vr, nvr, value);
}

/* --------------------------------------------------------------------------------- FMU state */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    INSTANCE;
    return (fmi2Status)fmu_get_state(fmu, "fmi2GetFMUstate", FMUstate);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    INSTANCE;
    return (fmi2Status)fmu_set_state(fmu, "fmi2SetFMUstate", FMUstate);
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    INSTANCE;
    return (fmi2Status)fmu_free_state(fmu, "fmi2FreeFMUstate", FMUstate);
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    INSTANCE;
    return (fmi2Status)fmu_serialized_size(fmu, "fmi2SerializedFMUstateSize", FMUstate, size);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    INSTANCE;
    return (fmi2Status)fmu_serialize(fmu, "fmi2SerializeFMUstate", FMUstate, (unsigned char *)serializedState, size);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    INSTANCE;
    return (fmi2Status)fmu_deserialize(fmu, "fmi2DeSerializeFMUstate", (const unsigned char *)serializedState, size,
                                       FMUstate);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    INSTANCE;
    return (fmi2Status)fmu_fail(fmu, "fmi2GetDirectionalDerivative",
                                "not provided (providesDirectionalDerivative=\"false\")");
}

/* ------------------------------------------------------------- model exchange: not supported */

static fmi2Status not_model_exchange(fmi2Component c, const char *function) {
    INSTANCE;
    return (fmi2Status)fmu_fail(fmu, function, "%s is a co-simulation FMU; model exchange functions are not "
                                "supported", FMU_MODEL_NAME);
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
    INSTANCE;
    const char *function = "fmi2SetRealInputDerivatives";
    if (!fmu_allowed(fmu, function, FMU_MODE_INITIALIZATION | FMU_MODE_STEP)) return fmi2Error;
    if (nvr > 0)
        return (fmi2Status)fmu_fail(fmu, function, "value reference %u (%s): input derivatives are not used "
                                    "(canInterpolateInputs=\"false\"; inputs are held over a step)",
                                    vr ? (unsigned)vr[0] : 0u, vr ? fmu_variable_name(vr[0]) : "?");
    return fmi2OK;
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)order, (void)value;
    INSTANCE;
    const char *function = "fmi2GetRealOutputDerivatives";
    if (!fmu_allowed(fmu, function, FMU_MODE_STEP | FMU_MODE_TERMINATED | FMU_ALSO_IN_ERROR)) return fmi2Error;
    if (nvr > 0) return (fmi2Status)fmu_fail(fmu, function, "not provided (maxOutputDerivativeOrder is 0)");
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    INSTANCE;
    return (fmi2Status)fmu_do_step(fmu, "fmi2DoStep", currentCommunicationPoint, communicationStepSize);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    INSTANCE;
    return (fmi2Status)fmu_fail(fmu, "fmi2CancelStep",
                                "no asynchronous step to cancel (fmi2DoStep never returns fmi2Pending)");
}

/* The step is always complete when fmi2DoStep returns: only the last successful time and the terminate
   flag carry information; the other status queries return fmi2Discard. */
static fmi2Status no_status(Fmu *fmu, const char *function, fmi2StatusKind s) {
    if (fmu->category_on[FMU_CATEGORY_WARNING]) {
        char text[1024];
        snprintf(text, sizeof text, "%s instance '%s': %s: status kind %d is not available (no asynchronous steps)",
                 FMU_MODEL_NAME, fmu->name, function, (int)s);
        fmu_send(fmu->logger, fmu->environment, fmu->name, FMU_DISCARD, fmu_category_names[FMU_CATEGORY_WARNING],
                 text);
    }
    return fmi2Discard;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    INSTANCE;
    (void)value;
    return no_status(fmu, "fmi2GetStatus", s);
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    INSTANCE;
    if (s != fmi2LastSuccessfulTime || value == NULL) return no_status(fmu, "fmi2GetRealStatus", s);
    *value = fmu->time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    INSTANCE;
    (void)value;
    return no_status(fmu, "fmi2GetIntegerStatus", s);
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    INSTANCE;
    if (s != fmi2Terminated || value == NULL) return no_status(fmu, "fmi2GetBooleanStatus", s);
    *value = fmi2False; /* the FMU never asks to stop: a failure is an fmi2Error of fmi2DoStep */
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    INSTANCE;
    (void)value;
    return no_status(fmu, "fmi2GetStringStatus", s);
}
