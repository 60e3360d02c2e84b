"""A monolithic reference of the paper's closed loop: no FMI, no master, no RK4.

The same sampled-data system the co-simulation computes, written out in one loop (docs/MODEL.md sections 1-7,
docs/DECISIONS.md "Held inputs"):

* at t_n = t0 + n h the controller core samples the plant state and the reference and returns tau_n
  (``output``), then commits its state over the step (``commit(h)``), exactly as the controller FMUs do in
  an exchange followed by ``fmi2DoStep``;
* the disturbance is sampled at t_n and held over [t_n, t_n+1), as a master delivers it to the plant;
* the plant clips tau_n to +-tau_max and computes the reaction torque from the clipped thrust, both held;
* between samples the plant's 12 states follow ``auv_core.plant.state_derivative`` under that held force,
  integrated by ``scipy.integrate.solve_ivp`` (DOP853, rtol 1e-10) instead of the plant's fixed-step RK4.

Every equation comes from ``auv_core`` (``plant.state_derivative`` over ``dynamics`` and ``kinematics``,
``reaction_torque``, ``disturbance``, ``reference`` and the controller classes of ``auv_core.control``):
one source of truth. What is independent of the co-simulation is the integration (an adaptive 8th-order
method to a tight tolerance against RK4 with a fixed step) and the orchestration (a plain loop against
fmpy, the SSP reader, the wiring, Gauss-Seidel ordering and the FMU adapters).

Parameters are given the way the co-simulation takes them, ``{"component.variable": value}``, over the
same defaults (``standin`` vehicle, the paper's disturbance and initial state, a controller preset of
``controllers.toml``), so one case description drives both. ``plant.substeps`` (the RK4 steps per
communication step) has no meaning here and is ignored.

Tolerances: rtol = 1e-10 with atol = 1e-12 on every state. The states are of order 0.01 to 30 (m, rad,
m/s, rad/s), so rtol governs every component above 1e-2 and atol only near zero crossings, where 1e-12 is
a millionth of the 1e-6 agreement the tests demand, yet a thousand times above the rounding of a double
of order 10 (~2e-15), which a smaller atol would make the step control chase.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.integrate import solve_ivp

from auv_core.control.presets import controller_preset, make_controller
from auv_core.disturbance import Disturbance, disturbance_preset
from auv_core.names import AXES, COORDINATES
from auv_core.params import STATE_NAMES, VehicleParams, initial_state, vehicle_preset
from auv_core.plant import clip, state_derivative
from auv_core.reaction_torque import reaction_torque
from auv_core.reference import Trajectory, scene
from orchestrator import ParameterError

RTOL = 1e-10
ATOL = 1e-12
METHOD = "DOP853"

PLANT_IGNORED = ("substeps",)
"""Plant FMU parameters that describe the co-simulation's integrator, not the system."""

DISTURBANCE_COEFFICIENTS = ("amplitude", "omega", "phase", "bias", "noise_rms")


def columns() -> list[str]:
    """The recorded columns, named as the co-simulation names them (``plant.x``, ``controller.tau_u`` ...)."""
    cols = [f"plant.{n}" for n in STATE_NAMES]
    cols += [f"plant.tau_applied_{a}" for a in AXES] + ["plant.reaction_torque"]
    cols += [f"controller.tau_{a}" for a in AXES]
    cols += [f"disturbance.tau_d_{a}" for a in AXES]
    for suffix in ("", "_dot", "_ddot"):
        cols += [f"reference.{c}_d{suffix}" for c in COORDINATES]
    return cols


@dataclass
class ClosedLoop:
    """The blocks of one closed loop, built from a controller kind, a preset and overrides.

    Attributes
    ----------
    vehicle : VehicleParams
        The plant's parameters (validated).
    state0 : list of 12 floats
        The plant's initial state.
    controller_kind : str
        ``dlismc``, ``pid`` or ``dlpid``.
    controller_parameters : dict
        The controller's complete parameter set.
    disturbance : Disturbance
    trajectory : Trajectory
    """

    vehicle: VehicleParams
    state0: list[float]
    controller_kind: str
    controller_parameters: dict[str, Any]
    disturbance: Disturbance
    trajectory: Trajectory
    ignored: dict[str, Any] = field(default_factory=dict)

    def make_controller(self) -> Any:
        return make_controller(self.controller_kind, self.controller_parameters, owner="controller")


def closed_loop(
    controller: str, preset: str = "paper", scene_number: int = 1, parameters: Mapping[str, Any] | None = None
) -> ClosedLoop:
    """The closed loop of a paper scene with a controller preset and ``component.variable`` overrides.

    Overrides follow the FMUs' parameter names: ``plant.<VehicleParams field>``, ``plant.x0`` ...
    ``plant.r0``; ``controller.<parameter>``; ``disturbance.amplitude_u`` ..., ``noise_bandwidth``,
    ``noise_components``, ``seed``; ``reference.scene``. An unknown name is an error (as in the master).
    """
    parameters = dict(parameters or {})
    by_component: dict[str, dict[str, Any]] = {"plant": {}, "controller": {}, "disturbance": {}, "reference": {}}
    for name, value in parameters.items():
        component, _, variable = name.partition(".")
        if component not in by_component or not variable:
            raise ParameterError(f"parameter {name!r}: expected plant.*, controller.*, disturbance.* or reference.*")
        by_component[component][variable] = value

    # Plant: vehicle parameters and initial state.
    ignored = {f"plant.{k}": by_component["plant"].pop(k) for k in PLANT_IGNORED if k in by_component["plant"]}
    plant = by_component["plant"]
    base = vehicle_preset("standin")
    state_keys = {f"{n}0": k for k, n in enumerate(STATE_NAMES)}
    state0 = list(initial_state())
    vehicle_changes = {}
    for key, value in plant.items():
        if key in state_keys:
            state0[state_keys[key]] = float(value)
        elif key in base.as_dict():
            vehicle_changes[key] = value
        else:
            raise ParameterError(f"plant.{key} is not a parameter of the plant")
    vehicle = base.replace(**vehicle_changes).validate(owner="plant")

    # Controller: the preset, then the overrides, validated by the core class.
    values = controller_preset(controller, preset)
    unknown = sorted(set(by_component["controller"]) - set(values))
    if unknown:
        raise ParameterError(f"controller.{unknown[0]} is not a parameter of the {controller} controller")
    values.update(by_component["controller"])

    # Disturbance.
    dist = disturbance_preset("paper")
    for key, value in by_component["disturbance"].items():
        head, _, axis = key.rpartition("_")
        if head in DISTURBANCE_COEFFICIENTS and axis in AXES:
            getattr(dist, head)[AXES.index(axis)] = float(value)
        elif key in ("noise_bandwidth",):
            dist.noise_bandwidth = float(value)
        elif key in ("noise_components", "seed"):
            setattr(dist, key, int(value))
        else:
            raise ParameterError(f"disturbance.{key} is not a parameter of the disturbance")

    # Reference: a paper scene (custom coefficient paths are the Reference FMU's business, not needed here).
    reference = dict(by_component["reference"])
    number = int(reference.pop("scene", scene_number))
    if reference:
        unsupported = next(iter(reference))
        raise ParameterError(f"reference.{unsupported}: only reference.scene is supported by the reference model")
    if number == 0:
        raise ParameterError(
            "reference.scene = 0 (a custom path): the reference model supports the paper's scenes only"
        )
    trajectory = scene(number)

    loop = ClosedLoop(vehicle, state0, controller, values, Disturbance(dist), trajectory, ignored)
    loop.make_controller()  # validates the controller's parameters now, not in the middle of a run
    return loop


def _rhs(t: float, y: np.ndarray, force: Sequence[float], vehicle: VehicleParams) -> tuple[float, ...]:
    return state_derivative(y.tolist(), force, vehicle)


def held_force(
    tau: Sequence[float], tau_d: Sequence[float], vehicle: VehicleParams
) -> tuple[list[float], float, list[float]]:
    """The plant's input over one step: (clipped thrust, reaction torque, total generalised force).

    The commanded thrust is clipped to +-tau_max, the reaction torque follows from the clipped thrust
    (docs/MODEL.md section 3, the plant's mode), and the held disturbance is added.
    """
    applied = [clip(value, vehicle.tau_max) for value in tau]
    t_f = reaction_torque(applied[0], applied[3], vehicle)
    force = [applied[i] + tau_d[i] for i in range(6)]
    force[3] += t_f
    return applied, t_f, force


def flow(
    state: Sequence[float],
    force: Sequence[float],
    h: float,
    vehicle: VehicleParams,
    rtol: float = RTOL,
    atol: float = ATOL,
    method: str = METHOD,
    max_step: float = math.inf,
) -> list[float]:
    """The plant state after a time h under a held ``force``, by ``solve_ivp`` (paper Eqs. 6, 10).

    The held system is autonomous, so the interval is (0, h): exactly the length h. The first trial step
    is the whole interval (or ``max_step``); the error control shrinks it where it must.
    """
    sol = solve_ivp(
        _rhs, (0.0, h), state, method=method, rtol=rtol, atol=atol, args=(force, vehicle),
        first_step=min(h, max_step), max_step=max_step,
    )  # fmt: skip
    if not sol.success:
        raise RuntimeError(f"solve_ivp failed: {sol.message}")
    out = sol.y[:, -1].tolist()
    bad = next((name for name, v in zip(STATE_NAMES, out, strict=True) if not math.isfinite(v)), None)
    if bad is not None:
        raise ArithmeticError(f"state {bad} became non-finite: the reference diverged")
    return out


def simulate_reference(
    loop: ClosedLoop,
    stop_time: float = 100.0,
    step_size: float = 0.01,
    start_time: float = 0.0,
    rtol: float = RTOL,
    atol: float = ATOL,
    method: str = METHOD,
    from_sample: int = 0,
    state: Sequence[float] | None = None,
    controller_state: Mapping[str, Any] | None = None,
    max_step: float = math.inf,
) -> np.ndarray:
    """Run the closed loop; a structured array with ``time`` and the :func:`columns` at every t_n.

    Recorded at t_n, as the co-simulation records after the exchange at t_n: the plant state at t_n, the
    thrust the plant applied over the step that ended at t_n (zero at the first sample), the controller's
    output at t_n, the disturbance and the reference at t_n.

    The clock is t_n = start_time + n step_size. A run may start later than start_time, at sample
    ``from_sample``, from a given plant ``state`` and controller state (``get_state()`` of the controller
    core at that sample, before its output): a window of a longer run, restarted from that run's values.
    ``max_step`` bounds solve_ivp's steps (an accuracy check with more steps per interval).
    """
    h = float(step_size)
    n_steps = round((stop_time - start_time) / h)
    if n_steps < 0 or abs(n_steps * h - (stop_time - start_time)) > 1e-9 * max(1.0, abs(stop_time)):
        raise ValueError(f"step {h!r} does not divide [{start_time}, {stop_time}]")
    if not 0 <= from_sample <= n_steps:
        raise ValueError(f"from_sample = {from_sample} is outside the run's {n_steps} steps")
    vehicle = loop.vehicle
    controller = loop.make_controller()
    if controller_state is not None:
        controller.set_state(controller_state)
    trajectory, disturbance = loop.trajectory, loop.disturbance
    cols = columns()
    data = np.empty((n_steps + 1 - from_sample, 1 + len(cols)))
    state = list(loop.state0 if state is None else state)
    applied = [0.0] * 6
    t_f = 0.0
    for n in range(from_sample, n_steps + 1):
        t = start_time + n * h
        # The source FMUs keep their own clock, t_{n-1} + h after each step, which can differ from t0 + n h
        # by an ulp; evaluating at the same double keeps that (harmless) difference out of the comparison.
        t_source = start_time if n == 0 else (start_time + (n - 1) * h) + h
        eta_d, eta_d_dot, eta_d_ddot = trajectory(t_source)
        tau_d = disturbance(t_source)
        tau = controller.output(t, state, eta_d + eta_d_dot + eta_d_ddot)
        row = data[n - from_sample]
        row[0] = t
        row[1:] = (*state, *applied, t_f, *tau, *tau_d, *eta_d, *eta_d_dot, *eta_d_ddot)
        if n == n_steps:
            break
        controller.commit(h)
        # Zero-order hold over [t_n, t_n+1): the clipped thrust, its reaction torque and the disturbance.
        applied, t_f, force = held_force(tau, tau_d, vehicle)
        try:
            state = flow(state, force, h, vehicle, rtol, atol, method, max_step)
        except (RuntimeError, ArithmeticError) as exc:
            raise type(exc)(f"on [{t!r}, {t + h!r}]: {exc}") from exc
    out = np.empty(len(data), dtype=[("time", float)] + [(c, float) for c in cols])
    out["time"] = data[:, 0]
    for k, c in enumerate(cols):
        out[c] = data[:, 1 + k]
    return out


def reference_run(
    controller: str,
    preset: str = "paper",
    scene_number: int = 1,
    parameters: Mapping[str, Any] | None = None,
    **kwargs: Any,
) -> np.ndarray:
    """:func:`closed_loop` then :func:`simulate_reference` (keyword arguments go to the latter)."""
    return simulate_reference(closed_loop(controller, preset, scene_number, parameters), **kwargs)
