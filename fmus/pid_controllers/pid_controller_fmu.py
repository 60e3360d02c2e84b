"""PidController.fmu: the single-loop PID of the paper's comparison (Section 4.1, Table 2; docs/MODEL.md section 7.2)
as an FMI 2.0 co-simulation slave.

A thin adapter over ``auv_core.control.pid.Pid`` (see ``auvfmu.ControllerSlave`` for the sampling
semantics): a discrete PID per coordinate of eta on e = eta_d - eta, derivative on the filtered
measurement, linear forces in the inertial frame rotated into the body frame by R^T, moments on the
attitude errors directly, outputs clipped to +-tau_max. Gains and the derivative filter time are tunable.
"""

from auvfmu import ControllerSlave


class PidController(ControllerSlave):
    """Single-loop PID on the position and attitude errors -> thrust."""

    description = "Single-loop PID of the comparison in Ju et al., JMSE 2024 (docs/MODEL.md 7.2)"
    kind = "pid"
