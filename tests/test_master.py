"""The master on small FMUs built here: analytic loops, Gauss-Seidel vs Jacobi delay, bad input."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest
from systems_for_tests import loop_system

from orchestrator.errors import (
    CosimError,
    DivergenceError,
    FmuCallError,
    FmuLoadError,
    ParameterError,
    SystemFileError,
)
from orchestrator.execution import Execution, RunSettings, parameter_overrides, simulate
from orchestrator.observers import MemoryRecorder, output_observers
from orchestrator.ssp import write_ssd


def test_gauss_seidel_feeds_a_gain_through_without_delay(tmp_path, blocks):
    a, h = 0.5, 0.1
    result = simulate(loop_system(tmp_path / "loop.ssd", blocks, gains=(-a,)), record=["integrator.x", "gain1.y"])
    x = [1.0]
    for _ in range(100):
        x.append(x[-1] + h * (-a * x[-1]))  # x_n+1 = x_n + h k x_n: the exact sampled-data recurrence
    np.testing.assert_array_equal(result["integrator.x"], x)
    np.testing.assert_array_equal(result["gain1.y"], -a * np.array(x))
    # ... which converges to exp(-a t) at first order in h.
    assert abs(result["integrator.x"][-1] - math.exp(-a * 10.0)) < 0.6 * a**2 * h * 10.0 * math.exp(-a * 10.0) + 1e-3


def test_jacobi_adds_exactly_one_step_of_delay_per_feedthrough_block(tmp_path, blocks):
    a, h = 0.5, 0.1
    result = simulate(
        loop_system(tmp_path / "loop.ssd", blocks, gains=(-a,), algorithm="jacobi"), record=["integrator.x"]
    )
    x_prev, x = 1.0, [1.0]  # the gain's input was set to x0 while initializing
    for _ in range(100):
        x_prev, x_next = x[-1], x[-1] + h * (-a * x_prev)  # u_n = k x_n-1
        x.append(x_next)
    np.testing.assert_array_equal(result["integrator.x"], x)


def test_a_chain_of_two_gains_has_no_delay_with_gauss_seidel_and_two_with_jacobi(tmp_path, blocks):
    k1, k2, h = -0.8, 0.5, 0.1
    gs = simulate(loop_system(tmp_path / "gs.ssd", blocks, gains=(k1, k2)), record=["integrator.x"])
    x = [1.0]
    for _ in range(100):
        x.append(x[-1] + h * (k2 * (k1 * x[-1])))
    np.testing.assert_array_equal(gs["integrator.x"], x)

    jac = simulate(loop_system(tmp_path / "j.ssd", blocks, gains=(k1, k2), algorithm="jacobi"), record=["integrator.x"])
    # Outputs are read before inputs are set: u_n = k2 k1 x_n-2, with the initial exchange leaving
    # gain1.u = x0 and gain2.u = k1*0 = 0 (gain1's output before its input arrived).
    u = [0.0, k2 * (k1 * 1.0)]
    x = [1.0]
    for n in range(100):
        if n >= 2:
            u.append(k2 * (k1 * x[n - 2]))
        x.append(x[-1] + h * u[n])
    np.testing.assert_array_equal(jac["integrator.x"], x)


def test_non_real_connections_are_exchanged_too(tmp_path, blocks):
    result = simulate(loop_system(tmp_path / "g.ssd", blocks, gains=(-0.1, 1.0, 1.0), stop=0.5), record=["gain3.y"])
    assert len(result) == 6  # integer chain count_in -> +1 per gain ran without error
    execution = Execution(loop_system(tmp_path / "g2.ssd", blocks, gains=(-0.1, 1.0, 1.0), stop=0.0))
    execution.load()
    try:
        assert execution.instances["gain1"].archive is execution.instances["gain3"].archive
    finally:
        execution.close()


def test_initialization_propagates_outputs_to_inputs(tmp_path, blocks):
    # Zero steps: the one exchange at t0 shows what initialization propagated.
    result = simulate(loop_system(tmp_path / "loop.ssd", blocks, gains=(-3.0,), stop=0.0), record=["gain1.y"])
    assert list(result["gain1.y"]) == [-3.0]


def test_communication_times_are_n_times_h_and_results_stream_to_disk(tmp_path, blocks):
    h = 0.1
    out = tmp_path / "run"
    result = simulate(loop_system(tmp_path / "loop.ssd", blocks, stop=30.0, step=h), out_dir=out)
    assert list(result["time"]) == [n * h for n in range(301)]  # not a running sum of h
    with open(out / "results.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0][0] == "time" and "integrator.x" in rows[0]
    col = rows[0].index("integrator.x")
    assert [float(r[col]) for r in rows[1:]] == list(result["integrator.x"])  # repr round-trips
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "completed" and info["steps"] == 300 and info["time_reached"] == 30.0
    assert set(info["fmus"]) == {"integrator", "gain1"} and len(info["fmus"]["gain1"]["sha256"]) == 64
    assert info["parameters"]["gain1"]["k"] == -0.5


def test_extracted_fmus_are_removed_after_the_run_without_the_cache(tmp_path, blocks, monkeypatch):
    monkeypatch.setenv("AUV_COSIM_FMU_CACHE", "off")  # with it, tests/test_fmu_cache.py
    execution = Execution(loop_system(tmp_path / "loop.ssd", blocks, stop=0.2))
    execution.run()
    dirs = {a.unzip_dir for a in execution.archives.values()}
    assert dirs and not any(d.exists() for d in dirs)


# ----------------------------------------------------------------------------------------- bad input
def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


SSD_HEAD = (
    '<?xml version="1.0" encoding="UTF-8"?>\n'
    '<ssd:SystemStructureDescription version="1.0" name="s" '
    'xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription">\n'
)


def test_malformed_xml_names_the_file_and_line(tmp_path):
    path = write(tmp_path / "bad.ssd", SSD_HEAD + '  <ssd:System name="s">\n    <ssd:Elements>\n  </ssd:System>\n')
    with pytest.raises(SystemFileError) as info:
        Execution(path, RunSettings(stop_time=1.0))
    assert str(path) in str(info.value) and info.value.line == 5 and "malformed XML" in str(info.value)


def test_schema_invalid_system_names_the_file_and_line(tmp_path):
    body = '  <ssd:System name="s"><ssd:Elements>\n  <ssd:Component name="plant"/>\n</ssd:Elements></ssd:System>\n'
    path = write(tmp_path / "bad.ssd", SSD_HEAD + body + "</ssd:SystemStructureDescription>\n")
    with pytest.raises(SystemFileError) as info:
        Execution(path, RunSettings(stop_time=1.0))
    assert "not a valid SSP 1.0" in str(info.value) and "source" in str(info.value) and info.value.line == 4


def run_failing(path, **kw):
    out = path.parent / "out"
    execution = Execution(path, RunSettings(**kw) if kw else None, observers=output_observers(out))
    with pytest.raises(CosimError) as info:
        execution.run()
    return info.value, out


def test_a_missing_fmu_names_the_file_and_component(tmp_path, blocks):
    path = loop_system(tmp_path / "loop.ssd", blocks)
    path.write_text(path.read_text().replace(str(blocks["MasterTestGain"]), str(tmp_path / "Nope.fmu")))
    error, out = run_failing(path)
    assert isinstance(error, FmuLoadError) and error.component == "gain1" and "Nope.fmu" in str(error)
    assert json.loads((out / "run.json").read_text())["status"] == "failed"


@pytest.mark.parametrize(
    "edit,kind,variable",
    [
        (('endConnector="u"', 'endConnector="v"', 1), SystemFileError, "v"),  # unknown variable
        (('startConnector="x"', 'startConnector="u"', 1), SystemFileError, "u"),  # input -> input
    ],
    ids=["unknown-variable", "causality"],
)
def test_bad_connections_name_component_and_variable(tmp_path, blocks, edit, kind, variable):
    path = loop_system(tmp_path / "loop.ssd", blocks)
    path.write_text(path.read_text().replace(*edit))
    error, _ = run_failing(path)
    assert isinstance(error, kind) and error.variable == variable and error.line is not None


def test_a_connection_between_incompatible_types_is_refused(tmp_path, blocks):
    path = loop_system(tmp_path / "loop.ssd", blocks, gains=(-0.5, 1.0))
    text = path.read_text().replace('startConnector="count_out"', 'startConnector="y"')
    path.write_text(text)
    error, _ = run_failing(path)
    assert "incompatible types Real -> Integer" in str(error) and error.component == "gain2"


def test_an_unconnected_input_keeps_its_start_value_with_a_warning_and_strict_mode_refuses_it(tmp_path, blocks):
    path = tmp_path / "open.ssd"
    write_ssd(path, "open", {"integrator": str(blocks["MasterTestIntegrator"])}, [], stop_time=1.0)
    out = tmp_path / "run"
    result = simulate(path, out_dir=out, record=["integrator.x"])
    assert list(result["integrator.x"]) == [1.0] * 101  # u keeps its start value 0: x stays at x0 (h = 0.01)
    warnings = json.loads((out / "run.json").read_text())["warnings"]
    assert len(warnings) == 1 and "integrator.u is neither connected nor given a value" in warnings[0]
    error, _ = run_failing(path, strict=True)
    assert "neither connected nor given a value" in str(error) and error.variable == "u"


def test_an_unknown_parameter_names_file_line_component_and_variable(tmp_path, blocks):
    path = loop_system(tmp_path / "loop.ssd", blocks)
    path.write_text(path.read_text().replace('name="k"', 'name="kk"'))
    error, _ = run_failing(path)
    assert isinstance(error, ParameterError) and error.component == "gain1" and error.variable == "kk"
    assert error.file == str(path) and error.line is not None


def test_a_parameter_of_the_wrong_type_is_refused(tmp_path, blocks):
    overrides = parameter_overrides(values={"gain1.k": "fast"})
    execution = Execution(loop_system(tmp_path / "loop.ssd", blocks), overrides=overrides)
    with pytest.raises(ParameterError, match="String value cannot set the Real variable 'k'"):
        execution.run()


def test_a_step_that_does_not_divide_the_stop_time_ends_with_a_short_step_at_the_stop_time(tmp_path, blocks):
    # Until Engine III this was refused ("does not divide"); now the last step is the short one, as fmpy takes it.
    a = 0.5
    result = simulate(loop_system(tmp_path / "loop.ssd", blocks, gains=(-a,)), stop_time=1.0, step_size=0.3,
                      record=["integrator.x"])  # fmt: skip
    assert list(result["time"]) == [0.0, 0.3, 0.6, 0.8999999999999999, 1.0]
    x = [1.0]
    for h in (0.3, 0.3, 0.3, 1.0 - 3 * 0.3):
        x.append(x[-1] + h * (-a * x[-1]))
    np.testing.assert_array_equal(result["integrator.x"], x)


def test_an_fmu_error_in_do_step_stops_with_component_and_time_and_keeps_results(tmp_path, blocks):
    path = loop_system(tmp_path / "loop.ssd", blocks, integrator={"fail_at": 0.55})
    error, out = run_failing(path)
    assert isinstance(error, FmuCallError) and error.component == "integrator"
    assert error.time == pytest.approx(0.5) and "deliberate failure" in str(error)
    times = [float(r.split(",")[0]) for r in (out / "results.csv").read_text().splitlines()[1:]]
    assert times == pytest.approx([0.1 * n for n in range(6)])
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "failed" and info["error"]["component"] == "integrator"
    assert info["error"]["time"] == pytest.approx(0.5)


def test_a_state_that_turns_nan_stops_with_the_variable_and_time(tmp_path, blocks):
    path = loop_system(tmp_path / "loop.ssd", blocks, integrator={"nan_at": 0.3})
    error, out = run_failing(path)
    assert isinstance(error, DivergenceError)
    assert (error.component, error.variable) == ("integrator", "x") and error.time == pytest.approx(0.3)
    assert len((out / "results.csv").read_text().splitlines()) == 1 + 3  # header, t = 0, 0.1, 0.2
    assert json.loads((out / "run.json").read_text())["error"]["variable"] == "x"


def test_an_algebraic_loop_is_refused_by_gauss_seidel_and_run_by_jacobi(tmp_path, blocks):
    path = tmp_path / "alg.ssd"
    g = str(blocks["MasterTestGain"])
    write_ssd(
        path, "alg", {"a": g, "b": g},
        [("a", "y", "b", "u"), ("b", "y", "a", "u"),
         ("a", "count_out", "b", "count_in"), ("b", "count_out", "a", "count_in")],
        {"a": {"k": 0.5}, "b": {"k": 0.5}}, stop_time=1.0, step_size=0.5,
    )  # fmt: skip
    with pytest.raises(SystemFileError, match="algebraic loop"):
        Execution(path).run()
    assert len(simulate(path, algorithm="jacobi")) == 3


def test_pre_loaded_archives_are_used_and_left_open(tmp_path, blocks):
    from orchestrator.fmu import FmuArchive

    cache = {p.resolve(): FmuArchive(p) for p in blocks.values()}
    try:
        for _ in range(2):
            execution = Execution(loop_system(tmp_path / "loop.ssd", blocks, stop=0.3), archives=cache)
            execution.run()
            assert {id(a) for a in execution.archives.values()} <= {id(a) for a in cache.values()}
        assert all(a.unzip_dir.exists() for a in cache.values())
    finally:
        for archive in cache.values():
            archive.close()


@pytest.mark.parametrize("process", [False, True], ids=["inline", "writer-process"])
def test_results_csv_is_the_same_from_either_writer(tmp_path, blocks, process):
    out = tmp_path / "run"
    path = loop_system(tmp_path / "loop.ssd", blocks, stop=60.0, step=0.1)
    memory = MemoryRecorder()
    Execution(path, observers=[memory, *output_observers(out, csv_process=process)]).run()
    expected = memory.result()
    with open(out / "results.csv") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["time", *memory.columns] and len(rows) == 602
    got = np.array([[float(x) for x in r] for r in rows[1:]])
    for k, name in enumerate(rows[0]):
        np.testing.assert_array_equal(got[:, k], expected[name])
