"""Reference trajectories eta_d(t) with analytic first and second derivatives (paper Sections 4.2-4.3,
MODEL.md section 5).

Each coordinate follows c_d(t) = offset + rate t + amplitude sin(omega t + phase), which is exactly the
form of both paper scenes (``data/scenes.toml``) and gives users a family of custom paths.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .params import ParameterError, load_toml

COORDINATES = ("x", "y", "z", "phi", "theta", "psi")
COEFFICIENTS = ("offset", "rate", "amplitude", "omega", "phase")


@dataclass(frozen=True)
class Coordinate:
    """c(t) = offset + rate t + amplitude sin(omega t + phase); units m or rad, s."""

    offset: float = 0.0
    rate: float = 0.0
    amplitude: float = 0.0
    omega: float = 0.0
    phase: float = 0.0

    def evaluate(self, t: float) -> tuple[float, float, float]:
        """(c, c_dot, c_ddot) at time t."""
        arg = self.omega * t + self.phase
        s, c = math.sin(arg), math.cos(arg)
        a, w = self.amplitude, self.omega
        return (self.offset + self.rate * t + a * s, self.rate + a * w * c, -a * w * w * s)


@dataclass(frozen=True)
class Trajectory:
    """Six coordinates (x, y, z, phi, theta, psi) of a reference path."""

    coordinates: tuple[Coordinate, ...]
    description: str = ""

    def __call__(self, t: float) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        """(eta_d, eta_d_dot, eta_d_ddot) at time t, each a 6-tuple."""
        values = [c.evaluate(t) for c in self.coordinates]
        return tuple(v[0] for v in values), tuple(v[1] for v in values), tuple(v[2] for v in values)

    def validate(self, owner: str = "") -> Trajectory:
        for name, coordinate in zip(COORDINATES, self.coordinates, strict=True):
            for key in COEFFICIENTS:
                value = getattr(coordinate, key)
                if not math.isfinite(value):
                    raise ParameterError(f"{name}_d_{key}", value, "is not a finite number", owner)
        return self


def scene(number: int) -> Trajectory:
    """The paper's Scene 1 or 2 from ``data/scenes.toml``."""
    scenes = load_toml("scenes.toml")["scene"]
    key = str(number)
    if key not in scenes:
        raise KeyError(f"scenes.toml: no scene {number} (have: {', '.join(scenes)})")
    entry = scenes[key]
    coordinates = []
    for name in COORDINATES:
        terms = entry.get(name, {})
        unknown = set(terms) - set(COEFFICIENTS)
        if unknown:
            raise KeyError(f"scenes.toml [scene.{key}.{name}]: unknown coefficient(s) {', '.join(sorted(unknown))}")
        coordinates.append(Coordinate(**{k: float(v) for k, v in terms.items()}))
    return Trajectory(tuple(coordinates), entry.get("description", "")).validate(f"scenes.toml [scene.{key}]")


def available_scenes() -> list[int]:
    return sorted(int(k) for k in load_toml("scenes.toml")["scene"])
