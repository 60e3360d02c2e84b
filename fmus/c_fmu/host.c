/*
 * A small FMI 2.0 co-simulation host in plain C, with no Python in the process: it loads the C twins (or
 * any FMI 2.0 co-simulation FMU for linux64 or win64), wires them, runs them and prints what it recorded, so
 * that a test can compare the numbers with the Python FMUs' and run the whole thing under valgrind, or as a
 * Windows program under Wine (dlopen/dlsym on Linux, LoadLibrary/GetProcAddress on Windows).
 *
 *     gcc -std=c99 -Wall -Wextra -Werror -I<fmpy>/c-code fmus/c_fmu/host.c -o host -ldl
 *     valgrind --leak-check=full --error-exitcode=99 ./host plan.txt
 *     x86_64-w64-mingw32-gcc -std=c99 -O2 -static -I<fmpy>/c-code fmus/c_fmu/host.c -o host.exe
 *     wine host.exe plan.txt
 *
 * The plan is a text file of commands, one per line ('#' starts a comment):
 *
 *     load NAME DIR MODEL_IDENTIFIER GUID   instantiate DIR/binaries/linux64/MODEL_IDENTIFIER.so as NAME
 *                                           (binaries/win64/MODEL_IDENTIFIER.dll on Windows)
 *     set NAME real|integer|boolean|string VR VALUE     before init: parameters and inputs
 *     init T0                               fmi2SetupExperiment(T0), enter and exit initialization, all
 *     connect SRC VR DST VR                 a Real connection
 *     record NAME VR                        a column of the printed rows
 *     order NAME...                         the Gauss-Seidel order (default: the order of loading)
 *     run H N gauss-seidel|jacobi           N steps of H: at t_k = T0 + k H exchange, print a row, step
 *     check-state NAME H N VR...            save, serialize and restore NAME's state: N more steps of H
 *                                           after each restore must give the same Reals VR...
 *     check-errors DIR MODEL_IDENTIFIER GUID real|integer|boolean|string VR BAD_VALUE
 *                                           a fresh instance: the bad value fails initialization, then
 *                                           reset, a skipped step, a model-exchange call and a wrong GUID
 *                                           are refused; each error is logged and the instance freed
 *     free                                  terminate and free every instance (a plan may go on with
 *                                           another system)
 *     mark TEXT                             print "mark TEXT" (to tell the runs of one plan apart)
 *
 * A row is "row T V1 V2 ..." with every value as %.17g (it reads back exactly). Exchange as the project's
 * master does it (orchestrator/algorithms.py): Gauss-Seidel sets an input right before its component's
 * outputs are read if its source comes earlier in the order, after all outputs were read otherwise; Jacobi
 * reads every output, then sets every input. The host exits non-zero if any check or FMI call fails.
 */

#define _POSIX_C_SOURCE 200809L
#ifdef _WIN32
#include <windows.h>
#define LIBRARY_PATH "%s/binaries/win64/%s.dll"
static void *library_open(const char *path) { return (void *)LoadLibraryA(path); }
static void *library_symbol(void *lib, const char *name) { return (void *)GetProcAddress((HMODULE)lib, name); }
static void library_close(void *lib) { FreeLibrary((HMODULE)lib); }
static const char *library_error(void) { return "LoadLibrary failed"; }
#else
#include <dlfcn.h>
#define LIBRARY_PATH "%s/binaries/linux64/%s.so"
static void *library_open(const char *path) { return dlopen(path, RTLD_NOW | RTLD_LOCAL); }
static void *library_symbol(void *lib, const char *name) { return dlsym(lib, name); }
static void library_close(void *lib) { dlclose(lib); }
static const char *library_error(void) { return dlerror(); }
#endif
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define MAX_INSTANCES 16
#define MAX_LINKS 256
#define MAX_RECORD 256
#define MAX_LINE 4096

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
    fmi2SetBooleanTYPE *set_boolean;
    fmi2SetStringTYPE *set_string;
    fmi2DoStepTYPE *do_step;
    fmi2GetFMUstateTYPE *get_state;
    fmi2SetFMUstateTYPE *set_state;
    fmi2FreeFMUstateTYPE *free_state;
    fmi2SerializedFMUstateSizeTYPE *serialized_size;
    fmi2SerializeFMUstateTYPE *serialize;
    fmi2DeSerializeFMUstateTYPE *deserialize;
    fmi2SetTimeTYPE *set_time;
} Api;

typedef struct {
    char name[64];
    void *library;
    Api api;
    fmi2Component c;
    double t0, time; /* start time and the time of the last communication point reached */
    long steps;
} Instance;

typedef struct {
    int src, dst;
    fmi2ValueReference src_vr, dst_vr;
} Link;

static Instance instances[MAX_INSTANCES];
static int n_instances = 0;
static Link links[MAX_LINKS];
static int n_links = 0;
static int record_instance[MAX_RECORD];
static fmi2ValueReference record_vr[MAX_RECORD];
static int n_record = 0;
static int order[MAX_INSTANCES];
static int n_order = 0;
static int errors_logged = 0;
static int failures = 0;
static int line_number = 0;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s %d %s] ", name, (int)status, category ? category : ""); /* FMI allows NULL */
    vfprintf(stderr, message, args);
    fprintf(stderr, "\n");
    va_end(args);
    if (status >= fmi2Error) errors_logged++; /* fmi2Error or fmi2Fatal */
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

#define CHECK(cond)                                                                              \
    do {                                                                                         \
        if (!(cond)) {                                                                           \
            fprintf(stderr, "host: plan line %d: check failed: %s (%s:%d)\n", line_number, #cond, \
                    __FILE__, __LINE__);                                                         \
            failures++;                                                                          \
        }                                                                                        \
    } while (0)

static void die(const char *format, ...) {
    va_list args;
    va_start(args, format);
    fprintf(stderr, "host: plan line %d: ", line_number);
    vfprintf(stderr, format, args);
    fprintf(stderr, "\n");
    va_end(args);
    exit(2);
}

static void *symbol(void *lib, const char *name) {
    void *f = library_symbol(lib, name);
    if (f == NULL) die("missing symbol %s", name);
    return f;
}

static void *open_library(const char *dir, const char *model_identifier, Api *api) {
    char path[4096];
    snprintf(path, sizeof path, LIBRARY_PATH, dir, model_identifier);
    void *lib = library_open(path);
    if (lib == NULL) die("%s: %s", path, library_error());
    *(void **)&api->instantiate = symbol(lib, "fmi2Instantiate");
    *(void **)&api->free_instance = symbol(lib, "fmi2FreeInstance");
    *(void **)&api->setup = symbol(lib, "fmi2SetupExperiment");
    *(void **)&api->enter_init = symbol(lib, "fmi2EnterInitializationMode");
    *(void **)&api->exit_init = symbol(lib, "fmi2ExitInitializationMode");
    *(void **)&api->terminate = symbol(lib, "fmi2Terminate");
    *(void **)&api->reset = symbol(lib, "fmi2Reset");
    *(void **)&api->get_real = symbol(lib, "fmi2GetReal");
    *(void **)&api->set_real = symbol(lib, "fmi2SetReal");
    *(void **)&api->set_integer = symbol(lib, "fmi2SetInteger");
    *(void **)&api->set_boolean = symbol(lib, "fmi2SetBoolean");
    *(void **)&api->set_string = symbol(lib, "fmi2SetString");
    *(void **)&api->do_step = symbol(lib, "fmi2DoStep");
    *(void **)&api->get_state = symbol(lib, "fmi2GetFMUstate");
    *(void **)&api->set_state = symbol(lib, "fmi2SetFMUstate");
    *(void **)&api->free_state = symbol(lib, "fmi2FreeFMUstate");
    *(void **)&api->serialized_size = symbol(lib, "fmi2SerializedFMUstateSize");
    *(void **)&api->serialize = symbol(lib, "fmi2SerializeFMUstate");
    *(void **)&api->deserialize = symbol(lib, "fmi2DeSerializeFMUstate");
    *(void **)&api->set_time = symbol(lib, "fmi2SetTime");
    return lib;
}

static int find(const char *name) {
    for (int k = 0; k < n_instances; k++)
        if (strcmp(instances[k].name, name) == 0) return k;
    die("no instance named %s", name);
    return -1;
}

/* Set one value of the given type from its text. */
static fmi2Status set_value(const Api *api, fmi2Component c, const char *type, fmi2ValueReference vr,
                            const char *text) {
    if (strcmp(type, "real") == 0) {
        fmi2Real x = strtod(text, NULL);
        return api->set_real(c, &vr, 1, &x);
    }
    if (strcmp(type, "integer") == 0 || strcmp(type, "boolean") == 0) {
        fmi2Integer x = (fmi2Integer)strtol(text, NULL, 10);
        return type[0] == 'i' ? api->set_integer(c, &vr, 1, &x) : api->set_boolean(c, &vr, 1, &x);
    }
    if (strcmp(type, "string") == 0) {
        fmi2String x = text;
        return api->set_string(c, &vr, 1, &x);
    }
    die("unknown type %s (real, integer, boolean, string)", type);
    return fmi2Fatal;
}

static void move(const Link *link) {
    fmi2Real x;
    CHECK(instances[link->src].api.get_real(instances[link->src].c, &link->src_vr, 1, &x) == fmi2OK);
    CHECK(instances[link->dst].api.set_real(instances[link->dst].c, &link->dst_vr, 1, &x) == fmi2OK);
}

static int rank(int instance) {
    for (int k = 0; k < n_order; k++)
        if (order[k] == instance) return k;
    die("instance %s is not in the order", instances[instance].name);
    return -1;
}

/* Move every connected value at a communication point (see the file's comment). */
static void exchange(int jacobi) {
    if (jacobi) {
        fmi2Real values[MAX_LINKS];
        for (int l = 0; l < n_links; l++)
            CHECK(instances[links[l].src].api.get_real(instances[links[l].src].c, &links[l].src_vr, 1, &values[l]) ==
                  fmi2OK);
        for (int l = 0; l < n_links; l++)
            CHECK(instances[links[l].dst].api.set_real(instances[links[l].dst].c, &links[l].dst_vr, 1, &values[l]) ==
                  fmi2OK);
        return;
    }
    fmi2Real late[MAX_LINKS];
    int is_late[MAX_LINKS] = {0};
    for (int k = 0; k < n_order; k++) {
        int comp = order[k];
        for (int l = 0; l < n_links; l++)  /* inputs from earlier components, before the outputs are read */
            if (links[l].dst == comp && rank(links[l].src) < k) move(&links[l]);
        for (int l = 0; l < n_links; l++)  /* outputs feeding later or the same component: read now, set last */
            if (links[l].src == comp && rank(links[l].dst) <= k) {
                CHECK(instances[comp].api.get_real(instances[comp].c, &links[l].src_vr, 1, &late[l]) == fmi2OK);
                is_late[l] = 1;
            }
    }
    for (int l = 0; l < n_links; l++)
        if (is_late[l])
            CHECK(instances[links[l].dst].api.set_real(instances[links[l].dst].c, &links[l].dst_vr, 1, &late[l]) ==
                  fmi2OK);
}

static void print_row(double t) {
    printf("row %.17g", t);
    for (int k = 0; k < n_record; k++) {
        fmi2Real x = 0.0;
        Instance *inst = &instances[record_instance[k]];
        CHECK(inst->api.get_real(inst->c, &record_vr[k], 1, &x) == fmi2OK);
        printf(" %.17g", x);
    }
    printf("\n");
}

static void step(Instance *inst, double h) {
    double t = inst->t0 + (double)inst->steps * h; /* t = t0 + n h, never a running sum */
    CHECK(inst->api.do_step(inst->c, t, h, fmi2True) == fmi2OK);
    inst->steps++;
    inst->time = inst->t0 + (double)inst->steps * h;
}

static void run(double h, long n, int jacobi) {
    double t0 = instances[0].t0 + (double)instances[0].steps * h;
    for (long k = 0; k <= n; k++) {
        exchange(jacobi);
        print_row(t0 + (double)k * h);
        if (k < n)
            for (int i = 0; i < n_instances; i++) step(&instances[i], h);
    }
}

/* The Reals vr[0..count) of one instance after n steps of h from its current state. */
static void advance_and_read(Instance *inst, double h, long n, const fmi2ValueReference *vr, int count,
                             fmi2Real *out) {
    for (long k = 0; k < n; k++) step(inst, h);
    CHECK(inst->api.get_real(inst->c, vr, (size_t)count, out) == fmi2OK);
}

static void check_state(Instance *inst, double h, long n, const fmi2ValueReference *vr, int count) {
    const Api *api = &inst->api;
    long steps = inst->steps;
    fmi2FMUstate saved = NULL, copy = NULL;
    fmi2Real first[MAX_RECORD], again[MAX_RECORD], third[MAX_RECORD];
    CHECK(api->get_state(inst->c, &saved) == fmi2OK);
    size_t size = 0;
    CHECK(api->serialized_size(inst->c, saved, &size) == fmi2OK && size > 0);
    fmi2Byte *bytes = malloc(size);
    CHECK(bytes != NULL && api->serialize(inst->c, saved, bytes, size) == fmi2OK);
    CHECK(api->deserialize(inst->c, bytes, size, &copy) == fmi2OK);
    free(bytes);
    advance_and_read(inst, h, n, vr, count, first);
    CHECK(api->set_state(inst->c, saved) == fmi2OK);
    inst->steps = steps;
    advance_and_read(inst, h, n, vr, count, again);
    CHECK(api->set_state(inst->c, copy) == fmi2OK);
    inst->steps = steps;
    advance_and_read(inst, h, n, vr, count, third);
    CHECK(memcmp(first, again, (size_t)count * sizeof *first) == 0);
    CHECK(memcmp(first, third, (size_t)count * sizeof *first) == 0);
    CHECK(api->get_state(inst->c, &saved) == fmi2OK); /* an existing state updated in place */
    CHECK(api->free_state(inst->c, &saved) == fmi2OK && saved == NULL);
    CHECK(api->free_state(inst->c, &copy) == fmi2OK && copy == NULL);
    printf("state %s %d values equal after restore and after deserialize\n", inst->name, count);
}

static void check_errors(const char *dir, const char *model_identifier, const char *guid, const char *type,
                         fmi2ValueReference vr, const char *bad) {
    Api api;
    void *lib = open_library(dir, model_identifier, &api);
    int logged = errors_logged;
    fmi2Component c = api.instantiate("bad", fmi2CoSimulation, guid, "", &callbacks, fmi2False, fmi2False);
    CHECK(c != NULL);
    CHECK(api.setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK);
    CHECK(set_value(&api, c, type, vr, bad) == fmi2OK);
    CHECK(api.enter_init(c) == fmi2OK);
    CHECK(api.exit_init(c) == fmi2Error);                /* the bad value, named in the log */
    CHECK(api.do_step(c, 0.0, 0.01, fmi2True) == fmi2Error); /* still in the error state */
    CHECK(api.reset(c) == fmi2OK);
    CHECK(api.enter_init(c) == fmi2OK && api.exit_init(c) == fmi2OK);
    CHECK(api.do_step(c, 0.0, 0.01, fmi2True) == fmi2OK);
    CHECK(api.do_step(c, 0.03, 0.01, fmi2True) == fmi2Error); /* a skipped communication point */
    api.free_instance(c);
    c = api.instantiate("me", fmi2CoSimulation, guid, "", &callbacks, fmi2False, fmi2False);
    CHECK(c != NULL && api.set_time(c, 1.0) == fmi2Error); /* model exchange only */
    api.free_instance(c);
    CHECK(api.instantiate("guid", fmi2CoSimulation, "{wrong}", "", &callbacks, fmi2False, fmi2False) == NULL);
    CHECK(errors_logged - logged == 5);
    printf("errors %s %d logged\n", model_identifier, errors_logged - logged);
    library_close(lib);
}

/* The next whitespace-separated word of a line, or NULL. */
static char *word(char **cursor) {
    char *p = *cursor;
    while (*p == ' ' || *p == '\t') p++;
    if (*p == '\0' || *p == '\n' || *p == '#') return NULL;
    char *start = p;
    while (*p != '\0' && *p != ' ' && *p != '\t' && *p != '\n') p++;
    if (*p != '\0') *p++ = '\0';
    *cursor = p;
    return start;
}

static char *need(char **cursor, const char *what) {
    char *w = word(cursor);
    if (w == NULL) die("missing %s", what);
    return w;
}

int main(int argc, char **argv) {
    if (argc != 2) {
        fprintf(stderr, "usage: host <plan file>\n");
        return 2;
    }
    FILE *plan = fopen(argv[1], "r");
    if (plan == NULL) {
        perror(argv[1]);
        return 2;
    }
    char line[MAX_LINE];
    while (fgets(line, sizeof line, plan) != NULL) {
        line_number++;
        char *cursor = line, *command = word(&cursor);
        if (command == NULL) continue;
        if (strcmp(command, "load") == 0) {
            if (n_instances == MAX_INSTANCES) die("too many instances");
            Instance *inst = &instances[n_instances];
            memset(inst, 0, sizeof *inst);
            snprintf(inst->name, sizeof inst->name, "%s", need(&cursor, "name"));
            char *dir = need(&cursor, "folder"), *model_identifier = need(&cursor, "model identifier");
            char *guid = need(&cursor, "GUID");
            inst->library = open_library(dir, model_identifier, &inst->api);
            inst->c = inst->api.instantiate(inst->name, fmi2CoSimulation, guid, "", &callbacks, fmi2False, fmi2False);
            if (inst->c == NULL) die("fmi2Instantiate of %s failed", inst->name);
            order[n_order++] = n_instances++;
        } else if (strcmp(command, "set") == 0) {
            Instance *inst = &instances[find(need(&cursor, "name"))];
            char *type = need(&cursor, "type");
            fmi2ValueReference vr = (fmi2ValueReference)strtoul(need(&cursor, "value reference"), NULL, 10);
            CHECK(set_value(&inst->api, inst->c, type, vr, need(&cursor, "value")) == fmi2OK);
        } else if (strcmp(command, "init") == 0) {
            double t0 = strtod(need(&cursor, "start time"), NULL);
            for (int k = 0; k < n_instances; k++) {
                Instance *inst = &instances[k];
                inst->t0 = inst->time = t0;
                CHECK(inst->api.setup(inst->c, fmi2False, 0.0, t0, fmi2False, 0.0) == fmi2OK);
                CHECK(inst->api.enter_init(inst->c) == fmi2OK);
            }
            exchange(0); /* initial values through the connections, as the master does in initialization mode */
            for (int k = 0; k < n_instances; k++) CHECK(instances[k].api.exit_init(instances[k].c) == fmi2OK);
        } else if (strcmp(command, "connect") == 0) {
            if (n_links == MAX_LINKS) die("too many connections");
            Link *link = &links[n_links++];
            link->src = find(need(&cursor, "source"));
            link->src_vr = (fmi2ValueReference)strtoul(need(&cursor, "source value reference"), NULL, 10);
            link->dst = find(need(&cursor, "destination"));
            link->dst_vr = (fmi2ValueReference)strtoul(need(&cursor, "destination value reference"), NULL, 10);
        } else if (strcmp(command, "record") == 0) {
            if (n_record == MAX_RECORD) die("too many recorded values");
            record_instance[n_record] = find(need(&cursor, "name"));
            record_vr[n_record++] = (fmi2ValueReference)strtoul(need(&cursor, "value reference"), NULL, 10);
        } else if (strcmp(command, "order") == 0) {
            n_order = 0;
            for (char *w = word(&cursor); w != NULL; w = word(&cursor)) order[n_order++] = find(w);
            if (n_order != n_instances) die("the order must name every instance once");
        } else if (strcmp(command, "run") == 0) {
            double h = strtod(need(&cursor, "step size"), NULL);
            long n = strtol(need(&cursor, "number of steps"), NULL, 10);
            char *algorithm = need(&cursor, "algorithm");
            if (strcmp(algorithm, "gauss-seidel") != 0 && strcmp(algorithm, "jacobi") != 0)
                die("unknown algorithm %s (gauss-seidel, jacobi)", algorithm);
            run(h, n, algorithm[0] == 'j');
        } else if (strcmp(command, "check-state") == 0) {
            Instance *inst = &instances[find(need(&cursor, "name"))];
            double h = strtod(need(&cursor, "step size"), NULL);
            long n = strtol(need(&cursor, "number of steps"), NULL, 10);
            fmi2ValueReference vr[MAX_RECORD];
            int count = 0;
            for (char *w = word(&cursor); w != NULL && count < MAX_RECORD; w = word(&cursor))
                vr[count++] = (fmi2ValueReference)strtoul(w, NULL, 10);
            if (count == 0) die("check-state needs the value references to compare");
            check_state(inst, h, n, vr, count);
        } else if (strcmp(command, "check-errors") == 0) {
            char *dir = need(&cursor, "folder"), *model_identifier = need(&cursor, "model identifier");
            char *guid = need(&cursor, "GUID"), *type = need(&cursor, "type");
            fmi2ValueReference vr = (fmi2ValueReference)strtoul(need(&cursor, "value reference"), NULL, 10);
            check_errors(dir, model_identifier, guid, type, vr, need(&cursor, "bad value"));
        } else if (strcmp(command, "mark") == 0) {
            printf("mark %s\n", need(&cursor, "text"));
        } else if (strcmp(command, "free") == 0) {
            for (int k = 0; k < n_instances; k++) {
                CHECK(instances[k].api.terminate(instances[k].c) == fmi2OK);
                instances[k].api.free_instance(instances[k].c);
                library_close(instances[k].library);
            }
            n_instances = n_order = n_links = n_record = 0;
        } else {
            die("unknown command %s", command);
        }
    }
    fclose(plan);
    if (n_instances > 0) die("the plan ends without 'free'");
    if (failures) fprintf(stderr, "host: %d check(s) failed\n", failures);
    return failures ? 1 : 0;
}
