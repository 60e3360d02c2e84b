/* Filling a C core's parameter struct from the FMU's values (core_glue.h). */

#include <stdio.h>
#include <string.h>

#include "core_glue.h"

static const int FMU_TYPE_OF_KIND[] = {
    [AUV_REAL] = FMU_REAL, [AUV_INTEGER] = FMU_INTEGER, [AUV_BOOLEAN] = FMU_BOOLEAN, [AUV_STRING] = FMU_STRING};

static int find(const char *name) {
    for (int vr = 0; vr < FMU_N_VARIABLES; vr++)
        if (strcmp(fmu_variables[vr].name, name) == 0) return vr;
    return -1;
}

int fmu_core_parameters(const Fmu *fmu, const AuvParameterTable *table, void *params, char *why, size_t size) {
    memset(params, 0, table->size);
    for (size_t k = 0; k < table->count; k++) {
        const AuvParameter *p = &table->parameters[k];
        int vr = find(p->name);
        if (vr < 0 || fmu_variables[vr].type != FMU_TYPE_OF_KIND[p->kind] ||
            fmu_variables[vr].causality != FMU_PARAMETER) {
            snprintf(why, size, "the %s core's parameter %s is not a parameter of this FMU with the same type "
                     "(the C core and the generated variable table disagree: rebuild)", table->block, p->name);
            return 1;
        }
        char *field = (char *)params + p->offset;
        switch (p->kind) {
            case AUV_REAL: memcpy(field, &fmu->v.real[vr], sizeof(double)); break;
            case AUV_INTEGER:
            case AUV_BOOLEAN: {
                int value = fmu->v.integer[vr];
                memcpy(field, &value, sizeof value);
                break;
            }
            case AUV_STRING: {
                const char *value = fmu->v.string[fmu_variables[vr].slot];
                memcpy(field, &value, sizeof value);
                break;
            }
        }
    }
    return 0;
}
