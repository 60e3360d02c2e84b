/*
 * The FMI 2.0 co-simulation library of auv-cosim's Python FMUs (binaries/linux64/<modelIdentifier>.so).
 *
 * Each fmi2 function calls the method of the Python slave object (a pythonfmu Fmi2Slave) that pythonfmu
 * 0.7's own library calls: setup_experiment, enter_initialization_mode, exit_initialization_mode, do_step,
 * terminate, get_/set_real, _integer, _boolean, _string, _get_fmu_state, _set_fmu_state, and the class's
 * _fmu_state_to_bytes and _fmu_state_from_bytes; after every call the slave's log queue
 * (_get_log_queue()) goes to the FMI logger. So a slave script written for pythonfmu runs unchanged.
 * fmus/build_bridge.py compiles it at `auv-cosim build` and fmus/build.py packs it instead of pythonfmu's
 * prebuilt binary, whose faults it avoids (docs/DECISIONS.md, "FMUs and pythonfmu"):
 *
 *  - no global C++ object and no exit handler: pythonfmu's binary destroys its global
 *    std::shared_ptr<PyState> twice at process exit (its static destructor, then the destructor
 *    function in .fini_array assigns to the destroyed object), so a process that loaded it could abort
 *    at exit ("corrupted double-linked list"); this library runs no code at exit at all;
 *  - no reference released that was never taken (pythonfmu Py_DECREFs the borrowed module dict);
 *  - a Python exception makes the call return fmi2Error, not fmi2Fatal: it concerns one instance,
 *    which can still be freed or reset; the exception is logged even with logging off;
 *  - a host without Python (C, C++) needs no LD_PRELOAD: the library depends on libpython, makes its
 *    symbols global for the standard library's extension modules, and starts the interpreter itself
 *    (without signal handlers; it is never finalized, since the host may call us from any thread until
 *    it exits). In a Python host the host's interpreter runs the slave, and the host's Python must be
 *    the version this library was built for.
 *
 * Logging: messages with status Warning or worse always reach the logger; others only with debug
 * logging on and their category enabled (fmi2SetDebugLogging with no categories enables all). Messages
 * are passed as printf formats with '%' escaped. A Python exception that the slave did not report
 * itself with an Error message is logged as "<class> instance '<name>': <fmi2 function>: <type>:
 * <message>" (category logStatusError), its traceback as an OK message of category logAll.
 *
 * Threads: every call takes the GIL (PyGILState_Ensure), so the host may call from any thread, one call
 * per instance at a time as FMI 2.0 requires.
 */

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <dlfcn.h>
#include <limits.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#ifndef PYBRIDGE_LIBPYTHON
#error "define PYBRIDGE_LIBPYTHON (libpython's soname), PYBRIDGE_PYTHON_VERSION and PYBRIDGE_PYTHON_HOME; fmus/build_bridge.py does"
#endif

#define MESSAGE_SIZE 1024

typedef struct {
    char *name;                       /* instance name */
    char *model;                      /* the slave class's name, for messages before the slave exists */
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
    int debug_logging;
    char **categories;                /* enabled categories for debug logging; none: all */
    size_t n_categories;
    int error_logged;                 /* an Error or Fatal message reached the logger in the current call */
    PyObject *cls;                    /* the slave class */
    PyObject *kwargs;                 /* its constructor arguments (again at fmi2Reset) */
    PyObject *slave;                  /* the slave object */
    PyObject *queue;                  /* its log queue (a list of pythonfmu LogMsg) */
    PyObject *strings;                /* the str objects whose UTF-8 fmi2GetString returned */
    PyObject *serialized;             /* bytes of serialized_state, between the two serialize calls */
    PyObject *serialized_state;
    double last_successful_time;
} Instance;

/* ------------------------------------------------------------------------------------------ logging */

static int category_enabled(const Instance *inst, const char *category) {
    if (!inst->debug_logging) return 0;
    if (inst->n_categories == 0) return 1;
    for (size_t i = 0; i < inst->n_categories; i++)
        if (category != NULL && strcmp(inst->categories[i], category) == 0) return 1;
    return 0;
}

/* Pass one message to the host's logger, which treats it as a printf format: '%' escaped. */
static void send(Instance *inst, fmi2Status status, const char *category, const char *text) {
    if (status >= fmi2Error) inst->error_logged = 1;
    if (inst->logger == NULL || (status < fmi2Warning && !category_enabled(inst, category))) return;
    size_t n = strlen(text);
    char *escaped = malloc(2 * n + 1);
    if (escaped == NULL) return;
    size_t j = 0;
    for (size_t i = 0; i < n; i++) {
        if (text[i] == '%') escaped[j++] = '%';
        escaped[j++] = text[i];
    }
    escaped[j] = '\0';
    inst->logger(inst->environment, inst->name, status, category, escaped);
    free(escaped);
}

static void sendf(Instance *inst, fmi2Status status, const char *category, const char *format, ...) {
    char text[MESSAGE_SIZE];
    va_list args;
    va_start(args, format);
    vsnprintf(text, sizeof text, format, args);
    va_end(args);
    send(inst, status, category, text);
}

/* An error of this library itself (not of the slave): "<class> instance '<name>': <function>: <why>". */
static fmi2Status fail(Instance *inst, const char *function, const char *format, ...) {
    char detail[MESSAGE_SIZE];
    va_list args;
    va_start(args, format);
    vsnprintf(detail, sizeof detail, format, args);
    va_end(args);
    sendf(inst, fmi2Error, "logStatusError", "%s instance '%s': %s: %s", inst->model, inst->name, function, detail);
    return fmi2Error;
}

/* The text of a Python object (str() of it), or a placeholder; never leaves an exception set. */
static char *text_of(PyObject *object, const char *fallback) {
    PyObject *s = object != NULL ? PyObject_Str(object) : NULL;
    const char *utf8 = s != NULL ? PyUnicode_AsUTF8(s) : NULL;
    char *copy = strdup(utf8 != NULL ? utf8 : fallback);
    Py_XDECREF(s);
    PyErr_Clear();
    return copy;
}

/* Pass the slave's queued messages to the logger and empty the queue; a pending exception is kept. */
static void drain(Instance *inst) {
    if (inst->queue == NULL || !PyList_Check(inst->queue) || PyList_GET_SIZE(inst->queue) == 0) return;
    PyObject *type, *value, *traceback;
    PyErr_Fetch(&type, &value, &traceback);
    Py_ssize_t n = PyList_GET_SIZE(inst->queue);
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *message = PyList_GET_ITEM(inst->queue, i);
        PyObject *status = PyObject_GetAttrString(message, "status");
        long code = status != NULL ? PyLong_AsLong(status) : -1;
        Py_XDECREF(status);
        PyErr_Clear();
        if (code < fmi2OK || code > fmi2Pending) code = fmi2Error; /* not a status: do not let it pass silently */
        PyObject *category = PyObject_GetAttrString(message, "category");
        char *category_text = category != NULL && category != Py_None ? text_of(category, "logAll") : NULL;
        Py_XDECREF(category);
        PyErr_Clear();
        PyObject *msg = PyObject_GetAttrString(message, "msg");
        char *text = text_of(msg, "(a log message that is not text)");
        Py_XDECREF(msg);
        send(inst, (fmi2Status)code, category_text, text);
        free(category_text);
        free(text);
    }
    PyList_SetSlice(inst->queue, 0, n, NULL);
    PyErr_Clear();
    PyErr_Restore(type, value, traceback);
}

/* Log the pending Python exception (unless the slave reported an error itself) and clear it. */
static fmi2Status report_exception(Instance *inst, const char *function) {
    PyObject *type, *value, *traceback;
    PyErr_Fetch(&type, &value, &traceback);
    PyErr_NormalizeException(&type, &value, &traceback);
    int interrupted = type != NULL && PyErr_GivenExceptionMatches(type, PyExc_KeyboardInterrupt);
    if (!inst->error_logged) {
        const char *kind = type != NULL ? ((PyTypeObject *)type)->tp_name : "unknown exception";
        char *detail = text_of(value, "");
        sendf(inst, fmi2Error, "logStatusError", "%s instance '%s': %s: %s%s%s", inst->model, inst->name, function,
              kind, detail[0] ? ": " : "", detail);
        free(detail);
        PyObject *module = PyImport_ImportModule("traceback");
        PyObject *lines = module != NULL && traceback != NULL
                              ? PyObject_CallMethod(module, "format_exception", "OOO", type, value, traceback)
                              : NULL;
        PyObject *empty = lines != NULL ? PyUnicode_FromString("") : NULL;
        PyObject *joined = empty != NULL ? PyUnicode_Join(empty, lines) : NULL;
        if (joined != NULL) {
            char *text = text_of(joined, "");
            send(inst, fmi2OK, "logAll", text);
            free(text);
        }
        Py_XDECREF(joined);
        Py_XDECREF(empty);
        Py_XDECREF(lines);
        Py_XDECREF(module);
        PyErr_Clear();
    }
    Py_XDECREF(type);
    Py_XDECREF(value);
    Py_XDECREF(traceback);
    /* Ctrl-C landed in the slave's code: the host (if it is Python) gets it back as its own, once it runs
       Python code again (last here, or the Python code above would take it). */
    if (interrupted) PyErr_SetInterrupt();
    return fmi2Error;
}

/* ----------------------------------------------------------------------------------- the interpreter */

static pthread_mutex_t python_lock = PTHREAD_MUTEX_INITIALIZER;

/* Interned method names, made once the interpreter runs. */
static PyObject *M_SETUP, *M_ENTER, *M_EXIT, *M_STEP, *M_TERMINATE, *M_GET_REAL, *M_SET_REAL, *M_GET_INTEGER,
    *M_SET_INTEGER, *M_GET_BOOLEAN, *M_SET_BOOLEAN, *M_GET_STRING, *M_SET_STRING, *M_GET_STATE, *M_SET_STATE,
    *M_TO_BYTES, *M_FROM_BYTES, *M_LOG_QUEUE;

static int intern_names(void) {
    struct {
        PyObject **slot;
        const char *name;
    } names[] = {
        {&M_SETUP, "setup_experiment"},       {&M_ENTER, "enter_initialization_mode"},
        {&M_EXIT, "exit_initialization_mode"}, {&M_STEP, "do_step"},
        {&M_TERMINATE, "terminate"},          {&M_GET_REAL, "get_real"},
        {&M_SET_REAL, "set_real"},            {&M_GET_INTEGER, "get_integer"},
        {&M_SET_INTEGER, "set_integer"},      {&M_GET_BOOLEAN, "get_boolean"},
        {&M_SET_BOOLEAN, "set_boolean"},      {&M_GET_STRING, "get_string"},
        {&M_SET_STRING, "set_string"},        {&M_GET_STATE, "_get_fmu_state"},
        {&M_SET_STATE, "_set_fmu_state"},     {&M_TO_BYTES, "_fmu_state_to_bytes"},
        {&M_FROM_BYTES, "_fmu_state_from_bytes"}, {&M_LOG_QUEUE, "_get_log_queue"},
    };
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        if (*names[i].slot != NULL) continue;
        *names[i].slot = PyUnicode_InternFromString(names[i].name);
        if (*names[i].slot == NULL) return 0;
    }
    return 1;
}

/* Make sure an interpreter runs in this process (the host's, or one we start); 0 after logging why not. */
static int ensure_python(Instance *inst) {
    int ok = 1;
    pthread_mutex_lock(&python_lock);
    if (!Py_IsInitialized()) {
        /* A host without Python. The standard library's extension modules find their Python symbols in
           the global scope, where a library loaded as our dependency is not: promote it there. */
        if (dlopen(PYBRIDGE_LIBPYTHON, RTLD_NOW | RTLD_NOLOAD | RTLD_GLOBAL) == NULL) {
            fail(inst, "fmi2Instantiate", "cannot make %s global: %s", PYBRIDGE_LIBPYTHON, dlerror());
            ok = 0;
        } else {
            PyConfig config;
            PyConfig_InitPythonConfig(&config);
            config.install_signal_handlers = 0; /* the host's signals stay the host's */
            config.parse_argv = 0;
            /* The standard library of the Python we were built with (else Python looks for "python3" on
               PATH and may take another installation's), unless the user chose one with PYTHONHOME. */
            const char *home = getenv("PYTHONHOME");
            PyStatus status = PyConfig_SetBytesString(&config, &config.home, home && *home ? home : PYBRIDGE_PYTHON_HOME);
            if (!PyStatus_Exception(status)) status = Py_InitializeFromConfig(&config);
            PyConfig_Clear(&config);
            if (PyStatus_Exception(status)) {
                fail(inst, "fmi2Instantiate", "cannot start Python %s: %s%s%s", PYBRIDGE_PYTHON_VERSION,
                     status.func ? status.func : "", status.func ? ": " : "", status.err_msg ? status.err_msg : "");
                ok = 0;
            } else {
                ok = intern_names();
                PyEval_SaveThread(); /* from here on every call takes the GIL itself */
            }
        }
    } else {
        const char *version = Py_GetVersion();
        size_t n = strlen(PYBRIDGE_PYTHON_VERSION);
        if (strncmp(version, PYBRIDGE_PYTHON_VERSION, n) != 0 || version[n] != '.') {
            fail(inst, "fmi2Instantiate",
                 "this FMU's library was built for Python %s, but the process runs Python %.20s: "
                 "rebuild the FMU with that Python (auv-cosim build)",
                 PYBRIDGE_PYTHON_VERSION, version);
            ok = 0;
        } else {
            PyGILState_STATE gil = PyGILState_Ensure();
            ok = intern_names();
            PyGILState_Release(gil);
        }
    }
    pthread_mutex_unlock(&python_lock);
    return ok;
}

/* ------------------------------------------------------------------------------------ the slave class */

/* "file:///a/b%20c" (or file:/..., file://localhost/...) -> "/a/b c"; a plain path stays as it is. */
static char *uri_to_path(const char *uri) {
    if (uri == NULL) return NULL;
    const char *p = uri;
    if (strncmp(p, "file:", 5) == 0) {
        p += 5;
        if (strncmp(p, "//", 2) == 0) {
            p += 2;
            if (strncmp(p, "localhost/", 10) == 0) p += 9;
            else if (*p != '/') return NULL; /* a remote host */
        }
    }
    char *path = malloc(strlen(p) + 1);
    if (path == NULL) return NULL;
    size_t j = 0;
    for (size_t i = 0; p[i] != '\0'; i++) {
        unsigned hex;
        if (p[i] == '%' && sscanf(p + i + 1, "%2x", &hex) == 1 && p[i + 1] && p[i + 2]) {
            path[j++] = (char)hex;
            i += 2;
        } else {
            path[j++] = p[i];
        }
    }
    while (j > 1 && path[j - 1] == '/') j--;
    path[j] = '\0';
    return path;
}

/* The first line of resources/slavemodule.txt: the slave script's module name. */
static char *slave_module_name(const char *resources) {
    char filename[4096];
    snprintf(filename, sizeof filename, "%s/slavemodule.txt", resources);
    FILE *f = fopen(filename, "r");
    if (f == NULL) return NULL;
    char line[512] = "";
    char *got = fgets(line, sizeof line, f);
    fclose(f);
    if (got == NULL) return NULL;
    line[strcspn(line, "\r\n")] = '\0';
    return line[0] ? strdup(line) : NULL;
}

/* The class of ``module`` deepest below a class named Fmi2Slave (pythonfmu's rule), new reference. */
static PyObject *slave_class(PyObject *module, const char *module_name) {
    PyObject *dict = PyModule_GetDict(module); /* borrowed */
    PyObject *key, *value, *best = NULL;
    Py_ssize_t pos = 0, best_depth = 0;
    while (PyDict_Next(dict, &pos, &key, &value)) {
        if (!PyType_Check(value)) continue;
        PyObject *owner = PyObject_GetAttrString(value, "__module__");
        int defined_here = owner != NULL && PyUnicode_Check(owner) &&
                           PyUnicode_CompareWithASCIIString(owner, module_name) == 0;
        Py_XDECREF(owner);
        PyErr_Clear();
        PyObject *mro = ((PyTypeObject *)value)->tp_mro;
        if (!defined_here || mro == NULL) continue;
        for (Py_ssize_t i = 1; i < PyTuple_GET_SIZE(mro); i++) {
            if (strcmp(((PyTypeObject *)PyTuple_GET_ITEM(mro, i))->tp_name, "Fmi2Slave") == 0 && i > best_depth) {
                best = value;
                best_depth = i;
            }
        }
    }
    Py_XINCREF(best);
    return best;
}

/* Construct the slave object (at instantiate and reset); 0 after reporting. */
static int construct(Instance *inst, const char *function) {
    Py_CLEAR(inst->queue);
    Py_CLEAR(inst->slave);
    inst->error_logged = 0;
    PyObject *args = PyTuple_New(0);
    inst->slave = args != NULL ? PyObject_Call(inst->cls, args, inst->kwargs) : NULL;
    Py_XDECREF(args);
    if (inst->slave != NULL) inst->queue = PyObject_CallMethodNoArgs(inst->slave, M_LOG_QUEUE);
    drain(inst);
    if (inst->slave == NULL || inst->queue == NULL) {
        report_exception(inst, function);
        Py_CLEAR(inst->slave);
        return 0;
    }
    return 1;
}

/* Import the slave module from the resources folder, find its class and construct the slave; 0 after reporting. */
static int load_slave(Instance *inst, const char *resources, fmi2Boolean visible) {
    const char *function = "fmi2Instantiate";
    char *module_name = slave_module_name(resources);
    if (module_name == NULL) {
        fail(inst, function, "cannot read the slave module's name from %s/slavemodule.txt", resources);
        return 0;
    }
    PyObject *sys_path = PySys_GetObject("path"); /* borrowed */
    PyObject *folder = PyUnicode_DecodeFSDefault(resources);
    int present = sys_path != NULL && folder != NULL ? PySequence_Contains(sys_path, folder) : -1;
    int ok = present > 0 || (present == 0 && PyList_Insert(sys_path, 0, folder) == 0);
    PyObject *module = ok ? PyImport_ImportModule(module_name) : NULL;
    if (module == NULL) {
        report_exception(inst, function);
        ok = 0;
    } else {
        inst->cls = slave_class(module, module_name);
        Py_DECREF(module);
        if (inst->cls == NULL) {
            fail(inst, function, "module %s (%s) defines no class derived from Fmi2Slave", module_name, resources);
            ok = 0;
        }
    }
    if (ok) {
        free(inst->model);
        inst->model = strdup(((PyTypeObject *)inst->cls)->tp_name);
        inst->kwargs = Py_BuildValue("{s:s,s:O,s:O}", "instance_name", inst->name, "resources", folder, "visible",
                                     visible ? Py_True : Py_False);
        if (inst->model != NULL && inst->kwargs != NULL) {
            ok = construct(inst, function);
        } else {
            report_exception(inst, function);
            ok = 0;
        }
    }
    Py_XDECREF(folder);
    free(module_name);
    return ok;
}

static void release(Instance *inst) {
    Py_CLEAR(inst->serialized);
    Py_CLEAR(inst->serialized_state);
    Py_CLEAR(inst->strings);
    Py_CLEAR(inst->queue);
    Py_CLEAR(inst->slave);
    Py_CLEAR(inst->kwargs);
    Py_CLEAR(inst->cls);
}

static void free_categories(Instance *inst) {
    for (size_t i = 0; i < inst->n_categories; i++) free(inst->categories[i]);
    free(inst->categories);
    inst->categories = NULL;
    inst->n_categories = 0;
}

static void free_instance(Instance *inst) {
    free_categories(inst);
    free(inst->model);
    free(inst->name);
    free(inst);
}

/* ------------------------------------------------------------------------------------- calling methods */

/* slave.<method>(*args): the result (new reference), or NULL after reporting the exception. */
static PyObject *invoke(Instance *inst, const char *function, PyObject *target, PyObject *method, PyObject *a,
                        PyObject *b, PyObject *c) {
    inst->error_logged = 0;
    if (target == NULL) {
        fail(inst, function, "the instance has no Python slave (its construction failed)");
        return NULL;
    }
    PyObject *stack[4] = {target, a, b, c};
    size_t n = 1 + (a != NULL) + (b != NULL) + (c != NULL);
    PyObject *result = PyObject_VectorcallMethod(method, stack, n | PY_VECTORCALL_ARGUMENTS_OFFSET, NULL);
    drain(inst);
    if (result == NULL) report_exception(inst, function);
    return result;
}

/* Call a method whose result is not needed; returns the FMI status. */
static fmi2Status run(Instance *inst, const char *function, PyObject *method, PyObject *a, PyObject *b, PyObject *c) {
    PyObject *result = invoke(inst, function, inst->slave, method, a, b, c);
    if (result == NULL) return fmi2Error;
    Py_DECREF(result);
    return fmi2OK;
}

static PyObject *vr_list(const fmi2ValueReference vr[], size_t nvr) {
    PyObject *list = PyList_New((Py_ssize_t)nvr);
    for (size_t i = 0; list != NULL && i < nvr; i++) {
        PyObject *item = PyLong_FromUnsignedLong(vr[i]);
        if (item == NULL) Py_CLEAR(list);
        else PyList_SET_ITEM(list, (Py_ssize_t)i, item);
    }
    return list;
}

/* The sequence a getter returned, checked to hold nvr items (a new "fast" sequence), or NULL after logging. */
static PyObject *values_of(Instance *inst, const char *function, PyObject *result, size_t nvr) {
    if (result == NULL) return NULL;
    PyObject *fast = PySequence_Fast(result, "not a sequence");
    Py_DECREF(result);
    if (fast == NULL) {
        PyErr_Clear();
        fail(inst, function, "the slave returned no sequence of values");
        return NULL;
    }
    if ((size_t)PySequence_Fast_GET_SIZE(fast) != nvr) {
        fail(inst, function, "the slave returned %zd values for %zu value references",
             PySequence_Fast_GET_SIZE(fast), nvr);
        Py_DECREF(fast);
        return NULL;
    }
    return fast;
}

#define ENTER(c, function)                                                                                    \
    Instance *inst = (Instance *)(c);                                                                         \
    if (inst == NULL) return fmi2Error;                                                                       \
    inst->error_logged = 0; /* report_exception logs unless this call has: not an earlier one */              \
    if (!Py_IsInitialized()) return fail(inst, function, "Python is no longer running in this process");      \
    PyGILState_STATE gil = PyGILState_Ensure()

#define LEAVE(status)                                                                                         \
    do {                                                                                                      \
        fmi2Status leave_status = (status);                                                                   \
        PyGILState_Release(gil);                                                                              \
        return leave_status;                                                                                  \
    } while (0)

/* ----------------------------------------------------------------------------------- FMI 2.0: common */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    (void)fmuGUID; /* the modelDescription.xml and this library are generic to each other */
    Instance *inst = calloc(1, sizeof *inst);
    if (inst == NULL) return NULL;
    inst->name = strdup(instanceName != NULL ? instanceName : "");
    inst->model = strdup("PythonFMU");
    inst->logger = functions != NULL ? functions->logger : NULL;
    inst->environment = functions != NULL ? functions->componentEnvironment : NULL;
    inst->debug_logging = loggingOn != fmi2False;
    inst->last_successful_time = 0.0;
    if (inst->name == NULL || inst->model == NULL) {
        free_instance(inst);
        return NULL;
    }
    if (fmuType != fmi2CoSimulation) {
        fail(inst, "fmi2Instantiate", "this FMU supports co-simulation only");
        free_instance(inst);
        return NULL;
    }
    char *resources = uri_to_path(fmuResourceLocation);
    if (resources == NULL) {
        fail(inst, "fmi2Instantiate", "resource location %s is not a local file URI",
             fmuResourceLocation ? fmuResourceLocation : "(null)");
        free_instance(inst);
        return NULL;
    }
    if (!ensure_python(inst)) {
        free(resources);
        free_instance(inst);
        return NULL;
    }
    PyGILState_STATE gil = PyGILState_Ensure();
    int ok = load_slave(inst, resources, visible);
    if (!ok) release(inst);
    PyGILState_Release(gil);
    free(resources);
    if (!ok) {
        free_instance(inst);
        return NULL;
    }
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    Instance *inst = (Instance *)c;
    if (inst == NULL) return;
    if (Py_IsInitialized()) { /* else the interpreter is gone with its objects */
        PyGILState_STATE gil = PyGILState_Ensure();
        drain(inst);
        release(inst);
        PyGILState_Release(gil);
    }
    free_instance(inst);
}

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    Instance *inst = (Instance *)c;
    if (inst == NULL) return fmi2Error;
    if (nCategories > 0 && categories == NULL) return fail(inst, "fmi2SetDebugLogging", "categories is NULL");
    free_categories(inst);
    inst->debug_logging = loggingOn != fmi2False;
    if (nCategories > 0) {
        inst->categories = calloc(nCategories, sizeof *inst->categories);
        if (inst->categories == NULL) return fail(inst, "fmi2SetDebugLogging", "out of memory");
        for (size_t i = 0; i < nCategories; i++) {
            inst->categories[i] = strdup(categories[i] != NULL ? categories[i] : "");
            inst->n_categories = i + 1;
            if (inst->categories[i] == NULL) return fail(inst, "fmi2SetDebugLogging", "out of memory");
        }
    }
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    ENTER(c, "fmi2SetupExperiment");
    PyObject *start = PyFloat_FromDouble(startTime);
    PyObject *stop = stopTimeDefined ? PyFloat_FromDouble(stopTime) : Py_NewRef(Py_None);
    PyObject *tol = toleranceDefined ? PyFloat_FromDouble(tolerance) : Py_NewRef(Py_None);
    fmi2Status status = start && stop && tol ? run(inst, "fmi2SetupExperiment", M_SETUP, start, stop, tol)
                                             : report_exception(inst, "fmi2SetupExperiment");
    Py_XDECREF(start);
    Py_XDECREF(stop);
    Py_XDECREF(tol);
    if (status == fmi2OK) inst->last_successful_time = startTime;
    LEAVE(status);
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ENTER(c, "fmi2EnterInitializationMode");
    LEAVE(run(inst, "fmi2EnterInitializationMode", M_ENTER, NULL, NULL, NULL));
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    ENTER(c, "fmi2ExitInitializationMode");
    LEAVE(run(inst, "fmi2ExitInitializationMode", M_EXIT, NULL, NULL, NULL));
}

fmi2Status fmi2Terminate(fmi2Component c) {
    ENTER(c, "fmi2Terminate");
    LEAVE(run(inst, "fmi2Terminate", M_TERMINATE, NULL, NULL, NULL));
}

fmi2Status fmi2Reset(fmi2Component c) {
    ENTER(c, "fmi2Reset");
    Py_CLEAR(inst->serialized);
    Py_CLEAR(inst->serialized_state);
    inst->last_successful_time = 0.0;
    LEAVE(construct(inst, "fmi2Reset") ? fmi2OK : fmi2Error);
}

/* ---------------------------------------------------------------------------------- FMI 2.0: values */

/* The getter's values for vr (a new fast sequence), or NULL after reporting. */
static PyObject *get_values(Instance *inst, const char *function, PyObject *method, const fmi2ValueReference vr[],
                            size_t nvr) {
    PyObject *vrs = vr_list(vr, nvr);
    if (vrs == NULL) {
        report_exception(inst, function);
        return NULL;
    }
    PyObject *result = invoke(inst, function, inst->slave, method, vrs, NULL, NULL);
    Py_DECREF(vrs);
    return values_of(inst, function, result, nvr);
}

/* The setter called with vr and the values made by make(i) (new references). */
static fmi2Status set_values(Instance *inst, const char *function, PyObject *method, const fmi2ValueReference vr[],
                             size_t nvr, PyObject *(*make)(const void *, size_t), const void *values) {
    PyObject *vrs = vr_list(vr, nvr);
    PyObject *list = PyList_New((Py_ssize_t)nvr);
    for (size_t i = 0; list != NULL && i < nvr; i++) {
        PyObject *item = make(values, i);
        if (item == NULL) Py_CLEAR(list);
        else PyList_SET_ITEM(list, (Py_ssize_t)i, item);
    }
    fmi2Status status = vrs && list ? run(inst, function, method, vrs, list, NULL) : report_exception(inst, function);
    Py_XDECREF(vrs);
    Py_XDECREF(list);
    return status;
}

static PyObject *make_real(const void *v, size_t i) { return PyFloat_FromDouble(((const fmi2Real *)v)[i]); }
static PyObject *make_integer(const void *v, size_t i) { return PyLong_FromLong(((const fmi2Integer *)v)[i]); }
static PyObject *make_boolean(const void *v, size_t i) { return PyBool_FromLong(((const fmi2Boolean *)v)[i]); }
static PyObject *make_string(const void *v, size_t i) {
    const char *s = ((const fmi2String *)v)[i];
    if (s == NULL) {
        PyErr_Format(PyExc_ValueError, "value %zu is a null pointer, not a string", i);
        return NULL;
    }
    return PyUnicode_FromString(s);
}

/* Store item as values[i] in the FMI type; 0 (with an exception set) if it does not convert. */
typedef int (*Store)(PyObject *item, void *values, size_t i);

static int store_real(PyObject *item, void *values, size_t i) {
    double x = PyFloat_AsDouble(item);
    if (x == -1.0 && PyErr_Occurred()) return 0;
    ((fmi2Real *)values)[i] = x;
    return 1;
}

static int store_integer(PyObject *item, void *values, size_t i) {
    long x = PyLong_AsLong(item);
    if (x == -1 && PyErr_Occurred()) return 0;
    if (x < INT_MIN || x > INT_MAX) {
        PyErr_Format(PyExc_OverflowError, "%ld is not a 32-bit integer", x);
        return 0;
    }
    ((fmi2Integer *)values)[i] = (fmi2Integer)x;
    return 1;
}

static int store_boolean(PyObject *item, void *values, size_t i) {
    int truth = PyObject_IsTrue(item);
    if (truth < 0) return 0;
    ((fmi2Boolean *)values)[i] = truth ? fmi2True : fmi2False;
    return 1;
}

/* The getter's values for vr, stored into the host's array. */
static fmi2Status get_into(Instance *inst, const char *function, PyObject *method, const fmi2ValueReference vr[],
                           size_t nvr, Store store, void *out) {
    PyObject *values = get_values(inst, function, method, vr, nvr);
    if (values == NULL) return fmi2Error;
    fmi2Status status = fmi2OK;
    PyObject **items = PySequence_Fast_ITEMS(values);
    for (size_t i = 0; i < nvr; i++) {
        if (!store(items[i], out, i)) {
            PyObject *type, *value, *traceback;
            PyErr_Fetch(&type, &value, &traceback);
            char *why = text_of(value, "it does not convert");
            status = fail(inst, function, "the value of value reference %u: %s", vr[i], why);
            free(why);
            Py_XDECREF(type);
            Py_XDECREF(value);
            Py_XDECREF(traceback);
            break;
        }
    }
    Py_DECREF(values);
    return status;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    ENTER(c, "fmi2GetReal");
    LEAVE(get_into(inst, "fmi2GetReal", M_GET_REAL, vr, nvr, store_real, value));
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    ENTER(c, "fmi2GetInteger");
    LEAVE(get_into(inst, "fmi2GetInteger", M_GET_INTEGER, vr, nvr, store_integer, value));
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    ENTER(c, "fmi2GetBoolean");
    LEAVE(get_into(inst, "fmi2GetBoolean", M_GET_BOOLEAN, vr, nvr, store_boolean, value));
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    ENTER(c, "fmi2GetString");
    PyObject *values = get_values(inst, "fmi2GetString", M_GET_STRING, vr, nvr);
    if (values == NULL) LEAVE(fmi2Error);
    /* The UTF-8 of a str lives as long as the str: keep them until the next fmi2GetString. */
    PyObject *kept = PyList_New(0);
    fmi2Status status = kept != NULL ? fmi2OK : report_exception(inst, "fmi2GetString");
    PyObject **items = PySequence_Fast_ITEMS(values);
    for (size_t i = 0; status == fmi2OK && i < nvr; i++) {
        PyObject *s = PyObject_Str(items[i]);
        const char *utf8 = s != NULL ? PyUnicode_AsUTF8(s) : NULL;
        if (utf8 == NULL || PyList_Append(kept, s) != 0) status = report_exception(inst, "fmi2GetString");
        else value[i] = utf8;
        Py_XDECREF(s);
    }
    Py_DECREF(values);
    if (status == fmi2OK) Py_XSETREF(inst->strings, kept);
    else Py_XDECREF(kept);
    LEAVE(status);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    ENTER(c, "fmi2SetReal");
    LEAVE(set_values(inst, "fmi2SetReal", M_SET_REAL, vr, nvr, make_real, value));
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    ENTER(c, "fmi2SetInteger");
    LEAVE(set_values(inst, "fmi2SetInteger", M_SET_INTEGER, vr, nvr, make_integer, value));
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    ENTER(c, "fmi2SetBoolean");
    LEAVE(set_values(inst, "fmi2SetBoolean", M_SET_BOOLEAN, vr, nvr, make_boolean, value));
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    ENTER(c, "fmi2SetString");
    LEAVE(set_values(inst, "fmi2SetString", M_SET_STRING, vr, nvr, make_string, value));
}

/* ----------------------------------------------------------------------------- FMI 2.0: FMU state */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ENTER(c, "fmi2GetFMUstate");
    if (FMUstate == NULL) LEAVE(fail(inst, "fmi2GetFMUstate", "FMUstate is NULL"));
    PyObject *state = invoke(inst, "fmi2GetFMUstate", inst->slave, M_GET_STATE, NULL, NULL, NULL);
    if (state == NULL) LEAVE(fmi2Error);
    Py_XDECREF((PyObject *)*FMUstate); /* a state handed out before, to be replaced */
    *FMUstate = state;
    LEAVE(fmi2OK);
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    ENTER(c, "fmi2SetFMUstate");
    if (FMUstate == NULL) LEAVE(fail(inst, "fmi2SetFMUstate", "FMUstate is NULL"));
    LEAVE(run(inst, "fmi2SetFMUstate", M_SET_STATE, (PyObject *)FMUstate, NULL, NULL));
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    ENTER(c, "fmi2FreeFMUstate");
    if (FMUstate != NULL && *FMUstate != NULL) {
        if (inst->serialized_state == (PyObject *)*FMUstate) {
            Py_CLEAR(inst->serialized);
            Py_CLEAR(inst->serialized_state);
        }
        Py_DECREF((PyObject *)*FMUstate);
        *FMUstate = NULL;
    }
    LEAVE(fmi2OK);
}

/* The serialized bytes of a state (borrowed; cached for the size query and the copy that follows it). */
static PyObject *serialized(Instance *inst, const char *function, fmi2FMUstate FMUstate) {
    if (FMUstate == NULL) {
        fail(inst, function, "FMUstate is NULL");
        return NULL;
    }
    if (inst->serialized != NULL && inst->serialized_state == (PyObject *)FMUstate) return inst->serialized;
    PyObject *bytes = invoke(inst, function, inst->cls, M_TO_BYTES, (PyObject *)FMUstate, NULL, NULL);
    if (bytes == NULL) return NULL;
    if (!PyBytes_Check(bytes)) {
        Py_DECREF(bytes);
        fail(inst, function, "_fmu_state_to_bytes returned no bytes");
        return NULL;
    }
    Py_XSETREF(inst->serialized, bytes);
    Py_XSETREF(inst->serialized_state, Py_NewRef((PyObject *)FMUstate));
    return bytes;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    ENTER(c, "fmi2SerializedFMUstateSize");
    PyObject *bytes = serialized(inst, "fmi2SerializedFMUstateSize", FMUstate);
    if (bytes == NULL) LEAVE(fmi2Error);
    *size = (size_t)PyBytes_GET_SIZE(bytes);
    LEAVE(fmi2OK);
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    ENTER(c, "fmi2SerializeFMUstate");
    PyObject *bytes = serialized(inst, "fmi2SerializeFMUstate", FMUstate);
    if (bytes == NULL) LEAVE(fmi2Error);
    if ((size_t)PyBytes_GET_SIZE(bytes) != size)
        LEAVE(fail(inst, "fmi2SerializeFMUstate", "size %zu given, the state takes %zd bytes", size,
                   PyBytes_GET_SIZE(bytes)));
    memcpy(serializedState, PyBytes_AS_STRING(bytes), size);
    LEAVE(fmi2OK);
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    ENTER(c, "fmi2DeSerializeFMUstate");
    if (FMUstate == NULL || (serializedState == NULL && size > 0))
        LEAVE(fail(inst, "fmi2DeSerializeFMUstate", "a NULL pointer was given"));
    PyObject *bytes = PyBytes_FromStringAndSize(serializedState, (Py_ssize_t)size);
    if (bytes == NULL) LEAVE(report_exception(inst, "fmi2DeSerializeFMUstate"));
    PyObject *state = invoke(inst, "fmi2DeSerializeFMUstate", inst->cls, M_FROM_BYTES, bytes, NULL, NULL);
    Py_DECREF(bytes);
    if (state == NULL) LEAVE(fmi2Error);
    Py_XDECREF((PyObject *)*FMUstate);
    *FMUstate = state;
    LEAVE(fmi2OK);
}

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown, (void)dvUnknown;
    if (c == NULL) return fmi2Error;
    return fail((Instance *)c, "fmi2GetDirectionalDerivative", "not provided (providesDirectionalDerivative=false)");
}

/* ------------------------------------------------------------------------ FMI 2.0: co-simulation */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    if (c == NULL) return fmi2Error;
    return fail((Instance *)c, "fmi2SetRealInputDerivatives", "inputs are not interpolated (canInterpolateInputs=false)");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    (void)vr, (void)nvr, (void)order, (void)value;
    if (c == NULL) return fmi2Error;
    return fail((Instance *)c, "fmi2GetRealOutputDerivatives", "no output derivatives (maxOutputDerivativeOrder=0)");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    ENTER(c, "fmi2DoStep");
    PyObject *t = PyFloat_FromDouble(currentCommunicationPoint);
    PyObject *h = PyFloat_FromDouble(communicationStepSize);
    PyObject *result = t && h ? invoke(inst, "fmi2DoStep", inst->slave, M_STEP, t, h, NULL) : NULL;
    if (result == NULL && PyErr_Occurred()) report_exception(inst, "fmi2DoStep");
    Py_XDECREF(t);
    Py_XDECREF(h);
    if (result == NULL) LEAVE(fmi2Error);
    int completed = PyObject_IsTrue(result);
    Py_DECREF(result);
    if (completed < 0) LEAVE(report_exception(inst, "fmi2DoStep"));
    /* False: the step was not done (fmi2Discard); the master may retry it shorter. */
    if (completed) inst->last_successful_time = currentCommunicationPoint + communicationStepSize;
    LEAVE(completed ? fmi2OK : fmi2Discard);
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    if (c == NULL) return fmi2Error;
    return fail((Instance *)c, "fmi2CancelStep", "doStep never returns fmi2Pending, so there is nothing to cancel");
}

/* A status inquiry this FMU cannot answer: fmi2Discard, as FMI 2.0 says, with a message. */
static fmi2Status no_status(fmi2Component c, const char *function, const char *why) {
    if (c == NULL) return fmi2Error;
    sendf((Instance *)c, fmi2Discard, "logStatusDiscard", "%s: %s", function, why);
    return fmi2Discard;
}


fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    if (c == NULL || value == NULL || s != fmi2LastSuccessfulTime)
        return no_status(c, "fmi2GetRealStatus", "only fmi2LastSuccessfulTime is available");
    *value = ((Instance *)c)->last_successful_time;
    return fmi2OK;
}


fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    if (c == NULL || value == NULL || s != fmi2Terminated)
        return no_status(c, "fmi2GetBooleanStatus", "only fmi2Terminated is available");
    *value = fmi2False; /* a discarded step asks for a shorter one, not for the end of the simulation */
    return fmi2OK;
}

#define NO_STATUS(function, type, why)                                            \
    fmi2Status function(fmi2Component c, const fmi2StatusKind s, type *value) { \
        (void)s, (void)value;                                                     \
        return no_status(c, #function, why);                                      \
    }

NO_STATUS(fmi2GetStatus, fmi2Status, "doStep never returns fmi2Pending")
NO_STATUS(fmi2GetIntegerStatus, fmi2Integer, "no integer status is defined")
NO_STATUS(fmi2GetStringStatus, fmi2String, "doStep never returns fmi2Pending")
