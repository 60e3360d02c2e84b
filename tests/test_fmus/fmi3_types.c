/* Fmi3Types: an FMI 3.0 co-simulation FMU in C with a variable of every FMI 3.0 type the master exchanges, for
   the type registry's tests (tests/fmi3_types.py builds it against the FMI 3.0 headers fmpy ships, and writes
   its modelDescription.xml).

   For each type T (Float32, Float64, Int8, UInt8, Int16, UInt16, Int32, UInt32, Int64, UInt64, Boolean, String,
   Binary): an input in_T (value reference 100 + k) and an output out_T = in_T (200 + k), direct feedthrough.
   Arrays: v_in (3) -> v_out = 2 v_in; m_in (2 x 3, row-major) -> m_out = m_in + 1; and s_in, s_out of n
   elements, n a structural parameter (UInt64, start 4, at most 8): s_out[i] = s_in[i] + i (i from 0).
   Nothing happens in a step but a count (steps, an Int32 output). */

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

#define TEXT 64
#define MAX_N 8
enum { F32, F64, I8, U8, I16, U16, I32, U32, I64, U64, BOOL, STR, BIN, N_TYPES };
enum { VR_TIME = 0, VR_STEPS = 1, VR_IN = 100, VR_OUT = 200, VR_V_IN = 300, VR_V_OUT, VR_M_IN, VR_M_OUT, VR_N,
       VR_S_IN, VR_S_OUT };

typedef struct {
    float f32; double f64; int8_t i8; uint8_t u8; int16_t i16; uint16_t u16; int32_t i32; uint32_t u32;
    int64_t i64; uint64_t u64; bool b; char s[TEXT]; uint8_t bin[TEXT]; size_t bin_size;
    double v[3], m[6], sv[MAX_N];
    double time;
    int32_t steps;
} State;

typedef struct {
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    uint64_t n;
    State s;
} Instance;

static fmi3Status bad(Instance *m, const char *function, fmi3ValueReference vr) {
    char text[128];
    snprintf(text, sizeof text, "%s: no variable of this type with value reference %u", function, (unsigned)vr);
    if (m->log) m->log(m->env, fmi3Error, "logStatusError", text);
    return fmi3Error;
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
    (void)name; (void)token; (void)resources; (void)visible; (void)logging; (void)required; (void)n_required;
    (void)update_cb;
    if (event_mode || early_return) return NULL;
    Instance *m = calloc(1, sizeof(Instance));
    if (!m) return NULL;
    m->env = env;
    m->log = log;
    m->n = 4;
    for (int i = 0; i < 3; i++) m->s.v[i] = i + 1;
    for (int i = 0; i < 6; i++) m->s.m[i] = i + 1;
    return m;
}

void fmi3FreeInstance(fmi3Instance c) { free(c); }
fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean a, fmi3Float64 b, fmi3Float64 start,
                                       fmi3Boolean d, fmi3Float64 e) {
    (void)a; (void)b; (void)d; (void)e;
    ((Instance *)c)->s.time = start;
    return fmi3OK;
}
fmi3Status fmi3ExitInitializationMode(fmi3Instance c) { (void)c; return fmi3OK; }
fmi3Status fmi3Terminate(fmi3Instance c) { (void)c; return fmi3OK; }
fmi3Status fmi3Reset(fmi3Instance c) { (void)c; return fmi3Error; }

/* Scalars of one type: in_T and out_T (= in_T). Arrays and the rest are the type's "extra" below. */
#define SCALARS(NAME, CT, K, FIELD, GET_EXTRA, SET_EXTRA)                                                       \
    fmi3Status fmi3Get##NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t n, CT v[], size_t nv) {    \
        Instance *m = c;                                                                                     \
        size_t j = 0;                                                                                        \
        for (size_t i = 0; i < n; i++) {                                                                     \
            if (vr[i] == VR_IN + K || vr[i] == VR_OUT + K) {                                                 \
                if (j >= nv) return fmi3Error;                                                               \
                v[j++] = m->s.FIELD;                                                                         \
            } else if (!GET_EXTRA(m, vr[i], v, nv, &j)) return bad(m, "fmi3Get" #NAME, vr[i]);              \
        }                                                                                                    \
        return j == nv ? fmi3OK : fmi3Error;                                                                 \
    }                                                                                                        \
    fmi3Status fmi3Set##NAME(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const CT v[],          \
                             size_t nv) {                                                                    \
        Instance *m = c;                                                                                     \
        size_t j = 0;                                                                                        \
        for (size_t i = 0; i < n; i++) {                                                                     \
            if (vr[i] == VR_IN + K) {                                                                        \
                if (j >= nv) return fmi3Error;                                                               \
                m->s.FIELD = v[j++];                                                                         \
            } else if (!SET_EXTRA(m, vr[i], v, nv, &j)) return bad(m, "fmi3Set" #NAME, vr[i]);              \
        }                                                                                                    \
        return j == nv ? fmi3OK : fmi3Error;                                                                 \
    }

#define NONE(m, vr, v, nv, j) ((void)(m), (void)(vr), (void)(v), (void)(nv), (void)(j), 0)

static int copy_out(const double *from, size_t count, double v[], size_t nv, size_t *j) {
    if (*j + count > nv) return 0;
    memcpy(v + *j, from, count * sizeof(double));
    *j += count;
    return 1;
}

static int get_f64(Instance *m, fmi3ValueReference vr, double v[], size_t nv, size_t *j) {
    double tmp[MAX_N > 6 ? MAX_N : 6];
    switch (vr) {
    case VR_TIME: return copy_out(&m->s.time, 1, v, nv, j);
    case VR_V_IN: return copy_out(m->s.v, 3, v, nv, j);
    case VR_V_OUT: for (int i = 0; i < 3; i++) tmp[i] = 2 * m->s.v[i]; return copy_out(tmp, 3, v, nv, j);
    case VR_M_IN: return copy_out(m->s.m, 6, v, nv, j);
    case VR_M_OUT: for (int i = 0; i < 6; i++) tmp[i] = m->s.m[i] + 1; return copy_out(tmp, 6, v, nv, j);
    case VR_S_IN: return copy_out(m->s.sv, m->n, v, nv, j);
    case VR_S_OUT: for (size_t i = 0; i < m->n; i++) tmp[i] = m->s.sv[i] + (double)i; return copy_out(tmp, m->n, v, nv, j);
    default: return 0;
    }
}

static int set_f64(Instance *m, fmi3ValueReference vr, const double v[], size_t nv, size_t *j) {
    double *to; size_t count;
    switch (vr) {
    case VR_V_IN: to = m->s.v; count = 3; break;
    case VR_M_IN: to = m->s.m; count = 6; break;
    case VR_S_IN: to = m->s.sv; count = m->n; break;
    default: return 0;
    }
    if (*j + count > nv) return 0;
    memcpy(to, v + *j, count * sizeof(double));
    *j += count;
    return 1;
}

static int get_u64(Instance *m, fmi3ValueReference vr, uint64_t v[], size_t nv, size_t *j) {
    if (vr != VR_N || *j >= nv) return 0;
    v[(*j)++] = m->n;
    return 1;
}

static int get_i32(Instance *m, fmi3ValueReference vr, int32_t v[], size_t nv, size_t *j) {
    if (vr != VR_STEPS || *j >= nv) return 0;
    v[(*j)++] = m->s.steps;
    return 1;
}

SCALARS(Float32, fmi3Float32, F32, f32, NONE, NONE)
SCALARS(Float64, fmi3Float64, F64, f64, get_f64, set_f64)
SCALARS(Int8, fmi3Int8, I8, i8, NONE, NONE)
SCALARS(UInt8, fmi3UInt8, U8, u8, NONE, NONE)
SCALARS(Int16, fmi3Int16, I16, i16, NONE, NONE)
SCALARS(UInt16, fmi3UInt16, U16, u16, NONE, NONE)
SCALARS(Int32, fmi3Int32, I32, i32, get_i32, NONE)
SCALARS(UInt32, fmi3UInt32, U32, u32, NONE, NONE)
SCALARS(Int64, fmi3Int64, I64, i64, NONE, NONE)
SCALARS(UInt64, fmi3UInt64, U64, u64, get_u64, NONE)
SCALARS(Boolean, fmi3Boolean, BOOL, b, NONE, NONE)

fmi3Status fmi3GetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n, fmi3String v[], size_t nv) {
    Instance *m = c;
    if (n != nv) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_IN + STR && vr[i] != VR_OUT + STR) return bad(m, "fmi3GetString", vr[i]);
        v[i] = m->s.s;
    }
    return fmi3OK;
}

fmi3Status fmi3SetString(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const fmi3String v[], size_t nv) {
    Instance *m = c;
    if (n != nv) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_IN + STR || !v[i] || strlen(v[i]) >= TEXT) return bad(m, "fmi3SetString", vr[i]);
        strcpy(m->s.s, v[i]);
    }
    return fmi3OK;
}

fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n, size_t sizes[], fmi3Binary v[],
                         size_t nv) {
    Instance *m = c;
    if (n != nv) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_IN + BIN && vr[i] != VR_OUT + BIN) return bad(m, "fmi3GetBinary", vr[i]);
        v[i] = m->s.bin;
        sizes[i] = m->s.bin_size;
    }
    return fmi3OK;
}

fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t n, const size_t sizes[],
                         const fmi3Binary v[], size_t nv) {
    Instance *m = c;
    if (n != nv) return fmi3Error;
    for (size_t i = 0; i < n; i++) {
        if (vr[i] != VR_IN + BIN || sizes[i] > TEXT) return bad(m, "fmi3SetBinary", vr[i]);
        memcpy(m->s.bin, v[i], sizes[i]);
        m->s.bin_size = sizes[i];
    }
    return fmi3OK;
}

fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_set_prior,
                      fmi3Boolean *event_needed, fmi3Boolean *terminate, fmi3Boolean *early,
                      fmi3Float64 *last_successful) {
    (void)no_set_prior;
    Instance *m = c;
    *event_needed = fmi3False;
    *terminate = fmi3False;
    *early = fmi3False;
    m->s.time = t + h;
    m->s.steps += 1;
    *last_successful = t + h;
    return fmi3OK;
}

fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *s) {
    State *copy = *s ? (State *)*s : malloc(sizeof(State));
    if (!copy) return fmi3Error;
    *copy = ((Instance *)c)->s;
    *s = copy;
    return fmi3OK;
}

fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState s) {
    ((Instance *)c)->s = *(State *)s;
    return fmi3OK;
}

fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *s) {
    (void)c;
    free(*s);
    *s = NULL;
    return fmi3OK;
}
