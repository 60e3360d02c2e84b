"""The names and units every layer shares: one definition each (docs/MODEL.md conventions).

eta = (x, y, z, phi, theta, psi) is the position and attitude in the inertial NED frame (z down);
nu = (u, v, w, p, q, r) the body-frame velocities; the generalised forces tau_u ... tau_r act on the
body axes. Units are SI, angles in radians.
"""

from __future__ import annotations

COORDINATES = ("x", "y", "z", "phi", "theta", "psi")
"""eta: inertial position and Euler angles (m, rad)."""
AXES = ("u", "v", "w", "p", "q", "r")
"""nu: body-frame velocities (m/s, rad/s); also the names of the six thrust axes tau_u ... tau_r."""
ANGLES = frozenset({"phi", "theta", "psi"})
"""The coordinates of eta that are angles (their errors are wrapped to (-pi, pi])."""

COORDINATE_UNITS = {"x": "m", "y": "m", "z": "m", "phi": "rad", "theta": "rad", "psi": "rad"}
VELOCITY_UNITS = {"u": "m/s", "v": "m/s", "w": "m/s", "p": "rad/s", "q": "rad/s", "r": "rad/s"}
FORCE_UNITS = {"u": "N", "v": "N", "w": "N", "p": "N.m", "q": "N.m", "r": "N.m"}
"""The unit of the generalised force on each body axis: force (N) on u, v, w, moment (N.m) on p, q, r."""
UNITS = {**COORDINATE_UNITS, **VELOCITY_UNITS}
"""The unit of each state variable, by name."""


def derivative_unit(unit: str, order: int) -> str:
    """The unit of the ``order``-th time derivative of a quantity in ``unit`` (``m`` -> ``m/s``, ``m/s2``)."""
    return unit if order == 0 else f"{unit}/s" if order == 1 else f"{unit}/s{order}"
