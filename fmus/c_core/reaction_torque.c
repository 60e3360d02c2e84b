/* Propeller reaction torque on the roll axis (reaction_torque.h; paper Eqs. 7-8, docs/MODEL.md section 3). */
#include "reaction_torque.h"

double auv_reaction_torque(double tau_u, double tau_p, const AuvThruster *t) {
    switch (t->mode) {
        case AUV_REACTION_PROPELLER: return t->propeller_factor * tau_u; /* -sigma (K_Q/K_T) D_p tau_u */
        case AUV_REACTION_PAPER: return t->torque_ratio * tau_p;         /* Eq. 10 as printed */
        default: return 0.0;
    }
}
