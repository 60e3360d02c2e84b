/*
 * What the glue of a block over a C core (fmus/c_core/) needs from the FMI layer: the core's parameter
 * struct filled from the FMU's values. The core lists its parameters once with their names, kinds and
 * struct offsets (AuvParameterTable, fmus/c_core/README.md); the names are the FMU's variable names, so
 * one function serves every block.
 */
#ifndef CORE_GLUE_H
#define CORE_GLUE_H

#include <stddef.h>

#include "fmu_layer.h"
#include "params.h"

/*
 * Write every parameter of `table` into `params` (a struct of table->size bytes) from the FMU variable of
 * the same name. String fields borrow the FMU's own buffer (valid until the variable is set again). A
 * parameter the FMU does not have, or has with another type, is an error (the core and the generated
 * table disagree: a build defect, reported rather than left at zero).
 */
int fmu_core_parameters(const Fmu *fmu, const AuvParameterTable *table, void *params, char *why, size_t size);

#endif
