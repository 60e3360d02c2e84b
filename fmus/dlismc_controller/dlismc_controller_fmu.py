"""DlismcController.fmu: the dual-loop integral sliding-mode controller (paper Section 3, Eqs. 11-27; docs/MODEL.md
section 7.1) as an FMI 2.0 co-simulation slave.

A thin adapter over ``auv_core.control.dlismc.Dlismc`` (see ``auvfmu.ControllerSlave`` for the sampling
semantics). Gains, nu_d limits and filter time constants are tunable; the controller's vehicle model,
anti_windup and compensate_reaction_torque are fixed. Besides tau_u ... tau_r the FMU outputs the virtual
velocities u_d ... r_d of its position loop.
"""

from auvfmu import ControllerSlave


class DlismcController(ControllerSlave):
    """DLISMC: integral sliding-mode position loop -> virtual velocities -> model-based velocity loop -> thrust."""

    description = "Dual-loop integral sliding-mode controller of Ju et al., JMSE 2024 (docs/MODEL.md 7.1)"
    kind = "dlismc"
