/* CIntegrator: x' = u under a held input, integrated exactly (x += h u), an FMI 2.0 co-simulation FMU in C
   for the master's retry tests. Its state can be saved and restored (canGetAndSetFMUstate="true").

   Parameters: x0 (initial state), discard_at and max_step: a step that would end after discard_at and
   is longer than max_step returns fmi2Discard *without* asking to terminate (fmi2GetBooleanStatus
   (fmi2Terminated) answers false), the FMI 2.0 way of saying "retry with a smaller step". */

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

enum { VR_X0, VR_DISCARD_AT, VR_MAX_STEP, VR_U, VR_X, N_REALS };

typedef struct {
    double r[N_REALS];
    double time, last_successful;
} State;

typedef struct {
    const fmi2CallbackFunctions *cb;
    char name[128];
    State s;
} Instance;

static void say(Instance *m, fmi2Status status, const char *text) {
    if (m->cb && m->cb->logger) m->cb->logger(m->cb->componentEnvironment, m->name, status, "logStatusError", "%s", text);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)c; (void)on; (void)n; (void)cats; return fmi2OK;
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)guid; (void)resources; (void)visible; (void)logging;
    if (type != fmi2CoSimulation) return NULL;
    Instance *m = calloc(1, sizeof(Instance));
    if (!m) return NULL;
    m->cb = cb;
    strncpy(m->name, name ? name : "", sizeof(m->name) - 1);
    m->s.r[VR_X0] = 1.0;
    m->s.r[VR_DISCARD_AT] = INFINITY;
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stop_defined, fmi2Real stop) {
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    Instance *m = c;
    m->s.time = m->s.last_successful = start;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Instance *m = c;
    m->s.r[VR_X] = m->s.r[VR_X0];
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Instance *m = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_REALS) { say(m, fmi2Error, "fmi2GetReal: no such variable"); return fmi2Error; }
        v[i] = m->s.r[vr[i]];
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Instance *m = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_REALS || vr[i] == VR_X) { say(m, fmi2Error, "fmi2SetReal: not settable"); return fmi2Error; }
        m->s.r[vr[i]] = v[i];
        if (vr[i] == VR_X0) m->s.r[VR_X] = v[i];
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior) {
    (void)no_set_prior;
    Instance *m = c;
    if (t + h > m->s.r[VR_DISCARD_AT] && h > m->s.r[VR_MAX_STEP]) {
        say(m, fmi2Discard, "step too long here: retry with a smaller one");
        return fmi2Discard;
    }
    m->s.r[VR_X] += h * m->s.r[VR_U];
    m->s.time = m->s.last_successful = t + h;
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    Instance *m = c;
    State *copy = *s ? (State *)*s : malloc(sizeof(State));
    if (!copy) return fmi2Error;
    *copy = m->s;
    *s = copy;
    return fmi2OK;
}
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    Instance *m = c;
    m->s = *(State *)s;
    return fmi2OK;
}
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)c;
    free(*s);
    *s = NULL;
    return fmi2OK;
}
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) {
    (void)c;
    if (k != fmi2Terminated) return fmi2Discard;
    *v = fmi2False;
    return fmi2OK;
}
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    Instance *m = c;
    if (k != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = m->s.last_successful;
    return fmi2OK;
}

/* Everything below is not supported by this FMU. */
#define UNSUPPORTED { (void)c; return fmi2Error; }
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) { (void)vr; (void)n; (void)v; UNSUPPORTED }
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) { (void)vr; (void)n; (void)v; UNSUPPORTED }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) { (void)vr; (void)n; (void)v; UNSUPPORTED }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) { (void)vr; (void)n; (void)v; UNSUPPORTED }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) { (void)vr; (void)n; (void)v; UNSUPPORTED }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) { (void)vr; (void)n; (void)v; UNSUPPORTED }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { (void)s; (void)n; UNSUPPORTED }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { (void)s; (void)b; (void)n; UNSUPPORTED }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) { (void)b; (void)n; (void)s; UNSUPPORTED }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) { (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; UNSUPPORTED }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) { (void)vr; (void)n; (void)o; (void)v; UNSUPPORTED }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) { (void)vr; (void)n; (void)o; (void)v; UNSUPPORTED }
fmi2Status fmi2CancelStep(fmi2Component c) UNSUPPORTED
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *s) { (void)k; (void)s; UNSUPPORTED }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) { (void)k; (void)v; UNSUPPORTED }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) { (void)k; (void)v; UNSUPPORTED }
