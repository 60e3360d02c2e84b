"""A run's settings, and their check against the system before anything is loaded.

:class:`RunSettings` is what a caller asks for (keyword arguments only); :func:`plan_run` merges it with the
system file's experiment and the defaults, checks it (a known algorithm, finite times, a step that divides
the interval, no more steps than the limit, component steps that are whole multiples of the base step) and
returns the :class:`RunPlan` the execution follows. Every error names the system file (and the line, for a
value the file gave).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from .errors import CosimError, SystemFileError
from .limits import DEFAULT_MAX_STEPS
from .ssp import SystemDescription

DEFAULT_STEP = 0.01


@dataclass(kw_only=True)
class RunSettings:
    """Experiment settings; ``None`` falls back to the system file, then to the defaults."""

    start_time: float | None = None
    stop_time: float | None = None
    step_size: float | None = None
    algorithm: str | None = None
    record: Sequence[str] = ("*",)
    record_every: int = 1
    on_discard: str = "retry"  # "retry" (roll back and halve the step, when the FMUs allow it) or "stop"
    checkpoint_every: int = 100  # communication points between saved states, for a retry
    max_halvings: int = 4  # a discarded step is retried in 2, 4, ... 2**max_halvings sub-steps
    step_timeout: float | None = None  # wall-clock limit (s) of any one FMI call; None: no limit
    strict: bool = False  # an input neither connected nor given a value is an error, not a warning
    component_steps: Mapping[str, float] | None = None  # component -> its own step [s], over the system file's
    max_steps: int | None = DEFAULT_MAX_STEPS  # refuse a run of more communication steps; None: no limit
    # The relative tolerance each FMU is given (fmi2SetupExperiment, fmi3EnterInitializationMode), as fmpy's
    # relative_tolerance; None: each FMU's own DefaultExperiment tolerance, or none defined.
    tolerance: float | None = None
    # Accept the model description slips whose meaning is clear (orchestrator.fmu.LENIENT_SLIPS) with a warning
    lenient: bool = False


@dataclass(frozen=True)
class RunPlan:
    """The settings a run follows once merged and checked: times in s, the grid t0 + n h for n < n_steps and
    t_{n_steps} = stop_time (:func:`time_grid`)."""

    start_time: float
    stop_time: float
    step_size: float
    algorithm: str
    n_steps: int
    last_step: float  # the last step's size: step_size, or the final short step to stop_time
    decimation: dict[str, int] = field(default_factory=dict)  # component -> k (it steps every k base steps), k > 1


def time_grid(t0: float, stop: float, h: float, file: str | None = None) -> tuple[int, float]:
    """The communication points t_n = t0 + n h (n < N) and t_N = stop: N and the last step's size.

    When the interval is a whole multiple of ``h`` (to 1e-9 h) every step is ``h``; otherwise the last step
    is the short one from t0 + (N-1) h to ``stop``, as fmpy and fmusim take it. The last point is ``stop``.
    A grid whose points are not distinct and increasing in float64 (a step below the spacing of float64
    numbers near t0 or stop) is refused: the FMUs would be asked to step from a time to itself.
    """
    span = stop - t0
    whole = round(span / h)
    if abs(whole * h - span) <= 1e-9 * h:
        n, last = whole, h
    else:
        n = math.floor(span / h) + 1
        while n > 1 and t0 + (n - 1) * h >= stop:  # floor of a rounded quotient may be one too many
            n -= 1
        last = stop - (t0 + (n - 1) * h)
    if n == 0:
        return 0, h
    # The points as the loop computes them (t0 + n h, never a running sum), all at once.
    points = t0 + np.arange(n, dtype=np.float64) * h
    points = np.append(points, stop)
    steps = np.diff(points)
    if not (steps > 0).all() or not points[-2] < stop:
        k = int(np.argmin(steps > 0)) if not (steps > 0).all() else n - 1
        raise CosimError(
            f"the time grid is not distinct in float64: t{k} = {float(points[k])!r} and t{k + 1} = "
            f"{float(points[k + 1])!r} s "
            f"(step {h!r} s from {t0!r} s; float64 numbers there are {np.spacing(max(abs(t0), abs(stop))):.3g} s "
            "apart): give a larger step or a start time nearer 0",
            file=file,
        )
    return n, last


def plan_run(system: SystemDescription, settings: RunSettings) -> RunPlan:
    """``settings`` over ``system``'s experiment over the defaults, checked (module docstring)."""
    from .algorithms import ALGORITHMS, DEFAULT_ALGORITHM  # the registry, read when a run is planned

    exp = system.experiment
    s = settings
    file = str(system.path)
    start_time = s.start_time if s.start_time is not None else exp.start_time
    stop_time = s.stop_time if s.stop_time is not None else exp.stop_time
    step_size = s.step_size if s.step_size is not None else (exp.step_size or DEFAULT_STEP)
    algorithm = s.algorithm or exp.algorithm or DEFAULT_ALGORITHM
    if exp.algorithm is not None and exp.algorithm not in ALGORITHMS:  # the system file's, named on its line
        raise SystemFileError(f"algorithm {exp.algorithm!r} is not one of {', '.join(ALGORITHMS)}", file=file,
                              line=exp.algorithm_line)  # fmt: skip
    if algorithm not in ALGORITHMS:
        raise CosimError(f"unknown algorithm {algorithm!r} ({', '.join(ALGORITHMS)})", file=file)
    if stop_time is None:
        raise CosimError("no stop time: give one or set DefaultExperiment stopTime", file=file)
    if not (step_size > 0 and math.isfinite(step_size)):
        raise CosimError(f"step size {step_size!r} must be a positive number", file=file)
    span = stop_time - start_time
    if not math.isfinite(span):
        raise CosimError(f"start time {start_time!r} and stop time {stop_time!r} must be finite",
                         file=file)  # fmt: skip
    if span < 0:
        raise CosimError(f"stop time {stop_time} is before start time {start_time}", file=file)
    ratio = span / step_size
    limit = s.max_steps
    if not math.isfinite(ratio) or (limit is not None and ratio > limit + 0.5):
        raise CosimError(
            f"{ratio:.3g} communication steps (stop time {stop_time:g} s, step {step_size:g} s) are more "
            f"than the limit of {limit}: give a larger step, or raise the limit (--max-steps)",
            file=file,
        )  # fmt: skip
    n_steps, last_step = time_grid(start_time, stop_time, step_size, file)
    decimation = _decimation(system, s, start_time, stop_time, step_size, n_steps, last_step)
    if s.record_every < 1:
        raise CosimError(f"record_every = {s.record_every} must be >= 1", file=file)
    if s.tolerance is not None and not (isinstance(s.tolerance, int | float) and 0 < s.tolerance < math.inf):
        raise CosimError(f"tolerance {s.tolerance!r} must be a positive number", file=file)
    return RunPlan(start_time, stop_time, step_size, algorithm, n_steps, last_step, decimation)


def _decimation(system: SystemDescription, settings: RunSettings, start_time: float, stop_time: float, h: float,
                n_steps: int, last_step: float) -> dict[str, int]:  # fmt: skip
    """Each component's step as a whole multiple k of the base step (libcosim's decimation factor), from
    the system file's ComponentStep annotations and the settings (which win); only those with k > 1."""
    file = str(system.path)
    steps = {**system.experiment.component_steps, **(settings.component_steps or {})}
    out: dict[str, int] = {}
    for component, step in steps.items():
        if component not in system.components:
            raise CosimError(f"component step for unknown component {component!r} "
                             f"({', '.join(system.components)})", file=file)  # fmt: skip
        k = round(step / h) if math.isfinite(step) and step > 0 else 0
        if k < 1 or abs(k * h - step) > 1e-9 * max(1.0, step):
            raise CosimError(f"the step {step!r} s of component {component!r} is not a whole multiple of the "
                             f"base step {h!r} s", file=file, component=component)  # fmt: skip
        if n_steps % k or last_step != h:
            raise CosimError(f"the step {step!r} s of component {component!r} does not divide the interval "
                             f"[{start_time}, {stop_time}]", file=file, component=component)  # fmt: skip
        if k > 1:
            out[component] = k
    return out
