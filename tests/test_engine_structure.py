"""The engine's structure (issue 21, section 3): the settings are checked in one module before anything is
loaded, a system file is read without the FMU layer or the algorithms, and settings are named, never
positional."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from orchestrator.errors import CosimError, SystemFileError
from orchestrator.settings import RunSettings, plan_run
from orchestrator.ssp import read_ssd
from orchestrator.systems import read_system

ROOT = Path(__file__).resolve().parent.parent
SYSTEMS = ROOT / "systems"


def test_run_settings_are_keyword_only():
    with pytest.raises(TypeError):
        RunSettings(0.0, 1.0)  # a swapped start and stop would run silently wrong
    assert RunSettings(stop_time=1.0).stop_time == 1.0


def test_an_unknown_algorithm_in_a_system_file_is_refused_naming_its_line(tmp_path):
    text = (SYSTEMS / "pid.ssd").read_text()
    line = next(i for i, t in enumerate(text.splitlines(), 1) if 'algorithm="gauss-seidel"' in t)
    path = tmp_path / "pid.ssd"
    path.write_text(text.replace('algorithm="gauss-seidel"', 'algorithm="gauss-seidle"'))
    (tmp_path / "parameters").symlink_to(SYSTEMS / "parameters", target_is_directory=True)
    system = read_ssd(path)  # reading the file needs no algorithm registry
    assert system.experiment.algorithm == "gauss-seidle" and system.experiment.algorithm_line == line
    with pytest.raises(SystemFileError, match="algorithm 'gauss-seidle' is not one of gauss-seidel, jacobi") as exc:
        plan_run(system, RunSettings(stop_time=1.0, algorithm="jacobi"))  # an override does not hide the typo
    assert (exc.value.file, exc.value.line) == (str(path), line)
    with pytest.raises(CosimError, match="unknown algorithm 'newton'"):
        plan_run(read_ssd(SYSTEMS / "pid.ssd"), RunSettings(stop_time=1.0, algorithm="newton"))


def test_plan_run_merges_settings_over_the_system_file_and_counts_the_steps():
    system = read_ssd(SYSTEMS / "pid.ssd")
    plan = plan_run(system, RunSettings(stop_time=2.0))
    assert (plan.start_time, plan.stop_time, plan.step_size, plan.algorithm) == (0.0, 2.0, 0.01, "gauss-seidel")
    assert plan.n_steps == 200 and plan.decimation == {}
    assert plan_run(system, RunSettings(stop_time=2.0, component_steps={"controller": 0.05})).decimation == {
        "controller": 5
    }
    short = plan_run(system, RunSettings(stop_time=2.0, step_size=0.3))  # 6 steps of 0.3 s, then 0.2 s to 2 s
    assert short.n_steps == 7 and short.last_step == 2.0 - 6 * 0.3 and plan.last_step == 0.01
    with pytest.raises(CosimError, match="does not divide the interval"):  # a slower component needs whole steps
        plan_run(system, RunSettings(stop_time=2.0, step_size=0.3, component_steps={"controller": 0.6}))


def test_a_system_file_is_read_without_loading_the_fmu_layer_or_the_algorithms():
    code = (
        "import sys; from orchestrator.systems import read_system; "
        f"read_system({str(SYSTEMS / 'pid.ssd')!r}); "
        "print(sorted(m for m in sys.modules if m.startswith('orchestrator.')))"
    )
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert "orchestrator.ssp" in loaded
    for module in ("orchestrator.fmu", "orchestrator.algorithms", "orchestrator.wiring", "orchestrator.fmi2"):
        assert repr(module) not in loaded


def test_read_system_reads_one_fmu_as_a_system_of_one_component(fmu_paths):
    system = read_system(fmu_paths["AuvPlant"])
    assert list(system.components) == ["AuvPlant"] and system.connections == []


def test_every_way_of_running_returns_one_result_type_with_the_run_record(tmp_path, blocks):
    from systems_for_tests import loop_system

    from orchestrator.execution import Execution, run_system
    from orchestrator.observers import output_observers
    from orchestrator.results import read_results, read_run_info
    from orchestrator.run_record import RunResult

    path = loop_system(tmp_path / "loop.ssd", blocks, stop=1.0, step=0.1)
    ran = Execution(path, RunSettings(record=("integrator.x",)), observers=output_observers(tmp_path / "o")).run()
    kept = run_system(path, settings=RunSettings(record=("integrator.x",)))
    failed = run_system(path, settings=RunSettings(step_size=-0.3))
    assert all(type(r) is RunResult for r in (ran, kept, failed))
    assert (ran.status, ran.steps, ran.time, ran.columns) == ("completed", 10, 1.0, ["integrator.x"])
    assert ran.ok and kept.ok and not failed.ok and "must be a positive number" in str(failed.error)
    on_disk = read_results(tmp_path / "o")
    assert kept.columns == ran.columns and list(kept.results["integrator.x"]) == list(on_disk["integrator.x"])
    record = read_run_info(tmp_path / "o")
    assert record["status"] == ran.info["status"] == "completed" and record["steps_planned"] == 10
    assert record["columns"] == ["integrator.x"] and set(record["fmus"]) == {"integrator", "gain1"}


def signal_installers(path: Path) -> list[int]:
    """The lines of ``path`` that install a signal handler (``signal.signal(...)``)."""
    import ast

    tree = ast.parse(path.read_text(), filename=str(path))
    return [
        node.lineno
        for node in ast.walk(tree)
        if isinstance(node, ast.Call) and ast.unparse(node.func) == "signal.signal"
    ]


def test_signal_handlers_are_installed_in_one_module():
    found = {
        str(path.relative_to(ROOT)): lines
        for package in ("orchestrator", "auv_cosim", "auv_core", "fmus")
        for path in sorted((ROOT / package).rglob("*.py"))
        if (lines := signal_installers(path))
    }
    # csv_writer.py is a standalone script (python -I -S) that imports nothing of the package
    assert sorted(found) == ["orchestrator/csv_writer.py", "orchestrator/signals.py"], found


def test_handlers_are_restored_and_a_stop_request_leaves_an_ignored_signal_ignored():
    import signal

    from orchestrator.signals import Handlers, StopRequest

    before = signal.getsignal(signal.SIGTERM)
    calls = []
    with Handlers({signal.SIGTERM: lambda n, f: calls.append(n)}):
        signal.raise_signal(signal.SIGTERM)
    assert calls == [signal.SIGTERM] and signal.getsignal(signal.SIGTERM) is before
    custom = signal.signal(signal.SIGUSR1, lambda n, f: calls.append("mine"))
    try:
        with Handlers({signal.SIGUSR1: lambda n, f: calls.append("theirs")}, over_custom=False):
            signal.raise_signal(signal.SIGUSR1)
        assert calls[-1] == "mine"
        signal.signal(signal.SIGUSR1, signal.SIG_IGN)
        with StopRequest() as stop:  # SIGINT and SIGTERM noted, not raised
            signal.raise_signal(signal.SIGTERM)
            assert stop.signum == signal.SIGTERM and stop.name == "SIGTERM"
            with pytest.raises(KeyboardInterrupt):
                signal.raise_signal(signal.SIGINT)  # the second one raises at once
        assert signal.getsignal(signal.SIGTERM) is before
        previous_int = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            with StopRequest() as stop:
                assert signal.getsignal(signal.SIGINT) is signal.SIG_IGN  # a worker told to ignore it keeps ignoring
        finally:
            signal.signal(signal.SIGINT, previous_int)
    finally:
        signal.signal(signal.SIGUSR1, custom)
