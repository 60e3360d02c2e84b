/*
 * The FMI 3.0 co-simulation API of the C twins: every function of fmi3Functions.h, each a thin mapping onto
 * the engine of fmu_layer.c that the FMI 2.0 API (fmi2_layer.c) shares, so that both FMUs of a block run
 * the same code and give the same numbers. An FMU is compiled with one of the two.
 *
 * What FMI 3.0 adds is refused where the FMU does not declare it (modelDescription.xml): no event mode
 * (hasEventMode="false": fmi3InstantiateCoSimulation with eventModeUsed fails), no intermediate update (a
 * non-empty list of required intermediate variables fails), no early return (earlyReturnAllowed is accepted,
 * as the standard makes it a permission, and fmi3DoStep never returns early), no clocks, no configuration
 * mode, no derivatives, no model exchange or scheduled execution. Float64 carries the Python twin's Real,
 * Int32 its Integer; every variable is a scalar (nValues must equal nValueReferences). Errors are fmi3Error,
 * never fmi3Fatal, and the instance then accepts what the engine's error state allows.
 */

#include <stdio.h>
#include <string.h>

#include "fmi3Functions.h"
#include "fmu_layer.h"

const FmuApiNames fmu_api_names = {
    "fmi3Reset", "fmi3SetFMUState", "fmi3FreeInstance", "fmi3EnterInitializationMode", "fmi3Terminate",
    {"Float64", "Int32", "Boolean", "String"},
};

void fmu_send(FmuHostLogger logger, void *environment, const char *instance, FmuStatus status,
              const char *category, const char *text) {
    (void)instance; /* fmi3LogMessageCallback has no instance argument: the text names it */
    if (logger != NULL) ((fmi3LogMessageCallback)logger)(environment, (fmi3Status)status, category, text);
}

#define INSTANCE                    \
    Fmu *fmu = instance;            \
    if (fmu == NULL) return fmi3Error

/* For an array function: the FMU's variables are scalars, one value per reference. */
static fmi3Status scalars(Fmu *fmu, const char *function, size_t nvr, size_t nValues) {
    if (nValues == nvr) return fmi3OK;
    return (fmi3Status)fmu_fail(fmu, function, "%zu values for %zu value references (every variable of %s is a "
                                "scalar)", nValues, nvr, FMU_MODEL_NAME);
}

static fmi3Status not_provided(fmi3Instance instance, const char *function, const char *why) {
    INSTANCE;
    return (fmi3Status)fmu_fail(fmu, function, "not provided (%s)", why);
}

/* --------------------------------------------------------------------------- common functions */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    INSTANCE;
    return (fmi3Status)fmu_set_debug_logging(fmu, "fmi3SetDebugLogging", loggingOn, nCategories, categories);
}

static void refuse_instance(fmi3LogMessageCallback logMessage, fmi3InstanceEnvironment environment,
                            const char *function, const char *name, const char *error, const char *token) {
    char text[1024];
    snprintf(text, sizeof text, "%s instance '%s': %s: %s (instantiation token given %s, built %s)", FMU_MODEL_NAME,
             name, function, error, token ? token : "(null)", FMU_GUID);
    fmu_send((FmuHostLogger)logMessage, environment, name, FMU_ERROR, fmu_category_names[FMU_CATEGORY_ERROR], text);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resourcePath, (void)visible, (void)requiredIntermediateVariables, (void)intermediateUpdate;
    const char *function = "fmi3InstantiateCoSimulation";
    const char *name = instanceName != NULL ? instanceName : "";
    const char *error = NULL;
    if (name[0] == '\0') error = "the instance name is empty";
    else if (instantiationToken == NULL || strcmp(instantiationToken, FMU_GUID) != 0)
        error = "instantiation token mismatch: the modelDescription.xml is not the one this binary was built with";
    else if (eventModeUsed) error = "event mode is not supported (hasEventMode=\"false\"): eventModeUsed must be false";
    else if (nRequiredIntermediateVariables > 0)
        error = "intermediate update is not supported (providesIntermediateUpdate=\"false\"): no intermediate "
                "variables can be required";
    Fmu *fmu = error ? NULL : fmu_new(name, (FmuHostLogger)logMessage, instanceEnvironment, loggingOn);
    if (error == NULL && fmu == NULL) error = "out of memory";
    if (error != NULL) {
        refuse_instance(logMessage, instanceEnvironment, function, name, error, instantiationToken);
        return NULL;
    }
    if (earlyReturnAllowed) fmu_trace(fmu, "earlyReturnAllowed: fmi3DoStep never returns early (it completes each step)");
    return fmu;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)resourcePath, (void)visible, (void)loggingOn;
    refuse_instance(logMessage, instanceEnvironment, "fmi3InstantiateModelExchange",
                    instanceName ? instanceName : "", "this FMU supports co-simulation only", instantiationToken);
    return NULL;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                               fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)resourcePath, (void)visible, (void)loggingOn, (void)clockUpdate, (void)lockPreemption,
        (void)unlockPreemption;
    refuse_instance(logMessage, instanceEnvironment, "fmi3InstantiateScheduledExecution",
                    instanceName ? instanceName : "", "this FMU supports co-simulation only", instantiationToken);
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) {
    if (instance != NULL) fmu_free(instance);
}

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    (void)toleranceDefined, (void)tolerance, (void)stopTimeDefined, (void)stopTime;
    INSTANCE;
    const char *function = "fmi3EnterInitializationMode";
    if (fmu_set_start_time(fmu, function, startTime) != FMU_OK) return fmi3Error;
    return (fmi3Status)fmu_enter_initialization(fmu, function);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    INSTANCE;
    return (fmi3Status)fmu_exit_initialization(fmu, "fmi3ExitInitializationMode");
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    return not_provided(instance, "fmi3EnterEventMode", "hasEventMode=\"false\"");
}

fmi3Status fmi3Terminate(fmi3Instance instance) {
    INSTANCE;
    return (fmi3Status)fmu_terminate(fmu, "fmi3Terminate");
}

fmi3Status fmi3Reset(fmi3Instance instance) {
    INSTANCE;
    return (fmi3Status)fmu_reset(fmu);
}

/* ------------------------------------------------------------------------------ get and set */

/* The independent variable time that FMI 3.0 requires: the value reference after the table's variables. */
#define TIME_VR ((fmi3ValueReference)FMU_N_VARIABLES)

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Float64 values[],
                          size_t nValues) {
    INSTANCE;
    const char *function = "fmi3GetFloat64";
    if (scalars(fmu, function, nvr, nValues) != fmi3OK) return fmi3Error;
    int has_time = 0;
    for (size_t i = 0; vr != NULL && i < nvr; i++) has_time |= vr[i] == TIME_VR;
    if (!has_time) {
        if (fmu_check_get(fmu, function, vr, nvr, values, FMU_REAL) != FMU_OK) return fmi3Error;
        for (size_t i = 0; i < nvr; i++) values[i] = fmu->v.real[vr[i]];
        return fmi3OK;
    }
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] == TIME_VR) {
            if (!fmu_allowed(fmu, function, FMU_ANY_MODE | FMU_ALSO_IN_ERROR)) return fmi3Error;
            values[i] = fmu->time;
        } else {
            if (fmu_check_get(fmu, function, &vr[i], 1, &values[i], FMU_REAL) != FMU_OK) return fmi3Error;
            values[i] = fmu->v.real[vr[i]];
        }
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Int32 values[],
                        size_t nValues) {
    INSTANCE;
    const char *function = "fmi3GetInt32";
    if (scalars(fmu, function, nvr, nValues) != fmi3OK) return fmi3Error;
    if (fmu_check_get(fmu, function, vr, nvr, values, FMU_INTEGER) != FMU_OK) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) values[i] = fmu->v.integer[vr[i]];
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Boolean values[],
                          size_t nValues) {
    INSTANCE;
    const char *function = "fmi3GetBoolean";
    if (scalars(fmu, function, nvr, nValues) != fmi3OK) return fmi3Error;
    if (fmu_check_get(fmu, function, vr, nvr, values, FMU_BOOLEAN) != FMU_OK) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) values[i] = fmu->v.integer[vr[i]] != 0;
    return fmi3OK;
}

fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3String values[],
                         size_t nValues) {
    INSTANCE;
    const char *function = "fmi3GetString";
    if (scalars(fmu, function, nvr, nValues) != fmi3OK) return fmi3Error;
    if (fmu_check_get(fmu, function, vr, nvr, values, FMU_STRING) != FMU_OK) return fmi3Error;
    /* The pointers stay valid until the variable is set again or the instance is reset or freed. */
    for (size_t i = 0; i < nvr; i++) values[i] = fmu->v.string[fmu_variables[vr[i]].slot];
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
    INSTANCE;
    const char *function = "fmi3SetFloat64";
    if (scalars(fmu, function, nvr, nValues) != fmi3OK) return fmi3Error;
    if (fmu_check_set(fmu, function, vr, nvr, values, FMU_REAL) != FMU_OK) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) fmu->v.real[vr[i]] = values[i];
    fmu_changed(fmu, vr, nvr);
    return fmi3OK;
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Int32 values[],
                        size_t nValues) {
    INSTANCE;
    const char *function = "fmi3SetInt32";
    if (scalars(fmu, function, nvr, nValues) != fmi3OK) return fmi3Error;
    if (fmu_check_set(fmu, function, vr, nvr, values, FMU_INTEGER) != FMU_OK) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) fmu->v.integer[vr[i]] = values[i];
    fmu_changed(fmu, vr, nvr);
    return fmi3OK;
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Boolean values[], size_t nValues) {
    INSTANCE;
    const char *function = "fmi3SetBoolean";
    if (scalars(fmu, function, nvr, nValues) != fmi3OK) return fmi3Error;
    if (fmu_check_set(fmu, function, vr, nvr, values, FMU_BOOLEAN) != FMU_OK) return fmi3Error;
    for (size_t i = 0; i < nvr; i++) fmu->v.integer[vr[i]] = values[i] ? 1 : 0;
    fmu_changed(fmu, vr, nvr);
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3String values[],
                         size_t nValues) {
    INSTANCE;
    const char *function = "fmi3SetString";
    if (scalars(fmu, function, nvr, nValues) != fmi3OK) return fmi3Error;
    return (fmi3Status)fmu_set_strings(fmu, function, vr, nvr, values);
}

/* The types the FMU has no variable of: an empty call is fine, any value reference is an error naming it. */
static fmi3Status no_variable_of(fmi3Instance instance, const char *function, const char *type,
                                 const fmi3ValueReference vr[], size_t nvr) {
    INSTANCE;
    int modes = strncmp(function, "fmi3Get", 7) == 0 ? FMU_ANY_MODE | FMU_ALSO_IN_ERROR : FMU_ANY_MODE;
    if (!fmu_allowed(fmu, function, modes)) return fmi3Error;
    if (nvr == 0) return fmi3OK;
    unsigned first = vr ? (unsigned)vr[0] : 0u;
    return (fmi3Status)fmu_fail(fmu, function, "value reference %u (%s) is not a%s %s variable (%s has none)", first,
                                vr ? fmu_variable_name(vr[0]) : "?", (type[0] == 'I' || type[0] == 'U') ? "n" : "",
                                type, FMU_MODEL_NAME);
}

#define NO_VARIABLES_OF(T, ctype)                                                                                  \
    fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, ctype values[],       \
                          size_t nValues) {                                                                        \
        (void)values, (void)nValues;                                                                               \
        return no_variable_of(instance, "fmi3Get" #T, #T, vr, nvr);                                                \
    }                                                                                                              \
    fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const ctype values[], \
                          size_t nValues) {                                                                        \
        (void)values, (void)nValues;                                                                               \
        return no_variable_of(instance, "fmi3Set" #T, #T, vr, nvr);                                                \
    }

NO_VARIABLES_OF(Float32, fmi3Float32)
NO_VARIABLES_OF(Int8, fmi3Int8)
NO_VARIABLES_OF(UInt8, fmi3UInt8)
NO_VARIABLES_OF(Int16, fmi3Int16)
NO_VARIABLES_OF(UInt16, fmi3UInt16)
NO_VARIABLES_OF(UInt32, fmi3UInt32)
NO_VARIABLES_OF(Int64, fmi3Int64)
NO_VARIABLES_OF(UInt64, fmi3UInt64)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, size_t valueSizes[],
                         fmi3Binary values[], size_t nValues) {
    (void)valueSizes, (void)values, (void)nValues;
    return no_variable_of(instance, "fmi3GetBinary", "Binary", vr, nvr);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const size_t valueSizes[],
                         const fmi3Binary values[], size_t nValues) {
    (void)valueSizes, (void)values, (void)nValues;
    return no_variable_of(instance, "fmi3SetBinary", "Binary", vr, nvr);
}

fmi3Status fmi3GetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, fmi3Clock values[]) {
    (void)values;
    return no_variable_of(instance, "fmi3GetClock", "Clock", vr, nvr);
}

fmi3Status fmi3SetClock(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr, const fmi3Clock values[]) {
    (void)values;
    return no_variable_of(instance, "fmi3SetClock", "Clock", vr, nvr);
}

/* ------------------------------------------------------------------ dependencies, derivatives */

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    (void)valueReference, (void)nDependencies;
    return not_provided(instance, "fmi3GetNumberOfVariableDependencies",
                        "the dependencies are in modelDescription.xml, ModelStructure");
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    (void)dependent, (void)elementIndicesOfDependent, (void)independents, (void)elementIndicesOfIndependents,
        (void)dependencyKinds, (void)nDependencies;
    return not_provided(instance, "fmi3GetVariableDependencies",
                        "the dependencies are in modelDescription.xml, ModelStructure");
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity,
        (void)nSensitivity;
    return not_provided(instance, "fmi3GetDirectionalDerivative", "providesDirectionalDerivatives=\"false\"");
}

fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed, (void)sensitivity,
        (void)nSensitivity;
    return not_provided(instance, "fmi3GetAdjointDerivative", "providesAdjointDerivatives=\"false\"");
}

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                    const fmi3Int32 orders[], fmi3Float64 values[], size_t nValues) {
    (void)vr, (void)orders, (void)values, (void)nValues;
    INSTANCE;
    const char *function = "fmi3GetOutputDerivatives";
    if (!fmu_allowed(fmu, function, FMU_MODE_STEP | FMU_MODE_TERMINATED | FMU_ALSO_IN_ERROR)) return fmi3Error;
    if (nvr > 0) return (fmi3Status)fmu_fail(fmu, function, "not provided (maxOutputDerivativeOrder is 0)");
    return fmi3OK;
}

/* --------------------------------------------------------------------------------- FMU state */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    INSTANCE;
    return (fmi3Status)fmu_get_state(fmu, "fmi3GetFMUState", FMUState);
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    INSTANCE;
    return (fmi3Status)fmu_set_state(fmu, "fmi3SetFMUState", FMUState);
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    INSTANCE;
    return (fmi3Status)fmu_free_state(fmu, "fmi3FreeFMUState", FMUState);
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    INSTANCE;
    return (fmi3Status)fmu_serialized_size(fmu, "fmi3SerializedFMUStateSize", FMUState, size);
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    INSTANCE;
    return (fmi3Status)fmu_serialize(fmu, "fmi3SerializeFMUState", FMUState, serializedState, size);
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    INSTANCE;
    return (fmi3Status)fmu_deserialize(fmu, "fmi3DeserializeFMUState", serializedState, size, FMUState);
}

/* ------------------------------------------------------------- configuration mode and clocks */

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    return not_provided(instance, "fmi3EnterConfigurationMode", "the FMU has no structural parameters");
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    return not_provided(instance, "fmi3ExitConfigurationMode", "the FMU has no structural parameters");
}

#define NO_CLOCKS "the FMU has no clocks"

fmi3Status fmi3GetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                  fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]) {
    (void)vr, (void)nvr, (void)intervals, (void)qualifiers;
    return not_provided(instance, "fmi3GetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                   fmi3UInt64 counters[], fmi3UInt64 resolutions[],
                                   fmi3IntervalQualifier qualifiers[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions, (void)qualifiers;
    return not_provided(instance, "fmi3GetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3GetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                               fmi3Float64 shifts[]) {
    (void)vr, (void)nvr, (void)shifts;
    return not_provided(instance, "fmi3GetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3GetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                fmi3UInt64 counters[], fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    return not_provided(instance, "fmi3GetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                  const fmi3Float64 intervals[]) {
    (void)vr, (void)nvr, (void)intervals;
    return not_provided(instance, "fmi3SetIntervalDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetIntervalFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                   const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    return not_provided(instance, "fmi3SetIntervalFraction", NO_CLOCKS);
}

fmi3Status fmi3SetShiftDecimal(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                               const fmi3Float64 shifts[]) {
    (void)vr, (void)nvr, (void)shifts;
    return not_provided(instance, "fmi3SetShiftDecimal", NO_CLOCKS);
}

fmi3Status fmi3SetShiftFraction(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                                const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]) {
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    return not_provided(instance, "fmi3SetShiftFraction", NO_CLOCKS);
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    return not_provided(instance, "fmi3EvaluateDiscreteStates", "providesEvaluateDiscreteStates=\"false\"");
}

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    (void)discreteStatesNeedUpdate, (void)terminateSimulation, (void)nominalsOfContinuousStatesChanged,
        (void)valuesOfContinuousStatesChanged, (void)nextEventTimeDefined, (void)nextEventTime;
    return not_provided(instance, "fmi3UpdateDiscreteStates", "hasEventMode=\"false\"");
}

/* ------------------------------------------------------------- model exchange: not supported */

#define NO_MODEL_EXCHANGE "a co-simulation FMU; model exchange functions are not supported"

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    return not_provided(instance, "fmi3EnterContinuousTimeMode", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    return not_provided(instance, "fmi3CompletedIntegratorStep", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) {
    (void)time;
    return not_provided(instance, "fmi3SetTime", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    (void)continuousStates, (void)nContinuousStates;
    return not_provided(instance, "fmi3SetContinuousStates", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    (void)derivatives, (void)nContinuousStates;
    return not_provided(instance, "fmi3GetContinuousStateDerivatives", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    (void)eventIndicators, (void)nEventIndicators;
    return not_provided(instance, "fmi3GetEventIndicators", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates) {
    (void)continuousStates, (void)nContinuousStates;
    return not_provided(instance, "fmi3GetContinuousStates", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    (void)nominals, (void)nContinuousStates;
    return not_provided(instance, "fmi3GetNominalsOfContinuousStates", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    (void)nEventIndicators;
    return not_provided(instance, "fmi3GetNumberOfEventIndicators", NO_MODEL_EXCHANGE);
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    (void)nContinuousStates;
    return not_provided(instance, "fmi3GetNumberOfContinuousStates", NO_MODEL_EXCHANGE);
}

/* ------------------------------------------------------------------------------ co-simulation */

fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    return not_provided(instance, "fmi3EnterStepMode",
                        "no event mode: fmi3ExitInitializationMode enters step mode (hasEventMode=\"false\")");
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime) {
    (void)noSetFMUStatePriorToCurrentPoint;
    INSTANCE;
    const char *function = "fmi3DoStep";
    if (eventHandlingNeeded == NULL || terminateSimulation == NULL || earlyReturn == NULL || lastSuccessfulTime == NULL)
        return (fmi3Status)fmu_fail(fmu, function, "NULL eventHandlingNeeded, terminateSimulation, earlyReturn or "
                                    "lastSuccessfulTime");
    FmuStatus status = fmu_do_step(fmu, function, currentCommunicationPoint, communicationStepSize);
    /* Never an event, never a request to stop (a failure is an fmi3Error), never an early return. */
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = fmu->time;
    return (fmi3Status)status;
}

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    (void)clockReference, (void)activationTime;
    return not_provided(instance, "fmi3ActivateModelPartition", "scheduled execution is not supported");
}
