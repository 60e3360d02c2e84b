"""The master's FMI 2.0 semantics against the probe FMU (tests/test_fmus/probe.c, a C FMU built here): links
and records of every type, the order of parameters and setupExperiment, an FMU that asks to stop,
Enumeration parameters by item name, log messages with their arguments, statuses outside the enumeration."""

from __future__ import annotations

import json
import textwrap

import numpy as np
import pytest
from probe import build_probe_fmu

from auv_cosim.cli import main as cli_main
from orchestrator.errors import FmuCallError, ParameterError
from orchestrator.execution import RunSettings, run_system, simulate
from orchestrator.results import read_results
from orchestrator.ssp import write_ssd


def chain(path, fmu, links, parameters=None, stop=1.0, step=0.1, algorithm=None, names=("src", "dst")):
    """Two probe instances, ``src`` -> ``dst``, with the given (source output, destination input) links."""
    a, b = names
    write_ssd(path, "chain", {a: str(fmu), b: str(fmu)}, [(a, o, b, i) for o, i in links], parameters or {},
              stop_time=stop, step_size=step, algorithm=algorithm)  # fmt: skip
    return path


TYPED = [("count", "i_in"), ("flag", "b_in"), ("label", "s_in")]


@pytest.mark.parametrize("algorithm", ["gauss-seidel", "jacobi"])
def test_integer_boolean_and_string_links_are_exchanged_between_fmus_that_have_no_real_link(
    tmp_path, probe_fmu, algorithm
):
    path = chain(tmp_path / "c.ssd", probe_fmu, TYPED, algorithm=algorithm)
    r = simulate(path, record=["src.count", "dst.i_out", "dst.b_out", "dst.s_out"])
    n = np.arange(11)
    assert list(r["src.count"]) == list(n)
    # Gauss-Seidel: dst sees src's value of the same instant; Jacobi: of the step before (and at t0, after
    # the two exchanges of initialization, the initial 0).
    seen = n if algorithm == "gauss-seidel" else np.maximum(n - 1, 0)
    assert list(r["dst.i_out"]) == list(seen)
    assert list(r["dst.b_out"]) == [bool(k % 2) for k in seen]
    assert list(r["dst.s_out"]) == [f"step {k}" for k in seen]
    assert [r.dtype[c].kind for c in ("dst.i_out", "dst.b_out", "dst.s_out")] == ["i", "b", "O"]


def test_constant_values_of_every_type_cross_before_the_first_step(tmp_path, probe_fmu):
    text = 'a, "b"\nc'  # a comma, quotes and a line break: RFC 4180 must quote it
    links = [("i_param_out", "i_in"), ("b_param_out", "b_in"), ("s_param_out", "s_in")]
    path = chain(tmp_path / "c.ssd", probe_fmu, links, {"src": {"i_start": -2_147_483_648, "b_start": False,
                                                            "s_start": text}}, stop=0.0)  # fmt: skip
    r = simulate(path, record=["dst.i_out", "dst.b_out", "dst.s_out"])
    assert (r["dst.i_out"][0], r["dst.b_out"][0], r["dst.s_out"][0]) == (-2_147_483_648, False, text)


def test_results_csv_holds_every_type_and_reads_back_equal_with_names_that_need_quoting(tmp_path, probe_fmu):
    names = ('src,"1"', "dst")
    path = chain(tmp_path / "c.ssd", probe_fmu, TYPED, {names[0]: {"s_start": 'x,y "z"\nw'}}, names=names)
    out = tmp_path / "run"
    memory = simulate(path, out_dir=out, record=[f"{names[0]}.*", "dst.*"])
    saved = read_results(out)
    assert saved.dtype == memory.dtype
    for name in memory.dtype.names:
        assert list(saved[name]) == list(memory[name]), name
    header = (out / "results.csv").read_text().splitlines()[0]
    assert header.startswith('time,"src,""1"".r_out"')  # RFC 4180: quoted, quotes doubled
    info = json.loads((out / "run.json").read_text())
    kinds = dict(zip(info["columns"], info["column_types"], strict=True))
    assert kinds['src,"1".count'] == "Integer" and kinds["dst.flag"] == "Boolean" and kinds["dst.label"] == "String"


def test_the_command_line_records_integer_boolean_and_string_outputs(tmp_path, probe_fmu):
    path = chain(tmp_path / "c.ssd", probe_fmu, TYPED)
    out = tmp_path / "run"
    assert cli_main(["run", str(path), "--out", str(out), "--record", "dst.*", "--no-progress"]) == 0
    r = read_results(out)
    assert {"dst.i_out", "dst.b_out", "dst.s_out", "dst.count", "dst.label"} <= set(r.dtype.names)
    assert r["dst.label"][-1] == "step 10"


def test_parameters_are_set_after_setup_experiment_so_an_fmu_that_resets_them_there_keeps_them(tmp_path):
    fmu = build_probe_fmu(tmp_path, "ResettingProbe", resets_parameters_in_setup=True)
    write_ssd(tmp_path / "s.ssd", "s", {"p": str(fmu)}, [], {"p": {"p": 3.0, "i_start": 9}}, stop_time=0.2,
              step_size=0.1)  # fmt: skip
    r = simulate(tmp_path / "s.ssd", record=["p.p_out", "p.i_param_out"])
    assert list(r["p.p_out"]) == [3.0] * 3 and list(r["p.i_param_out"]) == [9] * 3  # set before setup: 1.0, 7


def test_a_value_the_fmu_ignored_is_an_error_naming_it(tmp_path):
    fmu = build_probe_fmu(tmp_path, "DeafProbe", ignores_set_of_p=True)
    write_ssd(tmp_path / "s.ssd", "s", {"p": str(fmu)}, [], {"p": {"p": 3.0}}, stop_time=0.2, step_size=0.1)
    with pytest.raises(ParameterError) as info:
        simulate(tmp_path / "s.ssd")
    e = info.value
    assert (e.component, e.variable) == ("p", "p") and "set to 3.0 but the FMU holds 1.0" in e.message


def stopping(tmp_path, probe_fmu, step, stop, second=False):
    components = {"probe": str(probe_fmu), **({"other": str(probe_fmu)} if second else {})}
    write_ssd(tmp_path / "stop.ssd", "stop", components, [], {"probe": {"terminate_at": 9.0}}, stop_time=stop,
              step_size=step)  # fmt: skip
    return tmp_path / "stop.ssd"


def test_an_fmu_that_asks_to_stop_ends_the_run_cleanly_at_its_last_successful_time_as_fmpy_does(tmp_path, probe_fmu):
    out = tmp_path / "run"
    path = stopping(tmp_path, probe_fmu, 0.2, 10.0, second=True)
    assert cli_main(["run", str(path), "--out", str(out), "--no-progress"]) == 0
    info = json.loads((out / "run.json").read_text())
    assert info["status"] == "terminated" and info["error"] is None
    assert info["terminated"]["component"] == "probe" and info["terminated"]["last_successful_time"] == 9.0
    r = read_results(out)
    assert len(r) == 46 and r["time"][-1] == 9.0  # 0, 0.2, ... 9.0: fmpy's simulate_fmu on Stair gives the same
    assert r["probe.count"][-1] == 45 and r["other.time_out"][-1] == pytest.approx(9.0)  # the other FMU stepped too
    assert info["steps"] == 45 and info["time_reached"] == 9.0


def test_a_stop_inside_a_step_keeps_the_rows_up_to_the_last_point_every_fmu_completed(tmp_path, probe_fmu):
    run = run_system(stopping(tmp_path, probe_fmu, 0.7, 9.8))
    assert run.status == "terminated" and run.error is None
    assert run.results["time"][-1] == pytest.approx(8.4) and run.info["terminated"]["last_successful_time"] == 9.0


def test_enumeration_parameters_take_item_names_as_ssp_writes_them(tmp_path, probe_fmu):
    ssv = tmp_path / "mode.ssv"
    ssv.write_text(
        textwrap.dedent("""\
        <?xml version="1.0" encoding="UTF-8"?>
        <ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0"
            name="m">
          <ssv:Parameters>
            <ssv:Parameter name="p.mode"><ssv:Enumeration value="Option 2"/></ssv:Parameter>
          </ssv:Parameters>
        </ssv:ParameterSet>
        """)
    )
    write_ssd(tmp_path / "s.ssd", "s", {"p": str(probe_fmu)}, [], stop_time=0.1, step_size=0.1)
    assert list(simulate(tmp_path / "s.ssd", parameter_sets=[ssv], record=["p.mode_out"])["p.mode_out"]) == [2, 2]
    on_line = simulate(tmp_path / "s.ssd", parameters={"p.mode": "Option 3"}, record=["p.mode_out"])
    assert list(on_line["p.mode_out"]) == [3, 3]
    ssv.write_text(ssv.read_text().replace("Option 2", "Option 9"))
    with pytest.raises(ParameterError) as info:
        simulate(tmp_path / "s.ssd", parameter_sets=[ssv])
    e = info.value
    assert e.file == str(ssv) and e.line == 5 and e.variable == "mode"
    assert "'Option 9' is not an item of Mode (Option 1 = 1, Option 2 = 2, Option 3 = 3)" in e.message


def test_fmu_log_messages_keep_their_printf_arguments(tmp_path, probe_fmu):
    write_ssd(tmp_path / "s.ssd", "s", {"p": str(probe_fmu)}, [], stop_time=0.1, step_size=0.1)
    simulate(tmp_path / "s.ssd", out_dir=tmp_path / "run")
    log = (tmp_path / "run" / "fmu.log").read_text()
    assert "instantiated p (26 variables)" in log and "%" not in log


@pytest.mark.parametrize("status", [-1, 7])
def test_a_status_outside_the_fmi_enumeration_is_an_error_not_ok(tmp_path, probe_fmu, status):
    write_ssd(tmp_path / "s.ssd", "s", {"p": str(probe_fmu)}, [], {"p": {"bad_status": status}}, stop_time=1.0,
              step_size=0.1)  # fmt: skip
    run = run_system(tmp_path / "s.ssd", settings=RunSettings())
    assert run.status == "failed" and isinstance(run.error, FmuCallError)
    assert run.error.component == "p" and run.error.time == 0.0 and run.error.function == "fmi2DoStep"
    assert f"returned {status}, which is not an FMI 2.0 status" in run.error.message


@pytest.mark.parametrize(("name", "value", "says"), [
    ("p.i_start", 4_294_967_297, "outside the 32-bit range"), ("p.i_start", -(2**31) - 1, "outside the 32-bit range"),
    ("p.p", 10**400, "too large for a 64-bit float"),
])  # fmt: skip
def test_values_that_do_not_fit_the_fmi_type_are_refused_not_wrapped(tmp_path, probe_fmu, name, value, says):
    write_ssd(tmp_path / "s.ssd", "s", {"p": str(probe_fmu)}, [], stop_time=0.1, step_size=0.1)
    with pytest.raises(ParameterError) as info:
        simulate(tmp_path / "s.ssd", parameters={name: value})
    assert says in info.value.message and info.value.variable == name.split(".")[1]
