"""FMUs as other tools export them (issue 22): archives with an entry packed twice, Modelica-style names
(``x[1]``, ``der(x)``) taken literally, the tolerance passed to the FMU. Every FMU here is built by the
suite (the probe FMU of tests/probe.py, rewritten by the test where an archive needs a slip)."""

from __future__ import annotations

import json
import textwrap
import zipfile

import pytest

from auv_cosim.cli import main as cli_main
from orchestrator.errors import FmuLoadError
from orchestrator.execution import RunSettings, run_system, simulate
from orchestrator.fmu import FmuArchive
from orchestrator.recording import select_columns, unmatched_text
from orchestrator.results import read_results
from orchestrator.ssp import write_ssd
from orchestrator.sweeps.spec import StudyError, load_study


def repacked(source, dest, extra: dict[str, bytes]):
    """``source`` copied entry by entry into ``dest``, then ``extra`` appended: a name already there is packed
    a second time (the Reference FMUs' CMake does this with a manifest)."""
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            zout.writestr(info, zin.read(info))
        with pytest.warns(UserWarning, match="Duplicate name"):  # zipfile says so, and writes it anyway
            for name, data in extra.items():
                zout.writestr(name, data)
    return dest


def test_an_entry_packed_twice_with_the_same_bytes_loads_with_a_warning_in_run_json(tmp_path, probe_fmu):
    with zipfile.ZipFile(probe_fmu) as zf:
        md = zf.read("modelDescription.xml")
    fmu = repacked(probe_fmu, tmp_path / "Probe.fmu", {"modelDescription.xml": md})
    archive = FmuArchive(fmu, cache=False)
    try:
        assert archive.md.modelName and len(archive.warnings) == 1
        assert "'modelDescription.xml' appears twice with the same bytes" in archive.warnings[0]
    finally:
        archive.close()
    write_ssd(tmp_path / "s.ssd", "s", {"p": str(fmu)}, [], stop_time=0.2, step_size=0.1)
    out = tmp_path / "run"
    run = run_system(tmp_path / "s.ssd", out_dir=out)
    assert run.error is None and list(run.results["p.count"]) == [0, 1, 2]
    warnings = json.loads((out / "run.json").read_text())["warnings"]
    assert any("Probe.fmu: archive entry 'modelDescription.xml' appears twice with the same bytes" in w
               for w in warnings)  # fmt: skip


def test_an_entry_packed_twice_with_different_bytes_is_refused_naming_it(tmp_path, probe_fmu):
    with zipfile.ZipFile(probe_fmu) as zf:
        md = zf.read("modelDescription.xml")
    fmu = repacked(probe_fmu, tmp_path / "Probe.fmu", {"modelDescription.xml": md.replace(b"Probe", b"Probf", 1)})
    with pytest.raises(FmuLoadError) as info:
        FmuArchive(fmu, cache=False)
    assert "'modelDescription.xml' appears twice with different contents" in info.value.message
    assert info.value.file == str(fmu)


def test_an_ssp_archive_with_an_entry_packed_twice_runs_and_says_so(tmp_path, probe_fmu, capsys):
    write_ssd(tmp_path / "SystemStructure.ssd", "s", {"p": "resources/Probe.fmu"}, [], stop_time=0.1, step_size=0.1)
    ssd = (tmp_path / "SystemStructure.ssd").read_bytes()
    ssp = tmp_path / "s.ssp"
    with zipfile.ZipFile(ssp, "w") as zf:
        zf.writestr("SystemStructure.ssd", ssd)
        zf.write(probe_fmu, "resources/Probe.fmu")
        with pytest.warns(UserWarning):
            zf.writestr("SystemStructure.ssd", ssd)
    assert cli_main(["run", str(ssp), "--out", str(tmp_path / "run"), "--no-progress"]) == 0
    assert "'SystemStructure.ssd' appears twice with the same bytes" in capsys.readouterr().err
    with zipfile.ZipFile(ssp, "a") as zf, pytest.warns(UserWarning):
        zf.writestr("SystemStructure.ssd", ssd + b"\n")
    assert cli_main(["run", str(ssp), "--out", str(tmp_path / "run2"), "--no-progress"]) != 0
    assert "appears twice with different contents" in capsys.readouterr().err


# The probe's variables renamed as Modelica names them (the C code knows value references, not names).
MODELICA_NAMES = {"r_out": "x[1]", "time_out": "der(x)", "count": "x1", "p": "a.b[2,3]", "p_out": "y"}


@pytest.fixture
def modelica_fmu(tmp_path, probe_fmu):
    with zipfile.ZipFile(probe_fmu) as zf:
        md = zf.read("modelDescription.xml").decode()
    for old, new in MODELICA_NAMES.items():
        assert f'name="{old}"' in md
        md = md.replace(f'name="{old}"', f'name="{new}"')
    dest = tmp_path / "Modelica.fmu"
    with zipfile.ZipFile(probe_fmu) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            zout.writestr(info, md if info.filename == "modelDescription.xml" else zin.read(info))
    return dest


def test_a_bracketed_name_is_recorded_literally_not_as_a_pattern_picking_another_variable(tmp_path, modelica_fmu):
    # As a pattern, x[1] is "x1": the Integer output count renamed x1, a silently wrong column.
    write_ssd(tmp_path / "s.ssd", "s", {"m": str(modelica_fmu)}, [], {"m": {"a.b[2,3]": 2.5, "r_in": 0.75}},
              stop_time=0.2, step_size=0.1)  # fmt: skip
    run = run_system(tmp_path / "s.ssd", settings=RunSettings(record=("m.x[1]", "m.der(x)", "m.y", "m.a.b[2,3]")))
    assert run.error is None, run.error
    assert run.results.dtype.names == ("time", "m.a.b[2,3]", "m.x[1]", "m.der(x)", "m.y")  # declaration order
    assert list(run.results["m.x[1]"]) == [0.75] * 3 and list(run.results["m.y"]) == [2.5] * 3
    assert run.results["m.der(x)"] == pytest.approx([0.0, 0.1, 0.2])  # the FMU's time
    # a pattern that names no variable exactly is still a pattern: x[1] would be "x1" only without x[1]
    chosen, unmatched = select_columns({"m": FmuArchive(modelica_fmu, cache=False).scalars}, ["m.x[!1]", "m.x?"])
    assert {v.name for _, v in chosen} == {"x1"} and unmatched == ["m.x[!1]"]


def test_a_name_that_is_almost_a_bracketed_name_suggests_it(tmp_path, modelica_fmu):
    archive = FmuArchive(modelica_fmu, cache=False)
    try:
        variables = {"m": archive.scalars}
        chosen, unmatched = select_columns(variables, ["m.a.b[2, 3]", "m.der(x"])
        assert chosen == [] and unmatched == ["m.a.b[2, 3]", "m.der(x"]
        text = unmatched_text(variables, unmatched)
        assert "m.a.b[2, 3] (did you mean 'm.a.b[2,3]'" in text and "m.der(x (did you mean 'm.der(x)'" in text
    finally:
        archive.close()


def test_set_and_record_take_modelica_names_on_the_command_line_of_one_fmu(tmp_path, modelica_fmu):
    out = tmp_path / "run"
    assert cli_main(["run", str(modelica_fmu), "--out", str(out), "--no-progress", "--stop-time", "0.2",
                     "--step", "0.1", "--set", "a.b[2,3]=4.5", "--set", "r_in=1.25", "--record", "Modelica.x[1]",
                     "--record", "Modelica.y"]) == 0  # fmt: skip
    r = read_results(out)
    assert list(r["Modelica.x[1]"]) == [1.25] * 3 and list(r["Modelica.y"]) == [4.5] * 3
    assert cli_main(["run", str(modelica_fmu), "--out", str(tmp_path / "bad"), "--no-progress",
                     "--set", "a.b[2, 3]=1"]) != 0  # fmt: skip


def test_an_ssv_sets_a_bracketed_name(tmp_path, modelica_fmu):
    ssv = tmp_path / "m.ssv"
    ssv.write_text(
        textwrap.dedent("""\
        <?xml version="1.0" encoding="UTF-8"?>
        <ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0"
            name="m">
          <ssv:Parameters>
            <ssv:Parameter name="m.a.b[2,3]"><ssv:Real value="-3.5"/></ssv:Parameter>
          </ssv:Parameters>
        </ssv:ParameterSet>
        """)
    )
    write_ssd(tmp_path / "s.ssd", "s", {"m": str(modelica_fmu)}, [], stop_time=0.1, step_size=0.1)
    assert list(simulate(tmp_path / "s.ssd", parameter_sets=[ssv], record=["m.y"])["m.y"]) == [-3.5, -3.5]


def test_a_study_varies_a_bracketed_parameter_by_its_exact_name(tmp_path, modelica_fmu):
    write_ssd(tmp_path / "s.ssd", "s", {"m": str(modelica_fmu)}, [], stop_time=0.1, step_size=0.1)
    path = tmp_path / "study.toml"
    path.write_text(
        textwrap.dedent(f"""
        [study]
        system = "{tmp_path / "s.ssd"}"
        stop_time = 0.1
        [grid]
        "m.a.b[2,3]" = [1.0, 2.0]
        """)
    )
    study = load_study(path)
    assert study.n_samples == 2
    assert [s.inputs["m.a.b[2,3]"] for s in study.iter_samples()] == [1.0, 2.0]
    path.write_text(path.read_text().replace('"m.a.b[2,3]"', '"m.a.b[2, 3]"'))
    with pytest.raises(StudyError, match=r"has no variable 'a.b\[2, 3\]' \(did you mean 'a.b\[2,3\]'"):
        load_study(path)


# ------------------------------------------------------------------------------------------ tolerance
def with_default_tolerance(source, dest, tolerance: str):
    """``source`` with ``tolerance`` in its DefaultExperiment (added if the model description has none)."""
    with zipfile.ZipFile(source) as zf:
        md = zf.read("modelDescription.xml").decode()
    if "<DefaultExperiment" in md:
        md = md.replace("<DefaultExperiment ", f'<DefaultExperiment tolerance="{tolerance}" ', 1)
    else:
        md = md.replace("<ModelVariables>", f'<DefaultExperiment tolerance="{tolerance}"/>\n<ModelVariables>', 1)
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            zout.writestr(info, md if info.filename == "modelDescription.xml" else zin.read(info))
    return dest


def said_tolerance(out, function):
    """(toleranceDefined, tolerance) as the FMU logged them when its ``function`` was called."""
    line = next(x for x in (out / "fmu.log").read_text().splitlines() if f"{function}(toleranceDefined" in x)
    defined, tolerance = line.split("toleranceDefined = ")[1].split(", tolerance = ")
    return int(defined), float(tolerance.rstrip(")"))


def test_the_tolerance_reaches_fmi2_setup_experiment_and_run_json_as_fmpy_passes_it(tmp_path, probe_fmu):
    runs = {}
    for name, fmu, extra in [("none", probe_fmu, []), ("given", probe_fmu, ["--tolerance", "1e-6"]),
                             ("default", with_default_tolerance(probe_fmu, tmp_path / "Probe.fmu", "2.5e-7"), []),
                             ("over", tmp_path / "Probe.fmu", ["--tolerance", "0.001"])]:  # fmt: skip
        out = tmp_path / name
        assert cli_main(["run", str(fmu), "--out", str(out), "--no-progress", "--stop-time", "0.1", *extra]) == 0
        runs[name] = said_tolerance(out, "fmi2SetupExperiment"), json.loads((out / "run.json").read_text())
    assert runs["none"][0][0] == 0 and runs["none"][1]["tolerance"] == {"Probe": None}
    assert runs["given"][0] == (1, 1e-6) and runs["given"][1]["tolerance"] == {"Probe": 1e-6}
    assert runs["default"][0] == (1, 2.5e-7) and runs["default"][1]["tolerance"] == {"Probe": 2.5e-7}
    assert runs["over"][0] == (1, 0.001)  # the command line's over the FMU's own


def test_the_tolerance_reaches_fmi3_enter_initialization_mode(tmp_path):
    from fmi3_block import build_fmi3_block

    fmu = build_fmi3_block(tmp_path)
    write_ssd(tmp_path / "s.ssd", "s", {"b": str(fmu)}, [], stop_time=0.1, step_size=0.1)
    simulate(tmp_path / "s.ssd", out_dir=tmp_path / "none")
    assert said_tolerance(tmp_path / "none", "fmi3EnterInitializationMode")[0] == 0
    simulate(tmp_path / "s.ssd", out_dir=tmp_path / "given", tolerance=1e-5)
    assert said_tolerance(tmp_path / "given", "fmi3EnterInitializationMode") == (1, 1e-5)
    assert json.loads((tmp_path / "given" / "run.json").read_text())["tolerance"] == {"b": 1e-5}


@pytest.mark.parametrize("bad", ["0", "-1e-6", "inf", "nan", "tight"])
def test_a_tolerance_that_is_not_a_positive_number_is_refused(tmp_path, probe_fmu, bad, capsys):
    with pytest.raises(SystemExit):
        cli_main(["run", str(probe_fmu), "--out", str(tmp_path / "r"), f"--tolerance={bad}"])
    assert f"{bad!r} is not a finite number above 0" in capsys.readouterr().err
    in_xml = {"inf": "INF", "nan": "NaN", "tight": "INF"}.get(bad, bad)  # the schema's xs:double spellings
    fmu = with_default_tolerance(probe_fmu, tmp_path / "Probe.fmu", in_xml)
    assert cli_main(["run", str(fmu), "--out", str(tmp_path / "r"), "--no-progress"]) != 0
    assert f"DefaultExperiment tolerance {in_xml!r} is not a positive number" in capsys.readouterr().err


def test_the_testing_helper_passes_the_same_tolerance_as_the_command_line(tmp_path, probe_fmu):
    from orchestrator.testing import FmuUnderTest

    fmu = with_default_tolerance(probe_fmu, tmp_path / "Probe.fmu", "3e-8")
    for tolerance, said in [(None, (1, 3e-8)), (1e-4, (1, 1e-4))]:
        with FmuUnderTest(fmu, tolerance=tolerance) as f:
            f.step(0.1)
            texts = [text for _, _, text in f.messages if "fmi2SetupExperiment(" in text]
        assert len(texts) == 1 and f"toleranceDefined = {said[0]}," in texts[0]
        assert float(texts[0].split("tolerance = ")[1].rstrip(")")) == said[1]


# ------------------------------------------------------------------------------ lenient model descriptions
def rewritten(source, dest, *edits: tuple[str, str]):
    """``source`` with its modelDescription.xml edited: each (old, new) replaced once, and there."""
    with zipfile.ZipFile(source) as zf:
        md = zf.read("modelDescription.xml").decode()
    for old, new in edits:
        assert old in md, old
        md = md.replace(old, new, 1)
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for info in zin.infolist():
            zout.writestr(info, md if info.filename == "modelDescription.xml" else zin.read(info))
    return dest


COUNT = '<ScalarVariable name="count" valueReference="5" causality="output" variability="discrete"'
TIME_OUT = '<ScalarVariable name="time_out" valueReference="5" causality="output" variability="continuous" ' \
           'initial="calculated">\n      <Real/>'  # fmt: skip
STAIR = (COUNT, COUNT.replace('"discrete"', '"continuous"'))  # an Integer declared continuous (Test-FMUs Stair)
RESOURCE = (TIME_OUT, TIME_OUT.replace("<Real/>", '<Real start="0.5"/>'))  # calculated with a start (Resource)


@pytest.mark.parametrize("slip, says", [
    (STAIR, "variable 'count' (line {line}) has an Integer declared variability=\"continuous\""),
    (RESOURCE, "variable 'time_out' (line {line}) has initial=\"calculated\" with a start value"),
])  # fmt: skip
def test_a_model_description_slip_is_refused_with_a_hint_and_run_with_a_warning_when_lenient(
    tmp_path, probe_fmu, slip, says, capsys
):
    fmu = rewritten(probe_fmu, tmp_path / "Probe.fmu", slip)
    md = zipfile.ZipFile(fmu).read("modelDescription.xml").decode()
    line = md[: md.index(slip[1])].count("\n") + 1
    says = says.format(line=line)
    out = tmp_path / "strict"
    assert cli_main(["run", str(fmu), "--out", str(out), "--no-progress", "--stop-time", "0.2"]) != 0
    err = capsys.readouterr().err
    assert "invalid modelDescription.xml" in err and "--lenient (lenient=True) accepts it with a warning" in err
    out = tmp_path / "lenient"
    assert (
        cli_main(
            ["run", str(fmu), "--out", str(out), "--no-progress", "--stop-time", "0.2", "--step", "0.1", "--lenient"]
        )
        == 0
    )
    warnings = json.loads((out / "run.json").read_text())["warnings"]
    assert any(f"Probe.fmu: {says}" in w and "accepted by --lenient" in w for w in warnings), warnings
    assert list(read_results(out)["Probe.count"]) == [0, 1, 2]  # it runs as the strict reading of the same FMU
    write_ssd(tmp_path / "s.ssd", "s", {"p": str(fmu)}, [], stop_time=0.2, step_size=0.1)
    with pytest.raises(FmuLoadError, match="invalid modelDescription.xml"):
        simulate(tmp_path / "s.ssd")
    assert list(simulate(tmp_path / "s.ssd", lenient=True, record=["p.count"])["p.count"]) == [0, 1, 2]


@pytest.mark.parametrize("fault, says", [
    (('name="flag"', 'name="count"'), 'The variable name "count" (line'),  # a duplicated name
    (('name="label" valueReference="3"', 'name="label"'), "valueReference"),  # a missing value reference
    (('<Boolean/>', '<Float64/>'), "Float64"),  # an unknown type
])  # fmt: skip
def test_lenient_still_refuses_what_would_make_a_run_ambiguous(tmp_path, probe_fmu, fault, says):
    for edits in ([fault], [fault, STAIR]):  # alone, and beside a slip lenient would accept
        fmu = rewritten(probe_fmu, tmp_path / "Probe.fmu", *edits)
        with pytest.raises(FmuLoadError) as info:
            FmuArchive(fmu, cache=False, lenient=True)
        assert "invalid modelDescription.xml" in info.value.message and says in info.value.message
        assert "--lenient" not in info.value.message


def test_one_element_of_an_fmi3_array_is_recorded_by_its_bracketed_name(tmp_path):
    from fmi3_types import build_fmi3_types

    fmu = build_fmi3_types(tmp_path)
    out = tmp_path / "run"
    name = fmu.stem
    assert (
        cli_main(
            [
                "run",
                str(fmu),
                "--out",
                str(out),
                "--no-progress",
                "--stop-time",
                "0.2",
                "--step",
                "0.1",
                "--set",
                "v_in[2]=10",
                "--record",
                f"{name}.v_out[2]",
                "--record",
                f"{name}.m_out[2,3]",
            ]
        )
        == 0
    )
    r = read_results(out)
    assert r.dtype.names == ("time", f"{name}.v_out[2]", f"{name}.m_out[2,3]")  # one element each, not a pattern
    assert list(r[f"{name}.v_out[2]"]) == [20.0] * 3 and list(r[f"{name}.m_out[2,3]"]) == [7.0] * 3


def test_a_study_finds_an_fmi3_array_element_by_its_bracketed_name(tmp_path):
    from fmi3_types import build_fmi3_types

    fmu = build_fmi3_types(tmp_path)
    write_ssd(tmp_path / "s.ssd", "s", {"a": str(fmu)}, [], stop_time=0.1, step_size=0.1)
    path = tmp_path / "study.toml"
    path.write_text(f'[study]\nsystem = "{tmp_path / "s.ssd"}"\nstop_time = 0.1\n[grid]\n"a.v_in[2]" = [1.0, 2.0]\n')
    with pytest.raises(StudyError, match=r"a.v_in\[2\] is not a settable parameter \(causality input"):
        load_study(path)  # found (an input, which a study does not vary), not "has no variable"
