"""DlpidController.fmu: the dual-loop PID of the paper's comparison (Section 4.1, Table 2; docs/MODEL.md section 7.3)
as an FMI 2.0 co-simulation slave.

A thin adapter over ``auv_core.control.dlpid.Dlpid`` (see ``auvfmu.ControllerSlave`` for the sampling
semantics): an outer PID on eta_d - eta gives eta_dot_r = eta_dot_d + PID, mapped to nu_d = J^-1 eta_dot_r
and clipped; an inner PID on nu_d - nu gives the thrust. Gains, nu_d limits and the derivative filter time
are tunable; tau_max, the reaction-torque model, anti_windup and compensate_reaction_torque are fixed.
Besides tau_u ... tau_r the FMU outputs the virtual velocities u_d ... r_d of its position loop.
"""

from auvfmu import ControllerSlave


class DlpidController(ControllerSlave):
    """DLPID: PID position loop -> virtual velocities -> PID velocity loop -> thrust."""

    description = "Dual-loop PID of the comparison in Ju et al., JMSE 2024 (docs/MODEL.md 7.3)"
    kind = "dlpid"
