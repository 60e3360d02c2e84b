/* Probe: a configurable FMI 2.0 co-simulation FMU in C for the master's FMI semantics tests.

   tests/probe.py holds the table of variables; it writes modelDescription.xml and the header probe_config.h
   (value references, start values, build variant), then compiles this file. Value references are per type
   (Enumeration shares the Integer ones); in each type the parameters come first, then the inputs, then the
   outputs. Every variable has a slot in its type's array, indexed by value reference; setting a parameter
   or an input also writes the output that copies it, so a get is a plain read.

   Variables: parameters r_start, i_start, b_start, s_start, mode (Enumeration Mode, items 1..3), p,
   terminate_at, bad_status and extra[1..N_EXTRA]; inputs r_in, i_in, b_in, s_in; outputs r_out, i_out,
   b_out, s_out (= the inputs, direct feedthrough), count (doSteps done, the one that reaches terminate_at
   included), flag (count is odd), label
   ("step <count>"), time_out (the FMU's time), p_out, mode_out, r/i/b/s_param_out (the *_start
   parameters) and extra_out[k] (= extra[k]).

   doStep(t, h):
   - t must be the FMU's time (to 1e-9 relative), h > 0, and the FMU in step mode; else fmi2Error.
   - If the step reaches terminate_at (t + h >= terminate_at, or equal to 1e-9 relative), the FMU asks to
     stop the way the Reference FMU Stair does when its counter reaches 10: it advances to terminate_at
     (count, flag, label and time_out as at that time), returns fmi2Discard, and then answers
     fmi2GetBooleanStatus(fmi2Terminated) = true and fmi2GetRealStatus(fmi2LastSuccessfulTime) =
     terminate_at. Stair (FMI 2.0 CS, fixed solver step 0.2 s, counter 10 at t = 9 s; measured with fmpy
     0.3.32) does exactly this: the steps 8.8 + 0.2 and 8.5 + 0.5 return Discard with last successful time
     9.0, and so do 8.4 + 0.7 and 8 + 2, whose last successful time 9.0 lies inside the step; fmpy's
     simulate_fmu then records t = 9 and stops. Unlike Stair, which accepts more doSteps after that, the
     probe is then in the "step failed" state: doStep returns fmi2Error; fmi2Terminate, the getters,
     fmi2Reset and fmi2SetFMUstate (which restores the state machine's state too) are allowed.
   - Otherwise the step completes; if bad_status is nonzero it returns that raw integer as its status
     (e.g. -1 or 7, outside the FMI enumeration), else fmi2OK.

   Build variants (probe_config.h): RESETS_PARAMETERS_IN_SETUP (fmi2SetupExperiment resets every parameter
   to its start value, as the 20-sim KnuckleBoomCrane FMU does), IGNORES_SET_OF_P (fmi2SetReal on p
   returns fmi2OK but stores nothing), CAN_GET_SET_STATE (fmi2Get/Set/FreeFMUstate, a deep copy, work;
   serialization never does).

   Logging: fmi2SetupExperiment logs its toleranceDefined and tolerance (with loggingOn). Every message goes to the host's logger as a printf format with its arguments (a host that does
   not format varargs shows the bare format). Errors, warnings and the request to stop are always logged;
   fmi2OK messages ("instantiated ...") only with loggingOn. The FMI state machine is checked loosely: a
   call in a wrong state returns fmi2Error with a message (as in the Reference FMUs, the getters work from
   initialization mode on; parameters are fixed: settable until fmi2ExitInitializationMode). */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "probe_config.h"

enum { REAL, INTEGER, BOOLEAN, STRING };
static const char *const TYPE_NAME[] = {"Real", "Integer", "Boolean", "String"};
static const fmi2ValueReference FIRST_INPUT[] = {REAL_FIRST_INPUT, INTEGER_FIRST_INPUT, BOOLEAN_FIRST_INPUT,
                                                 STRING_FIRST_INPUT};
static const fmi2ValueReference FIRST_OUTPUT[] = {REAL_FIRST_OUTPUT, INTEGER_FIRST_OUTPUT, BOOLEAN_FIRST_OUTPUT,
                                                  STRING_FIRST_OUTPUT};
static const fmi2ValueReference COUNT[] = {N_REAL, N_INTEGER, N_BOOLEAN, N_STRING};

enum { INSTANTIATED = 1, INIT_MODE = 2, STEP_COMPLETE = 4, STEP_FAILED = 8, TERMINATED = 16 };
#define ANY_STATE (INSTANTIATED | INIT_MODE | STEP_COMPLETE | STEP_FAILED | TERMINATED)
#define GET_STATES (INIT_MODE | STEP_COMPLETE | STEP_FAILED | TERMINATED)

/* Everything fmi2GetFMUstate saves. */
typedef struct {
    int state;
    fmi2Boolean stop_requested;
    fmi2Real r[N_REAL];
    fmi2Integer i[N_INTEGER];
    fmi2Boolean b[N_BOOLEAN];
    char *s[N_STRING];
} Data;

typedef struct {
    fmi2CallbackFunctions cb;
    char *name;
    fmi2Boolean logging_on;
    Data d;
} Instance;

#define LOG(m, status, category, ...)                                                                      \
    do {                                                                                                   \
        if ((m)->cb.logger && ((status) != fmi2OK || (m)->logging_on))                                    \
            (m)->cb.logger((m)->cb.componentEnvironment, (m)->name, (status), (category), __VA_ARGS__);    \
    } while (0)
#define ERROR(m, ...) LOG(m, fmi2Error, "logStatusError", __VA_ARGS__)
#define NOW(m) ((m)->d.r[VR_TIME_OUT])

static char *copy_string(const char *text) {
    if (!text) text = "";
    char *copy = malloc(strlen(text) + 1);
    if (copy) strcpy(copy, text);
    return copy;
}

/* a and b equal to 1e-9 relative to a (a finite, b may be infinite). */
static int close_to(double a, double b) { return fabs(a - b) <= 1e-9 * fmax(1.0, fabs(a)); }

static const char *state_name(int state) {
    switch (state) {
    case INSTANTIATED: return "instantiated";
    case INIT_MODE: return "initialization mode";
    case STEP_COMPLETE: return "step complete";
    case STEP_FAILED: return "step failed";
    default: return "terminated";
    }
}

static int allowed(Instance *m, int states, const char *function) {
    if (!m) return 0;
    if (m->d.state & states) return 1;
    ERROR(m, "%s is not allowed in state \"%s\" (t = %g)", function, state_name(m->d.state), NOW(m));
    return 0;
}

static int exists(Instance *m, int type, fmi2ValueReference vr, const char *function) {
    if (vr < COUNT[type]) return 1;
    ERROR(m, "%s: there is no %s variable with value reference %u (t = %g)", function, TYPE_NAME[type], vr, NOW(m));
    return 0;
}

/* Parameters are fixed: settable before initialization ends; inputs always; outputs never. */
static int settable(Instance *m, int type, fmi2ValueReference vr, const char *function) {
    if (!allowed(m, INSTANTIATED | INIT_MODE | STEP_COMPLETE, function) || !exists(m, type, vr, function)) return 0;
    if (vr >= FIRST_OUTPUT[type]) {
        ERROR(m, "%s: value reference %u is an output, it cannot be set (t = %g)", function, vr, NOW(m));
        return 0;
    }
    if (vr < FIRST_INPUT[type] && m->d.state == STEP_COMPLETE) {
        ERROR(m, "%s: the parameter with value reference %u is fixed, it cannot be set after initialization (t = %g)",
              function, vr, NOW(m));
        return 0;
    }
    return 1;
}

/* The store_* functions write a slot and the output that copies it. */
static void store_real(Instance *m, fmi2ValueReference vr, fmi2Real v) {
    m->d.r[vr] = v;
    if (vr == VR_R_IN) m->d.r[VR_R_OUT] = v;
    else if (vr == VR_P) m->d.r[VR_P_OUT] = v;
    else if (vr == VR_R_START) m->d.r[VR_R_PARAM_OUT] = v;
    else if (vr >= VR_EXTRA && vr < VR_EXTRA + N_EXTRA) m->d.r[vr - VR_EXTRA + VR_EXTRA_OUT] = v;
}

static void store_integer(Instance *m, fmi2ValueReference vr, fmi2Integer v) {
    m->d.i[vr] = v;
    if (vr == VR_I_IN) m->d.i[VR_I_OUT] = v;
    else if (vr == VR_MODE) m->d.i[VR_MODE_OUT] = v;
    else if (vr == VR_I_START) m->d.i[VR_I_PARAM_OUT] = v;
}

static void store_boolean(Instance *m, fmi2ValueReference vr, fmi2Boolean v) {
    m->d.b[vr] = v != fmi2False;
    if (vr == VR_B_IN) m->d.b[VR_B_OUT] = m->d.b[vr];
    else if (vr == VR_B_START) m->d.b[VR_B_PARAM_OUT] = m->d.b[vr];
}

static int store_string_slot(Instance *m, fmi2ValueReference vr, const char *v) {
    char *copy = copy_string(v);
    if (!copy) return 0;
    free(m->d.s[vr]);
    m->d.s[vr] = copy;
    return 1;
}

static int store_string(Instance *m, fmi2ValueReference vr, const char *v) {
    if (vr == VR_S_IN && !store_string_slot(m, VR_S_OUT, v)) return 0;
    if (vr == VR_S_START && !store_string_slot(m, VR_S_PARAM_OUT, v)) return 0;
    return store_string_slot(m, vr, v);
}

/* The step outputs at time t after `count` steps. */
static int advance(Instance *m, fmi2Real t, fmi2Integer count) {
    char label[32];
    snprintf(label, sizeof label, "step %d", (int)count);
    m->d.r[VR_TIME_OUT] = t;
    m->d.i[VR_COUNT] = count;
    m->d.b[VR_FLAG] = count % 2 != 0;
    return store_string(m, VR_LABEL, label);
}

static int start_parameters(Instance *m) {
    store_real(m, VR_R_START, START_R_START);
    store_real(m, VR_P, START_P);
    store_real(m, VR_TERMINATE_AT, START_TERMINATE_AT);
    for (int k = 0; k < N_EXTRA; k++) store_real(m, VR_EXTRA + k, 0.5 * (k + 1));
    store_integer(m, VR_I_START, START_I_START);
    store_integer(m, VR_MODE, START_MODE);
    store_integer(m, VR_BAD_STATUS, START_BAD_STATUS);
    store_boolean(m, VR_B_START, START_B_START);
    return store_string(m, VR_S_START, START_S_START);
}

static int start_all(Instance *m) {
    m->d.state = INSTANTIATED;
    m->d.stop_requested = fmi2False;
    store_real(m, VR_R_IN, START_R_IN);
    store_integer(m, VR_I_IN, START_I_IN);
    store_boolean(m, VR_B_IN, START_B_IN);
    return store_string(m, VR_S_IN, START_S_IN) && start_parameters(m) && advance(m, 0.0, 0);
}

static void free_strings(Data *d) {
    for (int k = 0; k < N_STRING; k++) {
        free(d->s[k]);
        d->s[k] = NULL;
    }
}

/* A deep copy of src into dest (dest's strings are not freed). */
static int copy_data(Data *dest, const Data *src) {
    *dest = *src;
    for (int k = 0; k < N_STRING; k++) dest->s[k] = NULL;
    for (int k = 0; k < N_STRING; k++)
        if (!(dest->s[k] = copy_string(src->s[k]))) return 0;
    return 1;
}

static fmi2Status out_of_memory(Instance *m, const char *function) {
    ERROR(m, "%s: out of memory", function);
    return fmi2Error;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String categories[]) {
    (void)n; (void)categories;
    Instance *m = c;
    if (!allowed(m, ANY_STATE, "fmi2SetDebugLogging")) return fmi2Error;
    m->logging_on = on;
    return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging_on) {
    (void)resources; (void)visible;
    if (!cb) return NULL;
    Instance *m = calloc(1, sizeof(Instance));
    if (!m) return NULL;
    m->cb = *cb;
    m->logging_on = logging_on;
    m->name = copy_string(name);
    int ok = 0;
    if (type != fmi2CoSimulation) ERROR(m, "fmi2Instantiate: %s: this FMU supports co-simulation only", name);
    else if (!guid || strcmp(guid, GUID) != 0)
        ERROR(m, "fmi2Instantiate: the GUID %s is not this build's %s", guid ? guid : "(null)", GUID);
    else if (!m->name || !start_all(m)) ERROR(m, "fmi2Instantiate: out of memory");
    else ok = 1;
    if (!ok) {
        fmi2FreeInstance(m);
        return NULL;
    }
    LOG(m, fmi2OK, "logEvents", "instantiated %s (%d variables)", name, N_VARIABLES);
    return m;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *m = c;
    if (!m) return;
    free_strings(&m->d);
    free(m->name);
    free(m);
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolerance_defined, fmi2Real tolerance,
                               fmi2Real start, fmi2Boolean stop_defined, fmi2Real stop) {
    (void)stop_defined; (void)stop;
    Instance *m = c;
    if (!allowed(m, INSTANTIATED, "fmi2SetupExperiment")) return fmi2Error;
    LOG(m, fmi2OK, "logEvents", "fmi2SetupExperiment(toleranceDefined = %d, tolerance = %.17g)", (int)tolerance_defined,
        tolerance);
    if (RESETS_PARAMETERS_IN_SETUP && !start_parameters(m)) return out_of_memory(m, "fmi2SetupExperiment");
    m->d.r[VR_TIME_OUT] = start;
    return fmi2OK;
}

static fmi2Status transition(fmi2Component c, int from, int to, const char *function) {
    Instance *m = c;
    if (!allowed(m, from, function)) return fmi2Error;
    m->d.state = to;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    return transition(c, INSTANTIATED, INIT_MODE, "fmi2EnterInitializationMode");
}
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    return transition(c, INIT_MODE, STEP_COMPLETE, "fmi2ExitInitializationMode");
}
fmi2Status fmi2Terminate(fmi2Component c) {
    return transition(c, STEP_COMPLETE | STEP_FAILED, TERMINATED, "fmi2Terminate");
}

fmi2Status fmi2Reset(fmi2Component c) {
    Instance *m = c;
    if (!allowed(m, ANY_STATE, "fmi2Reset")) return fmi2Error;
    return start_all(m) ? fmi2OK : out_of_memory(m, "fmi2Reset");
}

#define GETTER(Function, Type, TYPE, slot)                                                                 \
    fmi2Status Function(fmi2Component c, const fmi2ValueReference vr[], size_t n, Type v[]) {              \
        Instance *m = c;                                                                                   \
        if (!allowed(m, GET_STATES, #Function)) return fmi2Error;                                          \
        for (size_t k = 0; k < n; k++) {                                                                   \
            if (!exists(m, TYPE, vr[k], #Function)) return fmi2Error;                                      \
            v[k] = m->d.slot[vr[k]];                                                                       \
        }                                                                                                  \
        return fmi2OK;                                                                                     \
    }
GETTER(fmi2GetReal, fmi2Real, REAL, r)
GETTER(fmi2GetInteger, fmi2Integer, INTEGER, i)
GETTER(fmi2GetBoolean, fmi2Boolean, BOOLEAN, b)
GETTER(fmi2GetString, fmi2String, STRING, s)

/* One value of fmi2Set<Type>, its variable checked by settable(). */
static fmi2Status set_real(Instance *m, fmi2ValueReference vr, fmi2Real v) {
    if (!(IGNORES_SET_OF_P && vr == VR_P)) store_real(m, vr, v);  /* the variant drops p silently */
    return fmi2OK;
}

static fmi2Status set_integer(Instance *m, fmi2ValueReference vr, fmi2Integer v) {
    if (vr == VR_MODE && (v < 1 || v > 3)) {
        ERROR(m, "fmi2SetInteger: mode = %d is not an item of Mode (1, 2, 3) (t = %g)", (int)v, NOW(m));
        return fmi2Error;
    }
    store_integer(m, vr, v);
    return fmi2OK;
}

static fmi2Status set_boolean(Instance *m, fmi2ValueReference vr, fmi2Boolean v) {
    store_boolean(m, vr, v);
    return fmi2OK;
}

static fmi2Status set_string(Instance *m, fmi2ValueReference vr, fmi2String v) {
    return store_string(m, vr, v) ? fmi2OK : out_of_memory(m, "fmi2SetString");
}

#define SETTER(Function, Type, TYPE, set)                                                                  \
    fmi2Status Function(fmi2Component c, const fmi2ValueReference vr[], size_t n, const Type v[]) {        \
        Instance *m = c;                                                                                   \
        for (size_t k = 0; k < n; k++)                                                                     \
            if (!settable(m, TYPE, vr[k], #Function) || set(m, vr[k], v[k]) != fmi2OK) return fmi2Error;   \
        return fmi2OK;                                                                                     \
    }
SETTER(fmi2SetReal, fmi2Real, REAL, set_real)
SETTER(fmi2SetInteger, fmi2Integer, INTEGER, set_integer)
SETTER(fmi2SetBoolean, fmi2Boolean, BOOLEAN, set_boolean)
SETTER(fmi2SetString, fmi2String, STRING, set_string)

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior) {
    (void)no_set_prior;
    Instance *m = c;
    if (!allowed(m, STEP_COMPLETE, "fmi2DoStep")) return fmi2Error;
    if (!close_to(t, NOW(m))) {
        ERROR(m, "fmi2DoStep: the communication point %.17g is not the FMU's time %.17g", t, NOW(m));
        return fmi2Error;
    }
    if (!(h > 0)) {
        ERROR(m, "fmi2DoStep: the step size %g at t = %g is not positive", h, t);
        return fmi2Error;
    }
    const fmi2Real terminate_at = m->d.r[VR_TERMINATE_AT];
    const int stop = t + h > terminate_at || close_to(t + h, terminate_at);
    const fmi2Real end = !stop ? t + h : terminate_at > t ? terminate_at : t;
    if (!advance(m, end, m->d.i[VR_COUNT] + 1)) return out_of_memory(m, "fmi2DoStep");
    if (stop) {
        m->d.stop_requested = fmi2True;
        m->d.state = STEP_FAILED;
        LOG(m, fmi2Discard, "logStatusDiscard", "asks to stop at t = %g (terminate_at = %g, step from %g by %g)",
            end, terminate_at, t, h);
        return fmi2Discard;
    }
    const fmi2Integer bad_status = m->d.i[VR_BAD_STATUS];
    if (bad_status != 0) {
        LOG(m, fmi2Warning, "logStatusWarning", "fmi2DoStep returns the status %d at t = %g (bad_status)",
            (int)bad_status, end);
        return (fmi2Status)bad_status;
    }
    return fmi2OK;
}

static fmi2Status not_available(fmi2Component c, fmi2StatusKind kind, const char *function) {
    Instance *m = c;
    if (!allowed(m, STEP_COMPLETE | STEP_FAILED | TERMINATED, function)) return fmi2Error;
    ERROR(m, "%s: status kind %d is not available (t = %g)", function, (int)kind, NOW(m));
    return fmi2Discard;
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Real *v) {
    Instance *m = c;
    if (kind != fmi2LastSuccessfulTime) return not_available(c, kind, "fmi2GetRealStatus");
    if (!allowed(m, STEP_COMPLETE | STEP_FAILED | TERMINATED, "fmi2GetRealStatus")) return fmi2Error;
    *v = NOW(m);
    return fmi2OK;
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Boolean *v) {
    Instance *m = c;
    if (kind != fmi2Terminated) return not_available(c, kind, "fmi2GetBooleanStatus");
    if (!allowed(m, STEP_COMPLETE | STEP_FAILED | TERMINATED, "fmi2GetBooleanStatus")) return fmi2Error;
    *v = m->d.stop_requested;
    return fmi2OK;
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Status *v) {
    (void)v;
    return not_available(c, kind, "fmi2GetStatus");
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind kind, fmi2Integer *v) {
    (void)v;
    return not_available(c, kind, "fmi2GetIntegerStatus");
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind kind, fmi2String *v) {
    (void)v;
    return not_available(c, kind, "fmi2GetStringStatus");
}

static int state_allowed(Instance *m, const char *function) {
    if (!allowed(m, ANY_STATE, function)) return 0;
    if (CAN_GET_SET_STATE) return 1;
    ERROR(m, "%s: this build declares canGetAndSetFMUstate=\"false\"", function);
    return 0;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Instance *m = c;
    if (!state_allowed(m, "fmi2GetFMUstate")) return fmi2Error;
    Data *saved = *state ? *state : calloc(1, sizeof(Data));
    if (!saved) return out_of_memory(m, "fmi2GetFMUstate");
    free_strings(saved);
    *state = saved;
    if (!copy_data(saved, &m->d)) return out_of_memory(m, "fmi2GetFMUstate");
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Instance *m = c;
    if (!state_allowed(m, "fmi2SetFMUstate")) return fmi2Error;
    if (!state) {
        ERROR(m, "fmi2SetFMUstate: the state is NULL (t = %g)", NOW(m));
        return fmi2Error;
    }
    free_strings(&m->d);
    if (!copy_data(&m->d, state)) return out_of_memory(m, "fmi2SetFMUstate");
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Instance *m = c;
    if (!state_allowed(m, "fmi2FreeFMUstate")) return fmi2Error;
    if (*state) {
        free_strings(*state);
        free(*state);
        *state = NULL;
    }
    return fmi2OK;
}

/* Everything below is not supported (serialization, model exchange, derivatives, asynchronous steps). */
static fmi2Status unsupported(fmi2Component c, const char *function) {
    Instance *m = c;
    if (m) ERROR(m, "%s is not supported by this FMU", function);
    return fmi2Error;
}
#define UNSUPPORTED(F, ...) fmi2Status F(fmi2Component c, __VA_ARGS__)
#define NOT_SUPPORTED return unsupported(c, __func__);
UNSUPPORTED(fmi2SerializedFMUstateSize, fmi2FMUstate s, size_t *n) { (void)s; (void)n; NOT_SUPPORTED }
UNSUPPORTED(fmi2SerializeFMUstate, fmi2FMUstate s, fmi2Byte b[], size_t n) { (void)s; (void)b; (void)n; NOT_SUPPORTED }
UNSUPPORTED(fmi2DeSerializeFMUstate, const fmi2Byte b[], size_t n, fmi2FMUstate *s) { (void)b; (void)n; (void)s; NOT_SUPPORTED }
UNSUPPORTED(fmi2GetDirectionalDerivative, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[],
            size_t nz, const fmi2Real dv[], fmi2Real dz[]) { (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; NOT_SUPPORTED }
UNSUPPORTED(fmi2SetRealInputDerivatives, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[],
            const fmi2Real v[]) { (void)vr; (void)n; (void)o; (void)v; NOT_SUPPORTED }
UNSUPPORTED(fmi2GetRealOutputDerivatives, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[],
            fmi2Real v[]) { (void)vr; (void)n; (void)o; (void)v; NOT_SUPPORTED }
UNSUPPORTED(fmi2NewDiscreteStates, fmi2EventInfo *e) { (void)e; NOT_SUPPORTED }
UNSUPPORTED(fmi2CompletedIntegratorStep, fmi2Boolean a, fmi2Boolean *b, fmi2Boolean *d) { (void)a; (void)b; (void)d; NOT_SUPPORTED }
UNSUPPORTED(fmi2SetTime, fmi2Real t) { (void)t; NOT_SUPPORTED }
UNSUPPORTED(fmi2SetContinuousStates, const fmi2Real x[], size_t n) { (void)x; (void)n; NOT_SUPPORTED }
UNSUPPORTED(fmi2GetDerivatives, fmi2Real d[], size_t n) { (void)d; (void)n; NOT_SUPPORTED }
UNSUPPORTED(fmi2GetEventIndicators, fmi2Real e[], size_t n) { (void)e; (void)n; NOT_SUPPORTED }
UNSUPPORTED(fmi2GetContinuousStates, fmi2Real x[], size_t n) { (void)x; (void)n; NOT_SUPPORTED }
UNSUPPORTED(fmi2GetNominalsOfContinuousStates, fmi2Real x[], size_t n) { (void)x; (void)n; NOT_SUPPORTED }
fmi2Status fmi2EnterEventMode(fmi2Component c) { NOT_SUPPORTED }
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { NOT_SUPPORTED }
fmi2Status fmi2CancelStep(fmi2Component c) { NOT_SUPPORTED }
