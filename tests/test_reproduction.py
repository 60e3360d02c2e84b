"""docs/REPRODUCTION.md and docs/reproduction/ are regenerated, never typed (issues 5 and 14).

Two kinds of checks:

* the committed report: it is the rendering of the committed ``claims.json``; its verdicts follow from the
  committed numbers (the matrix of ``metrics.csv``, the reruns of the noise floor, the ablation, the
  Monte Carlo study's results file); it comes from a full 100 s run at a commit of this repository; and a
  fresh co-simulation of a few of its runs gives the same numbers again;
* a fresh run of the generator (short horizon, into a temporary folder): its ``claims.json`` equals a
  recomputation from the ``results.csv`` files of the runs it made, and its report is the rendering of it.
"""

from __future__ import annotations

import csv
import datetime as dt
import json
import math
import re
import subprocess
from pathlib import Path

import pytest

from auv_cosim.cli import main as cli_main
from auv_cosim.compare import CONTROLLERS, make_tasks, run_task
from auv_cosim.metrics import flatten, run_metrics
from auv_cosim.scenarios import Scenario
from auv_cosim.verification import claims as claims_mod
from auv_cosim.verification import render as render_mod
from auv_cosim.verification import report, runs
from auv_cosim.verification.ablation import AblationRun, ablation_runs, run_ablation
from auv_cosim.verification.noise import noise_runs
from orchestrator.results import read_results

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
COMMITTED = DOCS / "reproduction" / "claims.json"
MONTE_CARLO = DOCS / "reproduction" / "robustness.csv"
MONTE_CARLO_AUTO = DOCS / "reproduction" / "robustness_auto.csv"
MONTE_CARLO_WIDE = DOCS / "reproduction" / "robustness_wide_c.csv"
FRESH_STOP = 3.0


def load(path: Path) -> dict:
    return json.loads(path.read_text())


def same(a, b, rel: float = 0.0) -> bool:
    """Numbers equal (None for NaN on either side), to ``rel`` relative."""
    a = math.nan if a is None else a
    b = math.nan if b is None else b
    if isinstance(a, bool) or isinstance(b, bool) or not isinstance(a, int | float):
        return a == b
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return a == b if rel == 0.0 else math.isclose(a, b, rel_tol=rel, abs_tol=1e-300)


def assert_same_metrics(ours: dict, theirs: dict, rel: float = 0.0, what: str = "") -> None:
    assert set(ours) == set(theirs), f"{what}: {set(ours) ^ set(theirs)}"
    bad = {k: (ours[k], theirs[k]) for k in ours if not same(ours[k], theirs[k], rel)}
    assert not bad, f"{what}: {bad}"


def convergence_rows(markdown: str) -> dict[tuple, list[str]]:
    """The cells of every row of the convergence tables of a report, by (preset, scene, axis, baseline)."""
    out = {}
    section = markdown.split("## Claim 1")[1].split("## Claim 2")[0]
    preset = None
    for line in section.splitlines():
        m = re.match(r"\*\*`(\w+)` presets\*\*", line)
        if m:
            preset = m.group(1)
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 10 and cells[0].isdigit():
            out[preset, int(cells[0]), cells[1], cells[2]] = cells
    return out


def check_convergence(claims: dict, metrics_csv: Path, markdown: str) -> None:
    """The convergence verdicts follow from the runs and reruns, the table shows them, and the runs'
    metrics in claims.json are metrics.csv's."""
    recomputed = runs.jsonable(
        claims_mod.convergence_claims(
            claims["runs"],
            claims["noise"],
            claims["generated"]["stop_time"],
            report.PRESETS,
            resolution=claims["generated"]["step_size"],
        )
    )
    assert recomputed == claims["convergence"]
    assert len(recomputed) == 12 * len(report.PRESETS)  # 12 paper numbers x the presets (paper, tuned, auto)
    cells = convergence_rows(markdown)
    assert len(cells) == len(recomputed)
    for e in recomputed:
        row = cells[e["preset"], e["scene"], e["axis"], e["baseline"]]
        assert row[6] == render_mod.pct(e["ours"], e["bound"]) and row[8] == e["verdict"]
    metrics = claims_mod.read_metrics_csv(metrics_csv)
    for run in claims["runs"]:
        assert_same_metrics(run["metrics"], metrics[run["preset"], run["scene"], run["controller"]], what=str(run))


def ablation_run_of(entry: dict) -> AblationRun:
    """The ablation run a claims.json entry describes (its case with the exact overrides, its factors)."""
    case = Scenario(entry["scene"], entry["controller"], entry["preset"], tuple(entry["parameters"].items()))
    return AblationRun(entry["study"], case, tuple(entry["factors"].items()))


def check_links(markdown: str, *folders: Path) -> int:
    """Every link of a report resolves in one of ``folders`` (its own, then the project's docs)."""
    links = re.findall(r"\]\(([^)]+)\)", markdown)
    for link in links:
        target = link.partition("#")[0]
        assert any((f / target).exists() for f in folders), f"broken link {link}"
    return len(links)


# ----------------------------------------------------------------------------------- committed report
@pytest.fixture(scope="module")
def committed():
    if not COMMITTED.is_file():
        pytest.fail(f"{COMMITTED} is missing: run `auv-cosim report --docs`")
    return load(COMMITTED)


def test_the_committed_report_is_the_rendering_of_the_committed_claims(committed):
    assert (DOCS / "REPRODUCTION.md").read_text() == render_mod.render(committed)


def test_the_committed_claims_come_from_a_full_run_at_a_commit_of_this_repository(committed):
    g = committed["generated"]
    assert g["stop_time"] == 100.0 and g["step_size"] == 0.01
    assert re.fullmatch(r"(python -m auv_cosim\.verification\.report|auv-cosim report) --out \S+ --stop-time 100 "
                        r"--step 0\.01 --docs --monte-carlo \S+ --monte-carlo-auto \S+( --monte-carlo-wide \S+)? "
                        r"--tuning \S+( --jobs \d+)?",
                        g["command"]), g["command"]  # fmt: skip
    dt.datetime.fromisoformat(g["date"])
    assert g["machine"]["cpus"] >= 1 and g["machine"]["python"]
    commit = g["git"]["commit"]
    assert re.fullmatch(r"[0-9a-f]{40}", commit)
    known = subprocess.run(["git", "cat-file", "-e", f"{commit}^{{commit}}"], cwd=ROOT, capture_output=True)
    shallow = subprocess.run(["git", "rev-parse", "--is-shallow-repository"], cwd=ROOT, capture_output=True, text=True)
    if known.returncode != 0 and shallow.stdout.strip() == "true":
        pass  # a shallow clone may not hold the commit the report was generated at
    else:
        proc = subprocess.run(["git", "merge-base", "--is-ancestor", commit, "HEAD"], cwd=ROOT, capture_output=True)
        assert proc.returncode == 0, f"{commit} is not in the history of HEAD"
    assert len(committed["runs"]) == 6 * len(report.PRESETS) and all(r["status"] == "completed"
                                                                     for r in committed["runs"])  # fmt: skip
    assert {(r["preset"], r["scene"], r["controller"]) for r in committed["runs"]} == {
        (p, s, c) for p in report.PRESETS for s in (1, 2) for c in CONTROLLERS.values()
    }
    assert committed["matrix_parameters"] == {"controller.compensate_reaction_torque": True}  # all three alike
    assert len(committed["ablation"]) == len(ablation_runs())
    assert len(committed["noise"]) == len(noise_runs())
    study = committed["monte_carlo_study"]
    assert study["file"] == MONTE_CARLO.name and len(study["rows"]) == study["study"]["n_samples"] == 600
    auto = committed["monte_carlo_auto_study"]
    assert auto["file"] == MONTE_CARLO_AUTO.name and len(auto["rows"]) == auto["study"]["n_samples"] == 600
    assert {c["preset"] for c in auto["study"]["cases"]} == {"auto"}
    assert auto["study"]["seed"] == study["study"]["seed"] and auto["study"]["random"] == study["study"]["random"]
    assert committed["tuning"]["cost"]["weights"] and len(committed["tuning"]["cases_result"]) == 3
    wide = committed["monte_carlo_wide_study"]
    assert wide["file"] == MONTE_CARLO_WIDE.name and len(wide["rows"]) == wide["study"]["n_samples"] == 600
    assert len(committed["sensitivity_runs"]) == 50 and committed["sensitivity"]["present"]
    assert check_links((DOCS / "REPRODUCTION.md").read_text(), DOCS) >= 36 + 4
    study = committed["step_study"]  # the step-size study at every step, on the C twins
    assert study["steps"] == [0.01, 0.005, 0.002, 0.001, 0.0005] and committed["steps"]["present"]
    assert all(r["samples"] == round(100 / r["step"]) + 1 for r in study["runs"])
    # its 10 ms runs on the C twins are the matrix's on the Python FMUs (smooth presets: the relay-like ones
    # amplify the last bit of a libm difference)
    python = {(r["kind"], r["gains"], r["scene"]): r["metrics"] for r in committed["runs"]}
    for r in study["runs"]:
        if r["step"] == 0.01 and r["study"] == "matrix" and r["preset"] != "paper":
            ours = python[r["controller"], r["preset"], r["scene"]]
            assert_same_metrics(r["metrics"], {k: ours[k] for k in r["metrics"]}, rel=1e-9, what=str(r["factors"]))


def test_the_committed_convergence_verdicts_are_those_of_the_committed_runs_and_reruns(committed):
    markdown = (DOCS / "REPRODUCTION.md").read_text()
    check_convergence(committed, DOCS / "reproduction" / "metrics.csv", markdown)


def test_the_committed_verdicts_follow_from_the_committed_numbers(committed):
    for name, entries in runs.jsonable(report.evaluate(committed)).items():
        assert entries == committed[name], name
    with open(DOCS / "reproduction" / "ablation.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(committed["ablation"])
    for row, entry in zip(rows, committed["ablation"], strict=True):
        assert json.loads(row["parameters"]) == entry["parameters"]
        for name, value in entry["metrics"].items():
            assert same(float(row[name]), value), (entry, name)


def test_the_committed_monte_carlo_data_are_those_of_its_results_file(committed):
    assert runs.jsonable(runs.read_monte_carlo(MONTE_CARLO)) == committed["monte_carlo_study"]
    assert runs.jsonable(runs.read_monte_carlo(MONTE_CARLO_AUTO)) == committed["monte_carlo_auto_study"]
    assert runs.jsonable(runs.read_monte_carlo(MONTE_CARLO_WIDE)) == committed["monte_carlo_wide_study"]
    assert runs.jsonable(runs.read_tuning(DOCS / "reproduction" / "tuning.json")) == committed["tuning"]


def test_the_committed_multirate_runs_are_those_of_its_table_and_a_fresh_short_run(committed, tmp_path):
    """The report's multirate section (issue 12): its numbers are those of multirate.csv beside the figure, at
    the controller steps 10, 20, 50 ms; and a fresh 5-s study computes them as the code does now (the first
    5 s of a 100-s run are the same steps, so max |e| over them cannot exceed the 100-s run's)."""
    import csv

    from auv_cosim.multirate import multirate_study

    m = committed["multirate"]
    assert [r["controller_step"] for r in m["runs"]] == [0.01, 0.02, 0.05]
    assert all(r["status"] == "completed" for r in m["runs"])
    assert (DOCS / m["figure"]).is_file()
    with open(DOCS / "reproduction" / "multirate" / "multirate.csv", newline="") as f:
        table = list(csv.DictReader(f))
    for row, run in zip(table, m["runs"], strict=True):
        assert {k: float(v) for k, v in row.items() if k != "status"} == {k: v for k, v in run.items()
                                                                          if k != "status"}  # fmt: skip
    short = multirate_study(tmp_path, stop_time=5.0)
    for run, full in zip(short["runs"], m["runs"], strict=True):
        assert run["status"] == "completed"
        assert run["position.max_abs"] <= full["position.max_abs"] + 1e-12


def test_the_auto_presets_are_the_best_gains_of_the_committed_tuning(committed):
    from auv_core.control.presets import controller_preset

    for result, case in zip(committed["tuning"]["cases_result"], committed["tuning"]["cases_describe"], strict=True):
        kind = Path(case["system"]).stem
        preset = controller_preset(kind, "auto")
        for name, value in result["parameters"].items():
            assert preset[name.removeprefix("controller.")] == value, (kind, name)
        best = next(e for e in committed["best"]["gains"] if (e["kind"], e["gains"]) == (kind, "auto"))
        # The tuning ran on the C twins, the report's matrix on the Python FMUs: the same cost
        assert best["cost"]["1"] == pytest.approx(result["cost"], rel=1e-9)


def test_a_fresh_cosimulation_gives_the_committed_numbers_again(committed, fmu_paths, tmp_path):
    # Smooth cases only: the relay-like presets amplify the last bit of a libm difference between machines.
    wanted = [("tuned", 1, "dlismc"), ("paper", 2, "pid")]
    wanted.append(("auto", 2, "dlpid"))
    tasks = [t for t in make_tasks(tmp_path, presets=report.PRESETS, parameters=committed["matrix_parameters"])
             if (t.preset, t.scene, t.controller) in wanted]  # fmt: skip
    assert len(tasks) == 3
    for task in tasks:
        assert run_task(task).status == "completed"
        results = read_results(task.out_dir)
        run = next(r for r in committed["runs"] if (r["preset"], r["scene"], r["kind"]) == (task.preset, task.scene,
                                                                                          task.controller))  # fmt: skip
        assert_same_metrics(runs.jsonable(flatten(run_metrics(results))), run["metrics"], rel=1e-9, what=task.out_dir)
        grid = runs.jsonable(runs.run_record(results)["convergence"])
        for definition, times in grid.items():
            assert_same_metrics(times, run["convergence"][definition], rel=1e-9, what=definition)
    entry = next(e for e in committed["ablation"] if e["study"] == "model_uncertainty" and e["preset"] == "tuned"
                 and e["controller"] == "dlismc" and e["factors"]["factor"] == 0.8
                 and e["factors"]["group"].startswith("all") and e["factors"]["side"] == "plant")  # fmt: skip
    run = ablation_run_of(entry)
    assert_same_metrics(runs.jsonable(run_ablation(run)["metrics"]), entry["metrics"], rel=1e-9, what=run.key)


# ---------------------------------------------------------------------------------------- a fresh run
@pytest.fixture(scope="module")
def fresh(tmp_path_factory, fmu_paths):
    out = tmp_path_factory.mktemp("report") / "out"
    argv = [
        "--out",
        str(out),
        "--stop-time",
        str(FRESH_STOP),
        "--no-build",
        "--monte-carlo",
        str(MONTE_CARLO),
        "--monte-carlo-auto",
        str(MONTE_CARLO_AUTO),
        "--monte-carlo-wide",
        str(MONTE_CARLO_WIDE),
        "--tuning",
        str(DOCS / "reproduction" / "tuning.json"),
        "--study-steps",
        "10",
    ]  # one step of the step-size study: its runs are checked, its cost kept small
    assert report.main(argv) == 0
    return out, argv


def test_the_generator_writes_the_report_under_out_from_its_claims_with_provenance(fresh):
    out, argv = fresh
    claims = load(out / "reproduction" / "claims.json")
    markdown = (out / "REPRODUCTION.md").read_text()
    assert markdown == render_mod.render(claims)
    g = claims["generated"]
    assert g["command"] == (f"python -m auv_cosim.verification.report --out {out} --stop-time {FRESH_STOP:g} "
                            "--step 0.01 --monte-carlo docs/reproduction/robustness.csv --monte-carlo-auto "
                            "docs/reproduction/robustness_auto.csv --monte-carlo-wide "
                            "docs/reproduction/robustness_wide_c.csv --tuning docs/reproduction/tuning.json "
                            "--study-steps 10 --no-build")  # fmt: skip
    assert abs(dt.datetime.fromisoformat(g["date"]) - dt.datetime.now(dt.UTC)) < dt.timedelta(hours=1)
    assert g["git"]["commit"] and g["stop_time"] == FRESH_STOP
    assert g["git"]["commit"] in markdown and g["date"] in markdown
    assert check_links(markdown, out, DOCS) >= 36 + 4
    assert (out / "reproduction" / "metrics.csv").read_text() == (out / "matrix" / "metrics.csv").read_text()
    assert (out / "reproduction" / "robustness.csv").read_bytes() == MONTE_CARLO.read_bytes()
    assert (out / "reproduction" / "robustness_auto.csv").read_bytes() == MONTE_CARLO_AUTO.read_bytes()
    assert (out / "reproduction" / MONTE_CARLO_WIDE.name).read_bytes() == MONTE_CARLO_WIDE.read_bytes()
    assert (out / "reproduction" / "tuning.json").read_bytes() == (DOCS / "reproduction" / "tuning.json").read_bytes()


def test_the_fresh_claims_equal_a_recomputation_from_the_runs_results_csv(fresh):
    out, _ = fresh
    claims = load(out / "reproduction" / "claims.json")
    assert len(claims["runs"]) == 6 * len(report.PRESETS)
    for run in claims["runs"]:
        results = read_results(out / "matrix" / run["results"])
        assert results["time"][-1] == FRESH_STOP
        assert_same_metrics(runs.jsonable(flatten(run_metrics(results))), run["metrics"], what=run["results"])
        record = runs.jsonable(runs.run_record(results))
        assert_same_metrics(record["extras"], run["extras"], what=run["results"])
        assert record["convergence"] == run["convergence"]


def test_the_fresh_verdicts_follow_from_its_numbers(fresh):
    out, _ = fresh
    claims = load(out / "reproduction" / "claims.json")
    check_convergence(claims, out / "matrix" / "metrics.csv", (out / "REPRODUCTION.md").read_text())
    for name, entries in runs.jsonable(report.evaluate(claims)).items():
        assert entries == claims[name], name


def test_the_fresh_ablation_numbers_are_those_of_rerunning_its_runs(fresh):
    out, _ = fresh
    claims = load(out / "reproduction" / "claims.json")
    by_key = {run.key: run for run in ablation_runs()}
    assert len(claims["ablation"]) == len(by_key)
    picks = [e for e in claims["ablation"] if e["study"] == "reaction_torque" and e["controller"] == "dlpid"][:1]
    picks += [e for e in claims["ablation"] if e["study"] == "eps" and e["factors"]["factor"] == 10.0][:1]
    picks += [e for e in claims["ablation"] if e["study"] == "model_uncertainty" and e["controller"] == "pid"
              and e["factors"]["side"] == "plant"][:1]  # fmt: skip
    for entry in picks:
        run = ablation_run_of(entry)
        assert run.key in by_key
        assert_same_metrics(runs.jsonable(run_ablation(run, FRESH_STOP)["metrics"]), entry["metrics"], what=run.key)


def test_the_report_subcommand_of_auv_cosim_takes_the_generators_options(capsys):
    with pytest.raises(SystemExit) as exc:
        cli_main(["report", "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    for option in ("--out", "--docs", "--monte-carlo", "--monte-carlo-auto", "--tuning", "--no-monte-carlo",
                   "--stop-time", "--step", "--jobs", "--no-build"):  # fmt: skip
        assert option in text
    assert "results/report" in text


def test_the_report_refuses_to_run_without_the_monte_carlo_results_it_needs(tmp_path, capsys):
    out = tmp_path / "out"
    assert report.main(["--out", str(out), "--monte-carlo", str(tmp_path / "none.csv"), "--no-build"]) == 2
    assert "none.csv: no results of the Monte Carlo study" in capsys.readouterr().err
    assert report.main(["--out", str(out), "--docs", "--no-monte-carlo", "--no-build"]) == 2
    assert "--docs needs the Monte Carlo study" in capsys.readouterr().err
    assert not out.exists()  # nothing was run or written
