"""Ocean disturbance forces and moments tau_d(t) (paper Section 4.1, docs/MODEL.md section 4).

Each axis j in (u, v, w, p, q, r) gets a bias, one sinusoid and optional band-limited noise:

    tau_d_j(t) = bias_j + A_j sin(omega_j t + phase_j) + sum_k a_j sin(Omega_k t + phi_jk)

The noise is a sum of N sinusoids with frequencies Omega_k = bandwidth (k - 1/2) / N, k = 1..N, and
phases phi_jk = 2 pi U_jk, each with amplitude a_j = rms_j sqrt(2/N) so its RMS is rms_j. The uniform
numbers U_jk come from SplitMix64 (:func:`splitmix64_uniforms`), a generator simple enough to reproduce
bit for bit in any language, so an FMU of this block written in C or Modelica can match it exactly.
tau_d is a smooth, deterministic function of time: a repeated or rolled-back run sees the same
disturbance, and an integrator of any order meets it at its true values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .names import AXES
from .params import ParameterError, load_toml

_MASK64 = (1 << 64) - 1


def splitmix64_uniforms(seed: int, count: int) -> list[float]:
    """``count`` uniform numbers in [0, 1) from SplitMix64 started at ``seed`` (taken modulo 2^64).

    Each output z is mixed from x += 0x9E3779B97F4A7C15 by the SplitMix64 finaliser, and mapped to
    (z >> 11) * 2^-53. Stream j of the disturbance (axis j) starts at ``seed * 6 + j``.
    """
    x = seed & _MASK64
    out = []
    for _ in range(count):
        x = (x + 0x9E3779B97F4A7C15) & _MASK64
        z = x
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK64
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK64
        z ^= z >> 31
        out.append((z >> 11) * (1.0 / 9007199254740992.0))
    return out


PARAMETER_BOUNDS = {
    **{f"noise_rms_{axis}": (0.0, None) for axis in AXES},
    "noise_bandwidth": (0.0, None),
    "noise_components": (1, None),
}
"""(min, max) of the parameters :meth:`DisturbanceParams.validate` bounds, by FMU name (None: unbounded;
noise_bandwidth must also be > 0)."""


@dataclass
class DisturbanceParams:
    """Coefficients of tau_d(t), each a 6-list over the axes (N for u, v, w; N*m for p, q, r; rad/s; rad)."""

    amplitude: list[float] = field(default_factory=lambda: [0.0] * 6)
    omega: list[float] = field(default_factory=lambda: [0.0] * 6)
    phase: list[float] = field(default_factory=lambda: [0.0] * 6)
    bias: list[float] = field(default_factory=lambda: [0.0] * 6)
    noise_rms: list[float] = field(default_factory=lambda: [0.0] * 6)
    noise_bandwidth: float = 1.0
    noise_components: int = 16
    seed: int = 0

    def validate(self, owner: str = "") -> DisturbanceParams:
        for name in ("amplitude", "omega", "phase", "bias", "noise_rms"):
            values = getattr(self, name)
            for axis, value in zip(AXES, values, strict=True):
                if not math.isfinite(value):
                    raise ParameterError(f"{name}_{axis}", value, "is not a finite number", owner)
        for axis, value in zip(AXES, self.noise_rms, strict=True):
            if value < 0.0:
                raise ParameterError(f"noise_rms_{axis}", value, "must be >= 0", owner)
        if not (math.isfinite(self.noise_bandwidth) and self.noise_bandwidth > 0.0):
            raise ParameterError("noise_bandwidth", self.noise_bandwidth, "must be a finite number > 0", owner)
        if self.noise_components < 1:
            raise ParameterError("noise_components", self.noise_components, "must be >= 1", owner)
        return self


def disturbance_preset(name: str = "paper") -> DisturbanceParams:
    """The named preset from ``data/disturbances.toml``."""
    table = load_toml("disturbances.toml")
    if name not in table:
        raise KeyError(f"disturbances.toml: no preset {name!r} (have: {', '.join(table)})")
    entry = table[name]
    params = DisturbanceParams(
        noise_bandwidth=float(entry.get("noise_bandwidth", 1.0)),
        noise_components=int(entry.get("noise_components", 16)),
        seed=int(entry.get("seed", 0)),
    )
    for j, axis in enumerate(AXES):
        coefficients = entry.get(axis, {})
        for key in ("amplitude", "omega", "phase", "bias", "noise_rms"):
            getattr(params, key)[j] = float(coefficients.get(key, 0.0))
    return params.validate(owner=f"disturbances.toml [{name}]")


class Disturbance:
    """tau_d(t) for fixed coefficients; the noise phases are drawn once, from ``seed``."""

    def __init__(self, params: DisturbanceParams) -> None:
        self.params = params.validate()
        n = params.noise_components
        self._noise_omega = [params.noise_bandwidth * (k + 0.5) / n for k in range(n)]
        self._noise_amplitude = [rms * math.sqrt(2.0 / n) for rms in params.noise_rms]
        # One stream per (seed, axis): changing the number of components of one axis leaves the others.
        self._noise_phase = [[2.0 * math.pi * u for u in splitmix64_uniforms(params.seed * 6 + j, n)] for j in range(6)]

    def __call__(self, t: float) -> tuple[float, ...]:
        """The six disturbance components at time t (s)."""
        p = self.params
        out = []
        for j in range(6):
            value = p.bias[j] + p.amplitude[j] * math.sin(p.omega[j] * t + p.phase[j])
            a = self._noise_amplitude[j]
            if a != 0.0:
                # A plain left-to-right sum, not sum(): from Python 3.12 sum() compensates rounding, and an
                # implementation of this block in another language must be able to match it bit for bit.
                noise = 0.0
                for om, ph in zip(self._noise_omega, self._noise_phase[j], strict=True):
                    noise += math.sin(om * t + ph)
                value += a * noise
            out.append(value)
        return tuple(out)
