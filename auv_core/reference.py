"""Reference trajectories eta_d(t) with analytic first and second derivatives (paper Sections 4.2-4.3,
docs/MODEL.md section 5).

Each coordinate follows c_d(t) = offset + rate t + amplitude sin(omega t + phase), which is exactly the
form of both paper scenes (``data/scenes.toml``) and gives users a family of custom paths.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .names import COORDINATES
from .params import ParameterError, load_toml

COEFFICIENTS = ("offset", "rate", "amplitude", "omega", "phase")


def _evaluate(rows, t: float) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """The formula, once: c = offset + rate t + a sin(w t + phase), its first and second derivatives, for
    each (offset, rate, a, w, phase) of ``rows``; a plain loop, since it runs at every communication point."""
    pos, vel, acc = [], [], []
    sin, cos = math.sin, math.cos
    for offset, rate, a, w, phase in rows:
        arg = w * t + phase
        s = sin(arg)
        pos.append(offset + rate * t + a * s)
        vel.append(rate + a * w * cos(arg))
        acc.append(-a * w * w * s)
    return tuple(pos), tuple(vel), tuple(acc)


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
        pos, vel, acc = _evaluate(((self.offset, self.rate, self.amplitude, self.omega, self.phase),), t)
        return pos[0], vel[0], acc[0]


@dataclass(frozen=True)
class Trajectory:
    """Six coordinates (x, y, z, phi, theta, psi) of a reference path."""

    coordinates: tuple[Coordinate, ...]
    description: str = ""

    def __post_init__(self) -> None:
        # The coefficients as plain tuples: this runs at every communication point.
        rows = tuple((c.offset, c.rate, c.amplitude, c.omega, c.phase) for c in self.coordinates)
        object.__setattr__(self, "_rows", rows)

    def __call__(self, t: float) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        """(eta_d, eta_d_dot, eta_d_ddot) at time t, each a 6-tuple."""
        return _evaluate(self._rows, t)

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
