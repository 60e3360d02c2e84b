"""docs/REPRODUCTION.md and docs/reproduction/ are regenerated, never typed (issue 5).

Two kinds of checks:

* the committed report: it is the generator's rendering of the committed ``claims.json``; its improvement
  percentages and verdicts follow from the committed ``metrics.csv`` and ablation metrics; it comes from a
  full 100 s run at a commit of this repository; and a fresh co-simulation of a few of its runs gives the
  same numbers again;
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
from auv_cosim.verification import report
from auv_cosim.verification.ablation import AblationRun, ablation_runs, run_ablation
from orchestrator.results import read_results

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
COMMITTED = DOCS / "reproduction" / "claims.json"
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


def convergence_rows(markdown: str) -> dict[tuple, str]:
    """The 'ours' cell of every row of the convergence tables of a report, by (preset, scene, axis, baseline)."""
    out = {}
    section = markdown.split("## Claim 1")[1].split("## Claim 2")[0]
    preset = None
    for line in section.splitlines():
        m = re.match(r"\*\*`(\w+)` presets\*\*", line)
        if m:
            preset = m.group(1)
        cells = [c.strip() for c in line.strip("|").split("|")]
        if len(cells) == 9 and cells[0].isdigit():
            out[preset, int(cells[0]), cells[1], cells[2]] = cells[6]
    return out


def check_improvements_come_from_metrics_csv(claims: dict, metrics_csv: Path, markdown: str) -> None:
    metrics = claims_mod.read_metrics_csv(metrics_csv)
    stop = claims["generated"]["stop_time"]
    recomputed = report.jsonable(claims_mod.convergence_claims(metrics, stop, report.PRESETS))
    assert recomputed == claims["convergence"]
    assert len(recomputed) == 24  # 12 paper numbers x 2 presets
    cells = convergence_rows(markdown)
    assert len(cells) == len(recomputed)
    for e in recomputed:
        assert cells[e["preset"], e["scene"], e["axis"], e["baseline"]] == report._pct(e["ours"], e["bound"])
    # ... and the runs' metrics in claims.json are metrics.csv's.
    for run in claims["runs"]:
        assert_same_metrics(run["metrics"], metrics[run["preset"], run["scene"], run["controller"]], what=str(run))


def ablation_run_of(entry: dict) -> AblationRun:
    """The ablation run a claims.json entry describes (its case with the exact overrides, its factors)."""
    case = Scenario(entry["scene"], entry["controller"], entry["preset"], tuple(entry["parameters"].items()))
    return AblationRun(entry["study"], case, tuple(entry["factors"].items()))


def check_links_exist(markdown: str, docs: Path) -> int:
    links = re.findall(r"\]\(([^)]+)\)", markdown)
    for link in links:
        assert (docs / link).is_file(), f"broken link {link}"
    return len(links)


# ----------------------------------------------------------------------------------- committed report
@pytest.fixture(scope="module")
def committed():
    if not COMMITTED.is_file():
        pytest.fail(f"{COMMITTED} is missing: run `python -m auv_cosim.verification.report --out results/report`")
    return load(COMMITTED)


def test_the_committed_report_is_the_rendering_of_the_committed_claims(committed):
    assert (DOCS / "REPRODUCTION.md").read_text() == report.render(committed)


def test_the_committed_claims_come_from_a_full_run_at_a_commit_of_this_repository(committed):
    g = committed["generated"]
    assert g["stop_time"] == 100.0 and g["step_size"] == 0.01
    assert re.fullmatch(r"(python -m verification\.report|auv-cosim report) --out \S+ --stop-time 100 --step 0\.01",
                        g["command"])  # fmt: skip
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
    runs = committed["runs"]
    assert len(runs) == 12 and all(r["status"] == "completed" for r in runs)
    assert {(r["preset"], r["scene"], r["controller"]) for r in runs} == {
        (p, s, c) for p in report.PRESETS for s in report.SCENES for c in CONTROLLERS.values()
    }
    assert len(committed["ablation"]) == len(ablation_runs())
    markdown = (DOCS / "REPRODUCTION.md").read_text()
    assert check_links_exist(markdown, DOCS) >= 28 + 3


def test_the_committed_improvements_are_those_of_the_committed_metrics_csv(committed):
    markdown = (DOCS / "REPRODUCTION.md").read_text()
    check_improvements_come_from_metrics_csv(committed, DOCS / "reproduction" / "metrics.csv", markdown)


def test_the_committed_verdicts_follow_from_the_committed_numbers(committed):
    sections = report.evaluate(committed["runs"], committed["ablation"], committed["generated"]["stop_time"])
    for name, entries in report.jsonable(sections).items():
        assert entries == committed[name], name
    # ablation.csv holds the same metrics as claims.json.
    with open(DOCS / "reproduction" / "ablation.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(committed["ablation"])
    for row, entry in zip(rows, committed["ablation"], strict=True):
        assert json.loads(row["parameters"]) == entry["parameters"]
        for name, value in entry["metrics"].items():
            assert same(float(row[name]), value), (entry, name)


def test_a_fresh_cosimulation_gives_the_committed_numbers_again(committed, fmu_paths, tmp_path):
    # Smooth cases only: the relay-like presets amplify the last bit of a libm difference between machines.
    wanted = [("tuned", 1, "dlismc"), ("paper", 2, "pid")]
    tasks = [t for t in make_tasks(tmp_path, presets=("paper", "tuned")) if (t.preset, t.scene, t.controller) in wanted]
    assert len(tasks) == 2
    for task in tasks:
        assert run_task(task).status == "completed"
        ours = flatten(run_metrics(read_results(task.out_dir)))
        run = next(r for r in committed["runs"] if (r["preset"], r["scene"], r["kind"]) == (task.preset, task.scene,
                                                                                          task.controller))  # fmt: skip
        assert_same_metrics(ours, run["metrics"], rel=1e-9, what=task.out_dir)
    entry = next(e for e in committed["ablation"] if e["study"] == "model_uncertainty" and e["preset"] == "tuned"
                 and e["factors"]["factor"] == 0.8 and e["factors"]["group"].startswith("all"))  # fmt: skip
    run = ablation_run_of(entry)
    assert_same_metrics(run_ablation(run)["metrics"], entry["metrics"], rel=1e-9, what=run.key)


# ---------------------------------------------------------------------------------------- a fresh run
@pytest.fixture(scope="module")
def fresh(tmp_path_factory, fmu_paths):
    root = tmp_path_factory.mktemp("report")
    out, docs = root / "out", root / "docs"
    argv = ["--out", str(out), "--docs", str(docs), "--stop-time", str(FRESH_STOP), "--no-build"]
    assert report.main(argv) == 0
    return out, docs, argv


def test_the_generator_writes_the_report_from_its_claims_with_provenance(fresh):
    out, docs, argv = fresh
    claims = load(docs / "reproduction" / "claims.json")
    markdown = (docs / "REPRODUCTION.md").read_text()
    assert markdown == report.render(claims)
    g = claims["generated"]
    assert g["command"] == (
        f"python -m auv_cosim.verification.report --out {out} --stop-time {FRESH_STOP:g} --step 0.01 "
        f"--docs {docs} --no-build"
    )
    assert abs(dt.datetime.fromisoformat(g["date"]) - dt.datetime.now(dt.UTC)) < dt.timedelta(hours=1)
    assert g["git"]["commit"] and g["stop_time"] == FRESH_STOP
    assert g["git"]["commit"] in markdown and g["date"] in markdown
    assert check_links_exist(markdown, docs) >= 28 + 3
    assert (docs / "reproduction" / "metrics.csv").read_text() == (out / "matrix" / "metrics.csv").read_text()


def test_the_fresh_claims_equal_a_recomputation_from_the_runs_results_csv(fresh):
    out, docs, _ = fresh
    claims = load(docs / "reproduction" / "claims.json")
    assert len(claims["runs"]) == 12
    for run in claims["runs"]:
        results = read_results(out / "matrix" / run["results"])
        assert results["time"][-1] == FRESH_STOP
        assert_same_metrics(report.jsonable(flatten(run_metrics(results))), run["metrics"], what=run["results"])
        assert_same_metrics(report.jsonable(claims_mod.run_extras(results)), run["extras"], what=run["results"])


def test_the_fresh_improvements_are_those_of_its_metrics_csv(fresh):
    out, docs, _ = fresh
    claims = load(docs / "reproduction" / "claims.json")
    check_improvements_come_from_metrics_csv(
        claims, out / "matrix" / "metrics.csv", (docs / "REPRODUCTION.md").read_text()
    )


def test_the_fresh_ablation_numbers_are_those_of_rerunning_its_runs(fresh):
    _, docs, _ = fresh
    claims = load(docs / "reproduction" / "claims.json")
    by_key = {run.key: run for run in ablation_runs()}
    assert len(claims["ablation"]) == len(by_key)
    picks = [e for e in claims["ablation"] if e["study"] == "reaction_torque" and e["controller"] == "dlpid"][:1]
    picks += [e for e in claims["ablation"] if e["study"] == "eps" and e["factors"]["factor"] == 10.0][:1]
    for entry in picks:
        run = ablation_run_of(entry)
        assert run.key in by_key
        assert_same_metrics(report.jsonable(run_ablation(run, FRESH_STOP)["metrics"]), entry["metrics"], what=run.key)


def test_the_report_subcommand_of_auv_cosim_takes_the_generators_options(capsys):
    with pytest.raises(SystemExit) as exc:
        cli_main(["report", "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    for option in ("--out", "--docs", "--stop-time", "--step", "--jobs", "--no-build"):
        assert option in text
