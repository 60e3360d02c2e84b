"""The run-to-run noise floor: the comparison matrix rerun with its initial state perturbed by 1e-9.

A closed loop that acts as a sampled relay (the ``paper`` DLISMC and DLPID presets, see
:data:`auv_cosim.verification.agreement.RELAY_HORIZON`) decides each sample by the side of a switch the
state lies on, so a change in the last digits of a number (a different libm, a reordered sum, 1e-9 in the
initial state) sends it along another trajectory with other statistics. How far those statistics move is
the resolution of any comparison built on them: a difference smaller than the spread of the reruns is
``within noise``, not a verdict.

Each matrix case (controller x preset x scene, with the matrix's own overrides) is rerun
:data:`RERUNS` times, every one of the 12 initial states (x0 ... r0 of the plant: m, rad, m/s, rad/s) moved
by +-:data:`PERTURBATION` with a fixed sign pattern per rerun. The smooth presets serve as a control: their
spread is orders of magnitude below any difference the report draws.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from auv_core.params import STATE_NAMES, initial_state

from ..scenarios import PAPER_SCENES as SCENES
from ..scenarios import Scenario
from .ablation import ALIKE, CONTROLLER_PRESETS
from .agreement import cosimulate

PERTURBATION = 1e-9
RERUNS = 4
SEED = 1009


def signs(rerun: int) -> tuple[int, ...]:
    """The sign (+1 or -1) of the perturbation of each of the 12 initial states in rerun ``rerun``."""
    rng = np.random.default_rng([SEED, rerun])
    return tuple(int(s) for s in rng.choice((-1, 1), size=len(STATE_NAMES)))


@dataclass(frozen=True)
class NoiseRun:
    """One rerun of a matrix case with a perturbed initial state."""

    scene: int
    controller: str
    preset: str
    rerun: int

    @property
    def case(self) -> Scenario:
        state0 = initial_state()
        moved = tuple((f"plant.{n}0", x + s * PERTURBATION)
                      for n, x, s in zip(STATE_NAMES, state0, signs(self.rerun), strict=True))  # fmt: skip
        return Scenario(self.scene, self.controller, self.preset, ALIKE + moved)


def noise_runs(scenes: Sequence[int] = SCENES, reruns: int = RERUNS) -> list[NoiseRun]:
    return [NoiseRun(s, c, p, k) for s in scenes for c, p in CONTROLLER_PRESETS for k in range(reruns)]


def run_noise(run: NoiseRun, stop_time: float = 100.0, step_size: float = 0.01) -> dict[str, Any]:
    """One rerun (in a worker process): its metrics and the convergence time of every coordinate under every
    definition of the grid."""
    from auv_cosim.metrics import convergence_grid, flatten, run_metrics, tracking_errors

    results, _ = cosimulate(run.case, stop_time, step_size)
    errors = tracking_errors(results)
    return {
        "scene": run.scene,
        "controller": run.controller,
        "preset": run.preset,
        "rerun": run.rerun,
        "signs": list(signs(run.rerun)),
        "metrics": flatten(run_metrics(results)),
        "convergence": convergence_grid(errors.time, errors.eta),
    }
