"""The speed benchmark's baseline, a plain numpy script of the closed loop (benchmarks/numpy_closed_loop.py),
computes the co-simulation's closed loop: a ratio of run times means something only between two programs
that compute the same thing. The script is an independent implementation (Fossen-style matrices, its own
RK4 and controller) that shares nothing with the project but the data files."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "benchmarks"))

import numpy_closed_loop  # noqa: E402

from orchestrator.execution import simulate  # noqa: E402

STATES = ("x", "y", "z", "phi", "theta", "psi", "u", "v", "w", "p", "q", "r")


@pytest.mark.parametrize("scene", [1, 2])
def test_the_numpy_script_follows_the_co_simulation_of_the_dlismc_loop(fmu_paths, scene):
    stop, h = 10.0, 0.01
    script = numpy_closed_loop.simulate(round(stop / h), h, "tuned", scene)
    parameters = ROOT / "systems" / "parameters"
    cosim = simulate(ROOT / "systems" / "dlismc.ssd", stop_time=stop,
                     parameter_sets=[parameters / f"scene{scene}.ssv", parameters / "dlismc_tuned.ssv"])  # fmt: skip
    column = {name: script[:, k] for k, name in enumerate(numpy_closed_loop.COLUMNS)}
    assert np.array_equal(column["time"], cosim["time"])
    for name in STATES:  # m, rad, m/s, rad/s; other roundings: they agree to about 1e-14
        np.testing.assert_allclose(column[name], cosim[f"plant.{name}"], rtol=0, atol=1e-9)
    for name in ("tau_u", "tau_v", "tau_p", "u_d", "r_d"):  # gains of hundreds multiply the rounding
        np.testing.assert_allclose(column[name], cosim[f"controller.{name}"], rtol=0, atol=1e-6)
    assert np.ptp(cosim["plant.x"]) > 1.0  # the vehicle moved: not two resting states agreeing
