"""DlpidController.fmu: the dual-loop PID of the paper's comparison (Section 4.1, Table 2; MODEL.md section 7.3)
as an FMI 2.0 co-simulation slave.

A thin adapter over ``auv_core.control.dlpid.Dlpid``: an outer PID on eta_d - eta gives eta_dot_r =
eta_dot_d + PID, mapped to nu_d = J^-1 eta_dot_r and clipped; an inner PID on nu_d - nu gives the thrust.
The controller samples at the communication points: its outputs at t_n follow from the inputs set at t_n
and the state committed by the previous doStep (direct feedthrough, declared per output in
ModelStructure), and are held over [t_n, t_n + h). doStep(t_n, h) commits the integrals and derivative
filters from the sample at t_n. Gains, nu_d limits and the derivative filter time are tunable; tau_max,
the reaction-torque model, anti_windup and compensate_reaction_torque are fixed. Start values: the
``paper`` preset of ``controllers.toml``. Besides tau_u ... tau_r the FMU outputs the virtual velocities
u_d ... r_d of its position loop.
"""

from auvfmu import AuvSlave

from auv_core.control.common import AXES, MEASURED, REFERENCE
from auv_core.control.dlpid import KIND, OUTPUT_DEPENDENCIES, PARAMETERS, Dlpid
from auv_core.control.presets import controller_preset

_UNIT = {
    "x": "m", "y": "m", "z": "m", "phi": "rad", "theta": "rad", "psi": "rad",
    "u": "m/s", "v": "m/s", "w": "m/s", "p": "rad/s", "q": "rad/s", "r": "rad/s",
}  # fmt: skip
_FORCE = {"u": "N", "v": "N", "w": "N", "p": "N m", "q": "N m", "r": "N m"}


def _reference_doc(name):
    base = name.split("_d")[0]
    unit = _UNIT[base]
    if name.endswith("_ddot"):
        return f"reference {base}, second derivative (not used) [{unit}/s2]"
    if name.endswith("_dot"):
        return f"reference {base}, first derivative [{unit}/s]"
    return f"reference {base} [{unit}]"


class DlpidController(AuvSlave):
    """DLPID: PID position loop -> virtual velocities -> PID velocity loop -> thrust."""

    description = "Dual-loop PID of the comparison in Ju et al., JMSE 2024 (MODEL.md 7.3)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        start = controller_preset(KIND, "paper")
        for spec in PARAMETERS:
            self.parameter(spec.name, start[spec.name], spec.description, tunable=spec.tunable)
        self._in_measured = [self.input(n, 0.0, f"measured {n} [{_UNIT[n]}]") for n in MEASURED]
        self._in_reference = [self.input(n, 0.0, _reference_doc(n)) for n in REFERENCE]
        self._out_tau = [
            self.output(
                f"tau_{a}",
                f"commanded generalised force, {a} axis, clipped to +-tau_max [{_FORCE[a]}]",
                depends_on=OUTPUT_DEPENDENCIES[f"tau_{a}"],
                discrete=True,
            )
            for a in AXES
        ]
        self._out_nud = [
            self.output(
                f"{a}_d",
                f"virtual velocity {a}_d of the position loop, clipped [{_UNIT[a]}]",
                depends_on=OUTPUT_DEPENDENCIES[f"{a}_d"],
                discrete=True,
            )
            for a in AXES
        ]
        self.controller = None

    def initialize_model(self):
        self.controller = Dlpid({spec.name: self.value(spec.name) for spec in PARAMETERS})

    def update_feedthrough(self):
        controller = self.controller
        tau = controller.output(self.time, self.read(self._in_measured), self.read(self._in_reference))
        self.write(self._out_tau, tau)
        self.write(self._out_nud, controller.virtual_velocity)

    def advance(self, time, step):
        if not self.controller.pending:  # e.g. right after an FMU state was restored
            self.update_feedthrough()
        self.controller.commit(step)

    def hidden_state(self):
        return self.controller.get_state() if self.controller is not None else {}

    def restore_hidden_state(self, state):
        if state and self.controller is not None:
            self.controller.set_state(state)
