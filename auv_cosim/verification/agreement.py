"""The co-simulation against the monolithic reference: agreement, RK4 order, and relay sensitivity.

Each check runs the co-simulation the way a user does (the orchestrator's :func:`~orchestrator.execution.simulate`
on ``systems/<controller>.ssd`` with the scene's and the preset's ``.ssv`` parameter sets, FMUs in
``build/fmus``) and the monolithic reference of :mod:`auv_cosim.verification.monolithic` on the same case, and
compares the recorded plant states sample by sample.

* :func:`agreement`: the largest position (m) and attitude (rad) difference over the run, and the first
  time a difference exceeds a threshold.
* :func:`replay_controller`: the controller core fed with the inputs the master delivered (the recorded
  plant state and reference at each t_n) must give the thrust the controller FMU gave, bit for bit (and it
  yields the controller's state at any sample, to restart the reference from).
* :func:`local_errors`: every step of the co-simulation's plant against the exact flow from the state it
  started from, under the input it held. Where the closed loop amplifies tiny differences (the relay-like
  presets) a whole-run agreement is impossible, but each step must still be right.
* :func:`relay_study`: for the relay-like presets, how far two accurate references drift apart (what
  agreement is possible at all), how long the co-simulation keeps 1e-6, and its one-step errors.
* :func:`rk4_order`: the co-simulation with 1, 2, 4 ... RK4 substeps in the plant against the reference.

:func:`run_parallel` runs such checks in worker processes (spawned, as the orchestrator's matrix runner does).
"""

from __future__ import annotations

import math
import multiprocessing
import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from auv_core.control.common import REFERENCE
from auv_core.params import STATE_NAMES
from auv_cosim.metrics import flatten, run_metrics
from auv_cosim.scenarios import PAPER_SCENES as SCENES
from auv_cosim.scenarios import Scenario

from .monolithic import ATOL, PLANT_IGNORED, RTOL, closed_loop, flow, held_force, simulate_reference

POSITION = ("x", "y", "z")
ATTITUDE = ("phi", "theta", "psi")
TOLERANCE = 1e-6
"""The agreement the co-simulation must reach: 1e-6 m in position and 1e-6 rad in attitude."""

TIGHT_RTOL, TIGHT_ATOL, TIGHT_STEPS = 1e-12, 1e-14, 4
"""The tighter reference that estimates the rtol 1e-10 reference's own error: rtol 1e-12, atol 1e-14 and at
least 4 solver steps per communication step. Where the solution is smooth DOP853 meets rtol 1e-10 and 1e-12
alike with one step per 10 ms interval, and two runs that take the same steps agree bit for bit, which says
nothing about their error; bounding the step makes the tight run a different, more accurate computation."""

SMOOTH_PRESETS = (("dlismc", "tuned"), ("pid", "paper"), ("dlpid", "tuned"))
"""Controller presets whose closed loop depends smoothly on its state: 1e-6 over 100 s must hold."""
ORDER_SUBSTEPS = (1, 2, 4)


def cosimulate(
    case: Scenario, stop_time: float = 100.0, step_size: float = 0.01, **parameters: Any
) -> tuple[np.ndarray, dict[str, Any]]:
    """The co-simulation of ``case`` (extra ``parameters`` as ``{"plant.substeps": 2}``): results and run info."""
    from orchestrator import RunSettings, run_system

    run = run_system(
        case.system(),
        settings=RunSettings(stop_time=stop_time, step_size=step_size),
        parameter_sets=case.parameter_sets(),
        parameters=case.overrides(**parameters),
    )
    if run.error is not None:
        raise run.error
    return run.results, run.info


def reference(
    case: Scenario, stop_time: float = 100.0, step_size: float = 0.01, rtol: float = RTOL, atol: float = ATOL, **kw: Any
) -> np.ndarray:
    """The monolithic reference of ``case`` (keyword arguments: ``parameters`` and those of simulate_reference)."""
    parameters = case.overrides(**kw.pop("parameters", {}))
    loop = closed_loop(case.controller, case.preset, case.scene, parameters)
    return simulate_reference(loop, stop_time=stop_time, step_size=step_size, rtol=rtol, atol=atol, **kw)


def tight_reference(case: Scenario, stop_time: float = 100.0, step_size: float = 0.01) -> np.ndarray:
    """The reference of ``case`` at the tighter settings of :data:`TIGHT_RTOL`."""
    return reference(case, stop_time, step_size, rtol=TIGHT_RTOL, atol=TIGHT_ATOL, max_step=step_size / TIGHT_STEPS)


def configuration_mismatches(case: Scenario, info: Mapping[str, Any]) -> list[str]:
    """Parameters the co-simulation applied (``run.json``'s ``parameters``) that the reference does not share.

    The two read their configuration independently (SSP parameter sets vs ``auv_core``'s presets); this
    makes sure they describe the same system.
    """
    loop = closed_loop(case.controller, case.preset, case.scene, case.overrides())
    applied = info.get("parameters", {})
    problems = []
    for name, value in applied.get("controller", {}).items():
        expected = loop.controller_parameters.get(name)
        if expected != value:
            problems.append(f"controller.{name}: co-simulation {value!r}, reference {expected!r}")
    vehicle = loop.vehicle.as_dict()
    state0 = dict(zip((f"{n}0" for n in STATE_NAMES), loop.state0, strict=True))
    for name, value in applied.get("plant", {}).items():
        if name in PLANT_IGNORED:  # the co-simulation's integrator, not the system
            continue
        expected = vehicle.get(name, state0.get(name))
        if expected != value:
            problems.append(f"plant.{name}: co-simulation {value!r}, reference {expected!r}")
    scene = applied.get("reference", {}).get("scene")
    if scene != case.scene:
        problems.append(f"reference.scene: co-simulation {scene!r}, reference {case.scene!r}")
    return problems


# ------------------------------------------------------------------------------------------ differences
def difference(a: np.ndarray, b: np.ndarray, names: Sequence[str]) -> np.ndarray:
    """max over ``names`` of |a - b| at every common sample (``plant.<name>`` columns, same time grid)."""
    n = min(len(a), len(b))
    if not np.array_equal(a["time"][:n], b["time"][:n]):
        raise ValueError("the two runs do not share their time grid")
    return np.max([np.abs(a[f"plant.{c}"][:n] - b[f"plant.{c}"][:n]) for c in names], axis=0)


def first_exceedance(time: np.ndarray, diff: np.ndarray, threshold: float) -> float | None:
    """The first time at which ``diff`` exceeds ``threshold``, or None."""
    above = np.flatnonzero(diff > threshold)
    return float(time[above[0]]) if len(above) else None


@dataclass
class Agreement:
    """How far the co-simulation of a case is from its reference (m for position, rad for attitude)."""

    case: Scenario
    stop_time: float
    step_size: float
    max_position: float
    max_attitude: float
    first_above_tolerance: float | None
    configuration_problems: list[str]
    cosim_wall_s: float
    reference_wall_s: float
    replay_max_thrust_difference: float
    cosim_metrics: dict[str, float] = field(default_factory=dict, repr=False)
    reference_metrics: dict[str, float] = field(default_factory=dict, repr=False)
    series: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    @property
    def within_tolerance(self) -> bool:
        return self.max_position <= TOLERANCE and self.max_attitude <= TOLERANCE


SERIES = ("time", *(f"plant.{n}" for n in STATE_NAMES), *(f"controller.tau_{a}" for a in "uvwpqr"))


def agreement(
    case: Scenario, stop_time: float = 100.0, step_size: float = 0.01, keep_series: bool = False
) -> Agreement:
    """Co-simulation and reference of ``case``, compared (optionally keeping both runs' states and thrust)."""
    t0 = time.perf_counter()
    cosim, info = cosimulate(case, stop_time, step_size)
    t1 = time.perf_counter()
    ref = reference(case, stop_time, step_size)
    t2 = time.perf_counter()
    return compare_runs(case, cosim, info, ref, step_size, (t1 - t0, t2 - t1), keep_series)


def compare_runs(
    case: Scenario,
    cosim: np.ndarray,
    info: Mapping[str, Any],
    ref: np.ndarray,
    step_size: float,
    wall: tuple[float, float] = (math.nan, math.nan),
    keep_series: bool = False,
) -> Agreement:
    """:class:`Agreement` of a co-simulation (results and run info) and a reference of ``case``."""
    pos, att = difference(cosim, ref, POSITION), difference(cosim, ref, ATTITUDE)
    tau, _ = replay_controller(case, cosim, step_size)
    replay = max(float(np.max(np.abs(tau[:, k] - cosim[f"controller.tau_{a}"]))) for k, a in enumerate("uvwpqr"))
    series = {}
    if keep_series:
        series = {f"cosim:{c}": np.array(cosim[c]) for c in SERIES}
        series |= {f"reference:{c}": np.array(ref[c]) for c in SERIES}
    return Agreement(
        case, float(cosim["time"][-1]), step_size, float(pos.max()), float(att.max()),
        first_exceedance(cosim["time"], np.maximum(pos, att), TOLERANCE),
        configuration_mismatches(case, info), wall[0], wall[1], replay,
        flatten(run_metrics(cosim)), flatten(run_metrics(ref)), series,
    )  # fmt: skip


# ---------------------------------------------------------------------------- replay and local errors
def replay_controller(
    case: Scenario, results: np.ndarray, step_size: float, checkpoints: Iterable[int] = ()
) -> tuple[np.ndarray, dict[int, dict[str, Any]]]:
    """The controller core run on the inputs a co-simulation delivered to its controller FMU.

    At every recorded sample n the core gets the recorded plant state and reference, its output is kept and
    its state committed over the step. Returns the thrust (samples x 6) and the core's state at each
    ``checkpoints`` sample (before that sample's output), as ``get_state()`` gives it.
    """
    loop = closed_loop(case.controller, case.preset, case.scene, case.overrides())
    controller = loop.make_controller()
    wanted = set(checkpoints)
    measured = np.column_stack([results[f"plant.{n}"] for n in STATE_NAMES])
    ref_inputs = np.column_stack([results[f"reference.{n}"] for n in REFERENCE])
    t = results["time"]
    tau = np.empty((len(t), 6))
    states = {}
    for n in range(len(t)):
        if n in wanted:
            states[n] = controller.get_state()
        tau[n] = controller.output(float(t[n]), measured[n].tolist(), ref_inputs[n].tolist())
        controller.commit(step_size)
    return tau, states


@dataclass
class LocalErrors:
    """One-step errors of a co-simulation: each recorded step against the exact flow from its own start.

    ``position``/``attitude``: max over the run of |x_{n+1} - Phi_h(x_n; held force_n)|, where Phi_h is the
    reference's integration from the co-simulation's state x_n under the force the plant held (the
    recorded controller output, clipped, with its reaction torque and the recorded disturbance).
    ``applied``: max |plant.tau_applied_* - clip(controller.tau_*)| and reaction torque, one step later.
    """

    position: float
    attitude: float
    applied: float


def local_errors(case: Scenario, results: np.ndarray, step_size: float) -> LocalErrors:
    """The co-simulation's plant, step by step, against :func:`auv_cosim.verification.monolithic.flow`."""
    vehicle = closed_loop(case.controller, case.preset, case.scene, case.overrides()).vehicle
    states = np.column_stack([results[f"plant.{n}"] for n in STATE_NAMES])
    tau = np.column_stack([results[f"controller.tau_{a}"] for a in "uvwpqr"])
    tau_d = np.column_stack([results[f"disturbance.tau_d_{a}"] for a in "uvwpqr"])
    recorded = np.column_stack(
        [results[f"plant.tau_applied_{a}"] for a in "uvwpqr"] + [results["plant.reaction_torque"]]
    )
    worst = np.zeros(12)
    applied_worst = 0.0
    for n in range(len(results) - 1):
        applied, t_f, force = held_force(tau[n].tolist(), tau_d[n].tolist(), vehicle)
        exact = flow(states[n].tolist(), force, step_size, vehicle)
        worst = np.maximum(worst, np.abs(np.asarray(exact) - states[n + 1]))
        applied_worst = max(applied_worst, float(np.max(np.abs(np.array([*applied, t_f]) - recorded[n + 1]))))
    return LocalErrors(float(worst[:3].max()), float(worst[3:6].max()), applied_worst)


# ----------------------------------------------------------------------------- sensitivity and order
@dataclass
class Order:
    """Co-simulation errors against the reference for several RK4 substep counts."""

    case: Scenario
    substeps: list[int]
    errors: list[float]  # max over the run and over position and attitude
    successive: list[float]  # max |cosim(s) - cosim(2s)|
    reference_error: float  # max |reference - tight_reference| (rtol 1e-10 against TIGHT_RTOL)

    @property
    def ratios(self) -> list[float]:
        return [a / b if b > 0 else math.inf for a, b in zip(self.errors, self.errors[1:], strict=False)]

    @property
    def successive_ratios(self) -> list[float]:
        s = self.successive
        return [a / b if b > 0 else math.inf for a, b in zip(s, s[1:], strict=False)]


def rk4_order(
    case: Scenario, substeps: Sequence[int] = (1, 2, 4), stop_time: float = 100.0, step_size: float = 0.01
) -> Order:
    """Errors of the co-simulation with ``substeps`` RK4 steps per communication step (each a halving)."""
    names = POSITION + ATTITUDE
    ref = reference(case, stop_time, step_size)
    tight = tight_reference(case, stop_time, step_size)
    runs = [cosimulate(case, stop_time, step_size, **{"plant.substeps": s})[0] for s in substeps]
    errors = [float(difference(r, ref, names).max()) for r in runs]
    successive = [float(difference(a, b, names).max()) for a, b in zip(runs, runs[1:], strict=False)]
    return Order(case, list(substeps), errors, successive, float(difference(ref, tight, names).max()))


# ------------------------------------------------------------------------------------ relay presets
RELAY_HORIZON = {("dlismc", "paper"): 1.0, ("dlpid", "paper"): 10.0}
"""Presets whose closed loop is a sampled relay, and the horizon (s) over which 1e-6 agreement must hold.

DLISMC ``paper``: alpha2/alpha1 = 1e10 in x and y (docs/MODEL.md 7.1) turns the position loop into a relay,
u_d, v_d, w_d = +-1.5 m/s by the sign of a position error, and tau_u, tau_v, tau_w switch between +-200 N.
DLPID ``paper``: P_y = 800 m/s per m outer and P_v = 800 N per m/s inner (docs/MODEL.md 7.3) make tau_v a relay.
Which side of a switch a sample falls on is decided by differences far below any solver's error, so two accurate
solutions part
after a while and the co-simulation's RK4 (local error up to ~1e-8 at h = 10 ms) parts from the reference
sooner: measured, 1e-6 is first exceeded at 1.1-1.4 s (DLISMC) and 14-17 s (DLPID). The horizons here
leave a margin below that; past them the tests check what still holds (see tests/test_verification.py).
"""


def smooth_cases(scenes: Sequence[int] = SCENES) -> list[Scenario]:
    return [Scenario(s, c, p) for s in scenes for c, p in SMOOTH_PRESETS]


def relay_cases(scenes: Sequence[int] = SCENES) -> list[Scenario]:
    return [Scenario(s, c, p) for s in scenes for c, p in RELAY_HORIZON]


ORDER_SMOOTH = Scenario(2, "pid", "paper", (("plant.dt1", 0.0), ("plant.d1", 0.0)))
"""The RK4 order check with a smooth right-hand side.

The quadratic damping terms (dt1|u|u, d1|p|p) have a second derivative that jumps where a velocity crosses
zero; at such a step RK4's local error is O(h^3), not O(h^5). Without them the right-hand side is smooth
and RK4's asymptotic h^4 must show. PID paper has the largest RK4 error of the smooth presets (~1e-6 at
one substep), far above the reference's own.
"""
ORDER_NOMINAL = Scenario(1, "pid", "paper")
"""The same check on the nominal plant, quadratic damping included."""


@dataclass
class RelayStudy:
    """What holds, and what cannot, for a relay-like preset (see :data:`RELAY_HORIZON`)."""

    agreement: Agreement
    horizon: dict[int, float | None]  # RK4 substeps -> first time the co-simulation is 1e-6 off the reference
    tolerance_drift: float  # max |reference - tight_reference| over the run
    tolerance_first_above: float | None  # first time that drift exceeds 1e-6
    local: LocalErrors


def relay_study(
    case: Scenario, stop_time: float = 100.0, step_size: float = 0.01, refined_substeps: int = 4
) -> RelayStudy:
    """Agreement, how the agreement horizon grows with RK4 substeps, the references' own drift, local errors."""
    t0 = time.perf_counter()
    base, info = cosimulate(case, stop_time, step_size)
    t1 = time.perf_counter()
    ref = reference(case, stop_time, step_size)
    t2 = time.perf_counter()
    result = compare_runs(case, base, info, ref, step_size, (t1 - t0, t2 - t1))
    tight = tight_reference(case, stop_time, step_size)
    refined, _ = cosimulate(case, stop_time, step_size, **{"plant.substeps": refined_substeps})
    horizon = {}
    for substeps, run in ((1, base), (refined_substeps, refined)):
        d = np.maximum(difference(run, ref, POSITION), difference(run, ref, ATTITUDE))
        horizon[substeps] = first_exceedance(run["time"], d, TOLERANCE)
    drift = np.maximum(difference(ref, tight, POSITION), difference(ref, tight, ATTITUDE))
    return RelayStudy(
        result, horizon, float(drift.max()), first_exceedance(ref["time"], drift, TOLERANCE),
        local_errors(case, base, step_size),
    )  # fmt: skip


# ---------------------------------------------------------------------------------------- parallel
def run_parallel(tasks: Sequence[tuple[Callable[..., Any], tuple]], jobs: int | None = None) -> list[Any]:
    """``[function(*args) for function, args in tasks]`` in spawned worker processes, in the order given."""
    jobs = min(jobs or os.cpu_count() or 1, len(tasks))
    if jobs <= 1:
        return [function(*args) for function, args in tasks]
    context = multiprocessing.get_context("spawn")  # no fork of a process that may hold FMU libraries
    with ProcessPoolExecutor(max_workers=jobs, mp_context=context) as pool:
        futures = [pool.submit(function, *args) for function, args in tasks]
        return [f.result() for f in futures]
