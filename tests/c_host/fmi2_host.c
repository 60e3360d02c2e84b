/*
 * A minimal FMI 2.0 co-simulation host in plain C, with no Python in the process: it loads an unzipped
 * FMU the way C and C++ masters do (dlopen RTLD_NOW | RTLD_LOCAL, no LD_PRELOAD), for the tests of the
 * Python FMUs' own FMI library (tests/test_fmu_library.py).
 *
 *     gcc -std=c99 -Wall -Wextra -Werror -I<fmpy>/c-code fmi2_host.c -o fmi2_host -ldl
 *     ./fmi2_host <unzipped FMU folder> <modelIdentifier> <GUID> <steps> <step size> <vr>...
 *
 * Two instances, "a" and "b", run side by side for <steps> steps from t = 0. Instance a saves its FMU
 * state half way, serializes and deserializes it, and replays the second half from the copy: the
 * replay must end on the same values. Then a getReal of an unknown value reference must fail with a
 * logged error and leave the instance freeable. Prints "<instance> <t> <values of the vrs>" for a and b
 * at the end (%.17g), and exits non-zero if a check failed.
 */

#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define MAX_VRS 64

static int errors_logged = 0;
static int failures = 0;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s %d %s] ", name, (int)status, category ? category : "");
    vfprintf(stderr, message, args);
    fprintf(stderr, "\n");
    va_end(args);
    if (status >= fmi2Error) errors_logged++;
}

#define CHECK(cond)                                                                \
    do {                                                                           \
        if (!(cond)) {                                                             \
            fprintf(stderr, "fmi2_host: %s:%d: %s\n", __FILE__, __LINE__, #cond);  \
            failures++;                                                            \
        }                                                                          \
    } while (0)

static void *lib;

static void *symbol(const char *name) {
    void *f = dlsym(lib, name);
    if (f == NULL) {
        fprintf(stderr, "fmi2_host: missing symbol %s\n", name);
        exit(2);
    }
    return f;
}

int main(int argc, char **argv) {
    if (argc < 7) {
        fprintf(stderr, "usage: fmi2_host <unzipped FMU folder> <modelIdentifier> <GUID> <steps> <h> <vr>...\n");
        return 2;
    }
    const char *dir = argv[1], *id = argv[2], *guid = argv[3];
    int steps = atoi(argv[4]);
    double h = atof(argv[5]);
    size_t nvr = (size_t)(argc - 6);
    if (nvr > MAX_VRS) return 2;
    fmi2ValueReference vr[MAX_VRS];
    for (size_t i = 0; i < nvr; i++) vr[i] = (fmi2ValueReference)strtoul(argv[6 + i], NULL, 10);

    char path[4096], uri[4096];
    snprintf(path, sizeof path, "%s/binaries/linux64/%s.so", dir, id);
    snprintf(uri, sizeof uri, "file://%s/resources", dir);
    lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "fmi2_host: %s\n", dlerror());
        return 2;
    }
    fmi2InstantiateTYPE *instantiate = (fmi2InstantiateTYPE *)symbol("fmi2Instantiate");
    fmi2FreeInstanceTYPE *free_instance = (fmi2FreeInstanceTYPE *)symbol("fmi2FreeInstance");
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)symbol("fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter = (fmi2EnterInitializationModeTYPE *)symbol("fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *leave = (fmi2ExitInitializationModeTYPE *)symbol("fmi2ExitInitializationMode");
    fmi2DoStepTYPE *do_step = (fmi2DoStepTYPE *)symbol("fmi2DoStep");
    fmi2GetRealTYPE *get_real = (fmi2GetRealTYPE *)symbol("fmi2GetReal");
    fmi2TerminateTYPE *terminate = (fmi2TerminateTYPE *)symbol("fmi2Terminate");
    fmi2GetFMUstateTYPE *get_state = (fmi2GetFMUstateTYPE *)symbol("fmi2GetFMUstate");
    fmi2SetFMUstateTYPE *set_state = (fmi2SetFMUstateTYPE *)symbol("fmi2SetFMUstate");
    fmi2FreeFMUstateTYPE *free_state = (fmi2FreeFMUstateTYPE *)symbol("fmi2FreeFMUstate");
    fmi2SerializedFMUstateSizeTYPE *state_size = (fmi2SerializedFMUstateSizeTYPE *)symbol("fmi2SerializedFMUstateSize");
    fmi2SerializeFMUstateTYPE *serialize = (fmi2SerializeFMUstateTYPE *)symbol("fmi2SerializeFMUstate");
    fmi2DeSerializeFMUstateTYPE *deserialize = (fmi2DeSerializeFMUstateTYPE *)symbol("fmi2DeSerializeFMUstate");
    fmi2GetRealStatusTYPE *real_status = (fmi2GetRealStatusTYPE *)symbol("fmi2GetRealStatus");

    fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    const char *names[2] = {"a", "b"};
    fmi2Component c[2];
    for (int k = 0; k < 2; k++) {
        c[k] = instantiate(names[k], fmi2CoSimulation, guid, uri, &callbacks, fmi2False, fmi2False);
        if (c[k] == NULL) {
            fprintf(stderr, "fmi2_host: fmi2Instantiate(%s) failed\n", names[k]);
            return 1;
        }
        CHECK(setup(c[k], fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK);
        CHECK(enter(c[k]) == fmi2OK);
        CHECK(leave(c[k]) == fmi2OK);
    }

    double end[2][MAX_VRS], replay[MAX_VRS];
    fmi2FMUstate saved = NULL, copy = NULL;
    int half = steps / 2;
    for (int n = 0; n < steps; n++) {
        if (n == half) CHECK(get_state(c[0], &saved) == fmi2OK);
        for (int k = 0; k < 2; k++) CHECK(do_step(c[k], n * h, h, fmi2True) == fmi2OK);
    }
    for (int k = 0; k < 2; k++) CHECK(get_real(c[k], vr, nvr, end[k]) == fmi2OK);

    size_t size = 0;
    CHECK(state_size(c[0], saved, &size) == fmi2OK && size > 0);
    fmi2Byte *bytes = malloc(size);
    CHECK(bytes != NULL && serialize(c[0], saved, bytes, size) == fmi2OK);
    CHECK(deserialize(c[0], bytes, size, &copy) == fmi2OK && copy != NULL);
    free(bytes);
    CHECK(free_state(c[0], &saved) == fmi2OK && saved == NULL);
    CHECK(set_state(c[0], copy) == fmi2OK);
    for (int n = half; n < steps; n++) CHECK(do_step(c[0], n * h, h, fmi2True) == fmi2OK);
    CHECK(get_real(c[0], vr, nvr, replay) == fmi2OK);
    for (size_t i = 0; i < nvr; i++) CHECK(replay[i] == end[0][i]);
    CHECK(free_state(c[0], &copy) == fmi2OK);

    double t = -1.0;
    CHECK(real_status(c[0], fmi2LastSuccessfulTime, &t) == fmi2OK && t == (steps - 1) * h + h);

    /* An unknown value reference: an error, logged, and the instance can still be freed. */
    fmi2ValueReference unknown = 1000000;
    double ignored;
    int before = errors_logged;
    CHECK(get_real(c[1], &unknown, 1, &ignored) == fmi2Error);
    CHECK(errors_logged > before);

    for (int k = 0; k < 2; k++) {
        printf("%s %.17g", names[k], steps * h);
        for (size_t i = 0; i < nvr; i++) printf(" %.17g", end[k][i]);
        printf("\n");
        CHECK(terminate(c[k]) == fmi2OK);
        free_instance(c[k]);
    }
    dlclose(lib);
    if (failures) fprintf(stderr, "fmi2_host: %d check(s) failed\n", failures);
    return failures ? 1 : 0;
}
