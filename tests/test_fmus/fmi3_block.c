/* Fmi3Block: an FMI 3.0 co-simulation FMU in C for the master's FMI 3.0 tests (tests/fmi3_block.py builds
   it against the FMI 3.0 headers fmpy ships, and writes its modelDescription.xml).

   x' = u under a held input, integrated exactly (x += h u) from x0; y = k x (no feedthrough);
   i_out = i_in + 1, b_out = !b_in, s_out = s_in followed by "!" (feedthrough of the other three types);
   steps counts the completed steps. Its state can be saved and restored (canGetAndSetFMUState).

   discard_at, max_step: a step ending after discard_at and longer than max_step returns fmi3Discard without
   asking to terminate (retry with a smaller step). terminate_at: the step that reaches it asks to end the
   simulation (terminateSimulation): ending exactly there it returns fmi3OK with lastSuccessfulTime = t + h;
   ending past it, fmi3Discard with lastSuccessfulTime = terminate_at (it stops there).
   fmi3EnterInitializationMode logs its toleranceDefined and tolerance (status OK). */

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

enum { VR_TIME, VR_X0, VR_K, VR_TERMINATE_AT, VR_DISCARD_AT, VR_MAX_STEP, VR_U, VR_X, VR_Y, N_FLOATS };
enum { VR_I_IN = 9, VR_I_OUT = 10, VR_B_IN = 11, VR_B_OUT = 12, VR_S_IN = 13, VR_S_OUT = 14, VR_STEPS = 15 };
#define TEXT 64

typedef struct {
    double f[N_FLOATS];
    int32_t i_in, steps;
    bool b_in;
    char s_in[TEXT], s_out[TEXT + 1];
} State;

typedef struct {
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    char name[128];
    State s;
} Instance;

static void say(Instance *m, fmi3Status status, const char *text) {
    if (m->log) m->log(m->env, status, "logStatusError", text);
}

static void update(Instance *m) {
    m->s.f[VR_Y] = m->s.f[VR_K] * m->s.f[VR_X];
    snprintf(m->s.s_out, sizeof m->s.s_out, "%s!", m->s.s_in);
}

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean on, size_t n, const fmi3String cats[]) {
    (void)c; (void)on; (void)n; (void)cats; return fmi3OK;
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String name, fmi3String token, fmi3String resources,
                                         fmi3Boolean visible, fmi3Boolean logging, fmi3Boolean event_mode,
                                         fmi3Boolean early_return, const fmi3ValueReference required[],
                                         size_t n_required, fmi3InstanceEnvironment env,
                                         fmi3LogMessageCallback log, fmi3IntermediateUpdateCallback update_cb) {
    (void)token; (void)resources; (void)visible; (void)logging; (void)required; (void)n_required;
    (void)update_cb;
    if (event_mode || early_return) return NULL; /* neither is supported */
    Instance *m = calloc(1, sizeof(Instance));
    if (!m) return NULL;
    m->env = env;
    m->log = log;
    strncpy(m->name, name ? name : "", sizeof(m->name) - 1);
    m->s.f[VR_X0] = 1.0;
    m->s.f[VR_K] = -1.0;
    m->s.f[VR_TERMINATE_AT] = INFINITY;
    m->s.f[VR_DISCARD_AT] = INFINITY;
    update(m);
    return m;
}

void fmi3FreeInstance(fmi3Instance c) { free(c); }

fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean tol_defined, fmi3Float64 tol, fmi3Float64 start,
                                       fmi3Boolean stop_defined, fmi3Float64 stop) {
    (void)stop_defined; (void)stop;
    Instance *m = c;
    char text[128];
    snprintf(text, sizeof text, "fmi3EnterInitializationMode(toleranceDefined = %d, tolerance = %.17g)",
             (int)tol_defined, tol);
    if (m->log) m->log(m->env, fmi3OK, "logEvents", text);
    m->s.f[VR_TIME] = start;
    m->s.f[VR_X] = m->s.f[VR_X0];
    update(m);
    return fmi3OK;
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance c) { update(c); return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance c) { (void)c; return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance c) { (void)c; return fmi3Error; }

fmi3Status fmi3GetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Float64 v[], size_t nv) {
    Instance *m = c;
    if (n != nv) { say(m, fmi3Error, "fmi3GetFloat64: one value per scalar"); return fmi3Error; }
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_FLOATS) { say(m, fmi3Error, "fmi3GetFloat64: no such variable"); return fmi3Error; }
        v[i] = m->s.f[vr[i]];
    }
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3Float64 v[],
                          size_t nv) {
    Instance *m = c;
    if (n != nv) { say(m, fmi3Error, "fmi3SetFloat64: one value per scalar"); return fmi3Error; }
    for (size_t i = 0; i < n; i++) {
        if (vr[i] >= N_FLOATS || vr[i] == VR_TIME || vr[i] == VR_X || vr[i] == VR_Y) {
            say(m, fmi3Error, "fmi3SetFloat64: not settable");
            return fmi3Error;
        }
        m->s.f[vr[i]] = v[i];
    }
    update(m);
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Int32 v[], size_t nv) {
    Instance *m = c;
    if (n != nv) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == VR_I_IN) v[i] = m->s.i_in;
        else if (vr[i] == VR_I_OUT) v[i] = m->s.i_in + 1;
        else if (vr[i] == VR_STEPS) v[i] = m->s.steps;
        else { say(m, fmi3Error, "fmi3GetInt32: no such variable"); return fmi3Error; }
    }
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3Boolean v[], size_t nv) {
    Instance *m = c;
    if (n != nv) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == VR_B_IN) v[i] = m->s.b_in;
        else if (vr[i] == VR_B_OUT) v[i] = !m->s.b_in;
        else { say(m, fmi3Error, "fmi3GetBoolean: no such variable"); return fmi3Error; }
    }
    return fmi3OK;
}

/* The one settable scalar of a type: its own input. */
#define SETTER(TYPE, VR, FIELD)                                                                                \
    fmi3Status fmi3Set##TYPE(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3##TYPE v[],     \
                             size_t nv) {                                                                      \
        Instance *m = c;                                                                                       \
        if (n != nv) return fmi3Error;                                                                         \
        for (size_t i = 0; i < n; i++) {                                                                       \
            if (vr[i] != VR) { say(m, fmi3Error, "fmi3Set" #TYPE ": not settable"); return fmi3Error; }        \
            m->s.FIELD = v[i];                                                                                 \
        }                                                                                                      \
        return fmi3OK;                                                                                         \
    }
SETTER(Int32, VR_I_IN, i_in)
SETTER(Boolean, VR_B_IN, b_in)

fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3String v[], size_t nv) {
    Instance *m = c;
    if (n != nv) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == VR_S_IN) v[i] = m->s.s_in;
        else if (vr[i] == VR_S_OUT) v[i] = m->s.s_out;
        else { say(m, fmi3Error, "fmi3GetString: no such variable"); return fmi3Error; }
    }
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3String v[], size_t nv) {
    Instance *m = c;
    if (n != nv) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_S_IN || !v[i] || strlen(v[i]) >= TEXT) {
            say(m, fmi3Error, "fmi3SetString: not settable, or too long");
            return fmi3Error;
        }
        strcpy(m->s.s_in, v[i]);
    }
    update(m);
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_set_prior,
                      fmi3Boolean *event_needed, fmi3Boolean *terminate, fmi3Boolean *early,
                      fmi3Float64 *last_successful) {
    (void)no_set_prior;
    Instance *m = c;
    double end = t + h, stop = m->s.f[VR_TERMINATE_AT];
    *event_needed = fmi3False;
    *early = fmi3False;
    *terminate = fmi3False;
    if (end > m->s.f[VR_DISCARD_AT] && h > m->s.f[VR_MAX_STEP]) {
        say(m, fmi3Discard, "step too long here: retry with a smaller one");
        *last_successful = t;
        return fmi3Discard;
    }
    if (end > stop + 1e-12) { /* it stops inside the step */
        m->s.f[VR_X] += (stop - t) * m->s.f[VR_U];
        update(m);
        m->s.f[VR_TIME] = stop;
        *terminate = fmi3True;
        *last_successful = stop;
        say(m, fmi3Discard, "terminate_at reached inside the step");
        return fmi3Discard;
    }
    m->s.f[VR_X] += h * m->s.f[VR_U];
    update(m);
    m->s.f[VR_TIME] = end;
    m->s.steps += 1;
    *last_successful = end;
    if (end >= stop - 1e-12) *terminate = fmi3True; /* it stops at the step's end */
    return fmi3OK;
}

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *s) {
    Instance *m = c;
    State *copy = *s ? (State *)*s : malloc(sizeof(State));
    if (!copy) return fmi3Error;
    *copy = m->s;
    *s = copy;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState s) {
    Instance *m = c;
    m->s = *(State *)s;
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *s) {
    (void)c;
    free(*s);
    *s = NULL;
    return fmi3OK;
}
