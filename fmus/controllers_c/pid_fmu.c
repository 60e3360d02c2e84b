/* PidControllerC.fmu: the C core of fmus/c_core/pid.h as an FMI 2.0 co-simulation FMU, the C twin of
   PidController.fmu (see controller_glue.h for the sampling semantics). */

#include "pid.h"

#define CONTROLLER AuvPid
#define CONTROLLER_PARAMS AuvPidParams
#define CONTROLLER_STATE AuvPidState
#define CONTROLLER_TABLE auv_pid_parameter_table
#define CONTROLLER_INIT auv_pid_init
#define CONTROLLER_OUTPUT auv_pid_output
#define CONTROLLER_COMMIT auv_pid_commit
#define CONTROLLER_PENDING auv_pid_pending
#define CONTROLLER_GET_STATE auv_pid_get_state
#define CONTROLLER_SET_STATE auv_pid_set_state
#define CONTROLLER_HAS_NU_D 0

#include "controller_glue.h"
