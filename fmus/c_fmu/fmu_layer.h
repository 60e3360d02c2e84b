/*
 * The contract between the FMI layers of the C twins and the glue of one block, and between the generic
 * co-simulation engine (fmu_layer.c) and the two thin FMI APIs over it (fmi2_layer.c, fmi3_layer.c).
 *
 * fmu_layer.c holds everything FMI 2.0 and FMI 3.0 co-simulation share: the lifecycle state machine, the
 * variable table (get/set by value reference, with type, causality and variability checks), the clock check
 * of the communication point, FMU state and its serialization, and error messages through the host's
 * logger naming the instance, the function, the variable and the time. fmi2_layer.c and fmi3_layer.c map
 * each function of their standard onto it; an FMU is compiled with exactly one of them. A block adds only
 * its model, through the five hooks below, and a variable table that fmus/build_c.py generates from the
 * block's Python twin into fmu_table.h (the same table for both FMI versions).
 *
 * The values of all variables live in FmuValues, indexed by value reference (the generator checks that the
 * references are 0 .. FMU_N_VARIABLES-1 in order). A block's dynamic state is a plain-old-data struct of
 * model_state_size bytes (no pointers): FMU state copies it byte for byte. Whatever the block derives
 * from its parameters (gains, tables) lives behind Fmu.model, owned by the glue, and is rebuilt from the
 * parameters whenever they change or a state is restored.
 */

#ifndef FMU_LAYER_H
#define FMU_LAYER_H

#include <stddef.h>
#include <stdint.h>

enum { FMU_REAL, FMU_INTEGER, FMU_BOOLEAN, FMU_STRING };
enum { FMU_PARAMETER, FMU_INPUT, FMU_OUTPUT };
enum { FMU_FIXED, FMU_TUNABLE, FMU_DISCRETE, FMU_CONTINUOUS };

/* The statuses both standards share, with their values (fmi2Status and fmi3Status agree on 0 .. 3). */
typedef enum { FMU_OK = 0, FMU_WARNING = 1, FMU_DISCARD = 2, FMU_ERROR = 3 } FmuStatus;

typedef struct {
    const char *name;
    int type;        /* FMU_REAL ... FMU_STRING */
    int causality;   /* FMU_PARAMETER, FMU_INPUT, FMU_OUTPUT */
    int variability; /* FMU_FIXED ... FMU_CONTINUOUS */
    int slot;        /* String variables: the index into FmuValues.string; others: unused (-1) */
} FmuVariable;

#include "fmu_table.h" /* generated: FMU_MODEL_NAME, FMU_GUID, FMU_N_VARIABLES, VR_<name>, ... */

/* Longest String value kept (the longer ones are refused with a message). */
#define FMU_STRING_SIZE 128

/* The value of every variable, by value reference. Integer (Int32 in FMI 3.0) and Boolean share `integer`. */
typedef struct {
    double real[FMU_N_VARIABLES];
    int32_t integer[FMU_N_VARIABLES];
    char string[FMU_N_STRING_SLOTS > 0 ? FMU_N_STRING_SLOTS : 1][FMU_STRING_SIZE];
} FmuValues;

/* Generated into fmu_table.c: the variables by value reference and their start values (0, "" if none). */
extern const FmuVariable fmu_variables[FMU_N_VARIABLES];
extern const double fmu_real_start[FMU_N_VARIABLES];
extern const int32_t fmu_integer_start[FMU_N_VARIABLES];
extern const char *const fmu_string_start[FMU_N_STRING_SLOTS > 0 ? FMU_N_STRING_SLOTS : 1];

typedef struct Fmu Fmu;

/* The host's logger as the FMI layer received it (fmi2CallbackLogger or fmi3LogMessageCallback). */
typedef void (*FmuHostLogger)(void);

enum { FMU_CATEGORY_WARNING = 0, FMU_CATEGORY_ERROR, FMU_CATEGORY_CALLS, FMU_N_CATEGORIES };

/* What the glue may read and write: the values, the FMU's time, its dynamic state and its model. */
struct Fmu {
    char *name;
    FmuHostLogger logger;
    void *environment;
    int category_on[FMU_N_CATEGORIES];
    int in_error;
    FmuValues v;
    double time;
    int mode;           /* one of the FMU_MODE_* flags */
    int stale;          /* feedthrough outputs must be recomputed from the inputs before they are read */
    int params_changed; /* the model must be rebuilt from the parameters before it is used */
    void *model_state;  /* model_state_size bytes: the block's dynamic state (plain old data) */
    void *model;        /* the block's model derived from the parameters; NULL until built; owned by the glue */
};

/* ------------------------------------------------------------------- hooks: one set per block (the glue)
 * Each returns 0 on success; on failure it writes the reason into why[size] (e.g. "parameter m0 = -1.0
 * must be > 0", the text of the Python twin) and returns non-zero. The layer adds the instance, the
 * function and the time, logs it and returns an error status. */

/* Size of the block's dynamic state (a POD struct the glue defines). */
extern const size_t model_state_size;

/* Validate the parameters, build the model from them, reset the dynamic state to the initial one and
 * write the outputs at fmu->time (the Python twin's initialize_model). */
int model_build(Fmu *fmu, char *why, size_t size);

/* The dynamic state was just copied back (a restored FMU state, or kept across a change of tunable
 * parameters): recompute what derives from it and the parameters, and write the outputs that follow
 * from it. The model has been built. */
int model_restored(Fmu *fmu, char *why, size_t size);

/* Blocks with direct feedthrough (FMU_FEEDTHROUGH): outputs at fmu->time from the inputs set so far. */
int model_outputs(Fmu *fmu, char *why, size_t size);

/* Advance from t by h and write the outputs at t + h. */
int model_step(Fmu *fmu, double t, double h, char *why, size_t size);

/* Release fmu->model (and set it to NULL); called on reset, free and before a rebuild. */
void model_free(Fmu *fmu);

/* A block whose outputs are a function of time and its parameters only (no inputs, no dynamic state)
 * defines its three stateless hooks with this: model_build writes the outputs at the restored time. */
#define FMU_STATELESS_HOOKS                                                               \
    const size_t model_state_size = 0;                                                    \
    int model_restored(Fmu *fmu, char *why, size_t size) {                                \
        (void)fmu, (void)why, (void)size;                                                 \
        return 0;                                                                         \
    }                                                                                     \
    int model_outputs(Fmu *fmu, char *why, size_t size) {                                 \
        (void)fmu, (void)why, (void)size;                                                 \
        return 0;                                                                         \
    }

/* ------------------------------------------------------------------------------- for the glue */

/* fmu->model, allocated zeroed on first use (size bytes); NULL with why = "out of memory" if that fails. */
void *fmu_model(Fmu *fmu, size_t size, char *why, size_t why_size);

/* free(fmu->model) and forget it: the model_free of a block whose model is one allocation. */
void fmu_free_model(Fmu *fmu);

/* x as Python's repr(x) writes it (10.0, 1e+16, inf, nan): the C cores' auv_format_repr (params.c). */
void fmu_format_double(char *buf, size_t size, double x);

/* Log a message with category logCalls (only when the host enabled it). */
void fmu_trace(const Fmu *fmu, const char *format, ...);

/* ------------------------------------------------------ for the FMI layers (fmi2_layer.c, fmi3_layer.c)
 * Every function takes the name of the FMI function it serves (for the messages), checks that the call is
 * allowed in the instance's state and returns FMU_OK, or logs why not, enters the error state and returns
 * FMU_ERROR. */

/* Lifecycle states as bit flags, so that each function names the states it may be called in. */
enum {
    FMU_MODE_INSTANTIATED = 1,
    FMU_MODE_INITIALIZATION = 2,
    FMU_MODE_STEP = 4,
    FMU_MODE_TERMINATED = 8,
    FMU_ANY_MODE = 15,
    FMU_ALSO_IN_ERROR = 16 /* the function may also be called after an earlier error */
};

/* The words of one standard that the engine's messages use; each FMI layer defines it. */
typedef struct {
    const char *reset, *set_state, *free_instance, *enter_initialization, *terminate;
    const char *type[4]; /* by FMU_REAL ... FMU_STRING: "Real" or "Float64", ... */
} FmuApiNames;
extern const FmuApiNames fmu_api_names;

/* Pass a text to the host's logger (the FMI layer knows its signature; FMI 2.0's takes a format). */
void fmu_send(FmuHostLogger logger, void *environment, const char *instance, FmuStatus status,
              const char *category, const char *text);

extern const char *const fmu_category_names[FMU_N_CATEGORIES];

/* A new instance in the state Instantiated with the start values; NULL if out of memory. */
Fmu *fmu_new(const char *name, FmuHostLogger logger, void *environment, int logging_on);
void fmu_free(Fmu *fmu);
FmuStatus fmu_fail(Fmu *fmu, const char *function, const char *format, ...);
int fmu_allowed(Fmu *fmu, const char *function, int modes);
const char *fmu_variable_name(uint32_t vr);

FmuStatus fmu_set_debug_logging(Fmu *fmu, const char *function, int logging_on, size_t n, const char *const categories[]);
FmuStatus fmu_set_start_time(Fmu *fmu, const char *function, double start_time); /* while Instantiated */
FmuStatus fmu_enter_initialization(Fmu *fmu, const char *function);
FmuStatus fmu_exit_initialization(Fmu *fmu, const char *function);
FmuStatus fmu_terminate(Fmu *fmu, const char *function);
FmuStatus fmu_reset(Fmu *fmu);

/* Before reading nvr values of `type`: checks and brings the outputs among them up to date. */
FmuStatus fmu_check_get(Fmu *fmu, const char *function, const uint32_t vr[], size_t nvr, const void *values,
                        int type);
/* Before writing nvr values of `type`: every reference is checked before anything is written; after
 * writing them, the layer calls fmu_changed. */
FmuStatus fmu_check_set(Fmu *fmu, const char *function, const uint32_t vr[], size_t nvr, const void *values,
                        int type);
void fmu_changed(Fmu *fmu, const uint32_t vr[], size_t nvr);
FmuStatus fmu_set_strings(Fmu *fmu, const char *function, const uint32_t vr[], size_t nvr,
                          const char *const values[]);

FmuStatus fmu_get_state(Fmu *fmu, const char *function, void **state);
FmuStatus fmu_set_state(Fmu *fmu, const char *function, const void *state);
FmuStatus fmu_free_state(Fmu *fmu, const char *function, void **state);
FmuStatus fmu_serialized_size(Fmu *fmu, const char *function, const void *state, size_t *size);
FmuStatus fmu_serialize(Fmu *fmu, const char *function, const void *state, unsigned char *bytes, size_t size);
FmuStatus fmu_deserialize(Fmu *fmu, const char *function, const unsigned char *bytes, size_t size, void **state);

/* One communication step from t by h (t checked against the FMU's own clock). */
FmuStatus fmu_do_step(Fmu *fmu, const char *function, double t, double h);

#endif
