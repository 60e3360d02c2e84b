"""The names and units every layer shares: one definition each (docs/MODEL.md conventions).

eta = (x, y, z, phi, theta, psi) is the position and attitude in the inertial NED frame (z down);
nu = (u, v, w, p, q, r) the body-frame velocities; the generalised forces tau_u ... tau_r act on the
body axes. Units are SI, angles in radians.

Units are written as Modelica and FMI tools read them: factors joined by ``.``, a power as a trailing
integer, one ``/`` (``N.m``, ``kg.m2``, ``m/s2``, ``1/(m.s)``; ``1`` is dimensionless). Every unit of a
parameter, input or output of our FMUs comes from the tables and functions here; the units of the
controller gains follow from the control laws (:func:`controller_units`).
"""

from __future__ import annotations

import math
import re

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

NO_SINGLE_UNIT = ""
"""The unit of a Real that has none: one limit shared by forces (N) and moments (N.m)."""

VEHICLE_UNITS = {
    "m0": "kg",
    "Ixx": "kg.m2",
    "Iyy": "kg.m2",
    "Izz": "kg.m2",
    "zG": "m",
    "dt1": "kg/m",  # (dt1 |u| + dt2) u is a force
    "dt2": "kg/s",
    "d1": "N.m.s2/rad2",  # (d1 |p| + d2) p is a moment
    "d2": "N.m.s/rad",
    "K_T": "1",
    "K_Q": "1",
    "D_p": "m",
    "sigma": "1",
    "rho": "kg/m3",
    "g": "m/s2",
    "tau_max": NO_SINGLE_UNIT,  # the limit of every DOF: N on u, v, w and N.m on p, q, r
}
"""The unit of each Real vehicle parameter (docs/MODEL.md section 6; c_cor is an Integer, the mode a String)."""

OPTION_UNITS = {
    "nu_d_max_linear": "m/s",
    "nu_d_max_angular": "rad/s",
    "nu_dot_filter_time": "s",
    "nu_d_dot_filter_time": "s",
    "derivative_filter_time": "s",
}
"""The unit of each Real controller option (limits and filter time constants)."""

DEGREES_PER_RADIAN = 180.0 / math.pi
DISPLAY_UNITS = {
    "rad": ("deg", DEGREES_PER_RADIAN),
    "rad/s": ("deg/s", DEGREES_PER_RADIAN),
    "rad/s2": ("deg/s2", DEGREES_PER_RADIAN),
}
"""unit -> (display unit, factor): what tools show by default (display value = factor * value)."""

BASE_UNITS = {"N": {"kg": 1, "m": 1, "s": -2}, "kg": {"kg": 1}, "m": {"m": 1}, "rad": {"rad": 1}, "s": {"s": 1}}
"""The symbols a unit may use, as SI base-unit exponents (FMI 2.0 BaseUnit: kg, m, s, rad)."""
_ORDER = tuple(BASE_UNITS)  # the order factors are written in: N.m.s/rad, kg.m2, N.s2/m
_FACTOR = re.compile(r"([A-Za-z]+)(-?\d*)$")


def _powers(unit: str) -> dict[str, int]:
    """``"N.m.s/rad"`` -> ``{"N": 1, "m": 1, "s": 1, "rad": -1}``; ValueError for anything else."""
    numerator, _, denominator = unit.partition("/")
    if denominator.startswith("(") and denominator.endswith(")"):
        denominator = denominator[1:-1]
    powers: dict[str, int] = {}
    for part, sign in ((numerator, 1), (denominator, -1)):
        if sign == -1 and not part:
            continue
        for factor in part.split("."):
            if factor == "1" and sign == 1 and part == "1":
                continue
            match = _FACTOR.match(factor)
            if match is None or match.group(1) not in BASE_UNITS:
                raise ValueError(f"unit {unit!r}: {factor!r} is not one of {', '.join(BASE_UNITS)} with a power")
            symbol, power = match.group(1), int(match.group(2) or 1)
            powers[symbol] = powers.get(symbol, 0) + sign * power
    return {s: p for s, p in powers.items() if p}


def _written(powers: dict[str, int]) -> str:
    def factors(sign: int) -> list[str]:
        return [s + (str(abs(powers[s])) if abs(powers[s]) > 1 else "") for s in _ORDER if powers.get(s, 0) * sign > 0]

    numerator, denominator = ".".join(factors(1)) or "1", factors(-1)
    if not denominator:
        return numerator
    return f"{numerator}/{denominator[0]}" if len(denominator) == 1 else f"{numerator}/({'.'.join(denominator)})"


def unit_product(*units: str) -> str:
    """The unit of a product of quantities in ``units`` (``unit_product("N", "s")`` -> ``"N.s"``)."""
    total: dict[str, int] = {}
    for unit in units:
        for symbol, power in _powers(unit).items():
            total[symbol] = total.get(symbol, 0) + power
    return _written(total)


def unit_quotient(numerator: str, denominator: str) -> str:
    """The unit of a quotient (``unit_quotient("N", "m/s")`` -> ``"N.s/m"``)."""
    inverse = {s: -p for s, p in _powers(denominator).items()}
    return unit_product(numerator, _written(inverse))


def base_units(unit: str) -> dict[str, int]:
    """SI base-unit exponents of ``unit`` (``"N.m"`` -> ``{"kg": 1, "m": 2, "s": -2}``), as FMI's BaseUnit."""
    out: dict[str, int] = {}
    for symbol, power in _powers(unit).items():
        for base, exponent in BASE_UNITS[symbol].items():
            out[base] = out.get(base, 0) + power * exponent
    return {b: e for b, e in out.items() if e}


def derivative_unit(unit: str, order: int) -> str:
    """The unit of the ``order``-th time derivative of a quantity in ``unit`` (``m`` -> ``m/s``, ``m/s2``)."""
    return unit if order == 0 else unit_quotient(unit, "s" if order == 1 else f"s{order}")


def _pid_units(error: str, output: str) -> tuple[str, str, str]:
    # u = Kp e + Ki integral(e dt) - Kd d(measurement)/dt
    return (
        unit_quotient(output, error),
        unit_quotient(output, unit_product(error, "s")),
        unit_quotient(unit_product(output, "s"), error),
    )


def _smc_units(error: str) -> tuple[str, str, str]:
    # S = alpha1 e + h, h_dot = alpha2 e, S_dot = -eps sat(S): S is a pure number (sat compares it with 1)
    return unit_quotient("1", error), unit_quotient("1", unit_product(error, "s")), "1/s"


def controller_units(kind: str) -> dict[str, str]:
    """The unit of every Real parameter of controller ``kind`` (``dlismc``, ``pid``, ``dlpid``), by name.

    Gains from their control laws (docs/MODEL.md 7.1-7.3): a DLISMC loop on an error in unit U has alpha1 in
    1/U, alpha2 in 1/(U.s), eps in 1/s; a PID from an error in U to an output in Y has Kp in Y/U, Ki in
    Y/(U.s), Kd in Y.s/U, the output being the generalised force of the coordinate's axis (PID, inner loop
    of DLPID) or the reference rate U/s (outer loop of DLPID). Options and the vehicle model follow.
    """
    gains: dict[str, str] = {}

    def add(names: tuple[str, str, str], units: tuple[str, str, str], channel: str) -> None:
        gains.update({f"{name}_{channel}": unit for name, unit in zip(names, units, strict=True)})

    for c, axis in zip(COORDINATES, AXES, strict=True):
        position = COORDINATE_UNITS[c]
        velocity = VELOCITY_UNITS[axis]
        if kind == "dlismc":
            add(("alpha1", "alpha2", "eps"), _smc_units(position), c)
            add(("alpha1", "alpha2", "eps"), _smc_units(velocity), axis)
        elif kind == "pid":
            add(("Kp", "Ki", "Kd"), _pid_units(position, FORCE_UNITS[axis]), c)
        elif kind == "dlpid":
            add(("Kp", "Ki", "Kd"), _pid_units(position, derivative_unit(position, 1)), c)
            add(("Kp", "Ki", "Kd"), _pid_units(velocity, FORCE_UNITS[axis]), axis)
        else:  # a controller added to the registry declares its gains' units itself (docs/EXTENDING.md)
            from .control.registry import controller

            gains = dict(controller(kind).module.GAIN_UNITS)
            break
    return {**gains, **OPTION_UNITS, **VEHICLE_UNITS}


def disturbance_units(axis: str) -> dict[str, str]:
    """The unit of each coefficient of tau_d on ``axis`` (docs/MODEL.md section 4)."""
    force = FORCE_UNITS[axis]
    return {"amplitude": force, "omega": "rad/s", "phase": "rad", "bias": force, "noise_rms": force}


def reference_units(coordinate: str) -> dict[str, str]:
    """The unit of each coefficient of the custom reference path of ``coordinate`` (docs/MODEL.md section 5)."""
    unit = COORDINATE_UNITS[coordinate]
    return {"offset": unit, "rate": derivative_unit(unit, 1), "amplitude": unit, "omega": "rad/s", "phase": "rad"}
