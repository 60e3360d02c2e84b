"""The command line as a user meets it: --help on every subcommand (a help text with its default for every
option, a description and examples), --version, -q/-v, -o, one FMU run on its own, and `systems`."""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from auv_cosim.cli import main, make_parser
from orchestrator import __version__
from orchestrator.execution import simulate
from orchestrator.results import read_results, read_run_info
from orchestrator.ssp import write_ssd

ROOT = Path(__file__).resolve().parent.parent
NO_DEFAULT_NEEDED = (argparse._HelpAction, argparse._VersionAction)


def subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = make_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def shown_default(action: argparse.Action) -> str | None:
    """The default as a help text would state it, for defaults that are plain values."""
    value = action.default
    if value is None or isinstance(value, bool) or (action.nargs == 0 and value == 0):
        return None
    if isinstance(value, list):
        return " ".join(map(str, value))
    if isinstance(value, float):
        return f"{value:g}"
    text = str(value)
    return Path(text).name if Path(text).is_absolute() else text  # a project folder, stated by its name


@pytest.mark.parametrize("name", list(subcommands()))
def test_every_option_of_every_subcommand_has_a_help_text_with_its_default(name):
    parser = subcommands()[name]
    formatter = parser._get_formatter()
    for action in parser._actions:
        if isinstance(action, NO_DEFAULT_NEEDED) or action.help == argparse.SUPPRESS:
            continue  # a hidden option (--debug after the subcommand; the top-level one says it all)
        label = "/".join(action.option_strings) or action.dest
        assert action.help, f"{name} {label} has no help text"
        text = formatter._expand_help(action)
        if action.option_strings:  # an option; a positional argument says what it is (its default if any)
            assert "default" in text, f"{name} {label}: the help text does not state the default: {text!r}"
        default = shown_default(action)
        if default is not None:
            assert default in text, f"{name} {label}: the default {default!r} is not the one stated: {text!r}"


@pytest.mark.parametrize("name", list(subcommands()))
def test_every_subcommand_has_a_description_examples_and_the_common_options(name):
    parser = subcommands()[name]
    assert parser.description and len(parser.description) > 80
    assert "examples:" in parser.epilog and f"  auv-cosim {name}" in parser.epilog
    text = parser.format_help()
    assert "-q, --quiet" in text and "-v, --verbose" in text
    outs = [a for a in parser._actions if "--out" in a.option_strings]
    assert all("-o" in a.option_strings for a in outs)
    # Every example parses (an example that does not run is worse than none).
    for line in parser.epilog.split("examples:\n", 1)[1].splitlines():
        args = make_parser().parse_args(line.split()[1:])
        assert args.command == name


@pytest.mark.parametrize("flag", ["--version", "-V"])
def test_version(flag, capsys):
    with pytest.raises(SystemExit) as info:
        main([flag])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"auv-cosim {__version__} (fmpy ") and "Python 3." in out


def plant_alone(tmp_path: Path, plant: Path) -> Path:
    """A system file with the plant alone: every input open (the engine warns about each)."""
    path = tmp_path / "plant.ssd"
    write_ssd(path, "plant_alone", {"plant": str(plant)}, [], stop_time=0.1, step_size=0.01)
    return path


def test_quiet_and_verbose_set_what_reaches_stderr(tmp_path, fmu_paths, capfd):
    # capfd: the run simulates in a supervised child process that writes to the same stderr
    system = str(plant_alone(tmp_path, fmu_paths["AuvPlant"]))
    assert main(["run", system, "-o", str(tmp_path / "a"), "--no-build"]) == 0
    captured = capfd.readouterr()
    assert "auv-cosim run: warning: " in captured.err and "plant.tau_u is neither connected" in captured.err
    assert "completed: 10 steps" in captured.out and "info:" not in captured.err
    assert main(["run", system, "-o", str(tmp_path / "b"), "--no-build", "-q"]) == 0
    captured = capfd.readouterr()
    assert captured.out == "" and captured.err == ""
    assert main(["run", system, "-o", str(tmp_path / "c"), "--no-build", "-v"]) == 0
    assert "auv-cosim run: info: " in capfd.readouterr().err


def test_other_libraries_stay_at_warnings_whatever_our_level(capsys):
    import logging

    from auv_cosim.cli import configure_logging

    try:
        configure_logging("sweep", verbose=2)
        logging.getLogger("distributed.scheduler").info("a Dask chatter line")
        logging.getLogger("distributed.nanny").warning("a Dask warning")
        logging.getLogger("orchestrator.fmu").debug("an FMU message")
        err = capsys.readouterr().err
        assert "Dask chatter" not in err and "auv-cosim sweep: warning: a Dask warning" in err
        assert "auv-cosim sweep: debug: an FMU message" in err
        configure_logging("sweep", quiet=True)
        logging.getLogger("orchestrator").warning("an engine warning")
        logging.getLogger("distributed").warning("a Dask warning")
        assert capsys.readouterr().err == ""
    finally:
        configure_logging("test")


def test_one_fmu_runs_on_its_own_with_the_outputs_of_a_system_run(tmp_path, fmu_paths, capsys):
    plant = fmu_paths["AuvPlant"]
    out = tmp_path / "alone"
    assert main(["run", str(plant), "--set", "tau_u=50", "--set", "AuvPlant.tau_r=2", "--stop-time", "2",
                 "-o", str(out), "-q"]) == 0  # fmt: skip
    assert {p.name for p in out.iterdir()} == {"results.csv", "run.json", "fmu.log"}
    info = read_run_info(out)
    assert info["status"] == "completed" and info["steps"] == 200 and info["warnings"] == []
    # Every input is held at its start value unless --set gives it one; run.json says which value.
    held = info["parameters"]["AuvPlant"]
    assert held["tau_u"] == 50.0 and held["tau_r"] == 2.0 and held["tau_v"] == 0.0 and held["tau_d_u"] == 0.0
    # The same FMU in a system file with the same inputs gives the same results, bit for bit.
    system = tmp_path / "same.ssd"
    write_ssd(system, "same", {"AuvPlant": str(plant)}, [], {"AuvPlant": {"tau_u": 50.0, "tau_r": 2.0}},
              stop_time=2.0, step_size=0.01)  # fmt: skip
    twin = simulate(system)
    alone = read_results(out)
    assert alone.dtype.names == twin.dtype.names and "AuvPlant.x" in alone.dtype.names
    for name in alone.dtype.names:
        np.testing.assert_array_equal(alone[name], twin[name])
    assert alone["AuvPlant.u"][-1] > 0.1  # the surge force did push the vehicle


def test_one_fmu_takes_its_default_experiment_and_the_python_api_runs_it_too(tmp_path, fmu_paths):
    import zipfile

    from hostile import rewrite

    assert main(["build", "-q"]) == 0  # the C disturbance too
    source = ROOT / "build" / "fmus" / "DisturbanceC.fmu"

    md = zipfile.ZipFile(source).read("modelDescription.xml").decode()
    tag = "<ModelVariables>"
    md = md.replace(tag, '<DefaultExperiment startTime="0.5" stopTime="1.5" stepSize="0.25"/>\n' + tag, 1)
    fmu = rewrite(source, tmp_path / "Dist.v2.fmu", replace={"modelDescription.xml": md.encode()})
    results = simulate(fmu)
    assert list(results["time"]) == [0.5, 0.75, 1.0, 1.25, 1.5]
    assert "Dist_v2.tau_d_u" in results.dtype.names  # the component is named after the file
    # tau_d_u = A sin(omega t + phase) + bias with the paper's defaults: not zero, and varying in time.
    assert np.ptp(results["Dist_v2.tau_d_u"]) > 0


def test_systems_writes_runnable_files_into_results_and_refresh_is_the_only_way_to_the_committed_ones(
    tmp_path, monkeypatch, fmu_paths, capsys
):
    monkeypatch.chdir(tmp_path)
    assert main(["systems", "-q"]) == 0
    written = sorted(p.relative_to(tmp_path).as_posix() for p in (tmp_path / "results" / "systems").rglob("*.ss?"))
    assert "results/systems/pid.ssd" in written and "results/systems/parameters/pid_paper.ssv" in written
    # Written outside the project, the systems name the project's FMUs by absolute path: they run from here.
    assert main(["run", "results/systems/pid.ssd", "--stop-time", "0.1", "-o", "r", "--no-build", "-q"]) == 0
    assert json.loads((tmp_path / "r" / "run.json").read_text())["status"] == "completed"
    assert main(["systems", "--refresh", "--dir", "x"]) == 1
    assert "--refresh rewrites the committed systems/" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_the_readme_lists_every_subcommand_with_its_options_as_help_does():
    readme = (ROOT / "README.md").read_text()
    section = readme.split("## The command line", 1)[1].split("\n## ", 1)[0]
    for name, parser in subcommands().items():
        assert re.search(rf"`auv-cosim {re.escape(name)}\b", section), f"README: no `auv-cosim {name}` in the table"
        bullet = re.search(rf"^- `{re.escape(name)}[ `].*?(?=^- |^$)", section, re.M | re.S)
        assert bullet, f"README: no options line for {name}"
        for action in parser._actions:
            if action.help == argparse.SUPPRESS:
                continue  # hidden (--debug after the subcommand: the README states the top-level one)
            for option in action.option_strings:
                if option.startswith("--") and option not in ("--help", "--quiet", "--verbose"):
                    assert re.search(rf"[`/ ]{re.escape(option)}\b", bullet.group(0)), f"README: {name} {option}"
    assert "--version" in section and "-q/--quiet" in section and "-v/--verbose" in section and "--debug" in section


def test_help_works_from_any_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as info:
        main(["run", "--help"])
    assert info.value.code == 0 and "examples:" in capsys.readouterr().out
    assert list(tmp_path.iterdir()) == []


def test_a_command_that_builds_nothing_imports_no_builder_or_engine(tmp_path):
    """The command line imports what a command needs inside it: `plot`'s error path loads neither pythonfmu
    (the builders) nor fmpy (the engine), which are a good part of a short command's start-up."""
    code = ("import sys\nfrom auv_cosim.cli import main\nassert main(['plot', sys.argv[1]]) == 1\n"
            "print(sorted(m for m in ('pythonfmu', 'fmus.build', 'fmpy') if m in sys.modules))")  # fmt: skip
    proc = subprocess.run([sys.executable, "-c", code, str(tmp_path / "none")], capture_output=True, text=True,
                          cwd=ROOT, timeout=60)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"
