"""``auv-cosim tune``: each controller's gains by optimisation over co-simulation runs (docs/TUNING.md).

The optimisation is the engine's (:mod:`orchestrator.sweeps.optimise`: differential evolution over Dask
tasks, a results file per case, resumable); this module adds what belongs to the application:

* the analysis the cost is computed from (:data:`auv_cosim.metrics.TRACKING`);
* the honest check of what was found: the best gains of each controller run again on the Python FMUs
  (:func:`auv_cosim.scenarios.system_file`; the tuning may use the C twins, ``systems/c/``) in every scene
  of the paper, beside the controller's hand-set presets, all with the same cost, so that a gain set that
  only fits the tuning scene shows (:func:`evaluation_study`);
* ``tune.json`` (everything, for the report and docs/TUNING.md) and ``convergence.png`` (the cost of every
  evaluation and the best so far, per controller);
* the best gains written as a preset (``--write-preset auto``) into ``auv_core/data/controllers.toml``
  (:func:`write_preset`), and the parameter sets regenerated from it (``auv-cosim systems``).
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import re
import subprocess
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from auv_core.params import DATA_DIR
from orchestrator import CosimError
from orchestrator.outputs import check_destination, make_folder, write_atomic
from orchestrator.sweeps.optimise import Tuning, TuningSummary, load_tuning, run_tuning
from orchestrator.sweeps.runner import connect, run_sweep
from orchestrator.sweeps.spec import Study, parse_study
from orchestrator.sweeps.store import read_rows

from .metrics import TRACKING
from .project import PROJECT_ROOT, SYSTEMS_DIR
from .scenarios import CONTROLLERS, preset_file, scene_file, system_file
from .scenarios import PAPER_SCENES as SCENES

QUICK = {"population": 5, "generations": 1, "stop_time": 5.0}
"""``--quick``: the smallest run of the whole chain (5 x 2 evaluations of 5 s per case)."""
CONTROLLERS_TOML = DATA_DIR / "controllers.toml"
SUMMARY = "tune.json"
FIGURE = "convergence.png"


def default_out(tuning: Tuning) -> Path:
    return Path("results") / "tune" / tuning.name


def controller_kind(system: str | Path) -> str | None:
    """The controller a system file closes the loop with (``systems/c/dlismc.ssd`` -> ``dlismc``), if any."""
    stem = Path(system).stem
    return stem if stem in CONTROLLERS else None


def _relative(path: str | Path) -> str:
    p = Path(path).resolve()
    return str(p.relative_to(PROJECT_ROOT)) if p.is_relative_to(PROJECT_ROOT) else str(path)


# ------------------------------------------------------------------------------------------ evaluation
def hand_presets(kind: str, systems_dir: Path = SYSTEMS_DIR) -> list[str]:
    """The presets of a controller written by hand (``paper``, and ``tuned`` where it has one)."""
    return sorted({preset_file(kind, p, systems_dir)[1] for p in ("paper", "tuned")}, key=("paper", "tuned").index)


def evaluation_study(tuning: Tuning, summary: TuningSummary, fixed_values: Mapping[str, Any],
                     stop_time: float | None = None, systems_dir: Path = SYSTEMS_DIR) -> Study | None:  # fmt: skip
    """The check of a tuning: for every tuned controller, its best gains and its hand presets, each in every
    scene of the paper, on the Python FMUs of ``systems_dir``; ``fixed_values`` (the tuning's ``[fixed]``
    values, e.g. compensation on) apply to all. None when no case closes the loop with a known controller."""
    cases = []
    for result, case in zip(summary.cases, tuning.cases, strict=True):
        kind = controller_kind(case.case.system_path)
        if kind is None:
            continue
        system = str(system_file(kind, systems_dir))
        gains = [("best", case.case.preset, result.parameters)] + [(p, p, {}) for p in hand_presets(kind, systems_dir)]
        for label, preset, values in gains:
            for scene in SCENES:
                cases.append({"name": f"{case.name}-{label}-scene{scene}", "system": system, "preset": preset,
                              "parameter_sets": [str(scene_file(scene, systems_dir))],
                              "values": {**fixed_values, **values}})  # fmt: skip
    if not cases:
        return None
    c0 = tuning.cases[0].case
    data = {"study": {"name": f"{tuning.name}-evaluation", "analysis": "auv_cosim.metrics:TRACKING",
                      "stop_time": stop_time or c0.stop_time, "step": c0.step, "algorithm": c0.algorithm},
            "cases": cases}  # fmt: skip
    return parse_study(data, tuning.path, default_analysis=TRACKING)


def evaluation_rows(tuning: Tuning, path: Path) -> list[dict[str, Any]]:
    """Per evaluation run: the tuned case, the gains (``best`` or a preset), the scene, its cost and terms."""
    _, rows = read_rows(path)
    out = []
    for row in rows:
        case, gains, scene = row["case"].rsplit("-", 2)
        terms = tuning.cost.terms(row) if row["status"] == "completed" else None
        out.append({"case": case, "gains": gains, "scene": int(scene.removeprefix("scene")), "status": row["status"],
                    "cost": tuning.cost(row), "terms": terms,
                    "metrics": {k: v for k, v in row.items() if "." in k and isinstance(v, float)}})  # fmt: skip
    return out


# ---------------------------------------------------------------------------------------------- output
def convergence_figure(tuning: Tuning, summary: TuningSummary, path: Path) -> Path:
    """The cost of every evaluation (dots) and the best so far (line), per case, on a log scale."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from .plots import save_figure

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for k, result in enumerate(summary.cases):
        costs = np.asarray(result.history, dtype=float)
        n = np.arange(1, len(costs) + 1)
        colour = f"C{k}"
        ax.plot(n, costs, ".", color=colour, alpha=0.25, markersize=3)
        ax.plot(n, np.minimum.accumulate(costs), "-", color=colour, label=f"{result.case}: best {result.cost:.4g}")
    ax.set_yscale("log")
    ax.set_xlabel(f"evaluation (population {tuning.population}, {tuning.generations + 1} generations)")
    ax.set_ylabel("cost (docs/TUNING.md)")
    ax.set_title(f"Tuning {tuning.name!r}: cost of each evaluation and best so far")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    return save_figure(fig, path, dpi=120)


def write_summary(tuning: Tuning, summary: TuningSummary, evaluation: list[dict[str, Any]] | None, path: Path,
                  command: str, fixed: Mapping[str, Any] | None = None) -> dict[str, Any]:  # fmt: skip
    """``tune.json``: the tuning as run (file, budget, cost, bounds, the values held fixed), each case's result
    and history, the check."""
    data = {"command": command, "date": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
            "tuning_file": _relative(tuning.path), "fixed": dict(fixed or {}), **summary.describe(tuning),
            "cases_describe": [{"name": c.name, "system": _relative(c.case.system_path), "preset": c.case.preset}
                               for c in tuning.cases],
            "evaluation": evaluation}  # fmt: skip
    text = json.dumps(data, indent=1, default=str) + "\n"
    write_atomic(path, text)
    return json.loads(text)  # as a reader of the file gets it (default=str applied)


def evaluation_table(evaluation: Sequence[Mapping[str, Any]]) -> str:
    """The check in a few lines: per case and gains, the cost in each scene and the position IAE."""
    lines = [f"{'case':<8} {'gains':<6} " + " ".join(f"{'cost S' + str(s):>11} {'IAE S' + str(s):>9}" for s in SCENES)]
    for case in dict.fromkeys(e["case"] for e in evaluation):
        for gains in dict.fromkeys(e["gains"] for e in evaluation if e["case"] == case):
            cells = []
            for scene in SCENES:
                e = next((x for x in evaluation if (x["case"], x["gains"], x["scene"]) == (case, gains, scene)), None)
                iae = e["metrics"].get("position.iae") if e else None
                cells.append(f"{e['cost']:>11.5g} {iae if iae is not None else math.nan:>9.4g}" if e else " " * 21)
            lines.append(f"{case:<8} {gains:<6} " + " ".join(cells))
    return "\n".join(lines)


# ---------------------------------------------------------------------------------------------- preset
def _toml_value(value: Any) -> str:
    """A preset value as TOML: a Boolean as true/false (not 1.0), a gain as the float's exact repr."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value)
    return repr(float(value))


def _preset_block(kind: str, name: str, values: Mapping[str, Any], description: str) -> str:
    lines = [f"[{kind}.{name}]", f"description = {json.dumps(description)}"]
    lines += [f"{key} = {_toml_value(v)}" for key, v in values.items()]
    return "\n".join(lines) + "\n"


def fixed_controller_values(fixed: Mapping[str, Any], kind: str) -> dict[str, Any]:
    """The tuning file's ``[fixed] values`` that concern the controller (``controller.<name>``), by name: the
    loop the gains were tuned in, which their preset must reproduce. A vehicle-model parameter or a name the
    controller does not have is refused (a preset cannot hold it)."""
    from auv_core.control.presets import parameter_specs

    specs = {spec.name: spec for spec in parameter_specs(kind)}
    out = {}
    for pname, value in fixed.items():
        component, _, variable = pname.partition(".")
        if component != "controller":
            continue
        if variable not in specs or specs[variable].rule == "model":
            raise ValueError(f"[fixed] {pname}: not a preset parameter of the {kind} controller, so the tuned "
                             "gains could not be written with the loop they were tuned in")  # fmt: skip
        out[variable] = value
    return out


def write_preset(summary: Mapping[str, Any], name: str = "auto", path: Path = CONTROLLERS_TOML,
                 fixed: Mapping[str, Any] | None = None) -> list[str]:  # fmt: skip
    """Write each tuned controller's best gains as preset ``name`` of ``controllers.toml`` (replacing one of
    that name; the other presets untouched): every gain of the case's base preset, the searched ones
    replaced, and the controller values the tuning held fixed (``fixed``, the tuning file's ``[fixed]
    values``; default: the summary's), so that the preset runs the loop the gains were tuned in. Returns the
    kinds written; every case must tune a known controller (:func:`controller_kind`). The file is checked
    before it is replaced, atomically."""
    import tomllib

    fixed = summary.get("fixed", {}) if fixed is None else fixed
    text = path.read_text()
    table = tomllib.loads(text)
    written = []
    for result, case in zip(summary["cases_result"], summary["cases_describe"], strict=True):
        kind = controller_kind(case["system"])
        if kind is None:
            raise ValueError(f"case {case['name']}: {case['system']} is not a loop of a known controller")
        base = table[kind][case["preset"]]
        values = {k: v for k, v in base.items() if k != "description"}
        for pname, value in result["parameters"].items():
            component, _, variable = pname.partition(".")
            if component != "controller" or variable not in values:
                raise ValueError(f"{path}: [{kind}.{case['preset']}] has no gain {variable!r} for {pname}")
            values[variable] = value
        values.update(fixed_controller_values(fixed, kind))
        description = (
            f"auv-cosim tune {summary['tuning_file']}: best of {result['evaluations']} evaluations on "
            f"Scene 1 (seed {summary['seed']}, cost {result['cost']:.6g}), {summary['date'][:10]}"
        )
        block = _preset_block(kind, name, values, description)
        text = _replace_table(text, kind, name, block)
        written.append(kind)
    tomllib.loads(text)  # still a valid file, before it replaces the old one
    write_atomic(path, text)
    return written


def _replace_table(text: str, kind: str, name: str, block: str) -> str:
    """``text`` with the table ``[kind.name]`` replaced by ``block``, or ``block`` added after the kind's last
    table."""
    lines = text.splitlines(keepends=True)
    header = re.compile(r"^\[([A-Za-z0-9_]+)\.([A-Za-z0-9_]+)\]\s*$")
    spans = []  # (kind, name, first line, line after its last key)
    for k, line in enumerate(lines):
        m = header.match(line)
        if m:
            spans.append([m.group(1), m.group(2), k, len(lines)])
        elif line.startswith("#") and spans and spans[-1][3] == len(lines) and line.startswith("# ---"):
            spans[-1][3] = k
    for i in range(len(spans) - 1):
        spans[i][3] = min(spans[i][3], spans[i + 1][2])
    for span in spans:  # trailing blank lines belong to no table
        while span[3] > span[2] and not lines[span[3] - 1].strip():
            span[3] -= 1
    mine = [s for s in spans if s[0] == kind]
    if not mine:
        raise ValueError(f"controllers.toml has no table of {kind!r}")
    same = next((s for s in mine if s[1] == name), None)
    if same is not None:
        return "".join(lines[: same[2]] + [block] + lines[same[3] :])
    end = mine[-1][3]
    return "".join(lines[:end] + ["\n", block] + lines[end:])


def regenerate_parameter_sets() -> None:
    """``auv-cosim systems --refresh --parameters-only`` in a fresh interpreter (this one read controllers.toml at
    import): the committed parameter sets of ``systems/`` and ``systems/c/``."""
    subprocess.run([sys.executable, "-m", "auv_cosim.cli", "systems", "--refresh", "--parameters-only"], check=True,
                   cwd=PROJECT_ROOT, stdout=subprocess.DEVNULL)  # fmt: skip


# ---------------------------------------------------------------------------------------------- command
def tune(path: str | Path, out: str | Path | None = None, *, scheduler: str | None = None, workers: int | None = None,
         resume: bool = False, force: bool = False, quick: bool = False, evaluate: bool = True,
         write: str | None = None, progress: bool = True, quiet: bool = True, quiet_progress: bool = False,
         command: str = "", log=print) -> dict[str, Any]:  # fmt: skip
    """The whole ``auv-cosim tune``: tune, check on every scene with the Python FMUs, write the summary and the
    figure, and (``write``) the preset. Returns the summary as written to ``tune.json``."""
    import tomllib

    tuning = load_tuning(path, analysis=TRACKING, **(QUICK if quick else {}))
    fixed = tomllib.loads(Path(path).read_text()).get("fixed", {}).get("values", {})
    if write:
        for case in tuning.cases:  # before hours of runs, not after
            kind = controller_kind(case.case.system_path)
            if kind is None:
                raise CosimError(f"case {case.name}: {case.case.system_path.name} closes the loop with none of the "
                                 f"controllers of {CONTROLLERS_TOML.name} ({', '.join(CONTROLLERS)}): --write-preset "
                                 "cannot write its gains", file=path)  # fmt: skip
            try:
                fixed_controller_values(fixed, kind)
            except ValueError as exc:
                raise CosimError(f"case {case.name}: {exc}: --write-preset cannot write its gains", file=path) from None
    out = Path(out) if out is not None else default_out(tuning)
    check_destination(out)  # not the root or a system folder, not a file
    make_folder(out)
    evaluation = None
    with connect(scheduler, workers, None, quiet) as client:
        summary = run_tuning(tuning, out, client=client, resume=resume, force=force, progress=progress,
                             quiet_progress=quiet_progress, log=log)  # fmt: skip
        study = evaluation_study(tuning, summary, fixed, QUICK["stop_time"] if quick else None) if evaluate else None
        if study is not None:
            if log is not None:
                log(f"checking the best gains and the hand presets on the Python FMUs, scenes "
                    f"{', '.join(map(str, SCENES))}: {study.n_samples} runs")  # fmt: skip
            target = out / "evaluation.csv"
            run_sweep(study, target, client=client, force=True, progress=progress, log=None,
                      quiet_progress=quiet_progress)  # fmt: skip
            evaluation = evaluation_rows(tuning, target)
    data = write_summary(tuning, summary, evaluation, out / SUMMARY, command, fixed)
    convergence_figure(tuning, summary, out / FIGURE)
    if log is not None:
        if evaluation:
            log(evaluation_table(evaluation))
            for result in summary.cases:
                same = [e for e in evaluation if (e["case"], e["gains"], e["scene"]) == (result.case, "best", 1)]
                if same:
                    log(
                        f"{result.case}: best cost {result.cost!r} in the tuning, {same[0]['cost']!r} on the "
                        "Python FMUs"
                    )
        log(
            f"tuned in {summary.tuning_time_s:.0f} s ({summary.wall_time_s:.0f} s in this session) on "
            f"{summary.workers} worker(s); {out / SUMMARY}, {out / FIGURE}"
        )
    if write:
        kinds = write_preset(data, write)
        regenerate_parameter_sets()
        if log is not None:
            log(f"wrote preset {write!r} of {', '.join(kinds)} into {CONTROLLERS_TOML} and the parameter sets")
    return data
