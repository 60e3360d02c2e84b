"""What a user sees when a name is misspelt or an FMU refuses a value: the closest names, and the FMU's
own words instead of a host layer's wrapping."""

from __future__ import annotations

import json
import textwrap
from pathlib import Path

import pytest

from auv_cosim.cli import main
from orchestrator.errors import FmuCallError, did_you_mean
from orchestrator.execution import Execution
from orchestrator.observers import output_observers
from orchestrator.ssp import write_ssd
from orchestrator.sweeps import StudyError, load_study

ROOT = Path(__file__).resolve().parent.parent
SYSTEMS = ROOT / "systems"


def test_did_you_mean_names_the_closest_candidates_first_and_nothing_when_none_is_close():
    gains = ["Kp_x", "Kp_y", "Ki_x", "Kd_x", "alpha1_x"]
    assert did_you_mean("Kpx", gains).startswith(" (did you mean 'Kp_x'")
    assert did_you_mean("kp_x", gains).startswith(" (did you mean 'Kp_x'")  # case first
    assert did_you_mean("Kp_x", ["Kp_x", "Kp_y"]) == " (did you mean 'Kp_y'?)"  # never the name itself
    assert did_you_mean("zzz", gains) == ""
    assert did_you_mean("Kp_z", gains, n=2).count("'") == 4


def run_error(capsys, *args: str) -> str:
    code = main(["run", *args, "--stop-time", "0.1", "--no-build", "--no-progress", "-q"])
    assert code == 1
    return capsys.readouterr().err


@pytest.mark.parametrize(("option", "value", "says"), [
    ("--set", "controller.Kp_xx=1", "no variable 'Kp_xx' to set (did you mean 'Kp_x'"),
    ("--set", "controler.Kp_x=1", "(did you mean 'controller'?)"),
    ("--record", "plant.psy", "plant.psy (did you mean 'plant.psi'"),
    ("--record", "plnt.*", "plnt.* (did you mean 'plant'?)"),
])  # fmt: skip
def test_a_misspelt_name_on_the_command_line_suggests_the_closest(tmp_path, fmu_paths, capsys, option, value, says):
    assert says in run_error(capsys, str(SYSTEMS / "pid.ssd"), option, value, "-o", str(tmp_path / "o"))


def test_a_connection_to_a_misspelt_variable_or_component_suggests_the_name(tmp_path, fmu_paths, capsys):
    (tmp_path / "build").symlink_to(ROOT / "build", target_is_directory=True)
    systems = tmp_path / "systems"
    systems.mkdir()
    (systems / "parameters").symlink_to(SYSTEMS / "parameters", target_is_directory=True)
    text = (SYSTEMS / "pid.ssd").read_text()
    bad = systems / "bad_port.ssd"
    bad.write_text(text.replace('endConnector="tau_u"', 'endConnector="tau_uu"'))
    assert "no variable 'tau_uu' (did you mean 'tau_u'" in run_error(capsys, str(bad), "-o", str(tmp_path / "a"))
    bad = systems / "bad_component.ssd"
    bad.write_text(text.replace('startElement="reference"', 'startElement="referense"', 1))
    err = run_error(capsys, str(bad), "-o", str(tmp_path / "b"))
    assert "unknown component 'referense' (did you mean 'reference'?)" in err


def test_a_study_with_a_misspelt_parameter_key_or_metric_suggests_the_name(tmp_path, fmu_paths):
    def study(body: str) -> Path:
        path = tmp_path / "s.toml"
        path.write_text(
            textwrap.dedent(f"""
            [study]
            name = "t"
            analysis = "auv_cosim.metrics:TRACKING"
            system = "{SYSTEMS / "pid.ssd"}"
            stop_time = 0.1
            {body}
        """)
        )
        return path

    cases = [
        ('metrics = ["position.iae"]\n[grid]\n"controller.Kp_xx" = [1.0, 2.0]', "did you mean 'Kp_x'"),
        ('metrics = ["position.iae"]\nsample = 3', "did you mean 'samples'"),
        ('metrics = ["position.iea"]', "did you mean 'position.iae'"),
    ]
    for body, hint in cases:
        with pytest.raises(StudyError) as info:
            load_study(study(textwrap.indent(body, " " * 12).strip()))
        assert hint in str(info.value), str(info.value)


# ------------------------------------------------------------------------------- the FMU's own words
def test_an_fmu_error_is_shown_in_the_fmus_own_words_not_its_runtimes_wrapping(tmp_path, hostile):
    # Mode 11: the model logs "Hostile instance 'h': fmi2ExitInitializationMode: parameter mode = 11 must be
    # < 11", then its runtime logs a wrapper text of its own, and the call returns fmi2Error.
    write_ssd(tmp_path / "h.ssd", "h", {"h": str(hostile)}, [], {"h": {"mode": 11}}, stop_time=0.2, step_size=0.1)
    out = tmp_path / "out"
    with pytest.raises(FmuCallError) as info:
        Execution(tmp_path / "h.ssd", observers=output_observers(out)).run()
    error = info.value
    assert error.message == "parameter mode = 11 must be < 11"
    assert str(error) == "Hostile.fmu (component 'h', t = 0 s): parameter mode = 11 must be < 11"
    assert (error.function, error.status, error.file) == ("fmi2ExitInitializationMode", 3, str(hostile))
    record = json.loads((out / "run.json").read_text())["error"]
    assert record["function"] == "fmi2ExitInitializationMode" and record["message"] == error.message
    log = (out / "fmu.log").read_text()
    assert "runtime: exception in model code" in log  # nothing dropped: the wrapper text is in fmu.log


def test_an_fmu_that_says_nothing_still_names_the_function_and_status(tmp_path, hostile):
    # Mode 2 returns fmi2Fatal from doStep with "deliberate fmi2Fatal in doStep": its own words, kept;
    # a status outside the enumeration (the probe's bad_status) keeps the master's description.
    write_ssd(tmp_path / "h.ssd", "h", {"h": str(hostile)}, [], {"h": {"mode": 2, "trigger_time": 0.15}},
              stop_time=0.5, step_size=0.1)  # fmt: skip
    with pytest.raises(FmuCallError) as info:
        Execution(tmp_path / "h.ssd").run()
    assert info.value.message == "deliberate fmi2Fatal in doStep" and info.value.function == "fmi2DoStep"


def test_a_rejected_plant_parameter_reads_as_the_plants_own_sentence(tmp_path, fmu_paths, capsys):
    err = run_error(capsys, str(SYSTEMS / "pid.ssd"), "--set", "plant.m0=-1", "-o", str(tmp_path / "o"))
    wanted = "AuvPlant.fmu (component 'plant', t = 0 s): parameter m0 = -1.0 must be > 0"
    assert err.strip() == f"auv-cosim run: error: {wanted}; results in {tmp_path / 'o'}"  # what ran is on disk
