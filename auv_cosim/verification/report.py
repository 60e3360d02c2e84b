"""The reproduction report: run everything afresh, evaluate the paper's claims, write and render them.

``python -m auv_cosim.verification.report --out DIR`` (or ``auv-cosim report --out DIR``):

1. runs the comparison matrix (:func:`auv_cosim.compare.compare`: both scenes x DLISMC, PID, DLPID with
   the ``paper`` and the ``tuned`` presets) into ``DIR/matrix``, with its figures and ``metrics.csv``;
2. runs the ablation (:mod:`auv_cosim.verification.ablation`) and the verification against the monolithic reference
   (:mod:`auv_cosim.verification.agreement`) in worker processes;
3. evaluates the paper's claims (:mod:`auv_cosim.verification.claims`) from ``metrics.csv``, the runs' ``results.csv``
   and the ablation's metrics, and writes ``DOCS/reproduction/claims.json`` (every number of the report,
   with the command, date, machine and git commit), ``metrics.csv``, ``ablation.csv`` and the figures;
4. renders ``DOCS/REPRODUCTION.md`` from ``claims.json`` alone (:func:`render`), so the committed report
   can be checked against the committed data.

``DOCS`` defaults to the project's ``docs/``. Never edit the outputs by hand: rerun the command.
"""

from __future__ import annotations

import argparse
import csv
import datetime as _dt
import json
import math
import os
import platform
import re
import shutil
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from auv_core.names import AXES
from auv_cosim.compare import compare
from auv_cosim.project import PROJECT_ROOT
from auv_cosim.scenarios import CONTROLLERS, PRESETS, SCENES, preset_file

from . import ablation as ablation_mod
from . import agreement as agree
from . import claims as claims_mod
from . import paper_claims
from .options import DEFAULT_DOCS, add_arguments, command_line

REPORT_NAME = "REPRODUCTION.md"
DATA_DIR = "reproduction"
SCHEMA = 1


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


# ------------------------------------------------------------------------------------------------ runs
def run_matrix(out: Path, stop_time: float, step_size: float, jobs: int | None, log) -> list[dict[str, Any]]:
    """The comparison matrix through ``auv_cosim.compare``; one entry per run, metrics from ``metrics.csv``."""
    from orchestrator.results import read_results

    outcomes = compare(out, SCENES, tuple(CONTROLLERS), PRESETS, stop_time, step_size, jobs, log=log)
    metrics = claims_mod.read_metrics_csv(out / "metrics.csv")
    runs = []
    for outcome in outcomes:
        t = outcome.task
        label = CONTROLLERS[t.controller]
        key = (t.preset, t.scene, label)
        results_dir = Path(t.out_dir)
        entry = {
            "preset": t.preset,
            "scene": t.scene,
            "controller": label,
            "kind": t.controller,
            "gains": preset_file(t.controller, t.preset)[1],
            "status": outcome.status,
            "results": str(results_dir.relative_to(out)),
            "metrics": metrics.get(key, {}),
            "extras": {},
        }
        if (results_dir / "results.csv").is_file():
            entry["extras"] = claims_mod.run_extras(read_results(results_dir))
        runs.append(entry)
    # In the report's order: presets, then scenes, then controllers.
    kinds = list(CONTROLLERS)
    return sorted(runs, key=lambda r: (PRESETS.index(r["preset"]), r["scene"], kinds.index(r["kind"])))


def _verification_tasks(stop_time: float, step_size: float) -> list[tuple]:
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
            relay.append(
                {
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
                }
            )
        elif isinstance(r, agree.Order):
            order.append(
                {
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
                }
            )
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
    }


# --------------------------------------------------------------------------------------------- figures
def _figure_paths(out: Path, docs: Path) -> dict[str, dict[str, list[str]]]:
    """Copy compare's figures under DOCS/reproduction/<preset>/scene<k>/; paths relative to DOCS."""
    figures: dict[str, dict[str, list[str]]] = {}
    for preset in PRESETS:
        for scene in SCENES:
            source = out / preset / f"scene{scene}"
            target = docs / DATA_DIR / preset / f"scene{scene}"
            target.mkdir(parents=True, exist_ok=True)
            names = []
            for png in sorted(source.glob("fig*.png")):
                shutil.copyfile(png, target / png.name)
                names.append((target / png.name).relative_to(docs).as_posix())
            figures.setdefault(preset, {})[str(scene)] = names
    return figures


def _roll_figures(ablation_results: Sequence[tuple], docs: Path) -> list[str]:
    """Roll error with and without compensation (propeller reaction torque), per scene."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    paths = []
    colours = {"dlismc": "tab:red", "pid": "tab:blue", "dlpid": "tab:green"}
    for scene in SCENES:
        fig, axes = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
        for run, result in ablation_results:
            f = dict(run.factors)
            if run.study != "reaction_torque" or run.case.scene != scene or f["mode"] != "propeller":
                continue
            ax = axes[0] if run.case.preset == "paper" else axes[1]
            style = "-" if f["compensation"] else ":"
            label = f"{CONTROLLERS[run.case.controller]} ({'with' if f['compensation'] else 'without'} comp.)"
            ax.plot(
                result["time"], result["roll_error"], style, color=colours[run.case.controller], lw=0.9, label=label
            )
        for ax, preset in zip(axes, PRESETS, strict=True):
            ax.set_ylabel(r"$e_\phi$ [rad]")
            ax.set_title(f"roll error under propeller reaction torque, scene {scene}, {preset} presets", fontsize=9)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7, ncol=3, loc="upper right")
        axes[-1].set_xlabel("time [s]")
        fig.tight_layout()
        path = docs / DATA_DIR / "ablation" / f"roll_compensation_scene{scene}.png"
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path.relative_to(docs).as_posix())
    return paths


def _chattering_figure(out: Path, docs: Path, stop_time: float) -> str:
    """tau_u and tau_q of DLISMC with the paper's and the tuned gains over a short window (Scene 1)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from orchestrator.results import read_results

    start = 0.5 * stop_time
    width = min(2.0, 0.1 * stop_time)
    fig, axes = plt.subplots(2, 1, figsize=(8, 4.5), sharex=True)
    for preset, colour in (("paper", "tab:red"), ("tuned", "tab:purple")):
        r = read_results(out / preset / "scene1" / "dlismc")
        window = (r["time"] >= start) & (r["time"] <= start + width)
        for ax, axis in zip(axes, ("u", "q"), strict=True):
            ax.step(
                r["time"][window],
                r[f"controller.tau_{axis}"][window],
                where="post",
                color=colour,
                lw=0.9,
                label=f"DLISMC {preset}",
            )
            ax.set_ylabel(rf"$\tau_{axis}$ [{'N' if axis == 'u' else 'N m'}]")
            ax.grid(alpha=0.3)
    axes[0].set_title(f"DLISMC thrust, scene 1, t in [{start:g}, {start + width:g}] s", fontsize=9)
    axes[0].legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("time [s]")
    fig.tight_layout()
    path = docs / DATA_DIR / "chattering_scene1.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path.relative_to(docs).as_posix()


def _write_ablation_csv(entries: Sequence[Mapping[str, Any]], path: Path) -> None:
    metric_names = list(ablation_mod.METRICS)
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow(["study", "scene", "controller", "preset", "factors", "parameters", *metric_names])
        for e in entries:
            writer.writerow(
                [
                    e["study"],
                    e["scene"],
                    e["controller"],
                    e["preset"],
                    json.dumps(jsonable(e["factors"]), sort_keys=True),
                    json.dumps(jsonable(e["parameters"]), sort_keys=True),
                    *(repr(e["metrics"].get(m, math.nan)) for m in metric_names),
                ]
            )


# ---------------------------------------------------------------------------------------------- claims
def evaluate(
    runs: Sequence[Mapping[str, Any]], ablation: Sequence[Mapping[str, Any]], stop_time: float
) -> dict[str, Any]:
    """Every claim section from the matrix runs and the ablation entries."""
    by_key = {(r["preset"], r["scene"], r["controller"]): r["metrics"] for r in runs}
    extras = {(r["preset"], r["scene"], r["controller"]): r["extras"] for r in runs}
    roll = claims_mod.roll_claims(ablation)
    sections = {
        "convergence": claims_mod.convergence_claims(by_key, stop_time, PRESETS),
        "thrust": claims_mod.thrust_claims(by_key, extras),
        "roll": roll,
        "roll_verdicts": claims_mod.roll_verdicts(roll),
        "robustness": claims_mod.robustness_claims(ablation),
        "eps": claims_mod.eps_evidence(ablation),
    }
    sections["summary"] = claims_mod.summary(sections)
    return sections


def generate(
    out: Path,
    docs: Path = DEFAULT_DOCS,
    stop_time: float = 100.0,
    step_size: float = 0.01,
    jobs: int | None = None,
    command: str = "",
    log=print,
) -> dict[str, Any]:
    """Run everything and write the report; return the claims as written to ``claims.json``."""
    wall0 = time.perf_counter()
    out = Path(out)
    docs = Path(docs)
    started = _dt.datetime.now(_dt.UTC)
    data = docs / DATA_DIR
    if data.exists():
        shutil.rmtree(data)  # nothing of an older run may survive into this one
    data.mkdir(parents=True)
    matrix_dir = out / "matrix"
    log(f"comparison matrix into {matrix_dir}")
    runs = run_matrix(matrix_dir, stop_time, step_size, jobs, log)

    ablation_runs = ablation_mod.ablation_runs(SCENES)
    tasks = _verification_tasks(stop_time, step_size)
    tasks += [(ablation_mod.run_ablation, (r, stop_time, step_size)) for r in ablation_runs]
    log(f"verification and ablation: {len(tasks)} tasks on {jobs or os.cpu_count()} worker(s)")
    t0 = time.perf_counter()
    results = agree.run_parallel(tasks, jobs)
    log(f"... done in {time.perf_counter() - t0:.1f} s")
    n_ver = len(tasks) - len(ablation_runs)
    verification = verification_entries(results[:n_ver])
    ablation_results = list(zip(ablation_runs, results[n_ver:], strict=True))
    ablation = [ablation_entry(r, res) for r, res in ablation_results]

    figures = _figure_paths(matrix_dir, docs)
    extra_figures = {
        "roll": _roll_figures(ablation_results, docs),
        "chattering": _chattering_figure(matrix_dir, docs, stop_time),
    }
    shutil.copyfile(matrix_dir / "metrics.csv", data / "metrics.csv")
    _write_ablation_csv(ablation, data / "ablation.csv")

    sections = evaluate(runs, ablation, stop_time)
    claims = {
        "schema": SCHEMA,
        "generated": {
            "command": command,
            "date": started.isoformat(timespec="seconds"),
            "machine": machine_info(),
            "git": git_info(),
            "stop_time": stop_time,
            "step_size": step_size,
            "jobs": jobs or os.cpu_count(),
            "wall_time_s": time.perf_counter() - wall0,
        },
        "paper": {
            "citation": paper_claims.CITATION,
            "statements": paper_claims.STATEMENTS,
            "bands": paper_claims.CONVERGENCE_BANDS,
            "thrust_limit": paper_claims.THRUST_LIMIT,
        },
        "criteria": {
            **claims_mod.CRITERIA,
            "transient_fraction": claims_mod.TRANSIENT_FRACTION,
            "jump_fraction": claims_mod.JUMP_FRACTION,
        },
        "facts": claims_mod.preset_facts(),
        "runs": runs,
        "figures": figures,
        "extra_figures": extra_figures,
        "ablation_design": {
            "reaction_torque_modes": list(ablation_mod.REACTION_TORQUE_MODES),
            "reaction_torque_controllers": [list(c) for c in ablation_mod.REACTION_TORQUE_CONTROLLERS],
            "model_groups": {k: list(v) for k, v in ablation_mod.MODEL_GROUPS.items()},
            "model_factors": list(ablation_mod.MODEL_FACTORS),
            "eps_factors": list(ablation_mod.EPS_FACTORS),
        },
        "ablation": ablation,
        "verification": verification,
        **sections,
    }
    text = json.dumps(jsonable(claims), indent=1, sort_keys=False) + "\n"
    (data / "claims.json").write_text(text)
    stored = json.loads(text)  # render from what was written, exactly as a reader of claims.json would
    (docs / REPORT_NAME).write_text(render(stored))
    log(f"wrote {docs / REPORT_NAME} and {data} in {time.perf_counter() - wall0:.1f} s")
    return stored


# --------------------------------------------------------------------------------------------- render
def _num(value: Any, spec: str = ".3g", missing: str = "n/c") -> str:
    if value is None:
        return missing
    if isinstance(value, bool):
        return "yes" if value else "no"
    return format(value, spec)


def _g(value: float) -> str:
    """A number in %g, exponents without padding: 1e-6, not 1e-06."""
    return re.sub(r"e([+-])0*(\d)", lambda m: "e" + ("-" if m.group(1) == "-" else "") + m.group(2), f"{value:g}")


def _pct(value: float | None, bound: str = "exact") -> str:
    if value is None:
        return "n/a"
    prefix = {"lower": ">= ", "upper": "<= "}.get(bound, "")
    return f"{prefix}{value:.1f} %"


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return lines + [""]


def _run(claims: Mapping[str, Any], preset: str, scene: int, controller: str) -> Mapping[str, Any]:
    for r in claims["runs"]:
        if (r["preset"], r["scene"], r["controller"]) == (preset, scene, controller):
            return r
    raise KeyError((preset, scene, controller))


def _counts(counts: Mapping[str, int]) -> str:
    return ", ".join(f"{n} {v}" for v, n in sorted(counts.items())) or "none"


def render(claims: Mapping[str, Any]) -> str:
    """The Markdown report from ``claims.json`` (its only input: every number below comes from there)."""
    g = claims["generated"]
    T = g["stop_time"]
    lines: list[str] = []
    add = lines.append
    git = g["git"]
    dirty = git["modified_tracked_files"]
    m = g["machine"]
    add("# Reproduction report: Ju, Cai, Liu, Zhang (2024) with auv-cosim")
    add("")
    add("<!-- Generated by verification/report.py from docs/reproduction/claims.json. Do not edit: rerun it. -->")
    add("")
    add(
        f"Generated by `{g['command']}` on {g['date']} (UTC), wall time {g['wall_time_s']:.0f} s with "
        f"{g['jobs']} worker process(es), on `{m['hostname']}` ({m['platform']}, {m['cpus']} CPUs, Python "
        f"{m['python']}, numpy {m['numpy']}, scipy {m['scipy']}, fmpy {m['fmpy']}), at git commit "
        f"`{git['commit']}`"
        + (
            f" with uncommitted changes to {', '.join(f'`{f}`' for f in dirty)}."
            if dirty
            else " with no uncommitted changes to tracked files."
        )
    )
    add("")
    add(
        f"Paper: {claims['paper']['citation']}. Spec: `../shared/spec/MODEL.md` (stands over the paper). "
        f"Every number below was computed by that run and formatted by code; the data are in "
        f"[`reproduction/claims.json`](reproduction/claims.json) (all of it), "
        f"[`reproduction/metrics.csv`](reproduction/metrics.csv) (the comparison matrix, as "
        f"`auv_cosim.compare` saved it) and [`reproduction/ablation.csv`](reproduction/ablation.csv)."
    )
    add("")
    add(
        f"Runs: {T:g} s at a communication step of {g['step_size'] * 1000:g} ms, Gauss-Seidel master, the stand-in "
        "vehicle of MODEL.md section 6 (the paper's vehicle data are unpublished), the paper's disturbance and "
        "initial state. Presets: `paper` = Table 2 (with the eps MODEL.md 7.1 prescribes, the paper gives none); "
        "`tuned` = MODEL.md 7.1 / 7.3 (PID has no tuned preset: its `tuned` runs use the Table 2 gains). "
        f"Convergence time: the first time after which |e| stays within {claims['paper']['bands']['x']:g} m "
        f"(or {claims['paper']['bands']['phi']:g} rad) to the end of the run (MODEL.md section 9); `n/c`: never."
    )
    add("")

    # ---- summary
    s = claims["summary"]
    add("## Summary")
    add("")
    rows = [
        [
            "DLISMC converges faster than DLPID and PID (x, y, z; both scenes), `paper` presets",
            _counts(_verdicts(claims["convergence"], preset="paper")),
        ],
        ["... the same with the `tuned` presets", _counts(_verdicts(claims["convergence"], preset="tuned"))],
        ["thrust within +-200 N and smooth (every run)", _counts(s["thrust"])],
        ["roll under reaction torque (DLPID cannot, DLISMC can; compensation helps)", _counts(s["roll_verdicts"])],
        [
            "robust to +-20 % model error (final RMS within "
            f"{claims['criteria']['robust_final_rms_factor']:g}x nominal)",
            _counts(s["robustness"]),
        ],
    ]
    lines += _table(["claim (MODEL.md section 9)", "our verdicts"], rows)
    lines += _verification_summary(claims)

    lines += _verification_section(claims)
    lines += _convergence_section(claims)
    lines += _thrust_section(claims)
    lines += _roll_section(claims)
    lines += _ablation_section(claims)
    lines += _per_run_section(claims)
    lines += _not_reproduced_section(claims)
    return "\n".join(lines).rstrip() + "\n"


def _verdicts(entries, **match) -> dict[str, int]:
    counts: dict[str, int] = {}
    for e in entries:
        if all(e.get(k) == v for k, v in match.items()):
            counts[e["verdict"]] = counts.get(e["verdict"], 0) + 1
    return counts


def _verification_summary(claims) -> list[str]:
    v = claims["verification"]
    relay = {(r["scene"], r["controller"], r["preset"]) for r in v["relay"]}
    within = [c for c in v["cases"] if c["within_tolerance"]]
    outside = [c for c in v["cases"] if not c["within_tolerance"]]
    smooth_outside = [c for c in outside if (c["scene"], c["controller"], c["preset"]) not in relay]
    text = (
        f"Verification: {len(within)} of {len(v['cases'])} scene x controller x preset runs agree with the "
        f"independent monolithic reference to {_g(v['tolerance'])} m and rad over the whole run"
    )
    if outside and not smooth_outside:
        text += (
            f"; the {len(outside)} others are the relay-like presets, for which two accurate references part "
            "as well (next section)."
        )
    elif smooth_outside:
        text += (
            "; **not within it: "
            + ", ".join(f"scene {c['scene']} {c['controller']} `{c['preset']}`" for c in smooth_outside)
            + "** (next section)."
        )
    else:
        text += "."
    return [text, ""]


def _verification_section(claims) -> list[str]:
    v = claims["verification"]
    lines = ["## Verification: the co-simulation against a monolithic reference", ""]
    lines.append(
        "`verification/monolithic.py` runs the same closed loop without FMI and without the plant's RK4: at "
        "t_n the controller core samples plant and reference and its thrust is held over [t_n, t_n+1), the "
        "disturbance is sampled at t_n and held, the plant clips the thrust and the reaction torque follows "
        "from the clipped thrust; between samples `scipy.integrate.solve_ivp` (DOP853) integrates "
        f"`auv_core.plant.state_derivative` at rtol {_g(v['rtol'])}, atol {_g(v['atol'])}. The equations are "
        "`auv_core`'s; the integration and the orchestration are independent of the co-simulation's. "
        "`replay`: the largest difference between the controller FMU's thrust and the controller core fed "
        "with the inputs the master delivered (0 = bit for bit)."
    )
    lines.append("")
    rows = []
    for c in v["cases"]:
        rows.append(
            [
                str(c["scene"]),
                c["controller"],
                c["preset"],
                _num(c["max_position"], ".2e"),
                _num(c["max_attitude"], ".2e"),
                _num(c["first_above_tolerance"], ".2f", "never"),
                "yes" if c["within_tolerance"] else "**no**",
                _num(c["replay_max_thrust_difference"], ".1e"),
                "none" if not c["configuration_problems"] else "; ".join(c["configuration_problems"]),
            ]
        )
    lines += _table(
        [
            "scene",
            "controller",
            "preset",
            "max abs position diff. [m]",
            "max abs attitude diff. [rad]",
            f"first t above {_g(v['tolerance'])} [s]",
            "within",
            "replay",
            "configuration",
        ],
        rows,
    )
    if v["relay"]:
        lines.append(
            f"**The relay-like presets.** DLISMC `paper` (alpha2/alpha1 = {_ratio(claims)}: u_d, v_d, w_d = "
            f"+-{claims['facts']['dlismc_nu_d_max_linear']:g} m/s by the sign of a position error) and DLPID "
            f"`paper` (P_y = {claims['facts']['dlpid_paper']['Kp_y']:g} outer, P_v = "
            f"{claims['facts']['dlpid_paper']['Kp_v']:g} inner: tau_v switches between the limits) decide each "
            "sample by the side of a switch the state lies on. Two accurate references, the reference and a tight "
            f"one (rtol {_g(v['tight_rtol'])}, atol {_g(v['tight_atol'])}, at least {v['tight_steps']} solver steps "
            f"per communication step), part too (table): agreement to {_g(v['tolerance'])} over the whole "
            "run is not a property any solver has for these cases. What holds instead: the agreement up to the "
            "horizon in the table (which grows when the plant's RK4 is refined, so the parting is seeded by "
            "integration error, not by a difference in the system), every single step (the co-simulation's step "
            "from x_n against the exact flow from x_n under the input it held), and the run's statistics."
        )
        lines.append("")
        rows = []
        for r in v["relay"]:
            h = r["horizon"]
            cm, rm = r["cosim_metrics"], r["reference_metrics"]
            rows.append(
                [
                    str(r["scene"]),
                    r["controller"],
                    r["preset"],
                    _num(h.get("1"), ".2f", "never"),
                    _num(h.get("4"), ".2f", "never"),
                    f"{r['horizon_required']:g}",
                    _num(r["reference_drift"], ".2e"),
                    _num(r["reference_drift_first_above"], ".2f", "never"),
                    f"{_num(r['local_position'], '.1e')} / {_num(r['local_attitude'], '.1e')}",
                    f"{_num(cm['position.iae'], '.4g')} / {_num(rm['position.iae'], '.4g')}",
                    f"{_num(cm['position.final_rms'], '.3g')} / {_num(rm['position.final_rms'], '.3g')}",
                ]
            )
        lines += _table(
            [
                "scene",
                "controller",
                "preset",
                f"{_g(v['tolerance'])} kept until [s], 1 RK4 substep",
                "... 4 substeps",
                "required [s]",
                "reference vs tight reference: max diff.",
                "... first t above 1e-6 [s]",
                "max one-step error pos. [m] / att. [rad]",
                "position IAE co-sim / ref. [m s]",
                "final-20 s RMS co-sim / ref. [m]",
            ],
            rows,
        )
    for o in v["order"]:
        smooth = bool(o["parameters"])
        what = ", ".join(f"{k} = {val:g}" for k, val in o["parameters"].items()) or "the nominal plant"
        lines.append(
            f"**RK4 order** ({o['controller']} `{o['preset']}`, scene {o['scene']}, {what}): the largest "
            "position/attitude difference to the reference for "
            + ", ".join(f"{s} substep(s): {_num(e, '.3e')}" for s, e in zip(o["substeps"], o["errors"], strict=True))
            + "; ratios per halving "
            + ", ".join(_num(r, ".1f") for r in o["ratios"])
            + " (successive differences: "
            + ", ".join(_num(r, ".1f") for r in o["successive_ratios"])
            + "); "
            f"the reference's own error (against the tight reference, rtol {_g(v['tight_rtol'])} with "
            f"{v['tight_steps']} steps per interval) is "
            f"{_num(o['reference_error'], '.1e')}. "
            + (
                "RK4 predicts 16 per halving for a smooth right-hand side."
                if smooth
                else "With the quadratic damping dt1|u|u, d1|p|p the right-hand side has a second derivative that "
                "jumps where a velocity crosses zero; RK4's local error is O(h^3) at those steps, so the ratio per "
                "halving is irregular (the error still falls by the factors shown)."
            )
        )
        lines.append("")
    return lines


def _convergence_section(claims) -> list[str]:
    lines = ["## Claim 1: convergence time per axis", ""]
    lines.append(
        "Paper, Section 4.4: how much faster DLISMC converges than DLPID and PID, per axis. Ours: "
        "100 (t_baseline - t_DLISMC) / t_baseline from the convergence times of `metrics.csv`. Where one of "
        f"the two never stays within the band in the {claims['generated']['stop_time']:g} s run, its time is "
        "unknown beyond the run; the entry then gives the bound the run supports (>= or <=, computed with the "
        "run's end). Verdict `reproduced`: DLISMC converges first, as the paper says (the magnitude is "
        "compared in the columns)."
    )
    lines.append("")
    for preset in PRESETS:
        lines.append(f"**`{preset}` presets**")
        lines.append("")
        rows = []
        for e in claims["convergence"]:
            if e["preset"] != preset:
                continue
            rows.append(
                [
                    str(e["scene"]),
                    e["axis"],
                    e["baseline"],
                    _pct(e["paper"]),
                    _num(e["t_dlismc"], ".2f"),
                    _num(e["t_baseline"], ".2f"),
                    _pct(e["ours"], e["bound"]),
                    e["verdict"],
                    e["why"],
                ]
            )
        lines += _table(
            [
                "scene",
                "axis",
                "DLISMC vs",
                "paper",
                "t_conv DLISMC [s]",
                "t_conv baseline [s]",
                "ours",
                "verdict",
                "why",
            ],
            rows,
        )
    return lines


def _thrust_section(claims) -> list[str]:
    c = claims["criteria"]
    lines = ["## Claim 2: thrust within +-200 N, changing smoothly", ""]
    lines.append(
        f'Paper: "{claims["paper"]["statements"]["thrust"]}". Ours: the commanded thrust is clipped to '
        "+-200 N in every controller and again in the plant, so it never exceeds the limit by construction; "
        "the question is whether it stays off the limit and changes smoothly. After the transient (from "
        f"t = {c['transient_fraction']:g} T) we count the fraction of the time at the limit and the jumps (a "
        f"change of more than {c['jump_fraction'] * 100:g} % of the limit between two samples) per second, the "
        "largest over the six channels. Our criterion for `smooth`: at most "
        f"{c['smooth_saturated_fraction'] * 100:g} % at the limit and {c['smooth_jumps_per_s']:g} jumps per second."
    )
    lines.append("")
    rows = []
    for e in claims["thrust"]:
        rows.append(
            [
                e["preset"],
                str(e["scene"]),
                e["controller"],
                _num(e["max_commanded"], ".1f"),
                _num(e["max_applied"], ".1f"),
                _num(e["saturated_fraction"], ".2f"),
                _num(e["saturated_after_transient"], ".2f"),
                _num(e["jumps_per_s"], ".2f"),
                "yes" if e["within_limit"] else "no",
                "yes" if e["smooth"] else "no",
                e["verdict"],
            ]
        )
    lines += _table(
        [
            "preset",
            "scene",
            "controller",
            "max abs commanded",
            "max abs applied",
            "time at limit (whole run)",
            "... after transient",
            "jumps per s",
            "within +-200",
            "smooth",
            "verdict",
        ],
        rows,
    )
    lines.append(f"![DLISMC thrust, paper vs tuned gains]({claims['extra_figures']['chattering']})")
    lines.append("")
    return lines


def _roll_section(claims) -> list[str]:
    lines = ["## Claim 3: roll under reaction torque, with and without compensation", ""]
    st = claims["paper"]["statements"]
    lines.append(
        f'Paper: "{st["roll"]}"; "{st["compensation"]}". Ours, from the ablation: the plant\'s reaction '
        "torque in mode `propeller` (T_f = -sigma (K_Q/K_T) D_p tau_u, our default) and `paper` (the paper's "
        "Eq. 10 as printed, T_f = (K_Q/K_T) tau_p), the controller's model of it in the same mode, compensation "
        "off and on. `stabilised`: the roll error stays within "
        f"{claims['paper']['bands']['phi']:g} rad from some time to the end of the run. `compensation improves`: "
        f"the roll RMS error is at least {claims['criteria']['compensation_min_reduction']:g} % smaller with it."
    )
    lines.append("")
    rows = []
    for e in claims["roll_verdicts"]:
        change = _num(e["change"], "+.1f") + " %" if e["change"] is not None else "n/a"
        rows.append([e["claim"], str(e["scene"]), e["mode"], "on" if e["compensation"] else "off",
                     _num(e["roll_rms"], ".3g"), _num(e["roll_final_rms"], ".3g"),
                     _num(e["roll_rms_without_torque"], ".3g"), change, _num(e["stabilised"]),
                     _num(e["stabilised_without_torque"]), e["verdict"], e["why"]])  # fmt: skip
    lines += _table(["claim (`paper` presets)", "scene", "reaction torque", "compensation", "roll RMS [rad]",
                     "final-20 s roll RMS [rad]", "roll RMS without reaction torque [rad]",
                     "roll RMS change by compensation", "stabilised", "... without reaction torque", "verdict",
                     "why"], rows)  # fmt: skip
    rows = []
    for e in claims["roll"]:
        change = _num(e["compensation_change"], "+.1f") + " %" if e["compensation_change"] is not None else "n/a"
        rows.append([CONTROLLERS[e["controller"]], e["preset"], str(e["scene"]), e["mode"],
                     _num(e["roll_rms_off"], ".3g"), _num(e["roll_rms_on"], ".3g"), change,
                     _num(e["roll_final_rms_off"], ".3g"), _num(e["roll_final_rms_on"], ".3g"),
                     f"{_num(e['stabilised_off'])} / {_num(e['stabilised_on'])}",
                     _num(e["reaction_torque_max_off"], ".2f")])  # fmt: skip
    lines += _table(["controller", "preset", "scene", "reaction torque", "roll RMS, comp. off [rad]",
                     "... on [rad]", "change", "final-20 s roll RMS off [rad]", "... on [rad]", "stabilised off / on",
                     "max abs T_f (comp. off) [N m]"], rows)  # fmt: skip
    for path in claims["extra_figures"]["roll"]:
        lines.append(f"![roll error with and without compensation]({path})")
        lines.append("")
    return lines


def _ablation_section(claims) -> list[str]:
    d = claims["ablation_design"]
    lines = ["## Ablation", ""]
    lines.append(
        "Every run of the ablation is a co-simulation through the orchestrator with `component.variable` "
        "overrides on the system's parameter sets (the exact overrides of each run are in `claims.json` and "
        "`ablation.csv`). Roll RMS error over the run (rad) and the IAE of the position error (m s)."
    )
    lines.append("")
    lines.append(
        f"**Reaction torque mode x compensation** (plant mode = controller model mode: "
        f"{', '.join(d['reaction_torque_modes'])})."
    )
    lines.append("")
    rows = []
    for e in sorted(
        (e for e in claims["ablation"] if e["study"] == "reaction_torque"),
        key=lambda e: (e["controller"], e["preset"], e["scene"], e["factors"]["mode"], e["factors"]["compensation"]),
    ):
        m = e["metrics"]
        rows.append(
            [
                CONTROLLERS[e["controller"]],
                e["preset"],
                str(e["scene"]),
                e["factors"]["mode"],
                "on" if e["factors"]["compensation"] else "off",
                _num(m["phi.rmse"], ".4g"),
                _num(m["position.iae"], ".4g"),
                _num(m["position.final_rms"], ".3g"),
                _num(m["reaction_torque.max_abs"], ".2f"),
            ]
        )
    lines += _table(
        [
            "controller",
            "preset",
            "scene",
            "mode",
            "compensation",
            "roll RMS [rad]",
            "position IAE [m s]",
            "final-20 s RMS [m]",
            "max abs T_f [N m]",
        ],
        rows,
    )
    lines.append(
        "**Model uncertainty**: the DLISMC's own model parameters scaled against the plant (which keeps the "
        f"nominal stand-in values), by {', '.join(f'{f:g}' for f in d['model_factors'])}, in groups: "
        + "; ".join(f"{k}" for k in d["model_groups"])
        + ". Verdict `reproduced`: the final-20 s RMS "
        f"position error stays within {claims['criteria']['robust_final_rms_factor']:g}x the nominal one."
    )
    lines.append("")
    rows = []
    for e in claims["robustness"]:
        rows.append(
            [
                e["preset"],
                str(e["scene"]),
                e["group"],
                f"{e['factor']:g}",
                _num(e["roll_rms"], ".4g"),
                _num(e["roll_rms_nominal"], ".4g"),
                _num(e["position_iae"], ".4g"),
                _num(e["position_iae_nominal"], ".4g"),
                f"{e['iae_change']:+.1f} %",
                _num(e["position_final_rms"], ".3g"),
                _num(e["position_final_rms_nominal"], ".3g"),
                e["verdict"],
            ]
        )
    lines += _table(
        [
            "preset",
            "scene",
            "parameters scaled",
            "factor",
            "roll RMS [rad]",
            "nominal",
            "position IAE [m s]",
            "nominal",
            "change",
            "final-20 s RMS [m]",
            "nominal",
            "verdict",
        ],
        rows,
    )
    lines.append(
        "**eps** (the paper gives none; MODEL.md 7.1 prescribes eps_pos = 1e-6 and eps_vel = 2 alpha1 T_M / I): "
        f"every eps of the `paper` DLISMC scaled by {', '.join(f'{f:g}' for f in d['eps_factors'])}."
    )
    lines.append("")
    rows = [
        [
            str(e["scene"]),
            f"{e['factor']:g}",
            _num(e["position_iae"], ".5g"),
            _num(e["position_final_rms"], ".4g"),
            _num(e["roll_rms"], ".4g"),
            _num(e["saturated_fraction"], ".3f"),
        ]
        for e in claims["eps"]
    ]
    lines += _table(
        ["scene", "eps factor", "position IAE [m s]", "final-20 s RMS [m]", "roll RMS [rad]", "max time at limit"], rows
    )
    return lines


def _per_run_section(claims) -> list[str]:
    lines = ["## Results per scene and controller", ""]
    lines.append(
        "Figures 7-13 (Scene 1) and 14-20 (Scene 2) of the paper, redrawn from our runs, and the metrics of "
        "each run (the full set per axis is in `reproduction/metrics.csv`)."
    )
    lines.append("")
    for preset in PRESETS:
        for scene in SCENES:
            lines.append(f"### `{preset}` presets, scene {scene}")
            lines.append("")
            figs = claims["figures"].get(preset, {}).get(str(scene), [])
            lines.append(" | ".join(f"[{Path(p).stem}]({p})" for p in figs) or "(no figures)")
            lines.append("")
            rows = []
            for controller in CONTROLLERS.values():
                try:
                    r = _run(claims, preset, scene, controller)
                except KeyError:
                    continue
                mm = r["metrics"]
                sat = max(mm.get(f"tau_{a}.saturated_fraction", math.nan) or 0.0 for a in AXES)
                chatter = sum(mm.get(f"tau_{a}.chattering", 0.0) or 0.0 for a in AXES)
                rows.append(
                    [
                        controller,
                        r["gains"],
                        r["status"],
                        _num(mm.get("x.convergence_time"), ".2f"),
                        _num(mm.get("y.convergence_time"), ".2f"),
                        _num(mm.get("z.convergence_time"), ".2f"),
                        _num(mm.get("position.iae"), ".4g"),
                        _num(mm.get("position.rmse"), ".3g"),
                        _num(mm.get("position.final_rms"), ".3g"),
                        _num(mm.get("phi.rmse"), ".3g"),
                        _num(sat, ".2f"),
                        _num(chatter, ".4g"),
                    ]
                )
            lines += _table(
                [
                    "controller",
                    "gains",
                    "status",
                    "t_conv x [s]",
                    "t_conv y [s]",
                    "t_conv z [s]",
                    "position IAE [m s]",
                    "position RMSE [m]",
                    "final-20 s RMS [m]",
                    "roll RMS [rad]",
                    "max time at limit",
                    "TV(tau) summed",
                ],
                rows,
            )
            if figs:
                lines.append(f"![trajectory]({figs[0]})")
                lines.append("")
    return lines


def _ratio(claims) -> str:
    ratios = claims["facts"]["dlismc_paper_alpha_ratio"]
    return f"{ratios['x']:.0e}".replace("+", "")


def _not_reproduced_section(claims) -> list[str]:
    """Why we differ from the paper, each reason stated only when the run's numbers show it."""
    lines = ["## What we do not reproduce, and why", ""]
    add = lines.append
    facts = claims["facts"]
    veh = facts["vehicle"]
    thrust = {(e["preset"], e["scene"], e["controller"]): e for e in claims["thrust"]}
    jump = claims["criteria"]["jump_fraction"] * 100
    limit = claims["paper"]["thrust_limit"]
    for scene in SCENES:
        e, t = thrust.get(("paper", scene, "DLISMC")), thrust.get(("tuned", scene, "DLISMC"))
        if not (e and t) or e["smooth"]:
            continue
        by = e["saturated_after_transient_by_axis"]
        relay = all(x is not None and x > 0.5 for x in (by["u"], by["v"], by["w"]))
        add(
            f"- **The thrust of the paper's DLISMC gains is not smooth (scene {scene}).** After the transient "
            f"tau_u, tau_v, tau_w are at the +-{limit:g} N limit {_num(by['u'], '.0%')}, {_num(by['v'], '.0%')}, "
            f"{_num(by['w'], '.0%')} of the time, and the thrust jumps by more than {jump:g} % of the limit "
            f"{_num(e['jumps_per_s'], '.1f')} times per second on the worst channel"
            + (f": with alpha2/alpha1 = {_ratio(claims)} in x and y the position loop is a relay (u_d, v_d, w_d = "
               f"+-{facts['dlismc_nu_d_max_linear']:g} m/s by the sign of the position error), so the smooth thrust "
               "curves of the paper cannot come from its Table 2 gains" if relay else "")
            + f". The `tuned` gains give {_num(t['saturated_after_transient'], '.0%')} of the time at the limit "
            f"after the transient and {_num(t['jumps_per_s'], '.2f')} jumps per second"
            + (" (smooth by our criterion)." if t["smooth"] else " (not smooth by our criterion either).")
        )  # fmt: skip
    for scene in SCENES:
        rows = [e for e in claims["eps"] if e["scene"] == scene]
        if not rows:
            continue
        iae = [e["position_iae"] for e in rows]
        spread = 100 * (max(iae) - min(iae)) / min(iae) if min(iae) > 0 else None
        small = spread is not None and spread < 1.0
        add(
            f"- **The eps the paper leaves out (scene {scene}).** Scaling every eps of the `paper` DLISMC by "
            + ", ".join(f"{e['factor']:g}" for e in rows) + " gives a position IAE of "
            + ", ".join(_num(x, ".5g") for x in iae) + f" m s, a spread of {_num(spread, '.2f')} %"
            + (f": next to alpha2/alpha1 = {_ratio(claims)} the reaching term hardly matters, so our choice of eps "
               "is not what separates our numbers from the paper's." if small else
               ": eps matters here, and the paper's unknown choice may explain part of the difference.")
        )  # fmt: skip
    dlpid_lost = []
    for scene in SCENES:
        try:
            r = _run(claims, "paper", scene, "DLPID")
        except KeyError:
            continue
        ex, mm = r["extras"], r["metrics"]
        final = mm.get("position.final_rms")
        if final is None or final < 1.0:
            continue
        dlpid_lost.append(scene)
        add(
            f"- **DLPID with the Table 2 gains does not track the stand-in vehicle (scene {scene}).** Final-20 s RMS "
            f"position error {_num(final, '.3g')} m; tau_v at the limit "
            f"{_num(ex.get('tau_v.saturated_after_transient'), '.0%')} of the time after the transient. P_u = "
            f"{facts['dlpid_paper']['Kp_u']:g} N/(m/s) cannot drive a {veh['m0']:g} kg hull against its damping, and "
            "sway saturates (MODEL.md 7.3): a consequence of the stand-in vehicle (the paper's own is unpublished). "
            "The convergence comparison against it only says that DLISMC converges and DLPID does not; the `tuned` "
            "DLPID is the fair comparison."
        )  # fmt: skip
    exact = [e for e in claims["convergence"] if e["preset"] == "paper" and e["bound"] == "exact"]
    if exact:
        gaps = [e["ours"] - e["paper"] for e in exact]
        add(
            f"- **Magnitudes of the convergence improvements (`paper` presets).** Where both converge ({len(exact)} "
            f"of {sum(e['preset'] == 'paper' for e in claims['convergence'])} entries) ours differ from the paper's "
            f"by {min(gaps):+.1f} to {max(gaps):+.1f} percentage points; the other entries are bounds because the "
            "baseline never stays within the band. The vehicle is a stand-in, so only the direction can be compared."
        )  # fmt: skip
    conv = [e for e in claims["convergence"] if e["verdict"] != "reproduced"]
    if conv:
        add(
            f"- **Convergence claims not reproduced ({sum(e['verdict'] == 'not reproduced' for e in conv)}) or "
            f"undetermined ({sum(e['verdict'] == 'undetermined' for e in conv)}):** "
            + "; ".join(f"{e['preset']} scene {e['scene']} {e['axis']} vs {e['baseline']} ({e['why']})" for e in conv)
            + ". Convergence times depend on the vehicle, which is a stand-in, and on a band the paper does not "
            f"state (we use MODEL.md's {claims['paper']['bands']['x']:g} m)."
        )  # fmt: skip
    rv = [e for e in claims["roll_verdicts"] if e["verdict"] != "reproduced"]
    if rv:
        measured = max((e["reaction_torque_max_off"] or 0.0) for e in claims["roll"] if e["mode"] == "propeller")
        worst_roll = max(
            ({**e, "value": max(e["roll_final_rms_off"], e["roll_final_rms_on"])} for e in claims["roll"]),
            key=lambda e: e["value"],
        )
        add(
            "- **Roll claims not reproduced:** "
            + "; ".join(f"{e['claim']} (scene {e['scene']}, {e['mode']} reaction torque: {e['why']})" for e in rv)
            + f". With the stand-in vehicle the propeller reaction torque is at most (K_Q/K_T) D_p tau_max = "
            f"{veh['reaction_torque_bound']:.2f} N m (largest measured: {measured:.2f} N m), against a restoring "
            f"moment zG m0 g = {veh['restoring_moment']:.1f} N m per rad: a static roll of "
            f"{veh['reaction_torque_bound'] / veh['restoring_moment']:.3f} rad at full surge thrust. The largest "
            f"final-20 s roll RMS error in the roll table is {worst_roll['value']:.3g} rad "
            f"({CONTROLLERS[worst_roll['controller']]} `{worst_roll['preset']}`, scene {worst_roll['scene']}, "
            f"{worst_roll['mode']} reaction torque)."
        )  # fmt: skip
    rb = [e for e in claims["robustness"] if e["verdict"] != "reproduced"]
    if rb:
        worst = max(rb, key=lambda e: e["position_final_rms"] / e["position_final_rms_nominal"])
        add(
            "- **Model uncertainty beyond our criterion:** "
            + "; ".join(f"{e['preset']} scene {e['scene']}, {e['group']} x{e['factor']:g}" for e in rb)
            + f". The worst: {worst['preset']} scene {worst['scene']}, {worst['group']} x{worst['factor']:g}, "
            f"final-20 s RMS {worst['position_final_rms']:.3g} m against {worst['position_final_rms_nominal']:.3g} m "
            "nominal. Every perturbed run completes; the steady error grows."
        )  # fmt: skip
    lines.append("")
    return lines


# ------------------------------------------------------------------------------------------------- CLI
def make_parser(prog: str = "python -m auv_cosim.verification.report") -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    add_arguments(parser)
    return parser


def run_from_args(args: argparse.Namespace, prog: str = "python -m auv_cosim.verification.report") -> int:
    """Build the FMUs (unless ``--no-build``), generate the report; 1 if a run of the matrix failed."""
    if not args.no_build:
        from fmus.build import DEFAULT_DEST, build_all

        build_all(DEFAULT_DEST, log=None)
    claims = generate(Path(args.out), Path(args.docs), args.stop_time, args.step, args.jobs, command_line(prog, args))
    return 1 if any(r["status"] != "completed" for r in claims["runs"]) else 0


def main(argv: Sequence[str] | None = None) -> int:
    args = make_parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    return run_from_args(args)


if __name__ == "__main__":
    sys.exit(main())
