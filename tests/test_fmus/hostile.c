/* A hostile FMI 2.0 co-simulation FMU for the master's fault tests, in C (no Python inside).

   Output y = time; parameter `mode` decides what doStep does once the step would end after
   `trigger_time`: 0 nothing, 1 return fmi2Error, 2 return fmi2Fatal, 3 return fmi2Discard,
   4 never return (sleep forever), 5 make y NaN, 6 return Discard only for steps longer than
   `max_step`, 7 dereference NULL (a segfault), 8 abort(), 9 exit(1), 10 log a message of 64 KiB at
   every step (from the start, whatever trigger_time says). Mode 11 fails fmi2ExitInitializationMode the
   way a model inside a runtime layer does: the model logs its own one-line reason (naming the instance and
   the function), then the layer logs a longer wrapper text of its own, and the call returns fmi2Error. It
   declares canGetAndSetFMUstate="false", so a master cannot roll it back.

   The environment variable HOSTILE_HANG names an FMI function that never returns (it sleeps forever):
   fmi2Instantiate, fmi2SetupExperiment, fmi2ExitInitializationMode, fmi2GetReal (after initialization)
   or fmi2Terminate; set before the master loads the FMU, as those come before any parameter.

   HOSTILE_ACT says what fmi2Instantiate does to the process it runs in (issue 23): chdir:<folder>, stop
   (SIGSTOP to itself), ttou (SIGTTOU to itself, as a write to the terminal with `stty tostop` does), stdin
   (read one byte of standard input), fork (start a helper that keeps every descriptor and sleeps 30 s),
   closefds (close every descriptor, 0 to 4095). */


#include <math.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"

#define VR_MODE 0
#define VR_TRIGGER 1
#define VR_MAX_STEP 2
#define VR_Y 3

typedef struct {
    const fmi2CallbackFunctions *cb;
    char name[128];
    int mode, initialized;
    double trigger, max_step, time, y;
} Instance;

/* Sleep forever if HOSTILE_HANG names this function. */
static void maybe_hang(const char *function) {
    const char *hang = getenv("HOSTILE_HANG");
    if (hang && strcmp(hang, function) == 0) for (;;) sleep(1);
}

/* The logger is printf-like, but a host written with ctypes (fmpy) sees only the format string: pass the
   (percent-free) text as the format itself. */
static void say(Instance *m, fmi2Status status, const char *text) {
    if (m->cb && m->cb->logger) m->cb->logger(m->cb->componentEnvironment, m->name, status, "logStatusError", text);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[]) {
    (void)c; (void)on; (void)n; (void)cats; return fmi2OK;
}

static void maybe_act(void) {
    const char *act = getenv("HOSTILE_ACT");
    char byte;
    if (!act) return;
    if (strncmp(act, "chdir:", 6) == 0) (void)!chdir(act + 6);
    else if (strcmp(act, "stop") == 0) raise(SIGSTOP);
    else if (strcmp(act, "ttou") == 0) raise(SIGTTOU);
    else if (strcmp(act, "stdin") == 0) (void)!read(0, &byte, 1);
    else if (strcmp(act, "fork") == 0) { if (fork() == 0) { sleep(30); _exit(0); } }
    else if (strcmp(act, "closefds") == 0) { for (int fd = 0; fd < 4096; fd++) close(fd); }
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid, fmi2String resources,
                              const fmi2CallbackFunctions *cb, fmi2Boolean visible, fmi2Boolean logging) {
    (void)guid; (void)resources; (void)visible; (void)logging;
    maybe_hang("fmi2Instantiate");
    maybe_act();
    if (type != fmi2CoSimulation) return NULL;
    Instance *m = calloc(1, sizeof(Instance));
    if (!m) return NULL;
    m->cb = cb;
    strncpy(m->name, name ? name : "", sizeof(m->name) - 1);
    m->trigger = INFINITY;
    m->max_step = INFINITY;
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined, fmi2Real tol, fmi2Real start,
                               fmi2Boolean stop_defined, fmi2Real stop) {
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    Instance *m = c;
    maybe_hang("fmi2SetupExperiment");
    m->time = m->y = start;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    maybe_hang("fmi2ExitInitializationMode");
    Instance *m = c;
    if (m->mode == 11) {
        char text[256];
        snprintf(text, sizeof text, "Hostile instance '%s': fmi2ExitInitializationMode: parameter mode = 11 "
                 "must be < 11", m->name);
        say(m, fmi2Error, text);
        say(m, fmi2Error, "runtime: exception in model code:\n  model_exit_initialization() failed (see above)");
        return fmi2Error;
    }
    m->initialized = 1;
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; maybe_hang("fmi2Terminate"); return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]) {
    Instance *m = c;
    if (m->initialized) maybe_hang("fmi2GetReal");
    for (size_t i = 0; i < n; i++) {
        switch (vr[i]) {
        case VR_TRIGGER: v[i] = m->trigger; break;
        case VR_MAX_STEP: v[i] = m->max_step; break;
        case VR_Y: v[i] = m->y; break;
        default: say(m, fmi2Error, "fmi2GetReal: no such Real"); return fmi2Error;
        }
    }
    return fmi2OK;
}
fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]) {
    Instance *m = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] == VR_TRIGGER) m->trigger = v[i];
        else if (vr[i] == VR_MAX_STEP) m->max_step = v[i];
        else { say(m, fmi2Error, "fmi2SetReal: not settable"); return fmi2Error; }
    }
    return fmi2OK;
}
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]) {
    Instance *m = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_MODE) return fmi2Error;
        v[i] = m->mode;
    }
    return fmi2OK;
}
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]) {
    Instance *m = c;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_MODE) return fmi2Error;
        m->mode = v[i];
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set_prior) {
    (void)no_set_prior;
    Instance *m = c;
    if (m->mode == 10) {
        static char big[65536];
        memset(big, 'x', sizeof big - 1);
        say(m, fmi2OK, big);
    }
    if (t + h > m->trigger) {
        switch (m->mode) {
        case 1: say(m, fmi2Error, "deliberate fmi2Error in doStep"); return fmi2Error;
        case 2: say(m, fmi2Fatal, "deliberate fmi2Fatal in doStep"); return fmi2Fatal;
        case 3: say(m, fmi2Discard, "deliberate fmi2Discard in doStep"); return fmi2Discard;
        case 4: for (;;) sleep(1); /* a doStep that never returns */
        case 5: m->time = t + h; m->y = NAN; return fmi2OK;
        case 6:
            if (h > m->max_step) { say(m, fmi2Discard, "step too long here"); return fmi2Discard; }
            break;
        case 7: { volatile int *p = NULL; *p = 1; break; } /* a segfault */
        case 8: abort();
        case 9: exit(1);
        default: break;
        }
    }
    m->time = t + h;
    m->y = m->time;
    return fmi2OK;
}

/* Everything below is not supported by this FMU. */
#define UNSUPPORTED { (void)c; return fmi2Error; }
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]) { (void)vr; (void)n; (void)v; UNSUPPORTED }
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]) { (void)vr; (void)n; (void)v; UNSUPPORTED }
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]) { (void)vr; (void)n; (void)v; UNSUPPORTED }
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]) { (void)vr; (void)n; (void)v; UNSUPPORTED }
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; UNSUPPORTED }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)s; UNSUPPORTED }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)s; UNSUPPORTED }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) { (void)s; (void)n; UNSUPPORTED }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) { (void)s; (void)b; (void)n; UNSUPPORTED }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) { (void)b; (void)n; (void)s; UNSUPPORTED }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[]) { (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; UNSUPPORTED }
fmi2Status fmi2EnterEventMode(fmi2Component c) UNSUPPORTED
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *e) { (void)e; UNSUPPORTED }
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) UNSUPPORTED
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean a, fmi2Boolean *b, fmi2Boolean *d) { (void)a; (void)b; (void)d; UNSUPPORTED }
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t) { (void)t; UNSUPPORTED }
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n) { (void)x; (void)n; UNSUPPORTED }
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real d[], size_t n) { (void)d; (void)n; UNSUPPORTED }
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real e[], size_t n) { (void)e; (void)n; UNSUPPORTED }
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n) { (void)x; (void)n; UNSUPPORTED }
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n) { (void)x; (void)n; UNSUPPORTED }
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) { (void)vr; (void)n; (void)o; (void)v; UNSUPPORTED }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) { (void)vr; (void)n; (void)o; (void)v; UNSUPPORTED }
fmi2Status fmi2CancelStep(fmi2Component c) UNSUPPORTED
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *s) { (void)k; (void)s; UNSUPPORTED }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) { (void)k; (void)v; UNSUPPORTED }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v) { (void)k; (void)v; UNSUPPORTED }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v) { (void)k; (void)v; UNSUPPORTED }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v) { (void)k; (void)v; UNSUPPORTED }
