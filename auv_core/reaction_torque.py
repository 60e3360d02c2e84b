"""Propeller reaction torque on the roll axis (paper Eqs. 7-8, docs/MODEL.md section 3).

A propeller gives thrust T = K_T rho n^2 D^4 and shaft torque Q = K_Q rho n^2 D^5 (the paper's Eq. 7
drops D and calls the shaft speed a radius, docs/MODEL.md 8.5), so Q = (K_Q/K_T) D T whatever the shaft speed.
"""

from __future__ import annotations

from .params import VehicleParams


def reaction_torque(tau_u: float, tau_p: float, params: VehicleParams, mode: str | None = None) -> float:
    """Roll moment T_f (N*m) from the applied surge thrust ``tau_u`` or roll moment ``tau_p``.

    Modes (docs/MODEL.md section 3):

    ``propeller`` (default)
        T_f = -sigma (K_Q/K_T) D_p tau_u: the main (surge) thruster's shaft torque, Eq. 8 with the
        dimensions restored; sigma is the propeller handedness.
    ``paper``
        T_f = (K_Q/K_T) tau_p: Eq. 10 as printed, roll input (1 + K_Q/K_T) tau_p.
    ``off``
        T_f = 0.
    """
    mode = params.reaction_torque_mode if mode is None else mode
    if mode == "propeller":
        return -params.sigma * params.torque_ratio * params.D_p * tau_u
    if mode == "paper":
        return params.torque_ratio * tau_p
    if mode == "off":
        return 0.0
    raise ValueError(f"unknown reaction torque mode {mode!r} (propeller, paper, off)")
