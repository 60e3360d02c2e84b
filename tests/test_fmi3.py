"""FMI 3.0 co-simulation FMUs in the same systems as FMI 2.0 ones: exchange of the shared types, exact
trajectories, state rollback, termination, and a clear refusal of the types the master does not exchange."""

from __future__ import annotations

import json

import numpy as np
import pytest
from fmi3_block import build_fmi3_block

from orchestrator.errors import CosimError, FmuCallError
from orchestrator.execution import Execution, RunSettings, simulate
from orchestrator.observers import output_observers
from orchestrator.ssp import write_ssd

A, H = 0.5, 0.1


@pytest.fixture(scope="module")
def fmi3(tmp_path_factory):
    return build_fmi3_block(tmp_path_factory.mktemp("fmi3"))


def mixed_loop(path, fmi3, blocks, probe, stop=3.0, block=None, algorithm=None):
    """block (FMI 3.0): x' = u -> gain (FMI 2.0, pythonfmu): y = -A x -> block.u; and the other types across
    versions, through the block's feedthrough: source.i/b/s_param_out -> block.i/b/s_in (FMI 2.0 -> 3.0),
    block.i/b/s_out -> sink.i/b/s_in (3.0 -> 2.0), where source and sink are probe FMUs."""
    components = {"source": str(probe), "block": str(fmi3), "gain": str(blocks["MasterTestGain"]), "sink": str(probe)}
    links = [("block", "x", "gain", "u"), ("gain", "y", "block", "u")]
    for kind in "ibs":
        links.append(("source", f"{kind}_param_out", "block", f"{kind}_in"))
        links.append(("block", f"{kind}_out", "sink", f"{kind}_in"))
    parameters = {"gain": {"k": -A}, "source": {"i_start": 41, "b_start": True, "s_start": "héllo"},
                  "block": {"x0": 1.0, **(block or {})}}  # fmt: skip
    write_ssd(path, "mixed", components, links, parameters, stop_time=stop, step_size=H, algorithm=algorithm)
    return path


def test_the_fmi3_test_block_is_a_valid_fmi3_fmu_by_fmpys_checks_and_validate(fmi3):
    from orchestrator.validate import check_fmu

    assert check_fmu(fmi3) == []  # fmpy's validate_fmu, our archive checks, instantiate and step once


def test_an_fmi3_integrator_in_a_loop_with_an_fmi2_gain_follows_the_exact_recurrence(tmp_path, fmi3, blocks, probe_fmu):
    path = mixed_loop(tmp_path / "gs.ssd", fmi3, blocks, probe_fmu)
    result = simulate(path, record=["block.x", "gain.y", "block.steps"])
    x = [1.0]
    for _ in range(30):
        x.append(x[-1] + H * (-A * x[-1]))  # Gauss-Seidel: no delay through the gain
    np.testing.assert_array_equal(result["block.x"], x)
    np.testing.assert_array_equal(result["gain.y"], -A * np.array(x))
    assert list(result["block.steps"]) == list(range(31))  # an Int32 output recorded as an Integer column

    jacobi = simulate(mixed_loop(tmp_path / "j.ssd", fmi3, blocks, probe_fmu, algorithm="jacobi"), record=["block.x"])
    x_prev, x = 1.0, [1.0]
    for _ in range(30):
        x_prev, x_next = x[-1], x[-1] + H * (-A * x_prev)  # one step of delay through the gain
        x.append(x_next)
    np.testing.assert_array_equal(jacobi["block.x"], x)


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_int32_boolean_and_string_cross_between_fmi2_and_fmi3(tmp_path, fmi3, blocks, probe_fmu, algorithm):
    path = mixed_loop(tmp_path / "types.ssd", fmi3, blocks, probe_fmu, stop=0.3, algorithm=algorithm)
    result = simulate(path, record=["block.i_out", "block.b_out", "block.s_out", "sink.i_out", "sink.b_out",
                                    "sink.s_out"])  # fmt: skip
    # 41 + 1 (block) = 42, true -> not -> false, the UTF-8 text gains the block's "!". Gauss-Seidel passes them
    # through the block's feedthrough (read from its FMI 3.0 ModelStructure) at once; with Jacobi the sink
    # still sees at t0 what the block said before its inputs arrived: i_in = 0, b_in = false, s_in = "".
    assert list(result["block.i_out"]) == [42] * 4
    assert list(result["block.b_out"]) == [False] * 4
    assert list(result["block.s_out"]) == ["héllo!"] * 4
    first = (42, False, "héllo!") if algorithm == "gauss-seidel" else (1, True, "!")
    assert list(result["sink.i_out"]) == [first[0]] + [42] * 3
    assert list(result["sink.b_out"]) == [first[1]] + [False] * 3
    assert list(result["sink.s_out"]) == [first[2]] + ["héllo!"] * 3


def test_a_discard_of_an_fmi3_fmu_is_retried_from_its_saved_state(tmp_path, fmi3, blocks, probe_fmu):
    path = mixed_loop(tmp_path / "retry.ssd", fmi3, blocks, probe_fmu,
                      block={"discard_at": 1.45, "max_step": 0.03})  # fmt: skip
    out = tmp_path / "out"
    execution = Execution(path, RunSettings(checkpoint_every=7, record=("block.x",)), observers=output_observers(out))
    execution.run()
    assert [r["sub_steps"] for r in execution.retries] == [4] * 16
    assert {r["component"] for r in execution.retries} == {"block"}
    x = [1.0]
    for n in range(30):
        v = x[-1]
        for _ in range(1 if n < 14 else 4):  # the gain sampled at each sub-step of a retried step
            v = v + (H if n < 14 else H / 4) * (-A * v)
        x.append(v)
    got = [float(line.split(",")[1]) for line in (out / "results.csv").read_text().splitlines()[1:]]
    np.testing.assert_allclose(got, x, rtol=1e-15)


def test_an_fmi3_fmu_that_asks_to_stop_at_a_step_end_ends_the_run_with_a_last_row(tmp_path, fmi3, blocks, probe_fmu):
    path = mixed_loop(tmp_path / "stop.ssd", fmi3, blocks, probe_fmu, block={"terminate_at": 1.0})
    out = tmp_path / "out"
    execution = Execution(path, RunSettings(record=("block.x",)), observers=output_observers(out))
    summary = execution.run()
    assert summary.status == "terminated" and summary.time == pytest.approx(1.0) and summary.steps == 10
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "terminated" and info["terminated"]["component"] == "block"
    assert info["terminated"]["last_successful_time"] == pytest.approx(1.0)
    rows = (out / "results.csv").read_text().splitlines()[1:]
    assert len(rows) == 11 and float(rows[-1].split(",")[0]) == pytest.approx(1.0)


def test_an_fmi3_fmu_that_stops_inside_a_step_ends_the_run_at_the_last_common_point(tmp_path, fmi3, blocks, probe_fmu):
    path = mixed_loop(tmp_path / "stop.ssd", fmi3, blocks, probe_fmu, block={"terminate_at": 1.05})
    execution = Execution(path, RunSettings(record=("block.x",)))
    summary = execution.run()
    assert summary.status == "terminated" and summary.time == pytest.approx(1.0)
    assert execution.terminated["last_successful_time"] == pytest.approx(1.05)
    assert "terminate_at reached inside the step" in execution.terminated["message"]


@pytest.mark.parametrize(
    "settings, says",
    [
        ({"on_discard": "stop"}, "(the FMU could not complete the step) and the step cannot be retried"),
        ({"max_halvings": 1}, "for the step from t = 1.4 s even in 2 sub-steps"),
        ({"component_steps": {"block": 2 * H}}, "for the step from t = 1.4 s; a component that steps every 2"),
    ],
)
def test_a_discard_of_an_fmi3_fmu_that_is_not_retried_names_fmi3dostep(tmp_path, fmi3, blocks, probe_fmu, settings,
                                                                       says):  # fmt: skip
    path = mixed_loop(tmp_path / "discard.ssd", fmi3, blocks, probe_fmu, block={"discard_at": 1.45, "max_step": 0.03})
    with pytest.raises(FmuCallError) as info:
        Execution(path, RunSettings(**settings)).run()
    e = info.value
    assert e.function == "fmi3DoStep" and e.message.startswith("fmi3DoStep returned Discard " + says)
    assert e.component == "block" and e.time == pytest.approx(1.4)


@pytest.mark.parametrize("terminate_at, rows", [(0.32, 4), (0.4, 5)])
def test_an_fmu_that_asks_to_stop_inside_a_retried_step_ends_the_run_terminated_not_failed(
    tmp_path, fmi3, terminate_at, rows
):
    # A (x = 1, its input open) discards every step longer than 0.03 s ending after 0.3 s, so the step from
    # 0.3 s is retried in sub-steps of 0.025 s; B (x' = A.x) asks to stop in one of them: inside it (0.32 s:
    # the run ends at 0.3 s, the last point every FMU completed) or at the base step's end (0.4 s: a last row).
    path = tmp_path / "stop.ssd"
    write_ssd(path, "stop", {"A": str(fmi3), "B": str(fmi3)}, [("A", "x", "B", "u")],
              {"A": {"discard_at": 0.3, "max_step": 0.03}, "B": {"terminate_at": terminate_at}}, stop_time=1.0,
              step_size=H)  # fmt: skip
    execution = Execution(path, RunSettings(record=("B.x",)))
    summary = execution.run()
    assert summary.status == "terminated" and summary.error is None
    assert summary.time == pytest.approx(H * (rows - 1)) and summary.steps == rows - 1
    assert execution.terminated["component"] == "B"
    assert execution.terminated["last_successful_time"] == pytest.approx(terminate_at)
    assert execution.retries[-1] == {"time": pytest.approx(0.3), "component": "A", "sub_steps": 4}


@pytest.mark.parametrize(
    "variable, what",
    [
        ('<Float32 name="f32" valueReference="20" causality="output"/>', "of type Float32"),
        (
            '<Int64 name="i64" valueReference="20" causality="parameter" variability="fixed" start="1"/>',
            "of type Int64",
        ),
        ('<UInt8 name="u8" valueReference="20" causality="input" start="1"/>', "of type UInt8"),
        ('<Binary name="blob" valueReference="20" causality="output"/>', "of type Binary"),
        ('<Float64 name="vec" valueReference="20" causality="output"><Dimension start="3"/></Float64>', "an array"),
    ],
)
def test_an_fmi3_variable_of_any_type_never_connected_recorded_or_set_does_not_stop_the_fmu_loading(
    tmp_path, blocks, variable, what
):
    # Until Engine III each of these was refused when the archive was opened ("the master exchanges Float64,
    # Int32, Boolean and String scalars only"); now every FMI 3.0 type is known (orchestrator.types), and one
    # the run does not use stops nothing.
    name = variable.split('name="')[1].split('"')[0]
    output = '    <Output valueReference="20"/>\n' if 'causality="output"' in variable else ""
    fmu = build_fmi3_block(tmp_path, "Odd", "    " + variable + "\n", output)
    path = tmp_path / "odd.ssd"
    write_ssd(path, "odd", {"block": str(fmu)}, [], stop_time=0.1, step_size=H)
    result = simulate(path, record=["block.x"])
    assert list(result["block.x"]) == [1.0, 1.0]
    assert name not in " ".join(result.dtype.names)


def test_a_clock_is_refused_by_name_where_a_run_uses_it(tmp_path):
    variable = '    <Clock name="tick" valueReference="20" causality="input" intervalVariability="triggered"/>\n'
    fmu = build_fmi3_block(tmp_path, "Clocked", variable)
    path = tmp_path / "clocked.ssd"
    write_ssd(path, "clocked", {"block": str(fmu)}, [], stop_time=0.1, step_size=H)
    assert len(simulate(path, record=["block.x"])) == 2  # unused: it stops nothing
    with pytest.raises(CosimError, match="block.tick is of type Clock, which results.csv does not record"):
        simulate(path, record=["block.tick"])


def test_an_fmi3_fmu_runs_on_its_own_with_every_input_held_at_its_start_value(tmp_path, fmi3):
    from orchestrator.results import read_run_info

    out = tmp_path / "alone"
    results = simulate(fmi3, out_dir=out, strict=True)  # strict: an input neither bound nor connected is refused
    info = read_run_info(out)
    assert info["status"] == "completed" and info["warnings"] == []
    held = info["parameters"][fmi3.stem]
    assert held["u"] == 0.0 and held["i_in"] == 0 and held["b_in"] is False and held["s_in"] == ""
    # u = 0 holds x at x0 = 1 over the DefaultExperiment (0 to 1 s in steps of 0.1 s)
    np.testing.assert_array_equal(results[f"{fmi3.stem}.x"], np.ones(11))
