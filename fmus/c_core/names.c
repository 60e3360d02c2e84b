/* The shared names (names.h; auv_core/names.py, params.STATE_NAMES, control.common.REFERENCE). */
#include "names.h"

const char *const AUV_COORDINATES[AUV_N_DOF] = {"x", "y", "z", "phi", "theta", "psi"};
const char *const AUV_STATE_NAMES[AUV_N_STATES] = {"x", "y", "z", "phi", "theta", "psi",
                                                    "u", "v", "w", "p",   "q",     "r"};
const char *const AUV_REFERENCE_NAMES[AUV_N_REFERENCE] = {
    "x_d",      "y_d",      "z_d",      "phi_d",      "theta_d",      "psi_d",
    "x_d_dot",  "y_d_dot",  "z_d_dot",  "phi_d_dot",  "theta_d_dot",  "psi_d_dot",
    "x_d_ddot", "y_d_ddot", "z_d_ddot", "phi_d_ddot", "theta_d_ddot", "psi_d_ddot"};
