"""The paper's comparison matrix: scenes x controllers (x gain presets), run in parallel processes, then
the figure set per scene and the metrics table.

Layout of the output folder::

    OUT/<preset>/scene<k>/<controller>/results.csv, run.json, fmu.log
    OUT/<preset>/scene<k>/fig07_trajectory.png ...      (Figures 7-13 for Scene 1, 14-20 for Scene 2; figNN from
                                                          the scene's first_figure in scenes.toml)
    OUT/metrics.csv, OUT/metrics.md, OUT/compare.json
"""

from __future__ import annotations

import csv
import json
import os
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from orchestrator import CosimError, RunResult

from .metrics import (
    DEFAULT_BANDS,
    DEFAULT_DWELL,
    FINAL_WINDOW,
    TRACKING_LIMIT,
    markdown_table,
    run_metrics,
    thrust_limit,
    tracks,
)
from .project import SYSTEMS_DIR
from .scenarios import CONTROLLERS, PRESETS, SCENES, Scenario, preset_file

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
    """One task of the matrix and how its run ended: the engine's one result type
    (:class:`orchestrator.run_record.RunResult`, without the recorded values, which stay in the worker),
    with the task and the metrics that compare adds."""

    task: Task
    run: RunResult
    metrics: dict | None = None  # run_metrics of what was recorded, computed in the worker

    @property
    def status(self) -> str:
        return self.run.status

    @property
    def wall_time(self) -> float:
        return self.run.wall_time

    @property
    def steps(self) -> int:
        return self.run.steps

    @property
    def error(self) -> str | None:
        """The run's error as one line (file, component, variable, time: message), or None."""
        return str(self.run.error) if self.run.error is not None else None

    def as_dict(self) -> dict[str, Any]:
        """The outcome as compare.json writes it (one entry of ``runs``)."""
        return {"task": asdict(self.task), "status": self.status, "wall_time": self.wall_time, "steps": self.steps,
                "error": self.error, "metrics": self.metrics}  # fmt: skip


def ended_without_running(task: Task, status: str, wall_time: float, steps: int, message: str) -> Outcome:
    """The outcome of a task whose run returned no result (its process crashed or was killed; it never started)."""
    return Outcome(task, RunResult(status, steps, None, wall_time, CosimError(message)))


def make_tasks(
    out: Path,
    scenes: Sequence[int] = SCENES,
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


def run_task(task: Task, observers: Sequence = ()) -> Outcome:
    """One co-simulation (in a worker process); never raises for a failing run: it is reported in the outcome."""
    from orchestrator.execution import RunSettings, run_system

    run = run_system(
        task.system,
        settings=RunSettings(stop_time=task.stop_time, step_size=task.step_size),
        parameter_sets=task.parameter_sets,
        parameters=task.parameters,
        out_dir=task.out_dir,
        observers=observers,
    )
    outcome = Outcome(task, replace(run, results=None))  # the values stay here, in the worker: the parent's
    if run.results is not None and len(run.results) >= 2:  # share stays small
        outcome.metrics = run_metrics(run.results, thrust_limit(run.info))
    return outcome


def _supervised_task(task: Task, heartbeat) -> tuple[int, Outcome]:
    """The child side of one task of :func:`run_matrix`."""
    outcome = run_task(task, observers=[heartbeat])
    return (130 if outcome.status == "interrupted" else 0), outcome


class MatrixInterrupted(KeyboardInterrupt):
    """The matrix was interrupted (``signum``); ``outcomes``: every task's, in order (``not run`` for those that
    never started)."""

    def __init__(self, signum: int, outcomes: list[Outcome]) -> None:
        super().__init__(signum)
        self.signum = signum
        self.outcomes = outcomes


GRACE_SECONDS = 10.0
"""After Ctrl-C, how long the runs under way have to stop cleanly before they are killed."""


def run_matrix(tasks: Sequence[Task], jobs: int | None = None, log=print) -> list[Outcome]:
    """Run the tasks in at most ``jobs`` supervised processes (default: one per core), one process per task
    (:mod:`orchestrator.supervision`: a task whose process crashes is recorded as ``crashed``); the outcomes in
    the order of the tasks. On Ctrl-C or SIGTERM no task is started any more, the runs under way stop as
    ``interrupted`` (and are killed if they do not within :data:`GRACE_SECONDS`, or at a third signal), the
    tasks not started are reported ``not run``, and :class:`MatrixInterrupted` is raised once every process
    has ended."""
    from orchestrator.supervision import Supervisor

    jobs = max(1, jobs or os.cpu_count() or 1)
    done: dict[int, Outcome] = {}
    pending = list(enumerate(tasks))
    with Supervisor() as supervisor:
        deadline = None
        while (pending and not supervisor.signum) or supervisor.running:
            while pending and len(supervisor.running) < jobs and not supervisor.signum:
                index, task = pending.pop(0)
                supervisor.start(_supervised_task, (task,), out_dir=task.out_dir, tag=index,
                                 record={"system": task.system, "parameter_sets": task.parameter_sets})  # fmt: skip
            if supervisor.signum and deadline is None:
                deadline = time.monotonic() + GRACE_SECONDS
            timeout = None if deadline is None else max(0.0, deadline - time.monotonic())
            for child in supervisor.wait(timeout=timeout if timeout is not None else 1.0):
                task = tasks[child.tag]
                outcome = child.payload
                if outcome is None:  # killed, crashed, or interrupted after its run had ended
                    status = "interrupted" if supervisor.signum else "crashed"
                    crash = child.crash or {"message": f"the task's process ended with status {child.exitcode}"}
                    outcome = ended_without_running(task, status, time.monotonic() - child.started,
                                                    int(crash.get("steps", 0)), crash["message"])  # fmt: skip
                done[child.tag] = outcome
                _report(log, len(done), len(tasks), outcome)
            if deadline is not None and time.monotonic() >= deadline:
                supervisor.kill_all()
        for index, task in pending:
            done[index] = ended_without_running(task, "not run", 0.0, 0, "interrupted before it started")
    # In the order of the tasks (each outcome carries a copy of its task from the worker: match by index).
    outcomes = [done[i] for i in range(len(tasks))]
    if supervisor.signum:
        raise MatrixInterrupted(supervisor.signum, outcomes)
    return outcomes


def _report(log, k: int, n: int, outcome: Outcome) -> None:
    if log is None:
        return
    t = outcome.task
    line = f"[{k}/{n}] {t.preset:6s} scene {t.scene} {CONTROLLERS.get(t.controller, t.controller):7s} {outcome.status}"
    line += f" in {outcome.wall_time:.1f} s"
    if outcome.error:
        line += f": {outcome.error}"
    log(line)


RUN_COLUMNS = ("preset", "scene", "controller", "gains", "status", "quantity")
"""The columns of metrics.csv that say which run and quantity a row is of; the others are metrics."""


def metric_rows(outcomes: Sequence[Outcome]) -> list[dict]:
    """One row per (preset, scene, controller, quantity) with every metric (blank where not defined); a run
    without metrics (it failed or crashed before recording two points) keeps one row with its status and no
    quantity, so that it is not missing from the table."""
    rows = []
    for outcome in outcomes:
        t = outcome.task
        run = {"preset": t.preset, "scene": t.scene, "controller": CONTROLLERS.get(t.controller, t.controller),
               "gains": t.gains, "status": outcome.status}  # fmt: skip
        for quantity, values in (outcome.metrics or {"": {}}).items():
            rows.append({**run, "quantity": quantity, **{m: values.get(m, "") for m in METRIC_COLUMNS}})
    return rows


def write_metrics(rows: Sequence[dict], out: Path) -> tuple[Path, Path]:
    from orchestrator.outputs import open_text, write_atomic

    csv_path, md_path = out / "metrics.csv", out / "metrics.md"
    fields = [*RUN_COLUMNS, *METRIC_COLUMNS]
    with open_text(csv_path) as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        for row in rows:
            writer.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in row.items()})
    write_atomic(md_path, summary_markdown(rows))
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
            entry["sat"] = max(entry.get("sat", 0.0), 100.0 * row["saturated_fraction"])
            entry[f"effort_{kind}"] = entry.get(f"effort_{kind}", 0.0) + row["effort"]
            entry[f"chatter_{kind}"] = entry.get(f"chatter_{kind}", 0.0) + row["chattering"]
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


def figures(outcomes: Sequence[Outcome], out: Path, log=None) -> list[Path]:
    """The figure set of every (preset, scene) from the saved results; ``log`` hears of each set as it starts
    (a few seconds each)."""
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
    for k, ((preset, scene), runs) in enumerate(groups.items(), 1):
        if log is not None:
            log(f"figures [{k}/{len(groups)}]: {preset} gains, scene {scene} ({len(runs)} runs)")
        paths += scene_figures(runs, scene, out / preset / f"scene{scene}", title_suffix=f"{preset} gains")
    return paths


COMPARE_FILES = ("metrics.csv", "metrics.md", "compare.json")
"""What compare writes at the top of its folder."""
SCENE_FILES = ("fig*.png", "animation.gif", "animation.mp4")
"""What it writes beside the runs of a scene (the figure set, the animation of --animate)."""


def previous_outputs(out: Path) -> list[Path]:
    """Every file a previous compare wrote into ``out``: its metrics and compare.json, and under
    ``<preset>/scene<k>/`` (for the presets of :data:`~auv_cosim.scenarios.PRESETS`) the figures, the animation
    and each run folder's files (results.csv, run.json, fmu.log). Nothing else in ``out`` is a compare's."""
    from orchestrator.outputs import RUN_FILES, previous_run_files

    files = previous_run_files(out, COMPARE_FILES)
    for preset in PRESETS:
        folder = out / preset
        if not folder.is_dir() or folder.is_symlink():
            continue
        for scene_dir in sorted(p for p in folder.glob("scene*") if p.is_dir() and not p.is_symlink()):
            files += [p for pattern in SCENE_FILES for p in sorted(scene_dir.glob(pattern)) if not p.is_dir()]
            for run_dir in sorted(p for p in scene_dir.iterdir() if p.is_dir() and not p.is_symlink()):
                files += previous_run_files(run_dir, RUN_FILES)
    return files


def compare(
    out: str | Path = "results",
    scenes: Sequence[int] = SCENES,
    controllers: Sequence[str] = tuple(CONTROLLERS),
    presets: Sequence[str] = ("paper",),
    stop_time: float = 100.0,
    step_size: float = 0.01,
    jobs: int | None = None,
    systems_dir: Path = SYSTEMS_DIR,
    plots: bool = True,
    log=print,
    parameters: dict[str, Any] | None = None,
    force: bool = False,
) -> list[Outcome]:
    """Run the matrix, then write metrics and figures; return the outcomes. ``parameters``:
    ``component.variable`` overrides applied to every run (after the scene's and the preset's sets). ``out`` is
    locked while the matrix runs (a second compare into it is refused); a folder that holds a previous
    compare's output (:func:`previous_outputs`) is refused unless ``force``, which removes those files and only
    those, so that no stale figure or run sits beside the new ones. On Ctrl-C the metrics and compare.json of
    what finished are written, then :class:`MatrixInterrupted` propagates."""
    from orchestrator.outputs import OutputError, prepare_folder, remove_files, write_atomic

    out = Path(out)
    lock = prepare_folder(out, force=False, files=(), what="compare")
    try:
        previous = previous_outputs(out)
        if previous and not force:
            names = ", ".join(sorted({p.name for p in previous})[:4])
            raise OutputError(f"holds the output of a previous compare ({len(previous)} files: {names}, ...): "
                              "--force to replace them (only what compare writes), or --out another folder",
                              file=out)  # fmt: skip
        remove_files(previous)
    except BaseException:
        lock.release()
        raise
    try:
        t0 = time.perf_counter()
        # absolute: an FMU of a task may chdir() before the task opens its outputs
        tasks = make_tasks(out.absolute(), scenes, controllers, presets, stop_time, step_size, systems_dir.absolute(),
                           parameters)  # fmt: skip
        interrupted = None
        try:
            outcomes = run_matrix(tasks, jobs, log)
        except MatrixInterrupted as exc:
            interrupted, outcomes = exc, exc.outcomes
        wall = time.perf_counter() - t0
        rows = metric_rows(outcomes)
        csv_path, md_path = write_metrics(rows, out)
        figure_paths = figures(outcomes, out, log) if plots and interrupted is None else []
        drawing = time.perf_counter() - t0 - wall
        summary = {
            "wall_time_s": wall,
            "jobs": jobs or os.cpu_count(),
            "interrupted": interrupted is not None,
            "runs": [o.as_dict() for o in outcomes],
            "metrics": [str(csv_path), str(md_path)],
            "figures": [str(p) for p in figure_paths],
        }
        write_atomic(out / "compare.json", json.dumps(summary, indent=2, default=str) + "\n")
    finally:
        lock.release()
    if interrupted is not None:
        if log is not None:
            done = sum(o.status == "completed" for o in outcomes)
            log(f"compare interrupted: {done} of {len(outcomes)} runs completed; metrics of those in {md_path}")
        raise interrupted
    if log is not None:
        failed = [o for o in outcomes if o.status != "completed"]
        log(f"{len(outcomes)} runs in {wall:.1f} s ({len(failed)} not completed); metrics: {md_path}; "
            f"{len(figure_paths)} figures in {drawing:.1f} s under {out}")  # fmt: skip
    return outcomes


if __name__ == "__main__":  # pragma: no cover
    sys.exit(0 if all(o.status == "completed" for o in compare()) else 1)
