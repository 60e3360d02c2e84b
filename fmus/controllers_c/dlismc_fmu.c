/* DlismcControllerC.fmu: the C core of fmus/c_core/dlismc.h as an FMI 2.0 co-simulation FMU, the C twin of
   DlismcController.fmu (see controller_glue.h for the sampling semantics). */

#include "dlismc.h"

#define CONTROLLER AuvDlismc
#define CONTROLLER_PARAMS AuvDlismcParams
#define CONTROLLER_STATE AuvDlismcState
#define CONTROLLER_TABLE auv_dlismc_parameter_table
#define CONTROLLER_INIT auv_dlismc_init
#define CONTROLLER_OUTPUT auv_dlismc_output
#define CONTROLLER_COMMIT auv_dlismc_commit
#define CONTROLLER_PENDING auv_dlismc_pending
#define CONTROLLER_GET_STATE auv_dlismc_get_state
#define CONTROLLER_SET_STATE auv_dlismc_set_state
#define CONTROLLER_HAS_NU_D 1

#include "controller_glue.h"
