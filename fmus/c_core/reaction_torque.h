/*
 * Propeller reaction torque on the roll axis (paper Eqs. 7-8, docs/MODEL.md section 3), as
 * auv_core/reaction_torque.py computes it.
 */
#ifndef AUV_C_CORE_REACTION_TORQUE_H
#define AUV_C_CORE_REACTION_TORQUE_H

#include "params.h"

/*
 * Roll moment T_f (N m) from the applied surge thrust tau_u or roll moment tau_p in the thruster's mode:
 * propeller -sigma (K_Q/K_T) D_p tau_u; paper (K_Q/K_T) tau_p; off 0.
 */
double auv_reaction_torque(double tau_u, double tau_p, const AuvThruster *thruster);

#endif
