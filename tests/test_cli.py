"""The command line end to end on the paper's systems, and the compare matrix on a short horizon."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from auv_cosim.cli import main
from auv_cosim.compare import compare
from orchestrator.results import read_results, read_run_info

ROOT = Path(__file__).resolve().parent.parent
SYSTEMS = ROOT / "systems"


@pytest.mark.parametrize("controller", ["dlismc", "pid", "dlpid"])
def test_cli_runs_scene_1_with_each_controller(tmp_path, fmu_paths, controller, capsys):
    out = tmp_path / controller
    code = main(["run", str(SYSTEMS / f"{controller}.ssd"), "--stop-time", "2", "--step", "0.01",
                 "--out", str(out), "--no-progress", "--no-build"])  # fmt: skip
    assert code == 0
    assert "completed: 200 steps" in capsys.readouterr().out
    results = read_results(out)
    assert len(results) == 201 and results["time"][-1] == 2.0
    info = read_run_info(out)
    assert info["status"] == "completed" and info["parameters"]["reference"]["scene"] == 1
    assert set(info["fmus"]) == {"plant", "disturbance", "reference", "controller"}
    # The controller's thrust reaches the plant one-for-one (Gauss-Seidel: no delay): the plant reports
    # as applied over [t_n, t_n+1) what the controller commanded at t_n.
    np.testing.assert_array_equal(results["plant.tau_applied_u"][1:], results["controller.tau_u"][:-1])
    assert np.all(np.abs(results["controller.tau_u"]) <= 200.0)


def test_cli_run_takes_parameter_sets_and_single_values(tmp_path, fmu_paths):
    out = tmp_path / "run"
    parameters = SYSTEMS / "parameters"
    code = main(["run", str(SYSTEMS / "dlismc.ssd"), "--stop-time", "1", "--out", str(out), "--no-progress",
                 "--no-build", "-p", str(parameters / "scene2.ssv"), "-p", str(parameters / "dlismc_tuned.ssv"),
                 "--set", "controller.alpha1_x=2.5", "--record", "plant.*",
                 "--record", "controller.tau_u"])  # fmt: skip
    assert code == 0
    info = read_run_info(out)
    assert info["parameters"]["reference"]["scene"] == 2
    assert info["parameters"]["controller"]["alpha1_x"] == 2.5
    assert info["parameters"]["controller"]["alpha1_y"] == 1.0  # from the tuned preset
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "time" and "controller.tau_u" in header and "reference.x_d" not in header
    assert all(h.startswith("plant.") for h in header[1:-1])


def copy_of_systems(tmp_path: Path) -> Path:
    """A writable copy of systems/ whose relative FMU paths still reach build/fmus."""
    import shutil

    shutil.copytree(SYSTEMS, tmp_path / "systems")
    (tmp_path / "build").symlink_to(ROOT / "build", target_is_directory=True)
    return tmp_path / "systems"


def test_cli_reports_a_bad_system_with_file_and_exit_code(tmp_path, fmu_paths, capsys):
    bad = copy_of_systems(tmp_path) / "bad.ssd"
    bad.write_text((SYSTEMS / "pid.ssd").read_text().replace('endConnector="tau_u"', 'endConnector="tau_uu"'))
    assert main(["run", str(bad), "--stop-time", "1", "--out", str(tmp_path / "o"), "--no-build", "--no-progress"]) == 1
    err = capsys.readouterr().err
    assert str(bad) in err and "tau_uu" in err and "component 'plant'" in err
    assert json.loads((tmp_path / "o" / "run.json").read_text())["status"] == "failed"


def test_a_missing_parameter_set_is_named_with_the_system_file_that_binds_it(tmp_path, capsys):
    systems = copy_of_systems(tmp_path)
    (systems / "parameters" / "scene1.ssv").unlink()
    assert main(["run", str(systems / "pid.ssd"), "--stop-time", "1", "--no-build", "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err
    assert f"{systems / 'pid.ssd'}:" in err and "'parameters/scene1.ssv'" in err and "not found" in err


def test_compare_runs_the_matrix_in_parallel_and_writes_metrics_and_figures(tmp_path, fmu_paths):
    outcomes = compare(tmp_path, presets=("paper", "tuned"), stop_time=3.0, jobs=2, log=None)
    assert len(outcomes) == 12 and all(o.status == "completed" for o in outcomes)
    for preset in ("paper", "tuned"):
        for scene, first in ((1, 7), (2, 14)):
            figs = sorted((tmp_path / preset / f"scene{scene}").glob("fig*.png"))
            assert sorted({int(f.name[3:5]) for f in figs}) == list(range(first, first + 7))
            assert len(figs) == 9  # Figs. 10-11 (17-18) twice: nu - nu_d, and nu - J^-1 eta_d_dot
    with open(tmp_path / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    runs = {(r["preset"], r["scene"], r["controller"]) for r in rows}
    assert len(runs) == 12
    # The table's numbers are the metrics of the saved results, recomputed here independently.
    row = next(
        r for r in rows if (r["preset"], r["scene"], r["controller"], r["quantity"]) == ("tuned", "2", "DLISMC", "x")
    )
    results = read_results(tmp_path / "tuned" / "scene2" / "dlismc")
    e = results["plant.x"] - results["reference.x_d"]
    assert float(row["max_abs"]) == pytest.approx(np.max(np.abs(e)), rel=1e-12)
    assert float(row["rmse"]) == pytest.approx(math.sqrt(np.mean(e**2)), rel=1e-12)
    assert "| tuned | 2 | DLISMC | tuned |" in (tmp_path / "metrics.md").read_text()
    assert "| tuned | 2 | PID | paper (no tuned preset) |" in (tmp_path / "metrics.md").read_text()


def test_make_run_runs_the_reports_matrix_with_every_controller_compensating(tmp_path, fmu_paths):
    """`make run` (Makefile) passes the report's matrix parameters to compare, so results/metrics.md and
    docs/REPRODUCTION.md give the same numbers."""
    from auv_cosim.verification.runs import ALIKE

    makefile = (Path(__file__).resolve().parent.parent / "Makefile").read_text()
    line = next(x for x in makefile.splitlines() if "auv-cosim compare" in x)
    sets = dict(s.split("=") for s in line.split("--set ")[1:] for s in [s.split()[0]])
    assert {k: v == "true" for k, v in sets.items()} == ALIKE
    sets = [f"--set={k}={str(v).lower()}" for k, v in ALIKE.items()]
    assert main(["compare", "--scenes", "1", "--controllers", "pid", "--stop-time", "0.5", "--no-plots",
                 "--no-build", "-q", "-o", str(tmp_path), *sets]) == 0  # fmt: skip
    assert read_run_info(tmp_path / "paper" / "scene1" / "pid")["parameters"]["controller"][
        "compensate_reaction_torque"] is True  # fmt: skip


def test_the_console_script_is_installed():
    proc = subprocess.run([str(Path(sys.executable).parent / "auv-cosim"), "--help"], capture_output=True, text=True)
    assert proc.returncode == 0 and "compare" in proc.stdout and "validate" in proc.stdout


def test_validate_passes_every_fmu_and_system_and_flags_a_broken_one(tmp_path, fmu_paths, capsys):
    assert main(["validate"]) == 0
    out = capsys.readouterr().out
    for name in ("AuvPlant", "DlismcController", "PidController", "DlpidController", "Reference", "Disturbance"):
        assert f"ok: {ROOT / 'build' / 'fmus' / name}.fmu" in out
    assert f"ok: {SYSTEMS / 'dlismc.ssd'}" in out
    bad = copy_of_systems(tmp_path) / "broken.ssd"
    bad.write_text((SYSTEMS / "dlpid.ssd").read_text().replace('endConnector="x_d_dot"', 'endConnector="x_d"', 1))
    assert main(["validate", str(bad)]) == 1
    assert "input controller.x_d is connected twice" in capsys.readouterr().out


def test_run_matrix_returns_the_outcomes_in_the_order_of_the_tasks(tmp_path, fmu_paths):
    from auv_cosim.compare import make_tasks, run_matrix

    tasks = make_tasks(tmp_path, scenes=(1, 2), controllers=("pid", "dlpid"), stop_time=0.5)
    outcomes = run_matrix(tasks, jobs=2, log=None)
    assert [(o.task.scene, o.task.controller) for o in outcomes] == [(t.scene, t.controller) for t in tasks]


def test_a_run_that_failed_keeps_its_line_in_the_metrics_tables(tmp_path, fmu_paths):
    """A run without metrics (here: a non-physical mass, refused at initialization) is one line of metrics.csv
    and metrics.md with its status and nothing else, not missing from a table of one line per run, and not
    shown with a 0 % time at the limit it never ran."""
    from auv_cosim.compare import summary_rows

    outcomes = compare(tmp_path, scenes=(1,), controllers=("pid",), stop_time=0.5, log=None, plots=False,
                       parameters={"plant.m0": -1.0})  # fmt: skip
    assert [o.status for o in outcomes] == ["failed"]
    with open(tmp_path / "metrics.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 1 and rows[0]["status"] == "failed" and rows[0]["controller"] == "PID"
    assert {k: v for k, v in rows[0].items() if k not in ("preset", "scene", "controller", "gains", "status")} == {
        k: "" for k in rows[0] if k not in ("preset", "scene", "controller", "gains", "status")
    }
    (entry,) = summary_rows(rows)
    assert entry["status"] == "failed" and "sat" not in entry and "iae" not in entry
    table = (tmp_path / "metrics.md").read_text().splitlines()
    assert any(line.startswith("| paper | 1 | PID | paper | failed |") for line in table)
