/* Every C core in one include (fmus/c_core/README.md). */
#ifndef AUV_C_CORE_H
#define AUV_C_CORE_H

#include "names.h"
#include "params.h"
#include "kinematics.h"
#include "dynamics.h"
#include "reaction_torque.h"
#include "plant.h"
#include "reference.h"
#include "control_common.h"
#include "dlismc.h"
#include "pid.h"
#include "dlpid.h"

#endif
