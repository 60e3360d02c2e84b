"""The time grid of a run: t_n = t0 + n h, a final short step ending exactly at the stop time, and grids
that float64 cannot resolve refused (issue 23 #14)."""

from __future__ import annotations

import zipfile

import numpy as np
import pytest
from fmi3_block import build_fmi3_block

from orchestrator.errors import CosimError
from orchestrator.execution import Execution, RunSettings, simulate, time_grid
from orchestrator.ssp import write_ssd


def test_a_whole_multiple_takes_equal_steps_to_the_stop_time():
    assert time_grid(0.0, 100.0, 0.01) == (10000, 0.01)
    assert time_grid(0.0, 0.3, 0.1) == (3, 0.1)  # 3 * 0.1 is 0.30000000000000004: still a whole multiple


def test_a_remainder_becomes_one_final_short_step():
    n, last = time_grid(0.0, 12.5663706143592, 0.1)  # the cross-check's 20-sim TorsionBar
    assert n == 126 and last == pytest.approx(0.0663706143592, abs=1e-12)
    assert 125 * 0.1 + last == pytest.approx(12.5663706143592, abs=1e-15)
    n, last = time_grid(0.0, 5e-9, 2e-9)  # once "completed: 2 steps to t = 4e-09 s"
    assert n == 3 and last == pytest.approx(1e-9, rel=1e-6)


def test_a_grid_float64_cannot_resolve_is_refused_in_one_line():
    with pytest.raises(CosimError, match="not distinct in float64") as caught:
        time_grid(1e16, 1.0000000000000008e16, 0.5)
    assert "\\n" not in str(caught.value) and "give a larger step" in str(caught.value)


def short_step_system(tmp_path, fmu, stop):
    path = tmp_path / "one.ssd"
    write_ssd(path, "one", {"block": str(fmu)}, [], {"block": {"k": -0.5}}, stop_time=stop, step_size=0.1)
    return path


def test_a_run_ends_at_the_stop_time_exactly_with_an_fmi3_fmu(tmp_path):
    fmu = build_fmi3_block(tmp_path)
    result = simulate(short_step_system(tmp_path, fmu, 0.25), record=["block.x", "block.steps"])
    assert list(result["time"]) == [0.0, 0.1, 0.2, 0.25]
    assert list(result["block.steps"]) == [0, 1, 2, 3]
    x = [1.0]
    for h in (0.1, 0.1, 0.25 - 0.2):
        x.append(x[-1] + h * 0.0)  # u = 0: the block integrates nothing, x stays at x0
    assert list(result["block.x"]) == x


def test_an_fmu_that_cannot_vary_its_step_is_refused_before_any_step_when_the_last_is_short(tmp_path):
    fmu = build_fmi3_block(tmp_path)
    fixed = tmp_path / "Fixed.fmu"
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(fixed, "w") as dst:
        for info in src.infolist():
            data = src.read(info)
            if info.filename == "modelDescription.xml":
                data = data.replace(b'canHandleVariableCommunicationStepSize="true"',
                                    b'canHandleVariableCommunicationStepSize="false"')  # fmt: skip
            dst.writestr(info, data)
    execution = Execution(short_step_system(tmp_path, fixed, 0.25))
    with pytest.raises(CosimError, match="cannot take the final short step") as caught:
        execution.run()
    assert caught.value.component == "block" and "Fixed.fmu" in str(caught.value)
    assert execution.steps == 0 and execution.instances == {}  # refused before anything was instantiated
    # A whole multiple needs no step of another size: the same FMU runs.
    assert len(simulate(short_step_system(tmp_path, fixed, 0.3))) == 4


def test_a_run_of_a_short_final_step_is_said_in_the_run_record(tmp_path):
    fmu = build_fmi3_block(tmp_path)
    execution = Execution(short_step_system(tmp_path, fmu, 0.25), RunSettings(record=("block.x",)))
    execution.run()
    assert execution.run_info["steps_planned"] == 3
    assert execution.run_info["last_step_size"] == pytest.approx(0.05)


def test_an_algorithm_that_takes_part_of_a_step_has_the_clock_follow_it_to_the_grid_point(tmp_path, blocks):
    from systems_for_tests import loop_system

    from orchestrator.algorithms import ALGORITHMS, GaussSeidel, register

    class Halving(GaussSeidel):
        """Takes at most half the step it is offered (an algorithm choosing its own step)."""

        def do_step(self, t, h, t_next):
            if h > 0.06:
                return super().do_step(t, h / 2, t + h / 2)
            return super().do_step(t, h, t_next)

    register("halving", Halving)
    try:
        a = 0.5
        result = simulate(loop_system(tmp_path / "loop.ssd", blocks, gains=(-a,)), algorithm="halving", stop_time=1.0,
                          step_size=0.1, record=["integrator.x"])  # fmt: skip
    finally:
        del ALGORITHMS["halving"]
    x = [1.0]
    for _ in range(10):
        mid = x[-1] + 0.05 * (-a * x[-1])  # two half steps, values exchanged between them
        x.append(mid + 0.05 * (-a * mid))
    assert list(result["time"]) == [k * 0.1 for k in range(10)] + [1.0]  # the grid points only, not the halves
    np.testing.assert_allclose(result["integrator.x"], x, rtol=1e-15)
