"""Multirate: components that step every k-th base step, against the exact recurrences of held inputs."""

from __future__ import annotations

import json

import numpy as np
import pytest
from systems_for_tests import loop_system

from orchestrator.errors import CosimError, FmuCallError
from orchestrator.execution import Execution, RunSettings, run_system, simulate
from orchestrator.observers import output_observers
from orchestrator.ssp import read_ssd, write_ssd

A, H, N = 0.5, 0.1, 60  # the loop x' = u, u = -A x of tests/systems_for_tests.loop_system; 6 s in steps of H


def held(n: int, k: int) -> int:
    """The last point of a component of factor k at or before base point n."""
    return k * (n // k)


def gauss_seidel_reference(k_int: int, k_gain: int) -> tuple[list[float], list[float]]:
    """The loop under the master's multirate Gauss-Seidel semantics, written from its definition: the
    integrator (factor k_int) steps by k_int h from its points with its input held; the gain (factor k_gain)
    computes y = -A u at its points from the integrator's latest value (no delay: feedthrough in
    dependency order); each input holds its source's latest value. Returns the recorded x and y at every
    base point (held between a component's points)."""
    x_at = {0: 1.0}  # the integrator's value at its points
    for q in range(0, N, k_int):
        g = held(q, k_gain)  # the gain's last point: its output then, from the integrator's value then
        u = -A * x_at[held(g, k_int)]
        x_at[q + k_int] = x_at[q] + k_int * H * u
    xs = [x_at[held(n, k_int)] for n in range(N + 1)]
    ys = [-A * x_at[held(held(n, k_gain), k_int)] for n in range(N + 1)]
    return xs, ys


@pytest.mark.parametrize("k_int, k_gain", [(1, 1), (1, 5), (3, 1), (2, 3)])
def test_gauss_seidel_multirate_follows_the_held_input_recurrence_exactly(tmp_path, blocks, k_int, k_gain):
    path = loop_system(tmp_path / "loop.ssd", blocks, gains=(-A,), stop=N * H, step=H)
    steps = {"integrator": k_int * H, "gain1": k_gain * H}
    result = simulate(path, record=["integrator.x", "gain1.y"], component_steps=steps)
    xs, ys = gauss_seidel_reference(k_int, k_gain)
    np.testing.assert_array_equal(result["integrator.x"], xs)
    np.testing.assert_array_equal(result["gain1.y"], ys)
    assert list(result["time"]) == [n * H for n in range(N + 1)]


def test_a_slow_gain_in_closed_form(tmp_path, blocks):
    # The gain every 5 steps: x_(n+1) = x_n - A h x_(5 floor(n/5)), so over one gain period x grows by the
    # factor (1 - 5 A h) exactly: x_(5j) = (1 - 5 A h)^j.
    path = loop_system(tmp_path / "loop.ssd", blocks, gains=(-A,), stop=N * H, step=H)
    x = simulate(path, record=["integrator.x"], component_steps={"gain1": 5 * H})["integrator.x"]
    np.testing.assert_allclose(x[::5], (1 - 5 * A * H) ** np.arange(N // 5 + 1), rtol=1e-13)
    assert not np.array_equal(x, simulate(path, record=["integrator.x"])["integrator.x"])


def test_jacobi_multirate_delays_by_one_step_of_the_feedthrough_blocks_own_rate(tmp_path, blocks):
    # Jacobi reads every output before setting any input: at the gain's point p its output still comes
    # from the input set at its previous point, x_(p-k); the initial exchanges leave u = -A x0 until then.
    k = 4
    path = loop_system(tmp_path / "loop.ssd", blocks, gains=(-A,), stop=N * H, step=H, algorithm="jacobi")
    x = simulate(path, record=["integrator.x"], component_steps={"gain1": k * H})["integrator.x"]
    ref = [1.0]
    for n in range(N):
        p = held(n, k)
        ref.append(ref[-1] + H * (-A * ref[max(p - k, 0)]))
    np.testing.assert_array_equal(x, ref)


def test_a_retried_step_in_a_multirate_system_gives_the_trajectory_without_the_discard(tmp_path, blocks):
    # The C integrator (factor 1) refuses steps longer than 0.03 s after t = 1.45 s: each is done in 4
    # sub-steps while the gain (factor 2) holds its output, so the trajectory is the one without discards.
    path = loop_system(tmp_path / "loop.ssd", blocks, gains=(-A,), stop=3.0, step=H, integrator_fmu="CIntegrator",
                       integrator={"discard_at": 1.45, "max_step": 0.03})  # fmt: skip
    out = tmp_path / "out"
    settings = RunSettings(checkpoint_every=7, record=("integrator.x",), component_steps={"gain1": 2 * H})
    execution = Execution(path, settings, observers=output_observers(out))
    execution.run()
    assert [r["sub_steps"] for r in execution.retries] == [4] * 16
    ref = [1.0]
    for n in range(30):
        ref.append(ref[-1] + H * (-A * ref[held(n, 2)]))
    got = [float(line.split(",")[1]) for line in (out / "results.csv").read_text().splitlines()[1:]]
    np.testing.assert_allclose(got, ref, rtol=1e-15)
    assert json.loads((out / "run.json").read_text())["component_steps"] == {"gain1": 2 * H}


def test_a_discard_of_a_slow_component_stops_with_its_reason(tmp_path, blocks):
    path = loop_system(tmp_path / "loop.ssd", blocks, gains=(-A,), stop=3.0, step=H, integrator_fmu="CIntegrator",
                       integrator={"discard_at": 1.45, "max_step": 0.03})  # fmt: skip
    with pytest.raises(FmuCallError, match="steps every 2 base steps is not retried") as info:
        simulate(path, component_steps={"integrator": 2 * H})
    assert info.value.component == "integrator" and info.value.time == pytest.approx(1.4)


def test_the_last_row_after_an_fmu_stops_holds_the_inputs_from_a_source_between_its_points(tmp_path, probe_fmu):
    # Probes: A.p_out (5.0) and A.label -> B.r_in, B.s_in; A steps every 2 base steps; C asks to stop at the
    # end of the step to 0.3 s, between A's points 0.2 and 0.4. The last row at 0.3 s is exchanged after C
    # stopped: B's inputs there must hold A's values from 0.2 s, as at every other point.
    probe = probe_fmu
    path = tmp_path / "stop.ssd"
    write_ssd(path, "stop", {"A": str(probe), "B": str(probe), "C": str(probe)},
              [("A", "p_out", "B", "r_in"), ("A", "label", "B", "s_in")],
              {"A": {"p": 5.0}, "C": {"terminate_at": 0.3}}, stop_time=1.0, step_size=H)  # fmt: skip
    settings = RunSettings(record=("B.r_out", "B.s_out"), component_steps={"A": 2 * H})
    run = run_system(path, settings=settings)
    assert run.status == "terminated" and list(run.results["time"]) == pytest.approx([0.0, 0.1, 0.2, 0.3])
    assert list(run.results["B.r_out"]) == [5.0] * 4
    assert list(run.results["B.s_out"]) == ["step 0", "step 0", "step 1", "step 1"]  # A's count at 0, 0.2 s


def test_component_steps_come_from_the_system_file_and_the_settings_win(tmp_path, blocks):
    path = loop_system(tmp_path / "loop.ssd", blocks, gains=(-A,), stop=N * H, step=H, component_steps={"gain1": 0.5})
    assert read_ssd(path).experiment.component_steps == {"gain1": 0.5}
    from_file = simulate(path, record=["integrator.x"])["integrator.x"]
    np.testing.assert_array_equal(from_file, gauss_seidel_reference(1, 5)[0])
    overridden = simulate(path, record=["integrator.x"], component_steps={"gain1": 0.3})["integrator.x"]
    np.testing.assert_array_equal(overridden, gauss_seidel_reference(1, 3)[0])


@pytest.mark.parametrize(
    "steps, message",
    [
        ({"gain1": 0.25}, "is not a whole multiple of the base step"),
        ({"gain1": 0.05}, "is not a whole multiple of the base step"),
        ({"gain1": 0.7}, "does not divide the interval"),
        ({"nobody": 0.2}, "unknown component 'nobody'"),
    ],
)
def test_bad_component_steps_are_refused_before_anything_runs(tmp_path, blocks, steps, message):
    path = loop_system(tmp_path / "loop.ssd", blocks, gains=(-A,), stop=N * H, step=H)
    with pytest.raises(CosimError, match=message):
        Execution(path, RunSettings(component_steps=steps))


def test_the_command_line_takes_component_steps(tmp_path, blocks):
    from auv_cosim.cli import main

    path = loop_system(tmp_path / "loop.ssd", blocks, gains=(-A,), stop=N * H, step=H)
    out = tmp_path / "out"
    assert main(["run", str(path), "--component-step", "gain1=0.5", "--out", str(out), "--no-progress",
                 "--inline-csv", "--record", "integrator.x"]) == 0  # fmt: skip
    got = [float(line.split(",")[1]) for line in (out / "results.csv").read_text().splitlines()[1:]]
    assert got == gauss_seidel_reference(1, 5)[0]
    assert main(["run", str(path), "--component-step", "gain1", "--out", str(out)]) == 1
