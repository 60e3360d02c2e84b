/*
 * The contract between the generic FMI 2.0 co-simulation layer (fmi2_layer.c) and the glue of one block.
 *
 * fmi2_layer.c implements every fmi2* function of fmi2Functions.h once: the lifecycle state machine, the
 * variable table (get/set of Real, Integer, Boolean and String by value reference, with type, causality
 * and variability checks), the clock check of the communication point, FMU state and its serialization,
 * and error messages through the host's logger naming the instance, the function, the variable and the
 * time. A block adds only its model, through the five hooks at the end of this file, and a variable table
 * that fmus/build_c.py generates from the block's Python twin into fmu_table.h.
 *
 * The values of all variables live in FmuValues, indexed by value reference (the generator checks that the
 * references are 0 .. FMU_N_VARIABLES-1 in order). A block's dynamic state is a plain-old-data struct of
 * model_state_size bytes (no pointers): FMU state copies it byte for byte. Whatever the block derives
 * from its parameters (gains, tables) lives behind Fmu.model, owned by the glue, and is rebuilt from the
 * parameters whenever they change or a state is restored.
 */

#ifndef FMI2_LAYER_H
#define FMI2_LAYER_H

#include <stddef.h>

#include "fmi2Functions.h"

enum { FMU_REAL, FMU_INTEGER, FMU_BOOLEAN, FMU_STRING };
enum { FMU_PARAMETER, FMU_INPUT, FMU_OUTPUT };
enum { FMU_FIXED, FMU_TUNABLE, FMU_DISCRETE, FMU_CONTINUOUS };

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

/* The value of every variable, by value reference. Integer and Boolean share `integer`. */
typedef struct {
    fmi2Real real[FMU_N_VARIABLES];
    fmi2Integer integer[FMU_N_VARIABLES];
    char string[FMU_N_STRING_SLOTS > 0 ? FMU_N_STRING_SLOTS : 1][FMU_STRING_SIZE];
} FmuValues;

/* Generated into fmu_table.c: the variables by value reference and their start values (0, "" if none). */
extern const FmuVariable fmu_variables[FMU_N_VARIABLES];
extern const fmi2Real fmu_real_start[FMU_N_VARIABLES];
extern const fmi2Integer fmu_integer_start[FMU_N_VARIABLES];
extern const char *const fmu_string_start[FMU_N_STRING_SLOTS > 0 ? FMU_N_STRING_SLOTS : 1];

typedef struct Fmu Fmu;

/* What the glue may read and write: the values, the FMU's time, its dynamic state and its model. */
struct Fmu {
    char *name;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment environment;
    int category_on[3];
    int in_error;
    FmuValues v;
    double time;
    int mode;           /* one of the MODE_* flags of fmi2_layer.c */
    int stale;          /* feedthrough outputs must be recomputed from the inputs before they are read */
    int params_changed; /* the model must be rebuilt from the parameters before it is used */
    void *model_state;  /* model_state_size bytes: the block's dynamic state (plain old data) */
    void *model;        /* the block's model derived from the parameters; NULL until built; owned by the glue */
};

/* ------------------------------------------------------------------- hooks: one set per block (the glue)
 * Each returns 0 on success; on failure it writes the reason into why[size] (e.g. "parameter m0 = -1.0
 * must be > 0", the text of the Python twin) and returns non-zero. The layer adds the instance, the
 * function and the time, logs it and returns fmi2Error. */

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

#endif
