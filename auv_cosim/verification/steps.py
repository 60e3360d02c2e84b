"""The step-size study of the reproduction report: every claim of the comparison matrix and of the roll
ablation at communication steps of 10, 5, 2, 1 and 0.5 ms, on the C twins (docs/C_FMU.md).

The paper's Simulink model states no solver, step or controller sampling (docs/DECISIONS.md); a reader takes
its figures as the continuous-time behaviour. Our co-simulation samples the controller at the communication
step, so a verdict that moves with the step is a property of the sampling, not of the controllers. Here the
controller keeps the plant's step (a claim about sampling is the multirate section's), and each claim is
evaluated by :mod:`.claims` with the same functions as at 10 ms, with the tie rule at the step's own time
resolution (one recorded sample) and without reruns (the noise floor is measured at 10 ms only).

A verdict *settles* at the largest step from which it equals the verdict at every smaller step of
:data:`STEPS`; a verdict that still changes between the two finest steps is *still moving*. The headline
verdicts are those at the finest step, with the step where they settled.

The C twins' closed loops equal the Python ones bit for bit (tests/test_c_twins.py), so the 10 ms runs here
give the matrix's numbers; the study costs about a fifth of the Python FMUs' time.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from auv_core.names import AXES
from auv_cosim.project import SYSTEMS_DIR
from auv_cosim.scenarios import CONTROLLERS, PRESETS, SCENES, Scenario, gains_run

from . import claims as claims_mod
from .ablation import ALIKE, CONTROLLER_PRESETS

STEPS = (0.01, 0.005, 0.002, 0.001, 0.0005)
"""The communication steps of the study [s], coarsest first."""
C_SYSTEMS_DIR = SYSTEMS_DIR / "c"
KEPT_METRICS = (
    "position.iae", "position.final_rms", "position.rmse", "phi.rmse", "phi.final_rms", "phi.max_abs",
    "reaction_torque.max_abs", *(f"tau_{a}.{m}" for a in AXES for m in ("max_abs", "saturated_fraction", "chattering")),
)  # fmt: skip
"""What a run of the study keeps of its metrics: what the claims read, and the figures the report quotes."""
COORDINATES_KEPT = ("x", "y", "z", "phi")
"""The coordinates whose convergence times the claims compare."""
ROLL_RUNS = {
    # controller -> (reaction-torque mode, compensation) of the runs roll_verdicts reads
    "dlismc": (("propeller", False), ("paper", True), ("paper", False), ("off", True)),
    "dlpid": (("propeller", False), ("paper", False), ("off", False)),
}
"""The reaction-torque runs of the roll claims besides the matrix's (DLISMC ``propeller`` with compensation is
the matrix run itself: the plant's and the controller's default mode is ``propeller``)."""


@dataclass(frozen=True)
class StepRun:
    """One co-simulation of the study: a case at a step, and what it stands for."""

    step: float
    study: str  # "matrix" or "reaction_torque"
    case: Scenario
    factors: tuple[tuple[str, Any], ...] = ()


def step_runs(steps: Sequence[float] = STEPS, scenes: Sequence[int] = SCENES) -> list[StepRun]:
    """The matrix (every controller with each preset it has, compensation on for all) and the reaction-torque
    runs of the roll claims, at every step; the finest steps first (the longest runs start first)."""
    runs = []
    for step in sorted(steps):
        for scene in scenes:
            for kind, preset in CONTROLLER_PRESETS:
                runs.append(StepRun(step, "matrix", Scenario(scene, kind, preset, ALIKE)))
                for mode, compensate in ROLL_RUNS.get(kind, ()):
                    params = (("plant.reaction_torque_mode", mode), ("controller.reaction_torque_mode", mode),
                              ("controller.compensate_reaction_torque", compensate))  # fmt: skip
                    runs.append(StepRun(step, "reaction_torque", Scenario(scene, kind, preset, params),
                                        (("mode", mode), ("compensation", compensate))))  # fmt: skip
    return runs


RECORD = (
    "plant.x", "plant.y", "plant.z", "plant.phi", "plant.theta", "plant.psi", "plant.u", "plant.v", "plant.w",
    "plant.p", "plant.q", "plant.r", "plant.reaction_torque", "plant.tau_max", "plant.tau_applied_*",
    "reference.*_d", "reference.*_d_dot", "controller.tau_*",
)  # fmt: skip
"""The columns the metrics and the thrust figures need (the rest is not recorded: 0.5 ms runs are long)."""


def run_step(run: StepRun, stop_time: float = 100.0) -> dict[str, Any]:
    """One run on the C twins (in a worker process): its kept metrics, thrust extras and convergence times."""
    from auv_cosim.metrics import convergence_grid, flatten, run_metrics, tracking_errors
    from orchestrator.execution import RunSettings, run_system

    case = run.case
    outcome = run_system(
        case.system(C_SYSTEMS_DIR),
        settings=RunSettings(stop_time=stop_time, step_size=run.step, record=RECORD),
        parameter_sets=case.parameter_sets(C_SYSTEMS_DIR),
        parameters=case.overrides(),
    )
    if outcome.error is not None:
        raise outcome.error
    results = outcome.results
    flat = flatten(run_metrics(results))
    errors = tracking_errors(results)
    grid = convergence_grid(errors.time, {c: errors.eta[c] for c in COORDINATES_KEPT})
    return {
        "step": run.step,
        "study": run.study,
        "scene": case.scene,
        "controller": case.controller,
        "preset": case.preset,
        "factors": dict(run.factors),
        "metrics": {k: flat[k] for k in KEPT_METRICS if k in flat},
        "extras": claims_mod.run_extras(results),
        "convergence": grid,
        "samples": int(len(results)),
    }


def run_study(stop_time: float, jobs: int | None, log=print, steps: Sequence[float] = STEPS,
              scenes: Sequence[int] = SCENES) -> dict[str, Any]:  # fmt: skip
    """Every run of the study in ``jobs`` worker processes: ``{"steps": [...], "runs": [...]}``."""
    import os
    import time

    from .agreement import run_parallel

    runs = step_runs(steps, scenes)
    log(f"step-size study: {len(runs)} runs on the C twins at {', '.join(f'{s * 1000:g}' for s in steps)} ms, "
        f"{jobs or os.cpu_count()} worker(s)")  # fmt: skip
    t0 = time.perf_counter()
    results = run_parallel([(run_step, (r, stop_time)) for r in runs], jobs)
    wall = time.perf_counter() - t0
    log(f"... done in {wall:.1f} s")
    results.sort(key=lambda r: (-r["step"], r["scene"], r["controller"], r["preset"], str(r["factors"])))
    return {"steps": sorted(steps, reverse=True), "stop_time": stop_time, "wall_time_s": wall, "runs": results}


# ------------------------------------------------------------------------------------------- evaluation
def matrix_at(study: Mapping[str, Any], step: float) -> list[dict[str, Any]]:
    """The comparison matrix at ``step`` in the form of the report's ``runs`` (per preset set, scene and
    controller; a controller without the preset runs its ``paper`` gains, as in the matrix)."""
    by_case = {(r["scene"], r["controller"], r["preset"]): r for r in study["runs"]
               if r["step"] == step and r["study"] == "matrix"}  # fmt: skip
    out = []
    for preset in PRESETS:
        for scene in sorted({k[0] for k in by_case}):
            for kind, label in CONTROLLERS.items():
                gains = gains_run(kind, preset)
                r = by_case.get((scene, kind, gains))
                if r is None:
                    continue
                out.append({"preset": preset, "scene": scene, "controller": label, "kind": kind, "gains": gains,
                            "status": "completed", "metrics": r["metrics"], "extras": r["extras"],
                            "convergence": r["convergence"]})  # fmt: skip
    return out


def ablation_at(study: Mapping[str, Any], step: float) -> list[dict[str, Any]]:
    """The reaction-torque runs at ``step`` in the form of the ablation's entries (the matrix's DLISMC runs
    stand for mode ``propeller`` with compensation)."""
    out = []
    for r in study["runs"]:
        if r["step"] != step:
            continue
        if r["study"] == "matrix" and r["controller"] == "dlismc":
            factors = {"mode": "propeller", "compensation": True}
        elif r["study"] == "reaction_torque":
            factors = r["factors"]
        else:
            continue
        out.append({"study": "reaction_torque", "scene": r["scene"], "controller": r["controller"],
                    "preset": r["preset"], "factors": factors, "metrics": r["metrics"],
                    "roll_convergence": {k: v["phi"] for k, v in r["convergence"].items()}})  # fmt: skip
    return out


def claim_key(family: str, e: Mapping[str, Any]) -> str:
    """A name of one claim entry that is the same at every step."""
    if family == "convergence":
        return f"convergence:{e['preset']}:{e['scene']}:{e['axis']}:{e['baseline']}"
    if family == "thrust":
        return f"thrust:{e['preset']}:{e['scene']}:{e['controller']}"
    return f"roll:{e['claim']}:{e['preset']}:{e['scene']}:{e['mode']}"


FAMILIES = (
    ("convergence", "DLISMC converges faster than DLPID and PID (x, y, z; both scenes)"),
    ("thrust", "thrust within +-200 N and smooth (each run once)"),
    ("DLISMC stabilises roll", "DLISMC stabilises roll under reaction torque"),
    ("DLPID cannot stabilise roll", "DLPID cannot stabilise roll under reaction torque"),
    ("compensation improves DLISMC roll", "compensation improves DLISMC roll under reaction torque"),
)
"""The claim families the study evaluates: (key, summary line)."""


def family_of(key: str, e: Mapping[str, Any]) -> str:
    return e["claim"] if key == "roll" else key


def claims_at(study: Mapping[str, Any], step: float) -> dict[str, list[dict[str, Any]]]:
    """Every claim entry at ``step`` (the tie rule at one sample of that step, no reruns)."""
    runs, ablation = matrix_at(study, step), ablation_at(study, step)
    presets = [p for p in PRESETS if any(r["preset"] == p for r in runs)]
    conv = claims_mod.convergence_claims(runs, [], study["stop_time"], presets, resolution=step)
    thrust = [e for e in claims_mod.thrust_claims(runs) if claims_mod.own_gains(e)]
    roll = claims_mod.roll_verdicts(ablation, runs, [], presets)
    return {"convergence": conv, "thrust": thrust, "roll": roll}


def settled_step(verdicts: Sequence[str], steps: Sequence[float]) -> tuple[float, bool]:
    """The largest step from which the verdict equals the finest step's at every smaller one, and whether
    it is settled (the two finest steps agree). ``verdicts`` and ``steps``: coarsest first."""
    k = len(verdicts) - 1
    while k > 0 and verdicts[k - 1] == verdicts[-1]:
        k -= 1
    return steps[k], len(verdicts) < 2 or verdicts[-1] == verdicts[-2]


MOVING = ("position.final_rms", "phi.final_rms", "tau_p.saturated_fraction", "tau_q.saturated_fraction",
          "tau_q.chattering")  # fmt: skip
"""The figures of each matrix run the report shows at every step."""


def evaluate(study: Mapping[str, Any] | None) -> dict[str, Any]:
    """The study's verdicts: per claim entry its verdict at every step and where it settles; per family the
    counts at 10 ms and at the settled steps; per matrix run the figures of :data:`MOVING` at every step."""
    if not study:
        return {"present": False}
    steps = list(study["steps"])
    per_step = {s: claims_at(study, s) for s in steps}
    entries: dict[str, dict[str, Any]] = {}
    for s in steps:
        for section, items in per_step[s].items():
            for e in items:
                key = claim_key(section, e)
                entry = entries.setdefault(
                    key,
                    {
                        "key": key,
                        "family": family_of(section, e),
                        "name": _entry_name(section, e),
                        "verdicts": {},
                        "why": {},
                    },
                )
                entry["verdicts"][repr(s)] = e["verdict"]
                entry["why"][repr(s)] = e.get("why", "")
    for entry in entries.values():
        seq = [entry["verdicts"].get(repr(s), "missing") for s in steps]
        entry["settled_step"], entry["settled"] = settled_step(seq, steps)
        entry["coarse"], entry["fine"] = seq[0], seq[-1]
        entry["moves"] = len(set(seq)) > 1
    families = []
    for family, title in FAMILIES:
        members = [e for e in entries.values() if e["family"] == family]
        coarse: dict[str, int] = {}
        fine: dict[str, int] = {}
        for e in members:
            coarse[e["coarse"]] = coarse.get(e["coarse"], 0) + 1
            fine[e["fine"]] = fine.get(e["fine"], 0) + 1
        families.append(
            {
                "family": family,
                "title": title,
                "entries": len(members),
                "moved": sum(e["moves"] for e in members),
                "still_moving": sum(not e["settled"] for e in members),
                "coarse": coarse,
                "fine": fine,
                "per_step": {repr(s): _tally([e["verdicts"].get(repr(s)) for e in members]) for s in steps},
            }
        )
    figures = []
    for r in study["runs"]:
        if r["study"] != "matrix" or r["step"] != steps[0]:
            continue
        row = {"scene": r["scene"], "controller": r["controller"], "preset": r["preset"], "values": {}}
        for m in MOVING:
            row["values"][m] = {repr(s): _metric(study, s, r, m) for s in steps}
        figures.append(row)
    kinds = list(CONTROLLERS)
    figures.sort(key=lambda r: (r["scene"], kinds.index(r["controller"]), PRESETS.index(r["preset"])))
    return {"present": True, "steps": steps, "wall_time_s": study.get("wall_time_s"),
            "entries": sorted(entries.values(), key=lambda e: e["key"]), "families": families,
            "figures": figures}  # fmt: skip


def _metric(study, step, ref, name) -> float | None:
    for r in study["runs"]:
        if (r["step"], r["study"], r["scene"], r["controller"], r["preset"]) == (
            step,
            "matrix",
            ref["scene"],
            ref["controller"],
            ref["preset"],
        ):
            v = r["metrics"].get(name)
            return None if v is None or not math.isfinite(v) else float(v)
    return None


def _tally(values: Sequence[str | None]) -> dict[str, int]:
    out: dict[str, int] = {}
    for v in values:
        if v is not None:
            out[v] = out.get(v, 0) + 1
    return dict(sorted(out.items()))


def _entry_name(section: str, e: Mapping[str, Any]) -> str:
    if section == "convergence":
        return f"scene {e['scene']} {e['axis']} vs {e['baseline']} (`{e['preset']}`)"
    if section == "thrust":
        return f"{e['controller']} `{e['preset']}` scene {e['scene']}"
    return f"scene {e['scene']}, {e['mode']} torque, `{e['preset']}`"


def relay_facts(steps: Sequence[float] = STEPS) -> dict[str, Any]:
    """The two mechanisms that make the ``paper`` DLISMC a relay: alpha2/alpha1 per coordinate of the position
    loop, and h alpha2/alpha1 at each step (the discrete integral sliding surface's loop gain: above 2 its
    sampled error grows each sample, so the outer loop runs into the nu_d clip and switches)."""
    from auv_core.control.presets import controller_preset
    from auv_core.names import COORDINATES

    d = controller_preset("dlismc", "paper")
    ratio = {c: d[f"alpha2_{c}"] / d[f"alpha1_{c}"] for c in COORDINATES}
    return {"ratio": ratio, "loop_gain": {c: {repr(s): s * r for s in steps} for c, r in ratio.items()},
            "stability_bound": 2.0, "nu_d_max_linear": d["nu_d_max_linear"],
            "nu_d_max_angular": d["nu_d_max_angular"]}  # fmt: skip


def total_steps(steps: Sequence[float] = STEPS, stop_time: float = 100.0) -> int:
    """Communication steps of the whole study (for its cost)."""
    per_step = len(step_runs((STEPS[0],)))
    return int(sum(per_step * round(stop_time / s) for s in steps))


__all__ = ["STEPS", "StepRun", "evaluate", "relay_facts", "run_step", "run_study", "settled_step", "step_runs"]
