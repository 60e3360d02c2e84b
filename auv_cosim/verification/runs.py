"""The running step of the reproduction report: every co-simulation it rests on, and what each one measured.

* the comparison matrix (:func:`auv_cosim.compare.compare`: both scenes x DLISMC, PID, DLPID x the
  ``paper`` and ``tuned`` presets, every controller compensating the reaction torque, :data:`ALIKE`);
* the verification against the monolithic reference (:mod:`.agreement`), the ablation (:mod:`.ablation`)
  and the noise floor (:mod:`.noise`), in worker processes;
* the Monte Carlo study's results (``auv-cosim sweep studies/robustness.toml``), read from its file.

The result is plain data (lists and dicts of numbers and strings) that :mod:`.claims` evaluates and
``claims.json`` keeps. Provenance (:func:`git_info`, :func:`machine_info`) lives here too.
"""

from __future__ import annotations

import math
import os
import platform
import subprocess
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from auv_cosim.compare import compare
from auv_cosim.metrics import convergence_grid, tracking_errors
from auv_cosim.project import PROJECT_ROOT
from auv_cosim.scenarios import PAPER_CONTROLLERS as CONTROLLERS
from auv_cosim.scenarios import PAPER_SCENES as SCENES
from auv_cosim.scenarios import PRESETS

from . import ablation as ablation_mod
from . import agreement as agree
from . import claims as claims_mod
from . import noise as noise_mod

ALIKE = dict(ablation_mod.ALIKE)
"""The matrix's overrides: every controller compensates the reaction torque it models."""
MONTE_CARLO_COLUMNS = ("sample", "case", "draw", "status", *claims_mod.MONTE_CARLO_METRICS)


# ----------------------------------------------------------------------------------------- provenance
def git_info(root: Path = PROJECT_ROOT) -> dict[str, Any]:
    """The commit checked out and the tracked files that differ from it (``None`` outside a git checkout)."""

    def git(*args: str) -> str | None:
        try:
            proc = subprocess.run(["git", *args], cwd=root, capture_output=True, text=True, timeout=30)
        except (OSError, subprocess.SubprocessError):
            return None
        return proc.stdout.rstrip("\n") if proc.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    status = git("status", "--porcelain", "--untracked-files=no")
    dirty = sorted(line[3:] for line in status.splitlines() if len(line) > 3) if status else []
    return {"commit": commit, "modified_tracked_files": dirty}


def machine_info() -> dict[str, Any]:
    import fmpy
    import scipy

    return {
        "hostname": platform.node(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "fmpy": fmpy.__version__,
    }


def jsonable(value: Any) -> Any:
    """``value`` with NaN and infinities as null, tuples as lists and numpy scalars as Python numbers."""
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [jsonable(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


# ---------------------------------------------------------------------------------------------- matrix
def run_record(results: np.ndarray) -> dict[str, Any]:
    """What the report keeps of a run besides ``metrics.csv``: thrust and roll extras, and the convergence
    time of every coordinate under every definition of the grid."""
    errors = tracking_errors(results)
    return {"extras": claims_mod.run_extras(results), "convergence": convergence_grid(errors.time, errors.eta)}


def run_report_matrix(out: Path, stop_time: float, step_size: float, jobs: int | None, log) -> list[dict[str, Any]]:
    """The comparison matrix through ``auv_cosim.compare``; one entry per run, metrics from ``metrics.csv``."""
    from orchestrator import read_results

    outcomes = compare(out, SCENES, tuple(CONTROLLERS), PRESETS, stop_time, step_size, jobs, log=log,
                       parameters=ALIKE, force=True)  # fmt: skip
    metrics = claims_mod.read_metrics_csv(out / "metrics.csv")
    runs = []
    for outcome in outcomes:
        t = outcome.task
        label = CONTROLLERS[t.controller]
        results_dir = Path(t.out_dir)
        entry = {
            "preset": t.preset,
            "scene": t.scene,
            "controller": label,
            "kind": t.controller,
            "gains": t.gains,
            "status": outcome.status,
            "results": str(results_dir.relative_to(out)),
            "metrics": metrics.get((t.preset, t.scene, label), {}),
            "extras": {},
            "convergence": {},
        }
        if (results_dir / "results.csv").is_file():
            entry.update(run_record(read_results(results_dir)))
        runs.append(entry)
    kinds = list(CONTROLLERS)
    return sorted(runs, key=lambda r: (PRESETS.index(r["preset"]), r["scene"], kinds.index(r["kind"])))


# --------------------------------------------------------------------------- verification, ablation, noise
def verification_tasks(stop_time: float, step_size: float) -> list[tuple]:
    tasks = [(agree.relay_study, (c, stop_time, step_size)) for c in agree.relay_cases()]
    tasks += [
        (agree.rk4_order, (c, agree.ORDER_SUBSTEPS, stop_time, step_size))
        for c in (agree.ORDER_SMOOTH, agree.ORDER_NOMINAL)
    ]
    tasks += [(agree.agreement, (c, stop_time, step_size)) for c in agree.smooth_cases()]
    return tasks


def _case_entry(a: agree.Agreement) -> dict[str, Any]:
    c = a.case
    return {
        "scene": c.scene,
        "controller": CONTROLLERS[c.controller],
        "preset": c.preset,
        "max_position": a.max_position,
        "max_attitude": a.max_attitude,
        "first_above_tolerance": a.first_above_tolerance,
        "within_tolerance": a.within_tolerance,
        "replay_max_thrust_difference": a.replay_max_thrust_difference,
        "configuration_problems": a.configuration_problems,
        "cosim_wall_s": a.cosim_wall_s,
        "reference_wall_s": a.reference_wall_s,
    }


def verification_entries(results: Sequence[Any]) -> dict[str, Any]:
    cases, relay, order = [], [], []
    for r in results:
        if isinstance(r, agree.RelayStudy):
            entry = _case_entry(r.agreement)
            cases.append(entry)
            keys = ("position.iae", "position.final_rms", "tau_u.saturated_fraction")
            relay.append({
                **{k: entry[k] for k in ("scene", "controller", "preset")},
                "horizon_required": agree.RELAY_HORIZON[r.agreement.case.controller, r.agreement.case.preset],
                "horizon": {str(s): t for s, t in r.horizon.items()},
                "reference_drift": r.tolerance_drift,
                "reference_drift_first_above": r.tolerance_first_above,
                "local_position": r.local.position,
                "local_attitude": r.local.attitude,
                "local_applied": r.local.applied,
                "cosim_metrics": {k: r.agreement.cosim_metrics[k] for k in keys},
                "reference_metrics": {k: r.agreement.reference_metrics[k] for k in keys},
            })  # fmt: skip
        elif isinstance(r, agree.Order):
            order.append({
                "scene": r.case.scene,
                "controller": CONTROLLERS[r.case.controller],
                "preset": r.case.preset,
                "parameters": dict(r.case.parameters),
                "substeps": r.substeps,
                "errors": r.errors,
                "ratios": r.ratios,
                "successive": r.successive,
                "successive_ratios": r.successive_ratios,
                "reference_error": r.reference_error,
            })  # fmt: skip
        else:
            cases.append(_case_entry(r))

    def key(e: Mapping[str, Any]) -> tuple:
        return (e["scene"], e["controller"], e["preset"])

    return {
        "tolerance": agree.TOLERANCE,
        "rtol": agree.RTOL,
        "atol": agree.ATOL,
        "tight_rtol": agree.TIGHT_RTOL,
        "tight_atol": agree.TIGHT_ATOL,
        "tight_steps": agree.TIGHT_STEPS,
        "cases": sorted(cases, key=key),
        "relay": sorted(relay, key=key),
        "order": order,
    }


def ablation_entry(run: ablation_mod.AblationRun, result: Mapping[str, Any]) -> dict[str, Any]:
    c = run.case
    return {
        "study": run.study,
        "scene": c.scene,
        "controller": c.controller,
        "preset": c.preset,
        "factors": dict(run.factors),
        "parameters": dict(c.parameters),
        "metrics": result["metrics"],
        "roll_convergence": result["roll_convergence"],
    }


@dataclass
class Measured:
    """Everything the workers measured: verification, ablation (with the raw roll errors), noise reruns."""

    verification: dict[str, Any]
    ablation_results: list[tuple[ablation_mod.AblationRun, dict[str, Any]]]
    noise: list[dict[str, Any]] = field(default_factory=list)

    @property
    def ablation(self) -> list[dict[str, Any]]:
        return [ablation_entry(r, res) for r, res in self.ablation_results]


def run_workers(stop_time: float, step_size: float, jobs: int | None, log) -> Measured:
    """The verification, the ablation and the noise floor in ``jobs`` worker processes."""
    ablation_runs = ablation_mod.ablation_runs(SCENES)
    noise_runs = noise_mod.noise_runs(SCENES)
    tasks = verification_tasks(stop_time, step_size)
    n_ver = len(tasks)
    tasks += [(ablation_mod.run_ablation, (r, stop_time, step_size)) for r in ablation_runs]
    tasks += [(noise_mod.run_noise, (r, stop_time, step_size)) for r in noise_runs]
    log(f"verification, ablation and noise floor: {len(tasks)} tasks on {jobs or os.cpu_count()} worker(s)")
    t0 = time.perf_counter()
    results = agree.run_parallel(tasks, jobs)
    log(f"... done in {time.perf_counter() - t0:.1f} s")
    n_abl = n_ver + len(ablation_runs)
    return Measured(verification_entries(results[:n_ver]),
                    list(zip(ablation_runs, results[n_ver:n_abl], strict=True)), list(results[n_abl:]))  # fmt: skip


# ------------------------------------------------------------------------------------------ Monte Carlo
def read_monte_carlo(path: str | Path) -> dict[str, Any]:
    """The Monte Carlo study's results file, reduced to what the report evaluates: the study's description
    (cases with their system file and preset) and, per sample, its case, draw, status and metrics."""
    from orchestrator.sweeps.store import read_rows

    path = Path(path)
    meta, rows = read_rows(path)
    study = meta["study"]
    missing = [m for m in claims_mod.MONTE_CARLO_METRICS if m not in meta["columns"]]
    if missing:
        raise ValueError(f"{path}: the study recorded no {', '.join(missing)}: rerun it with the current study file")
    return {
        "file": path.name,
        "study": {
            "name": study["name"], "description": study.get("description", ""), "seed": study.get("seed"),
            "samples": study.get("samples"), "n_samples": study.get("n_samples"),
            "cases": [{"name": c["name"], "system": Path(c["system"]).name, "preset": c["preset"],
                       "stop_time": c["stop_time"], "step": c["step"]} for c in study["cases"]],
            "random": study.get("random", {}),
        },
        "rows": [{k: r.get(k) for k in MONTE_CARLO_COLUMNS} for r in rows],
    }  # fmt: skip


# --------------------------------------------------------------------------------------------- tuning
TUNING_KEYS = ("command", "date", "tuning_file", "description", "seed", "method", "population", "generations",
               "evaluations_per_case", "strategy", "mutation", "recombination", "cost", "cases", "wall_time_s",
               "tuning_time_s", "startup_s", "workers")  # fmt: skip
CASE_RESULT_KEYS = ("case", "best", "parameters", "cost", "terms", "best_evaluation", "evaluations", "ran",
                    "wall_time_s", "tuning_time_s")  # fmt: skip


TUNING_COPY = "tuning.json"
"""The name of the tuning summary's copy in the report's data folder."""


def read_tuning(path: str | Path) -> dict[str, Any]:
    """What the report keeps of ``auv-cosim tune``'s summary (``tune.json``): the tuning as run (file, seed,
    budget, cost, bounds, time), each controller's best gains and cost, and the check of the best gains and
    the hand presets on the Python FMUs in every scene (costs only)."""
    import json

    data = json.loads(Path(path).read_text())
    missing = [k for k in (*TUNING_KEYS, "cases_result", "cases_describe") if k not in data]
    if missing:
        raise ValueError(f"{path}: not the summary of `auv-cosim tune` (no {', '.join(missing)})")
    out = {k: data[k] for k in TUNING_KEYS}
    out["file"] = TUNING_COPY  # the name of its copy in the report, whatever the name it was read from
    out["cases_result"] = [{k: r[k] for k in CASE_RESULT_KEYS} for r in data["cases_result"]]
    out["cases_describe"] = data["cases_describe"]
    out["evaluation"] = [{k: e[k] for k in ("case", "gains", "scene", "status", "cost", "terms")}
                         for e in data.get("evaluation") or []]  # fmt: skip
    return out
