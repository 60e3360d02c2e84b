"""AuvPlant.fmu: the 6-DOF AUV (paper Eqs. 1-10, docs/MODEL.md sections 1-3) as an FMI 2.0 co-simulation slave.

A thin adapter over ``auv_core.plant.Plant``: fixed-step RK4 inside doStep with ``substeps`` internal
steps, the commanded thrust clipped to +-tau_max and held with the disturbance over the step. No output
depends on an input at the same instant: tau_applied_* and reaction_torque report what was applied over
the step that ended at the current communication point (zero before the first step).
"""

import math

from auvfmu import AuvSlave

from auv_core.kinematics import SingularAttitudeError, check_pitch
from auv_core.names import AXES, FORCE_UNITS, UNITS, VEHICLE_UNITS
from auv_core.params import (
    PARAMETER_BOUNDS,
    PARAMETER_DOC,
    STATE_NAMES,
    ParameterError,
    VehicleParams,
    initial_state,
    vehicle_preset,
)
from auv_core.plant import Plant

STATE_DOC = {
    "x": "north position", "y": "east position", "z": "depth",
    "phi": "roll", "theta": "pitch", "psi": "yaw",
    "u": "surge velocity", "v": "sway velocity", "w": "heave velocity",
    "p": "roll rate", "q": "pitch rate", "r": "yaw rate",
}  # fmt: skip
MIN_SUBSTEPS = 1


class AuvPlant(AuvSlave):
    """6-DOF AUV plant with thruster saturation and propeller reaction torque."""

    description = "6-DOF AUV (Ju et al., JMSE 2024, Eq. 10) with thruster limit and propeller reaction torque"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        defaults = vehicle_preset("standin").as_dict()
        self._param_names = tuple(defaults)
        for name, value in defaults.items():
            unit = VEHICLE_UNITS[name] if isinstance(value, float) else None
            bounds = PARAMETER_BOUNDS.get(name, (None, None))
            self.parameter(name, value, PARAMETER_DOC[name], unit=unit, bounds=bounds)
        for name, value in zip(STATE_NAMES, initial_state(), strict=True):
            self.parameter(f"{name}0", value, f"initial {STATE_DOC[name]}", unit=UNITS[name])
        self.parameter("substeps", 1, "RK4 steps per communication step", bounds=(MIN_SUBSTEPS, None))
        self._in_tau = self.group(
            self.input(f"tau_{a}", 0.0, f"commanded generalised force, {a} axis", FORCE_UNITS[a]) for a in AXES
        )
        self._in_dist = self.group(
            self.input(f"tau_d_{a}", 0.0, f"disturbance, {a} axis", FORCE_UNITS[a]) for a in AXES
        )
        self._out_state = self.group(self.output(n, STATE_DOC[n], unit=UNITS[n]) for n in STATE_NAMES)
        self._out_applied = self.group(
            self.output(
                f"tau_applied_{a}", f"thrust applied over the last step (after the limit), {a}", unit=FORCE_UNITS[a]
            )
            for a in AXES
        )
        self._out_tf = self.output(
            "reaction_torque", "reaction torque T_f applied over the last step", unit=FORCE_UNITS["p"]
        )
        self.plant = None

    def initialize_model(self):
        params = VehicleParams(**{name: self.value(name) for name in self._param_names}).validate()
        substeps = self.value("substeps")
        if substeps < MIN_SUBSTEPS:
            raise ParameterError("substeps", substeps, f"must be >= {MIN_SUBSTEPS}")
        state0 = [self.value(f"{n}0") for n in STATE_NAMES]
        for name, value in zip(STATE_NAMES, state0, strict=True):
            if not math.isfinite(value):
                raise ParameterError(f"{name}0", value, "is not a finite number")
        try:
            check_pitch(state0[4])
        except SingularAttitudeError as exc:
            raise ParameterError("theta0", state0[4], str(exc)) from exc
        plant = Plant(params, state0, substeps)
        self.plant = plant
        self._publish()

    def _publish(self):
        plant = self.plant
        self.write(self._out_state, plant.state)
        self.write(self._out_applied, plant.tau_applied)
        self.values[self._out_tf] = plant.reaction_torque

    def advance(self, time, step):
        self.plant.step(time, step, self.read(self._in_tau), self.read(self._in_dist))
        self._publish()

    def hidden_state(self):
        plant = self.plant
        if plant is None:
            return {}
        return {
            "state": list(plant.state),
            "tau_applied": list(plant.tau_applied),
            "reaction_torque": plant.reaction_torque,
        }

    def restore_hidden_state(self, state):
        if state and self.plant is not None:
            self.plant.state = list(state["state"])
            self.plant.tau_applied = list(state["tau_applied"])
            self.plant.reaction_torque = state["reaction_torque"]
            self._publish()
