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

/* Copy n doubles / ints. */
void auv_copy(double *to, const double *from, int n);

#endif
