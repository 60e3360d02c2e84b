"""The paper's comparison matrix: scenes x controllers (x gain presets), run in parallel processes, then
the figure set per scene and the metrics table.

Layout of the output folder::

    OUT/<preset>/scene<k>/<controller>/results.csv, run.json, fmu.log
    OUT/<preset>/scene<k>/fig07_trajectory.png ...      (Figures 7-13 for Scene 1, 14-20 for Scene 2)
    OUT/metrics.csv, OUT/metrics.md, OUT/compare.json
"""

from __future__ import annotations

import csv
import json
import multiprocessing
import os
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from .metrics import DEFAULT_BANDS, DEFAULT_DWELL, FINAL_WINDOW, TRACKING_LIMIT, markdown_table, run_metrics, tracks
from .project import SYSTEMS_DIR
from .scenarios import CONTROLLERS, Scenario, preset_file

METRIC_COLUMNS = ("convergence_time", "iae", "rmse", "max_abs", "final_rms", "final_max", "effort",
                  "saturated_fraction", "chattering")  # fmt: skip


@dataclass
class Task:
    preset: str
    scene: int
    controller: str
    system: str
    parameter_sets: list[str]
    out_dir: str
    stop_time: float
    step_size: float
    parameters: dict[str, Any] = field(default_factory=dict)  # component.variable overrides of every run

    @property
    def gains(self) -> str:
        """The preset whose gains the run uses (PID has no ``tuned`` preset and runs its ``paper`` gains)."""
        return preset_file(self.controller, self.preset, Path(self.system).parent)[1]


@dataclass
class Outcome:
    task: Task
    status: str
    wall_time: float
    steps: int
    error: str | None
    metrics: dict | None = None  # run_metrics of what was recorded, computed in the worker


def make_tasks(
    out: Path,
    scenes: Sequence[int] = (1, 2),
    controllers: Sequence[str] = tuple(CONTROLLERS),
    presets: Sequence[str] = ("paper",),
    stop_time: float = 100.0,
    step_size: float = 0.01,
    systems_dir: Path = SYSTEMS_DIR,
    parameters: dict[str, Any] | None = None,
) -> list[Task]:
    tasks = []
    for preset in presets:
        for scene in scenes:
            for controller in controllers:
                scenario = Scenario(scene, controller, preset)
                tasks.append(
                    Task(
                        preset, scene, controller,
                        str(scenario.system(systems_dir)),
                        [str(p) for p in scenario.parameter_sets(systems_dir, strict=False)],
                        str(out / preset / f"scene{scene}" / controller),
                        stop_time, step_size, dict(parameters or {}),
                    )
                )  # fmt: skip
    return tasks


def run_task(task: Task) -> Outcome:
    """One co-simulation (in a worker process); never raises for a failing run: it is reported in the outcome."""
    from orchestrator.execution import RunSettings, run_system

    run = run_system(
        task.system,
        settings=RunSettings(stop_time=task.stop_time, step_size=task.step_size),
        parameter_sets=task.parameter_sets,
        parameters=task.parameters,
        out_dir=task.out_dir,
    )
    outcome = Outcome(task, run.status, run.wall_time, run.steps, str(run.error) if run.error else None)
    if run.results is not None and len(run.results) >= 2:  # here, in the worker: the parent's share stays small
        outcome.metrics = run_metrics(run.results)
    return outcome


def _pool_context():
    """fork where it is safe (POSIX, no FMU ever loaded in this process): it starts workers in
    milliseconds; spawn otherwise, since a forked child of a process that holds FMU libraries (and,
    for pythonfmu, their Python objects) inherits them half-alive."""
    from orchestrator import fmu

    if os.name == "posix" and sys.platform != "darwin" and fmu.instances_created == 0:
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context("spawn")


def run_matrix(tasks: Sequence[Task], jobs: int | None = None, log=print) -> list[Outcome]:
    """Run the tasks in ``jobs`` worker processes (default: one per core); the outcomes in the order of the tasks."""
    jobs = jobs or os.cpu_count() or 1
    outcomes: list[Outcome] = []
    if jobs == 1:
        for k, task in enumerate(tasks, start=1):
            outcomes.append(run_task(task))
            _report(log, k, len(tasks), outcomes[-1])
        return outcomes
    context = _pool_context()
    done: dict[int, Outcome] = {}
    with ProcessPoolExecutor(max_workers=min(jobs, len(tasks)), mp_context=context) as pool:
        index = {pool.submit(run_task, task): i for i, task in enumerate(tasks)}
        for k, future in enumerate(as_completed(index), start=1):
            done[index[future]] = future.result()
            _report(log, k, len(tasks), done[index[future]])
    # In the order of the tasks (each outcome carries a copy of its task from the worker: match by index).
    return [done[i] for i in range(len(tasks))]


def _report(log, k: int, n: int, outcome: Outcome) -> None:
    if log is None:
        return
    t = outcome.task
    line = f"[{k}/{n}] {t.preset:6s} scene {t.scene} {CONTROLLERS.get(t.controller, t.controller):7s} {outcome.status}"
    line += f" in {outcome.wall_time:.1f} s"
    if outcome.error:
        line += f": {outcome.error}"
    log(line)


def metric_rows(outcomes: Sequence[Outcome]) -> list[dict]:
    """One row per (preset, scene, controller, quantity) with every metric (blank where not defined)."""
    rows = []
    for outcome in outcomes:
        t = outcome.task
        metrics = outcome.metrics
        if metrics is None:
            continue
        for quantity, values in metrics.items():
            row = {"preset": t.preset, "scene": t.scene, "controller": CONTROLLERS.get(t.controller, t.controller),
                   "gains": t.gains, "status": outcome.status, "quantity": quantity}  # fmt: skip
            row.update({m: values.get(m, "") for m in METRIC_COLUMNS})
            rows.append(row)
    return rows


def write_metrics(rows: Sequence[dict], out: Path) -> tuple[Path, Path]:
    csv_path, md_path = out / "metrics.csv", out / "metrics.md"
    fields = ["preset", "scene", "controller", "gains", "status", "quantity", *METRIC_COLUMNS]
    with open(csv_path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in row.items()})
    md_path.write_text(summary_markdown(rows))
    return csv_path, md_path


SUMMARY_COLUMNS = [
    ("preset", "preset", ""), ("scene", "scene", ""), ("controller", "controller", ""), ("gains", "gains", ""),
    ("status", "status", ""), ("tracks", f"tracks (final-{FINAL_WINDOW:g} s RMS <= {TRACKING_LIMIT:g} m)", ""),
    ("conv_x", "t_conv x [s]", ".2f"), ("conv_y", "t_conv y [s]", ".2f"), ("conv_z", "t_conv z [s]", ".2f"),
    ("iae", "IAE of e_pos [m s]", ".1f"), ("rmse", "RMS e_pos [m]", ".3f"),
    ("final_rms", f"final-{FINAL_WINDOW:g} s RMS e_pos [m]", ".3f"),
    ("final_max", f"final-{FINAL_WINDOW:g} s max e_pos [m]", ".3f"), ("roll_rms", "RMS e_phi [rad]", ".4f"),
    ("sat", "time at limit, worst channel [%]", ".1f"),
    ("effort_force", "effort u, v, w [N s]", ".0f"), ("effort_moment", "effort p, q, r [N m s]", ".0f"),
    ("chatter_force", "TV(tau) u, v, w [N]", ".0f"), ("chatter_moment", "TV(tau) p, q, r [N m]", ".0f"),
]  # fmt: skip
"""The columns of metrics.md: (key, header with its unit, number format)."""


def summary_rows(rows: Sequence[dict]) -> list[dict]:
    """One entry per run (preset, scene, controller) with the quantities of :data:`SUMMARY_COLUMNS`."""
    by_run: dict[tuple, dict] = {}
    for row in rows:
        key = (row["preset"], row["scene"], row["controller"])
        entry = by_run.setdefault(key, {
            "preset": key[0], "scene": key[1], "controller": key[2], "status": row["status"],
            "gains": row["gains"] if row["gains"] == row["preset"] else f"{row['gains']} (no {row['preset']} preset)",
            "sat": 0.0, "effort_force": 0.0, "effort_moment": 0.0, "chatter_force": 0.0, "chatter_moment": 0.0,
        })  # fmt: skip
        q = row["quantity"]
        if q in ("x", "y", "z"):
            entry[f"conv_{q}"] = row["convergence_time"]
        if q == "position":
            entry.update(iae=row["iae"], rmse=row["rmse"], final_rms=row["final_rms"], final_max=row["final_max"])
            entry["tracks"] = "yes" if tracks(row["final_rms"]) else "**no**"
        if q == "phi":
            entry["roll_rms"] = row["rmse"]
        if q.startswith("tau_"):
            kind = "force" if q[-1] in "uvw" else "moment"
            entry["sat"] = max(entry["sat"], 100.0 * row["saturated_fraction"])
            entry[f"effort_{kind}"] += row["effort"]
            entry[f"chatter_{kind}"] += row["chattering"]
    return list(by_run.values())


def summary_markdown(rows: Sequence[dict]) -> str:
    """The Markdown metrics table: one line per run, the quantities a reader compares first."""
    text = (
        "# Metrics\n\n"
        "e_pos = |(x, y, z) - (x_d, y_d, z_d)|, e_phi = phi - phi_d. t_conv: the time from which the error of "
        f"that axis stays within {DEFAULT_BANDS['x']:g} m to the end of the run, staying at least "
        f"{DEFAULT_DWELL:g} s (docs/MODEL.md 9.1; n/c: not converged). A run that does not track its reference "
        f"(final-{FINAL_WINDOW:g} s RMS e_pos above {TRACKING_LIMIT:g} m) is marked **no**: its convergence "
        "times mean nothing. Time at limit: the largest share of the run any one thrust channel spends at the "
        "+-tau_max limit. Effort: the integral of |tau| dt; TV(tau): its total variation (chattering), both "
        "summed over the force channels (N) and the moment channels (N m) separately. Gains: the preset whose "
        "gains ran. Full per-axis metrics in metrics.csv.\n\n"
    )
    return text + markdown_table(summary_rows(rows), SUMMARY_COLUMNS)


def figures(outcomes: Sequence[Outcome], out: Path) -> list[Path]:
    """The figure set of every (preset, scene) from the saved results."""
    from orchestrator.results import read_results

    from .plots import scene_figures

    groups: dict[tuple[str, int], dict[str, object]] = {}
    for outcome in outcomes:
        t = outcome.task
        path = Path(t.out_dir) / "results.csv"
        if path.is_file():
            results = read_results(path)
            if len(results) >= 2:
                label = CONTROLLERS.get(t.controller, t.controller)
                if t.gains != t.preset:
                    label = f"{label} ({t.gains} gains)"
                groups.setdefault((t.preset, t.scene), {})[label] = results
    paths = []
    for (preset, scene), runs in groups.items():
        paths += scene_figures(runs, scene, out / preset / f"scene{scene}", title_suffix=f"{preset} gains")
    return paths


def compare(
    out: str | Path = "results",
    scenes: Sequence[int] = (1, 2),
    controllers: Sequence[str] = tuple(CONTROLLERS),
    presets: Sequence[str] = ("paper",),
    stop_time: float = 100.0,
    step_size: float = 0.01,
    jobs: int | None = None,
    systems_dir: Path = SYSTEMS_DIR,
    plots: bool = True,
    log=print,
    parameters: dict[str, Any] | None = None,
) -> list[Outcome]:
    """Run the matrix, then write metrics and figures; return the outcomes. ``parameters``:
    ``component.variable`` overrides applied to every run (after the scene's and the preset's sets)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    tasks = make_tasks(out, scenes, controllers, presets, stop_time, step_size, systems_dir, parameters)
    outcomes = run_matrix(tasks, jobs, log)
    wall = time.perf_counter() - t0
    rows = metric_rows(outcomes)
    csv_path, md_path = write_metrics(rows, out)
    figure_paths = figures(outcomes, out) if plots else []
    summary = {
        "wall_time_s": wall,
        "jobs": jobs or os.cpu_count(),
        "runs": [asdict(o) for o in outcomes],
        "metrics": [str(csv_path), str(md_path)],
        "figures": [str(p) for p in figure_paths],
    }
    (out / "compare.json").write_text(json.dumps(summary, indent=2, default=str) + "\n")
    if log is not None:
        failed = [o for o in outcomes if o.status != "completed"]
        log(f"{len(outcomes)} runs in {wall:.1f} s ({len(failed)} not completed); metrics: {md_path}; "
            f"{len(figure_paths)} figures under {out}")  # fmt: skip
    return outcomes


if __name__ == "__main__":  # pragma: no cover
    sys.exit(0 if all(o.status == "completed" for o in compare()) else 1)
