"""Disturbance.fmu: ocean disturbance forces and moments tau_d(t) (paper Section 4.1, docs/MODEL.md section 4).

A thin adapter over ``auv_core.disturbance``: per axis a bias, one sinusoid and optional seeded
band-limited noise, a function of time only (no inputs). The outputs at a communication point are tau_d
at that time.
"""

from auvfmu import AuvSlave

from auv_core import disturbance as core
from auv_core.names import FORCE_UNITS, disturbance_units


class Disturbance(AuvSlave):
    """tau_d(t) = bias + amplitude sin(omega t + phase) + band-limited noise, per axis."""

    description = "Ocean disturbance of Ju et al., JMSE 2024, Section 4.1, with optional seeded noise"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        preset = core.disturbance_preset("paper")
        bounds = core.PARAMETER_BOUNDS
        self._coefficient_vrs = {}
        for j, axis in enumerate(core.AXES):
            for key, unit in disturbance_units(axis).items():
                name = f"{key}_{axis}"
                self._coefficient_vrs[key, j] = self.parameter(
                    name,
                    getattr(preset, key)[j],
                    f"{key.replace('_', ' ')} of tau_d_{axis}",
                    unit=unit,
                    bounds=bounds.get(name, (None, None)),
                )
        self.parameter(
            "noise_bandwidth",
            preset.noise_bandwidth,
            "highest noise frequency",
            unit="rad/s",
            bounds=bounds["noise_bandwidth"],
        )
        self.parameter(
            "noise_components", preset.noise_components, "sinusoids in the noise sum", bounds=bounds["noise_components"]
        )
        self.parameter("seed", preset.seed, "seed of the noise phases")
        self._out = self.group(
            self.output(f"tau_d_{a}", f"disturbance, {a} axis", unit=FORCE_UNITS[a]) for a in core.AXES
        )
        self.model = None

    def initialize_model(self):
        params = core.DisturbanceParams(
            noise_bandwidth=self.value("noise_bandwidth"),
            noise_components=self.value("noise_components"),
            seed=self.value("seed"),
        )
        for (key, j), vr in self._coefficient_vrs.items():
            getattr(params, key)[j] = self.values[vr]
        self.model = core.Disturbance(params)
        self.write(self._out, self.model(self.time))

    def advance(self, time, step):
        self.write(self._out, self.model(time + step))
