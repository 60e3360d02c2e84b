"""PidController.fmu: the single-loop PID of the paper's comparison (Section 4.1, Table 2; MODEL.md section 7.2)
as an FMI 2.0 co-simulation slave.

A thin adapter over ``auv_core.control.pid.Pid``: a discrete PID per coordinate of eta on e = eta_d - eta,
derivative on the filtered measurement, linear forces in the inertial frame rotated into the body frame by
R^T, moments on the attitude errors directly, outputs clipped to +-tau_max. Sampled at the communication
points with direct feedthrough (declared per output in ModelStructure), held over [t_n, t_n + h); doStep
commits the integrals and filters from the sample at t_n. Gains and the derivative filter time are
tunable. Start values: the ``paper`` preset of ``controllers.toml``.
"""

from auvfmu import AuvSlave

from auv_core.control.common import AXES, MEASURED, REFERENCE
from auv_core.control.pid import KIND, OUTPUT_DEPENDENCIES, PARAMETERS, Pid
from auv_core.control.presets import controller_preset

_UNIT = {
    "x": "m", "y": "m", "z": "m", "phi": "rad", "theta": "rad", "psi": "rad",
    "u": "m/s", "v": "m/s", "w": "m/s", "p": "rad/s", "q": "rad/s", "r": "rad/s",
}  # fmt: skip
_FORCE = {"u": "N", "v": "N", "w": "N", "p": "N m", "q": "N m", "r": "N m"}


_UNUSED = " (not used by this controller)"


def _reference_doc(name):
    base = name.split("_d")[0]
    unit = _UNIT[base]
    if name.endswith("_ddot"):
        return f"reference {base}, second derivative{_UNUSED} [{unit}/s2]"
    if name.endswith("_dot"):
        return f"reference {base}, first derivative{_UNUSED} [{unit}/s]"
    return f"reference {base} [{unit}]"


class PidController(AuvSlave):
    """Single-loop PID on the position and attitude errors -> thrust."""

    description = "Single-loop PID of the comparison in Ju et al., JMSE 2024 (MODEL.md 7.2)"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        start = controller_preset(KIND, "paper")
        for spec in PARAMETERS:
            self.parameter(spec.name, start[spec.name], spec.description, tunable=spec.tunable)
        self._in_measured = [
            self.input(n, 0.0, f"measured {n}{_UNUSED if n in AXES else ''} [{_UNIT[n]}]") for n in MEASURED
        ]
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
        self.controller = None

    def initialize_model(self):
        self.controller = Pid({spec.name: self.value(spec.name) for spec in PARAMETERS})

    def update_feedthrough(self):
        tau = self.controller.output(self.time, self.read(self._in_measured), self.read(self._in_reference))
        self.write(self._out_tau, tau)

    def advance(self, time, step):
        if not self.controller.pending:  # e.g. right after an FMU state was restored
            self.update_feedthrough()
        self.controller.commit(step)

    def hidden_state(self):
        return self.controller.get_state() if self.controller is not None else {}

    def restore_hidden_state(self, state):
        if state and self.controller is not None:
            self.controller.set_state(state)
