"""auv-cosim tune (orchestrator/sweeps/optimise.py, auv_cosim/tuning.py): the tuning file, a quick tuning end
to end, and a tuning killed with SIGKILL and resumed, which runs only what was not done and reaches the
same result as an uninterrupted one."""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time
import tomllib
from pathlib import Path

import pytest

pytest.importorskip("distributed")
pytest.importorskip("scipy")

from auv_cosim.cli import main  # noqa: E402
from auv_cosim.metrics import TRACKING  # noqa: E402
from auv_cosim.tuning import write_preset  # noqa: E402
from orchestrator.sweeps import read_rows  # noqa: E402
from orchestrator.sweeps.optimise import Cost, Dimension, expand, load_tuning  # noqa: E402
from orchestrator.sweeps.spec import StudyError  # noqa: E402
from orchestrator.sweeps.store import meta_path  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
CLI = [sys.executable, "-m", "auv_cosim.cli"]


@pytest.fixture(scope="module")
def project(tmp_path_factory, fmu_paths, c_fmus) -> Path:
    """A private copy of systems/ and build/fmus (C twins included): other work cannot change them meanwhile."""
    root = tmp_path_factory.mktemp("tune_project")
    shutil.copytree(ROOT / "systems", root / "systems")
    shutil.copytree(ROOT / "build" / "fmus", root / "build" / "fmus")
    (root / "studies").mkdir()
    return root


def tuning_file(root: Path, name: str = "t", population: int = 5, generations: int = 1, stop_time: float = 5.0,
                search: str = "", cases: str = "") -> Path:  # fmt: skip
    path = root / "studies" / f"{name}.toml"
    default = textwrap.dedent("""
        [[cases]]
        name = "PID"
        system = "../systems/c/pid.ssd"
        preset = "paper"

        [cases.search]
        "controller.Kp_{x,y,z}" = { low = 10.0, high = 10000.0, scale = "log" }
        "controller.Kd_{x,y,z}" = { low = 1.0, high = 1000.0, scale = "log" }
        """)
    path.write_text(
        textwrap.dedent(f"""
        [study]
        name = "{name}"
        analysis = "auv_cosim.metrics:TRACKING"
        seed = 7
        stop_time = {stop_time}
        step = 0.01

        [optimiser]
        population = {population}
        generations = {generations}

        [cost]
        "position.iae" = 1.0
        "{{phi,theta,psi}}.iae" = 10.0
        "tau_*.chattering" = 1e-3
        "tau_*.saturated_fraction" = 100.0

        [fixed]
        parameter_sets = ["../systems/c/parameters/scene1.ssv"]
        values = {{ "controller.compensate_reaction_torque" = true }}
        """)
        + (cases or default)
        + search
    )
    return path


def test_brace_expansion_log_scale_and_the_cost_of_a_row():
    assert expand("controller.Kp_{x,y,z}") == ["controller.Kp_x", "controller.Kp_y", "controller.Kp_z"]
    assert expand("{a,b}.{c,d}") == ["a.c", "a.d", "b.c", "b.d"]
    assert expand("plain.name") == ["plain.name"]
    d = Dimension("k", ("c.k",), 0.01, 100.0, "log")
    assert d.bounds == (-2.0, 2.0) and d.value(0.0) == 1.0 and d.value(-2.0) == 0.01
    assert Dimension("k", ("c.k",), -1.0, 3.0).bounds == (-1.0, 3.0)
    cost = Cost({"a.iae": 1.0, "t_*.tv": 0.5}, {"a.iae": ("a.iae",), "t_*.tv": ("t_u.tv", "t_v.tv")}, 1e6)
    row = {"status": "completed", "a.iae": 2.0, "t_u.tv": 4.0, "t_v.tv": 6.0}
    assert cost.terms(row) == {"a.iae": 2.0, "t_*.tv": 5.0} and cost(row) == 7.0
    assert cost({**row, "status": "failed"}) == 1e6
    assert cost({**row, "t_v.tv": math.nan}) == 1e6  # a metric that is not finite: the run counts as failed


def test_the_tuning_file_is_checked_before_anything_runs(project):
    good = tuning_file(project, "good")
    tuning = load_tuning(good, analysis=TRACKING)
    (case,) = tuning.cases
    assert case.dimensions[0].parameters == ("controller.Kp_x", "controller.Kp_y", "controller.Kp_z")
    assert tuning.cost.metrics["{phi,theta,psi}.iae"] == ("phi.iae", "theta.iae", "psi.iae")
    assert len(tuning.cost.metrics["tau_*.chattering"]) == 6
    assert tuning.evaluations_per_case == 10
    bad = {
        "no_variable": ('"controller.Ki_{x,q}" = { low = 1.0, high = 2.0 }', "has no variable 'Ki_q'"),
        "low_high": ('"controller.Ki_x" = { low = 2.0, high = 1.0 }', "needs low < high"),
        "log_zero": ('"controller.Ki_x" = { low = 0.0, high = 1.0, scale = "log" }', "must be > 0 on a log scale"),
        "twice": ('"controller.Kp_x" = { low = 1.0, high = 2.0 }', "controller.Kp_x is searched twice"),
        "boolean": ('"controller.anti_windup" = { low = 0.0, high = 1.0 }', "is a Boolean parameter"),
    }
    for name, (line, message) in bad.items():
        path = tuning_file(project, name, search=line + "\n")
        with pytest.raises(StudyError, match=message) as info:
            load_tuning(path, analysis=TRACKING)
        assert str(path) in str(info.value)
    path = tuning_file(project, "given", search='"controller.derivative_filter_time" = { low = 0.01, high = 0.1 }\n')
    path.write_text(
        path.read_text().replace(
            'preset = "paper"', 'preset = "paper"\nvalues = { "controller.derivative_filter_time" = 0.05 }'
        )
    )
    with pytest.raises(StudyError, match="also given a value"):
        load_tuning(path, analysis=TRACKING)
    path = tuning_file(project, "cost")
    path.write_text(path.read_text().replace('"position.iae" = 1.0', '"position.iea" = 1.0'))
    with pytest.raises(StudyError, match='cost."position.iea".*names no metric'):
        load_tuning(path, analysis=TRACKING)
    with pytest.raises(StudyError, match="too small"):
        load_tuning(good, analysis=TRACKING, population=4)


def test_tune_quick_runs_end_to_end_and_checks_the_best_gains_on_the_python_fmus(project, tmp_path):
    path = tuning_file(project, "quick", population=8, generations=3, stop_time=30.0)  # --quick overrides all three
    out = tmp_path / "out"
    code = main(["tune", str(path), "--quick", "--out", str(out), "--workers", "2", "--no-build", "--no-progress"])
    assert code == 0
    summary = json.loads((out / "tune.json").read_text())
    assert summary["population"] == 5 and summary["generations"] == 1 and summary["evaluations_per_case"] == 10
    (result,) = summary["cases_result"]
    meta, rows = read_rows(out / "PID.csv")
    assert [r["sample"] for r in rows] == list(range(10)) and all(r["status"] == "completed" for r in rows)
    assert [r["draw"] for r in rows] == [0] * 5 + [1] * 5  # generation
    assert meta["study"]["cases"][0]["stop_time"] == 5.0
    costs = [r["cost"] for r in rows]
    assert result["history"] == costs and result["cost"] == min(costs)
    best = rows[result["best_evaluation"]]
    for name, value in result["best"].items():
        assert best[name] == value
        assert 10.0 <= value <= 10000.0 if "Kp" in name else 1.0 <= value <= 1000.0
    # The cost is the stated combination of the recorded metrics
    expected = (best["position.iae"] + 10 * (best["phi.iae"] + best["theta.iae"] + best["psi.iae"])
                + 1e-3 * sum(best[f"tau_{a}.chattering"] for a in "uvwpqr")
                + 100 * sum(best[f"tau_{a}.saturated_fraction"] for a in "uvwpqr"))  # fmt: skip
    assert result["cost"] == pytest.approx(expected, rel=1e-12)
    # The check: the best gains and the hand presets on the Python FMUs in both scenes
    evaluation = {(e["gains"], e["scene"]): e for e in summary["evaluation"]}
    assert set(evaluation) == {("best", 1), ("best", 2), ("paper", 1), ("paper", 2)}
    assert all(e["status"] == "completed" for e in evaluation.values())
    assert evaluation["best", 1]["cost"] == pytest.approx(result["cost"], rel=1e-9)  # C twins = Python FMUs
    assert (out / "convergence.png").stat().st_size > 10_000


def _same_row(a: dict, b: dict) -> bool:
    """Rows equal, NaN (a convergence that never came) equal to NaN."""

    def same(x, y) -> bool:
        return x == y or (isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y))

    return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)


def _data_rows(path: Path) -> int:
    if not path.is_file():
        return 0
    text = path.read_text()
    return max(0, text.count("\n") - 1)  # whole lines after the header


def _tune(path: Path, out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([*CLI, "tune", str(path), "--out", str(out), "--workers", "1", "--no-build",
                             "--no-progress", "--no-evaluate", *extra],
                            cwd=path.parent, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            start_new_session=True)  # fmt: skip


def test_a_tuning_killed_with_sigkill_resumes_without_redoing_evaluations_and_reaches_the_same_result(
    project, tmp_path
):
    path = tuning_file(project, "kill", population=6, generations=4, stop_time=20.0)
    total = 30
    reference = _tune(path, tmp_path / "reference")
    output, _ = reference.communicate(timeout=600)
    assert reference.returncode == 0, output.decode()[-3000:]

    killed = tmp_path / "killed"
    proc = _tune(path, killed)
    t0 = time.monotonic()
    while _data_rows(killed / "PID.csv") < 8:
        assert proc.poll() is None, proc.stdout.read().decode()[-3000:]
        assert time.monotonic() - t0 < 300, "the tuning wrote no rows"
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)  # the command, its local cluster's scheduler, nannies and workers
    proc.wait(timeout=60)
    proc.stdout.close()
    _, before = read_rows(killed / "PID.csv")
    assert 8 <= len(before) < total, "killed after the tuning had finished: nothing to resume"

    again = _tune(path, killed, "--resume")
    output, _ = again.communicate(timeout=600)
    assert again.returncode == 0, output.decode()[-3000:]
    meta, rows = read_rows(killed / "PID.csv")
    assert [r["sample"] for r in rows] == list(range(total))
    assert meta["sessions"][-1]["ran"] == total - len(before)  # the finished evaluations were not run again
    assert meta["sessions"][-1]["read_back"] == len(before)
    resumed = {r["sample"]: r for r in rows}
    for old in before:  # kept as they were, wall time and worker included
        assert _same_row(resumed[old["sample"]], old)
    _, ref_rows = read_rows(tmp_path / "reference" / "PID.csv")
    assert [(r["key"], r["cost"]) for r in rows] == [(r["key"], r["cost"]) for r in ref_rows]
    ref = json.loads((tmp_path / "reference" / "tune.json").read_text())["cases_result"][0]
    got = json.loads((killed / "tune.json").read_text())["cases_result"][0]
    assert (got["best"], got["cost"], got["history"]) == (ref["best"], ref["cost"], ref["history"])
    assert json.loads(meta_path(killed / "PID.csv").read_text())["format"].startswith("auv-cosim sweep results")


def test_the_best_gains_become_a_preset_of_controllers_toml_and_nothing_else_changes(tmp_path):
    source = ROOT / "auv_core" / "data" / "controllers.toml"
    target = tmp_path / "controllers.toml"
    shutil.copy(source, target)
    summary = {
        "tuning_file": "my_studies/t.toml", "seed": 7, "date": "2026-01-01T00:00:00+00:00",
        "cases_describe": [{"name": "PID", "system": "systems/c/pid.ssd", "preset": "paper"}],
        "cases_result": [{"parameters": {"controller.Kp_x": 123.5, "controller.Kd_x": 0.25}, "evaluations": 10,
                          "cost": 42.0}],
    }  # fmt: skip
    assert write_preset(summary, "auto", target) == ["pid"]
    first = target.read_text()
    data, original = tomllib.loads(first), tomllib.loads(source.read_text())
    auto = data["pid"]["auto"]
    assert auto["Kp_x"] == 123.5 and auto["Kd_x"] == 0.25
    assert {k: v for k, v in auto.items() if k not in ("Kp_x", "Kd_x", "description")} == {
        k: v for k, v in original["pid"]["paper"].items() if k not in ("Kp_x", "Kd_x", "description")
    }
    assert "my_studies/t.toml" in auto["description"]
    assert {k: v for k, v in data["pid"].items() if k != "auto"} == {k: v for k, v in original["pid"].items()
                                                                       if k != "auto"}  # fmt: skip
    assert {k: v for k, v in data.items() if k != "pid"} == {k: v for k, v in original.items() if k != "pid"}
    summary["cases_result"][0]["parameters"]["controller.Kp_x"] = 7.0
    write_preset(summary, "auto", target)  # replaces the table, adds no second one
    assert target.read_text().count("[pid.auto]") == 1 and tomllib.loads(target.read_text())["pid"]["auto"]["Kp_x"] == 7
    assert first.replace("Kp_x = 123.5", "Kp_x = 7.0") == target.read_text()


def test_the_preset_keeps_the_controller_values_the_tuning_held_fixed(tmp_path):
    """The gains were tuned with [fixed] values (studies/tune.toml: every controller compensating the reaction
    torque; the PID's default is not to): the preset must run that loop, a Boolean as a TOML Boolean, and a
    value a preset cannot hold is refused before the file is touched."""
    from auv_core.control.presets import controller_preset

    source = ROOT / "auv_core" / "data" / "controllers.toml"
    target = tmp_path / "controllers.toml"
    shutil.copy(source, target)
    summary = {
        "tuning_file": "my_studies/t.toml", "seed": 7, "date": "2026-01-01T00:00:00+00:00",
        "fixed": {"controller.compensate_reaction_torque": True, "plant.m0": 90.0},
        "cases_describe": [{"name": "PID", "system": "systems/c/pid.ssd", "preset": "paper"}],
        "cases_result": [{"parameters": {"controller.Kp_x": 123.5}, "evaluations": 10, "cost": 42.0}],
    }  # fmt: skip
    assert controller_preset("pid", "paper")["compensate_reaction_torque"] is False
    write_preset(summary, "auto", target)
    auto = tomllib.loads(target.read_text())["pid"]["auto"]
    assert auto["compensate_reaction_torque"] is True and auto["Kp_x"] == 123.5 and "m0" not in auto
    before = target.read_text()
    summary["fixed"] = {"controller.tau_max": 100.0}  # a vehicle-model value: not a preset's
    with pytest.raises(ValueError, match="controller.tau_max: not a preset parameter"):
        write_preset(summary, "auto", target)
    assert target.read_text() == before


def test_write_preset_is_refused_before_anything_runs_for_a_loop_of_no_known_controller(project, tmp_path, capsys):
    c = project / "systems" / "c"
    shutil.copy(c / "pid.ssd", c / "mine.ssd")
    shutil.copy(c / "parameters" / "pid_paper.ssv", c / "parameters" / "mine_paper.ssv")
    path = tuning_file(project, "unknown")
    path.write_text(path.read_text().replace("../systems/c/pid.ssd", "../systems/c/mine.ssd"))
    out = tmp_path / "out"
    code = main(["tune", str(path), "--write-preset", "auto", "--out", str(out), "--no-build", "--no-progress"])
    assert code == 1
    assert "case PID: mine.ssd closes the loop with none of the controllers" in capsys.readouterr().err
    assert not out.exists()
