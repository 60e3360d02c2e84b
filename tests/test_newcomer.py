"""What a newcomer met in issue 26: a mistyped option, validate's defaults, the Python API's errors on a fresh
clone (no FMUs built yet) and of a bad parameter, the help of compare's registries."""

from __future__ import annotations

import shutil

import pytest
from conftest import ROOT

from auv_cosim import cli
from orchestrator.errors import CosimError


def test_a_mistyped_option_gets_the_closest_option_of_its_command(capsys):
    with pytest.raises(SystemExit) as exit_:
        cli.main(["run", "systems/pid.ssd", "--stop-tme", "2"])
    assert exit_.value.code == 2
    assert "--stop-tme: did you mean --stop-time?" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli.main(["compare", "--scens", "1"])
    assert "did you mean --scenes?" in capsys.readouterr().err


def test_validate_without_arguments_checks_the_c_systems_too(monkeypatch):
    seen = []

    def validate_paths(paths, log=None):
        seen.extend(paths)
        return 0

    monkeypatch.setattr("orchestrator.validate.validate_paths", validate_paths)
    assert cli.main(["validate", "-q"]) == 0
    c_systems = sorted((ROOT / "systems" / "c").glob("*.ssd"))
    assert c_systems and set(c_systems) <= set(seen)
    assert set(sorted((ROOT / "systems").glob("*.ssd"))) <= set(seen)


def test_simulate_on_a_fresh_clone_says_how_to_build_the_fmus(tmp_path):
    from orchestrator.execution import simulate

    clone = tmp_path / "clone"
    shutil.copytree(ROOT / "systems", clone / "systems")
    (clone / "build" / "fmus").mkdir(parents=True)  # nothing built yet
    with pytest.raises(CosimError, match=r"FMU file not found \(build the project's FMUs first: `auv-cosim build`\)"):
        simulate(clone / "systems" / "pid.ssd", stop_time=0.1)


def test_an_api_error_names_the_parameters_argument_not_the_command_line():
    from orchestrator.execution import simulate

    with pytest.raises(CosimError) as error:
        simulate(ROOT / "systems" / "c" / "pid.ssd", stop_time=0.1, parameters={"controller.Kp_xx": 1.0})
    assert str(error.value).startswith("parameters, component 'controller', variable 'Kp_xx'")
    assert "<command line>" not in str(error.value)


def test_compare_help_lists_the_registered_controllers_and_scenes(capsys):
    with pytest.raises(SystemExit):
        cli.main(["compare", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "scenes.toml: 1 2 (default: all)" in text and "controllers.toml: dlismc pid dlpid (default: all)" in text
