"""compare into a folder that holds a previous compare's output: refused unless force, which removes what compare
wrote there and nothing else (issue 26: stale figures beside new metrics)."""

from __future__ import annotations

import pytest

from auv_cosim.cli import main
from auv_cosim.compare import compare
from orchestrator.outputs import OutputError


def test_compare_refuses_a_previous_compares_folder_and_force_replaces_only_its_files(tmp_path, capsys):
    out = tmp_path / "cmp"
    kwargs = dict(scenes=(1,), controllers=("pid",), stop_time=0.2, plots=False, log=None)
    compare(out, **kwargs)
    run_dir = out / "paper" / "scene1" / "pid"
    assert (run_dir / "results.csv").is_file()
    stale = out / "tuned" / "scene2" / "fig14_trajectory.png"  # a figure of an earlier, larger compare
    stale.parent.mkdir(parents=True)
    stale.write_bytes(b"old")
    mine = [out / "notes.txt", out / "paper" / "scene1" / "my_plot.png", run_dir / "my_analysis.csv"]
    for path in mine:
        path.write_text("the user's")
    with pytest.raises(OutputError, match="previous compare.*--force"):
        compare(out, **kwargs)
    assert stale.exists() and (out / "metrics.csv").exists()  # nothing removed by the refusal

    assert main(["compare", "-o", str(out), "--scenes", "1", "--controllers", "pid", "--stop-time", "0.2",
                 "--no-plots", "--no-build"]) == 1  # fmt: skip
    assert "previous compare" in capsys.readouterr().err

    compare(out, force=True, **kwargs)
    assert not stale.exists()
    assert all(path.read_text() == "the user's" for path in mine)
    assert (run_dir / "results.csv").is_file() and (out / "compare.json").is_file()


def test_compare_says_when_it_draws_each_figure_set_and_how_long_the_whole_command_took(tmp_path, capsys):
    lines = []
    compare(tmp_path / "cmp", scenes=(1, 2), controllers=("pid",), stop_time=0.2, jobs=2, log=lines.append)
    figures = [line for line in lines if line.startswith("figures [")]
    assert figures == ["figures [1/2]: paper gains, scene 1 (1 runs)", "figures [2/2]: paper gains, scene 2 (1 runs)"]
    assert lines[-1].startswith("2 runs in ") and " figures in " in lines[-1]

    assert main(["compare", "-o", str(tmp_path / "cli"), "--scenes", "1", "--controllers", "pid", "--stop-time",
                 "0.2", "--no-plots", "--no-build"]) == 0  # fmt: skip
    assert capsys.readouterr().out.splitlines()[-1].startswith("compare done in ")


def test_compare_json_writes_each_outcome_from_the_engines_run_result_with_the_keys_it_always_had(tmp_path):
    import json
    from dataclasses import asdict

    from auv_cosim.compare import Outcome, ended_without_running, make_tasks
    from orchestrator import RunResult

    out = tmp_path / "cmp"
    outcomes = compare(out, scenes=(1,), controllers=("pid",), stop_time=0.2, plots=False, log=None)
    (outcome,) = outcomes
    assert isinstance(outcome, Outcome) and isinstance(outcome.run, RunResult)
    assert outcome.run.results is None  # the recorded values stayed in the worker; the metrics came back
    assert outcome.run.info["status"] == "completed" and outcome.run.columns  # the run record came with it
    (entry,) = json.loads((out / "compare.json").read_text())["runs"]
    assert list(entry) == ["task", "status", "wall_time", "steps", "error", "metrics"]
    assert entry["task"] == asdict(outcome.task) and list(entry["task"]) == [
        "preset",
        "scene",
        "controller",
        "system",
        "parameter_sets",
        "out_dir",
        "stop_time",
        "step_size",
        "parameters",
    ]
    assert (entry["status"], entry["steps"], entry["error"]) == ("completed", 20, None)
    assert entry["wall_time"] == outcome.run.wall_time > 0
    assert json.dumps(entry) == json.dumps(outcome.as_dict(), default=str)  # every value as it was (NaN included)
    assert set(entry["metrics"]) >= {"position", "x", "tau_u"}

    # A task whose process crashed: its message, as it was, is the error.
    (task,) = make_tasks(tmp_path, scenes=(1,), controllers=("pid",))
    crashed = ended_without_running(task, "crashed", 1.5, 7, "the task's process ended with status -11")
    assert crashed.as_dict() == {"task": asdict(task), "status": "crashed", "wall_time": 1.5, "steps": 7,
                                 "error": "the task's process ended with status -11", "metrics": None}  # fmt: skip
