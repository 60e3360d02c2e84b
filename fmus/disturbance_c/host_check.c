/*
 * A minimal FMI 2.0 host in plain C for DisturbanceC.fmu, with no Python in the process: run it under
 * valgrind to check the FMU for memory errors and leaks (tests/test_disturbance_c_fmu.py does).
 *
 *     gcc -std=c99 -Wall -Wextra -Werror -I<fmpy>/c-code host_check.c -o host_check -ldl
 *     valgrind --leak-check=full --error-exitcode=99 ./host_check <unzipped FMU folder> <GUID>
 *
 * It runs a default and a noisy instance side by side (1000 steps of 0.01 s), saves, serializes and
 * restores FMU state, provokes a bad parameter, a skipped communication point and a model-exchange call,
 * resets and frees everything. It prints "tau_d <instance> <t> <six values>" at the end of each run
 * (for the caller to compare against the Python model) and exits non-zero if a check fails.
 */

#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

static int errors_logged = 0;
static int failures = 0;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s %d %s] ", name, (int)status, category);
    vfprintf(stderr, message, args);
    fprintf(stderr, "\n");
    va_end(args);
    if (status == fmi2Error) errors_logged++;
}

#define CHECK(cond)                                                            \
    do {                                                                       \
        if (!(cond)) {                                                         \
            fprintf(stderr, "host_check: %s:%d: %s\n", __FILE__, __LINE__, #cond); \
            failures++;                                                        \
        }                                                                      \
    } while (0)

typedef struct {
    fmi2InstantiateTYPE *instantiate;
    fmi2FreeInstanceTYPE *free_instance;
    fmi2SetupExperimentTYPE *setup;
    fmi2EnterInitializationModeTYPE *enter_init;
    fmi2ExitInitializationModeTYPE *exit_init;
    fmi2TerminateTYPE *terminate;
    fmi2ResetTYPE *reset;
    fmi2GetRealTYPE *get_real;
    fmi2SetRealTYPE *set_real;
    fmi2SetIntegerTYPE *set_integer;
    fmi2DoStepTYPE *do_step;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *serialized_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
    fmi2SetTimeTYPE *set_time;
} Api;

static void *symbol(void *lib, const char *name) {
    void *f = dlsym(lib, name);
    if (f == NULL) {
        fprintf(stderr, "host_check: missing symbol %s\n", name);
        exit(2);
    }
    return f;
}

static const fmi2ValueReference OUT[6] = {33, 34, 35, 36, 37, 38};
enum { VR_NOISE_RMS_U = 4, VR_NOISE_RMS_R = 29, VR_NOISE_BANDWIDTH = 30, VR_NOISE_COMPONENTS = 31, VR_SEED = 32 };

static fmi2Component start(const Api *api, const fmi2CallbackFunctions *cb, const char *guid, const char *name,
                           int noisy) {
    fmi2Component c = api->instantiate(name, fmi2CoSimulation, guid, "", cb, fmi2False, fmi2True);
    CHECK(c != NULL);
    CHECK(api->setup(c, fmi2False, 0.0, 0.0, fmi2True, 10.0) == fmi2OK);
    if (noisy) {
        const fmi2ValueReference vr[3] = {VR_NOISE_RMS_U, VR_NOISE_RMS_R, VR_NOISE_BANDWIDTH};
        const fmi2Real value[3] = {2.0, 0.5, 2.0};
        const fmi2ValueReference ivr[2] = {VR_NOISE_COMPONENTS, VR_SEED};
        const fmi2Integer ivalue[2] = {64, -5};
        CHECK(api->set_real(c, vr, 3, value) == fmi2OK);
        CHECK(api->set_integer(c, ivr, 2, ivalue) == fmi2OK);
    }
    CHECK(api->enter_init(c) == fmi2OK);
    CHECK(api->exit_init(c) == fmi2OK);
    return c;
}

static void print_outputs(const Api *api, fmi2Component c, const char *name, double t) {
    double y[6];
    CHECK(api->get_real(c, OUT, 6, y) == fmi2OK);
    printf("tau_d %s %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", name, t, y[0], y[1], y[2], y[3], y[4], y[5]);
}

int main(int argc, char **argv) {
    if (argc != 3) {
        fprintf(stderr, "usage: host_check <unzipped FMU folder> <GUID>\n");
        return 2;
    }
    char path[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/DisturbanceC.so", argv[1]);
    const char *guid = argv[2];
    void *lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "host_check: %s\n", dlerror());
        return 2;
    }
    Api api;
    *(void **)&api.instantiate = symbol(lib, "fmi2Instantiate");
    *(void **)&api.free_instance = symbol(lib, "fmi2FreeInstance");
    *(void **)&api.setup = symbol(lib, "fmi2SetupExperiment");
    *(void **)&api.enter_init = symbol(lib, "fmi2EnterInitializationMode");
    *(void **)&api.exit_init = symbol(lib, "fmi2ExitInitializationMode");
    *(void **)&api.terminate = symbol(lib, "fmi2Terminate");
    *(void **)&api.reset = symbol(lib, "fmi2Reset");
    *(void **)&api.get_real = symbol(lib, "fmi2GetReal");
    *(void **)&api.set_real = symbol(lib, "fmi2SetReal");
    *(void **)&api.set_integer = symbol(lib, "fmi2SetInteger");
    *(void **)&api.do_step = symbol(lib, "fmi2DoStep");
    *(void **)&api.get_state = symbol(lib, "fmi2GetFMUstate");
    *(void **)&api.set_state = symbol(lib, "fmi2SetFMUstate");
    *(void **)&api.free_state = symbol(lib, "fmi2FreeFMUstate");
    *(void **)&api.serialized_size = symbol(lib, "fmi2SerializedFMUstateSize");
    *(void **)&api.serialize = symbol(lib, "fmi2SerializeFMUstate");
    *(void **)&api.deserialize = symbol(lib, "fmi2DeSerializeFMUstate");
    *(void **)&api.set_time = symbol(lib, "fmi2SetTime");

    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    const double h = 0.01;
    const int n = 1000;

    /* Two instances side by side; a state of the noisy one saved half way, serialized and restored. */
    fmi2Component a = start(&api, &cb, guid, "a", 0);
    fmi2Component b = start(&api, &cb, guid, "b", 1);
    fmi2FMUstate half = NULL;
    double at_end[6], again[6];
    for (int k = 0; k < n; k++) {
        CHECK(api.do_step(a, k * h, h, fmi2True) == fmi2OK);
        CHECK(api.do_step(b, k * h, h, fmi2True) == fmi2OK);
        if (k + 1 == n / 2) CHECK(api.get_state(b, &half) == fmi2OK);
    }
    print_outputs(&api, a, "a", n * h);
    print_outputs(&api, b, "b", n * h);
    CHECK(api.get_real(b, OUT, 6, at_end) == fmi2OK);

    size_t size = 0;
    CHECK(api.serialized_size(b, half, &size) == fmi2OK);
    fmi2Byte *bytes = malloc(size);
    CHECK(bytes != NULL && api.serialize(b, half, bytes, size) == fmi2OK);
    fmi2FMUstate copy = NULL;
    CHECK(api.deserialize(b, bytes, size, &copy) == fmi2OK);
    free(bytes);
    CHECK(api.set_state(b, copy) == fmi2OK);
    for (int k = n / 2; k < n; k++) CHECK(api.do_step(b, k * h, h, fmi2True) == fmi2OK);
    CHECK(api.get_real(b, OUT, 6, again) == fmi2OK);
    CHECK(memcmp(at_end, again, sizeof at_end) == 0);
    CHECK(api.get_state(b, &half) == fmi2OK); /* update an existing state in place */
    CHECK(api.free_state(b, &half) == fmi2OK && half == NULL);
    CHECK(api.free_state(b, &copy) == fmi2OK && copy == NULL);
    CHECK(api.terminate(a) == fmi2OK);
    api.free_instance(a);

    /* Errors: each returns fmi2Error, is logged, and leaves a freeable instance. */
    int logged = errors_logged;
    fmi2Component c = api.instantiate("c", fmi2CoSimulation, guid, "", &cb, fmi2False, fmi2False);
    const fmi2ValueReference ncomp = VR_NOISE_COMPONENTS;
    const fmi2Integer zero = 0;
    CHECK(api.set_integer(c, &ncomp, 1, &zero) == fmi2OK);
    CHECK(api.enter_init(c) == fmi2OK);
    CHECK(api.exit_init(c) == fmi2Error);
    CHECK(api.do_step(c, 0.0, h, fmi2True) == fmi2Error); /* still in the error state */
    CHECK(api.reset(c) == fmi2OK);
    CHECK(api.enter_init(c) == fmi2OK && api.exit_init(c) == fmi2OK);
    CHECK(api.do_step(c, 0.0, h, fmi2True) == fmi2OK);
    CHECK(api.do_step(c, 3 * h, h, fmi2True) == fmi2Error); /* skipped communication point */
    api.free_instance(c);
    fmi2Component d = api.instantiate("d", fmi2CoSimulation, "{wrong}", "", &cb, fmi2False, fmi2False);
    CHECK(d == NULL);
    d = start(&api, &cb, guid, "d", 1);
    CHECK(api.set_time(d, 1.0) == fmi2Error); /* model exchange only */
    api.free_instance(d);
    CHECK(errors_logged - logged == 5);

    /* Instance b is unaffected by all of the above. */
    CHECK(api.do_step(b, n * h, h, fmi2True) == fmi2OK);
    print_outputs(&api, b, "b", (n + 1) * h);
    api.free_instance(b);

    dlclose(lib);
    if (failures) fprintf(stderr, "host_check: %d check(s) failed\n", failures);
    return failures ? 1 : 0;
}
