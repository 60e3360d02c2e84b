"""Vehicle parameters: the named presets of ``data/vehicles.toml`` and their physical validation.

The parameter set is docs/MODEL.md section 6. One frozen dataclass carries it to the dynamics, the reaction
torque model and the controllers' internal models, so every equation reads the same numbers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from functools import cached_property
from typing import Any

from .data_files import DATA_DIR, load_toml  # noqa: F401 (both used here and re-exported)
from .names import NO_SINGLE_UNIT, VEHICLE_UNITS

REACTION_TORQUE_MODES = ("propeller", "paper", "off")

_PARAMETER_TEXT = {
    "m0": "mass incl. added mass",
    "Ixx": "roll inertia",
    "Iyy": "pitch inertia",
    "Izz": "yaw inertia",
    "zG": "centre of gravity below the origin",
    "dt1": "quadratic damping of u, v, w",
    "dt2": "linear damping of u, v, w",
    "d1": "quadratic damping of p, q, r",
    "d2": "linear damping of p, q, r",
    "K_T": "propeller thrust coefficient",
    "K_Q": "propeller torque coefficient",
    "D_p": "propeller diameter",
    "sigma": "propeller handedness, +1 or -1",
    "rho": "water density",
    "g": "gravity",
    "tau_max": "thruster limit of every DOF (N on u, v, w; N.m on p, q, r)",
    "c_cor": "Coriolis factor: 1 physical, 2 the paper's literal factor [-]",
    "reaction_torque_mode": "reaction torque model: propeller | paper | off (docs/MODEL.md section 3)",
}


def _with_unit(name: str, text: str) -> str:
    unit = VEHICLE_UNITS.get(name, NO_SINGLE_UNIT)
    return text if unit == NO_SINGLE_UNIT else f"{text} [{'-' if unit == '1' else unit}]"


PARAMETER_DOC = {name: _with_unit(name, text) for name, text in _PARAMETER_TEXT.items()}
"""What each vehicle parameter is, with its unit (``names.VEHICLE_UNITS``): the description of the plant's FMU
parameters and of the controllers' model parameters."""

POSITIVE = ("m0", "Ixx", "Iyy", "Izz", "K_T", "D_p", "rho", "g", "tau_max")
"""Vehicle parameters that must be > 0 (:meth:`VehicleParams.validate`)."""
NONNEGATIVE = ("dt1", "dt2", "d1", "d2", "K_Q")
"""Vehicle parameters that must be >= 0."""
PARAMETER_BOUNDS = {
    **{name: (0.0, None) for name in POSITIVE + NONNEGATIVE},
    "sigma": (-1.0, 1.0),
    "c_cor": (1, 2),
}
"""(min, max) that every valid value of a vehicle parameter lies in (None: unbounded), for tools to warn
before a run; :meth:`VehicleParams.validate` is the full rule (> 0 where min is 0 for POSITIVE, sigma +-1,
Ixx and Iyy above m0*zG^2)."""


class ParameterError(ValueError):
    """A parameter value that is not physical or not allowed.

    Attributes
    ----------
    name : str
        The parameter's name (the FMU variable name).
    value : object
        The offending value.
    """

    def __init__(self, name: str, value: Any, reason: str, owner: str = "") -> None:
        self.name = name
        self.value = value
        self.reason = reason
        self.owner = owner
        where = f"{owner}: " if owner else ""
        super().__init__(f"{where}parameter {name} = {value!r} {reason}")


@dataclass(frozen=True)
class VehicleParams:
    """Physical constants of the vehicle (docs/MODEL.md section 6; symbols as in paper Eq. 10).

    Units: kg, kg*m^2, m, kg/m, kg/s, N*m*s^2, N*m*s, kg/m^3, m/s^2, N (N*m).
    """

    m0: float
    Ixx: float
    Iyy: float
    Izz: float
    zG: float
    dt1: float
    dt2: float
    d1: float
    d2: float
    K_T: float
    K_Q: float
    D_p: float
    sigma: float
    rho: float
    g: float
    tau_max: float
    c_cor: int = 1
    reaction_torque_mode: str = "propeller"

    # Derived numbers, each computed once per (frozen) parameter set: the equations read them at every
    # evaluation. Each is the very expression the equations would write in place, so the result is the
    # same double (the C core, fmus/c_core, computes them in place and matches bit for bit).
    @cached_property
    def torque_ratio(self) -> float:
        """K_Q / K_T, the torque-to-thrust coefficient ratio of paper Eq. 8."""
        return self.K_Q / self.K_T

    @cached_property
    def nonlinear_coefficients(self) -> tuple[float, ...]:
        """What n(nu, eta) of Eq. 10 multiplies by (:func:`auv_core.dynamics.nonlinear_terms`): m0, zG,
        c_cor, dt1, dt2, d1, d2, m0 zG, (m0 zG) g, Izz - Iyy, Ixx - Izz, Iyy - Ixx."""
        mzg = self.m0 * self.zG
        return (self.m0, self.zG, self.c_cor, self.dt1, self.dt2, self.d1, self.d2, mzg, mzg * self.g,
                self.Izz - self.Iyy, self.Ixx - self.Izz, self.Iyy - self.Ixx)  # fmt: skip

    @cached_property
    def mass_coefficients(self) -> tuple[float, ...]:
        """What M^-1 of Eq. 10 needs (:func:`auv_core.dynamics.solve_mass`): m0, Ixx, Iyy, Izz, m0 zG and the
        determinants m0 Iyy - (m0 zG)^2, m0 Ixx - (m0 zG)^2 of its (u, q) and (v, p) blocks."""
        m0, Ixx, Iyy = self.m0, self.Ixx, self.Iyy
        mzg = m0 * self.zG
        return m0, Ixx, Iyy, self.Izz, mzg, m0 * Iyy - mzg * mzg, m0 * Ixx - mzg * mzg

    @property
    def weight_zG(self) -> float:
        """Restoring moment scale zG*m0*g of paper Eq. 10 (N*m)."""
        return self.zG * self.m0 * self.g

    def validate(self, owner: str = "") -> VehicleParams:
        """Raise :class:`ParameterError` naming the first non-physical parameter; return self."""
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, float | int) and not isinstance(value, bool) and not math.isfinite(value):
                raise ParameterError(f.name, value, "is not a finite number", owner)
        for name in POSITIVE:
            if not getattr(self, name) > 0.0:
                raise ParameterError(name, getattr(self, name), "must be > 0", owner)
        for name in NONNEGATIVE:
            if getattr(self, name) < 0.0:
                raise ParameterError(name, getattr(self, name), "must be >= 0", owner)
        if self.sigma not in (1.0, -1.0):
            raise ParameterError("sigma", self.sigma, "must be +1 or -1 (propeller handedness)", owner)
        if self.c_cor not in (1, 2):
            raise ParameterError("c_cor", self.c_cor, "must be 1 (physical) or 2 (paper's literal factor)", owner)
        if self.reaction_torque_mode not in REACTION_TORQUE_MODES:
            raise ParameterError(
                "reaction_torque_mode",
                self.reaction_torque_mode,
                f"is not one of {', '.join(REACTION_TORQUE_MODES)}",
                owner,
            )
        # M of docs/MODEL.md section 2 is positive definite iff both 2x2 blocks (u,q) and (v,p) are.
        coupling = self.m0 * self.zG**2
        for name in ("Ixx", "Iyy"):
            if not getattr(self, name) > coupling:
                raise ParameterError(
                    name,
                    getattr(self, name),
                    f"must exceed m0*zG^2 = {coupling:g} for a positive-definite inertia matrix M",
                    owner,
                )
        return self

    def replace(self, **changes: Any) -> VehicleParams:
        """A copy with some parameters changed (not validated)."""
        return replace(self, **changes)

    def as_dict(self) -> dict[str, Any]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


def vehicle_preset(name: str = "standin") -> VehicleParams:
    """The named vehicle preset from ``data/vehicles.toml``, validated."""
    table = load_toml("vehicles.toml")
    if name not in table:
        raise KeyError(f"vehicles.toml: no vehicle preset {name!r} (have: {', '.join(table)})")
    entry = {k: v for k, v in table[name].items() if k != "description"}
    known = {f.name for f in fields(VehicleParams)}
    unknown = set(entry) - known
    if unknown:
        raise KeyError(f"vehicles.toml [{name}]: unknown parameter(s) {', '.join(sorted(unknown))}")
    missing = known - set(entry) - {"c_cor", "reaction_torque_mode"}
    if missing:
        raise KeyError(f"vehicles.toml [{name}]: missing parameter(s) {', '.join(sorted(missing))}")
    floats = {k: (float(v) if k not in ("c_cor", "reaction_torque_mode") else v) for k, v in entry.items()}
    return VehicleParams(**floats).validate(owner=f"vehicles.toml [{name}]")


STATE_NAMES = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")
"""Names of the 12 states: eta = (x, y, z, phi, theta, psi), nu = (u, v, w, p, q, r)."""


def initial_state() -> tuple[float, ...]:
    """The paper's initial state eta(0), nu(0) (Section 4.1) from ``data/scenes.toml``."""
    table = load_toml("scenes.toml")["initial_state"]
    return tuple(float(table[f"{n}0"]) for n in STATE_NAMES)
