/* Helpers the C cores share among themselves; not part of the API (auv_core.h does not include this). */
#ifndef AUV_C_CORE_INTERNAL_H
#define AUV_C_CORE_INTERNAL_H

#include <stddef.h>

#include "params.h"

/* Write a printf-style message into (message, size) if message is not NULL; return status. */
int auv_fail(char *message, size_t size, int status, const char *format, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 4, 5)))
#endif
    ;

/* AUV_PARAMETER_ERROR with "parameter <name> = <repr(value)> <reason>" (auv_core.params.ParameterError). */
int auv_fail_real(char *message, size_t size, const char *name, double value, const char *reason);
int auv_fail_int(char *message, size_t size, const char *name, int value, const char *reason);
int auv_fail_string(char *message, size_t size, const char *name, const char *value, const char *reason);

/* Python's "math domain error" (ValueError of math.sin, math.cos, math.remainder on an infinity). */
int auv_fail_domain(char *message, size_t size);

/* RuntimeError of SampledController._take_sample: commit() without a sample. */
int auv_fail_no_sample(char *message, size_t size);

/* Copy n doubles. */
void auv_copy(double *to, const double *from, int n);

/*
 * A block's parameter table from its X-macro list, e.g.
 *     #define AUV_TABLE_TYPE AuvPlantParams
 *     AUV_PARAMETER_TABLE(plant, AUV_PLANT_PARAMETERS)
 * defines auv_plant_parameter_table.
 */
#define AUV_TABLE_ENTRY(kind, name, rule) {#name, AUV_##kind, AUV_RULE_##rule, offsetof(AUV_TABLE_TYPE, name)},
#define AUV_PARAMETER_TABLE(block, LIST)                                                                  \
    static const AuvParameter block##_parameters[] = {LIST(AUV_TABLE_ENTRY)};                             \
    const AuvParameterTable auv_##block##_parameter_table = {                                             \
        #block, sizeof(AUV_TABLE_TYPE), sizeof block##_parameters / sizeof block##_parameters[0], block##_parameters};

/* With AUV_VEHICLE_PARAMETERS: copy the vehicle fields of `params` (any struct listing them) into `vehicle`. */
#define AUV_COPY_VEHICLE_FIELD(kind, name, rule) vehicle.name = params->name;

#endif
