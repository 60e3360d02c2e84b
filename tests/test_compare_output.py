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
