/* DlpidControllerC.fmu: the C core of fmus/c_core/dlpid.h as an FMI 2.0 co-simulation FMU, the C twin of
   DlpidController.fmu (see controller_glue.h for the sampling semantics). */

#include "dlpid.h"

#define CONTROLLER AuvDlpid
#define CONTROLLER_PARAMS AuvDlpidParams
#define CONTROLLER_STATE AuvDlpidState
#define CONTROLLER_TABLE auv_dlpid_parameter_table
#define CONTROLLER_INIT auv_dlpid_init
#define CONTROLLER_OUTPUT auv_dlpid_output
#define CONTROLLER_COMMIT auv_dlpid_commit
#define CONTROLLER_PENDING auv_dlpid_pending
#define CONTROLLER_GET_STATE auv_dlpid_get_state
#define CONTROLLER_SET_STATE auv_dlpid_set_state
#define CONTROLLER_HAS_NU_D 1

#include "controller_glue.h"
