"""Reference.fmu: the reference path eta_d(t) with analytic first and second derivatives (paper Sections
4.2-4.3, docs/MODEL.md section 5).

A thin adapter over ``auv_core.reference``. ``scene`` = 1 or 2 selects the paper's scenes from
``auv_core/data/scenes.toml``; ``scene`` = 0 builds the path from the coefficient parameters
``<c>_d_offset + <c>_d_rate t + <c>_d_amplitude sin(<c>_d_omega t + <c>_d_phase)``. The coefficients'
start values are Scene 1's; changing one while a built-in scene is selected is an error rather than
silently ignored.
"""

from auvfmu import AuvSlave

from auv_core import reference as core
from auv_core.names import COORDINATE_UNITS, derivative_unit, reference_units
from auv_core.params import ParameterError


class Reference(AuvSlave):
    """eta_d, eta_d_dot, eta_d_ddot of the selected scene, at the current communication point."""

    description = "Reference trajectories of Ju et al., JMSE 2024, Scenes 1 and 2, or a custom sinusoid-plus-ramp path"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.parameter(
            "scene", 1, "1 or 2: the paper's scenes; 0: the coefficient parameters below",
            bounds=(0, max(core.available_scenes())),
        )  # fmt: skip
        default = core.scene(1)
        self._coefficient_vrs = []
        for name, coordinate in zip(core.COORDINATES, default.coordinates, strict=True):
            units = reference_units(name)
            self._coefficient_vrs.append(
                [
                    self.parameter(
                        f"{name}_d_{key}",
                        getattr(coordinate, key),
                        f"{key} of {name}_d, used when scene = 0",
                        unit=units[key],
                    )
                    for key in core.COEFFICIENTS
                ]
            )

        def outputs(suffix, what, order):
            return [
                self.output(f"{n}_d{suffix}", f"{what}{n}_d", unit=derivative_unit(COORDINATE_UNITS[n], order))
                for n in core.COORDINATES
            ]

        # eta_d, eta_d_dot, eta_d_ddot: 18 outputs written in one go at every step
        self._outputs = self.group(outputs("", "reference ", 0) + outputs("_dot", "first derivative of ", 1)
                                   + outputs("_ddot", "second derivative of ", 2))  # fmt: skip
        self.trajectory = None

    def initialize_model(self):
        number = self.value("scene")
        if number == 0:
            coordinates = tuple(core.Coordinate(*(self.values[vr] for vr in vrs)) for vrs in self._coefficient_vrs)
            trajectory = core.Trajectory(coordinates, "custom").validate()
        else:
            if number not in core.available_scenes():
                raise ParameterError(
                    "scene", number, f"is not 0 (custom) or a scene of scenes.toml {core.available_scenes()}"
                )
            for vrs in self._coefficient_vrs:
                for vr in vrs:
                    if self.values[vr] != self._starts[vr]:
                        raise ParameterError(
                            self.vars[vr].name,
                            self.values[vr],
                            f"was changed but scene = {number} selects a "
                            "built-in scene; set scene = 0 to use the coefficient parameters",
                        )
            trajectory = core.scene(number)
        self.trajectory = trajectory
        self._publish(self.time)

    def _publish(self, t):
        pos, vel, acc = self.trajectory(t)
        self.write(self._outputs, (*pos, *vel, *acc))

    def advance(self, time, step):
        self._publish(time + step)
