"""The reproduction report: run everything afresh, evaluate the paper's claims, write and render them.

``auv-cosim report`` (or ``python -m auv_cosim.verification.report``) puts together three steps, each in
its own module:

1. running (:mod:`.runs`): the comparison matrix into ``OUT/matrix`` (with its figures and
   ``metrics.csv``), the verification against the monolithic reference, the ablation and the noise floor
   in worker processes, and the Monte Carlo study's results files (``auv-cosim sweep
   studies/robustness.toml``, and with ``--preset auto``, run separately: about 10 minutes each on 2 cores)
   and the summary of the tuning that made the ``auto`` presets (``auv-cosim tune studies/tune.toml``);
2. evaluating (:mod:`.claims`): the paper's claims over the grid of convergence definitions, against the
   noise floor, into ``reproduction/claims.json`` (every number of the report, with the command, date,
   machine and git commit), beside ``metrics.csv``, ``ablation.csv``, the study's results, the multirate
   runs (:mod:`auv_cosim.multirate`) and the figures;
3. rendering (:mod:`.render`, prose in ``templates/REPRODUCTION.md``): ``REPRODUCTION.md`` from
   ``claims.json`` alone, so the committed report can be checked against the committed data.

The report goes under ``OUT`` (``OUT/REPRODUCTION.md``, ``OUT/reproduction/``); ``--docs`` writes it over
the committed ``docs/REPRODUCTION.md`` and ``docs/reproduction/`` instead. Never edit those by hand.
"""

from __future__ import annotations

import argparse
import csv
import datetime as _dt
import io
import json
import math
import os
import shutil
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from auv_cosim.scenarios import PRESETS
from orchestrator.outputs import write_atomic

from . import ablation as ablation_mod
from . import claims as claims_mod
from . import figures as figures_mod
from . import noise as noise_mod
from . import paper_claims, runs
from . import sensitivity as sensitivity_mod
from . import steps as steps_mod
from .agreement import run_parallel
from .options import DEFAULT_DOCS, add_arguments, command_line, study_steps
from .render import render

REPORT_NAME = "REPRODUCTION.md"
DATA_DIR = figures_mod.DATA_DIR
SCHEMA = 2
jsonable = runs.jsonable


def write_ablation_csv(entries: Sequence[Mapping[str, Any]], path: Path) -> None:
    metric_names = [*ablation_mod.METRICS, "saturated_fraction"]
    table = io.StringIO(newline="")
    writer = csv.writer(table)
    writer.writerow(["study", "scene", "controller", "preset", "factors", "parameters", *metric_names])
    for e in entries:
        writer.writerow([e["study"], e["scene"], e["controller"], e["preset"],
                         json.dumps(jsonable(e["factors"]), sort_keys=True),
                         json.dumps(jsonable(e["parameters"]), sort_keys=True),
                         *(repr(e["metrics"].get(m, math.nan)) for m in metric_names)])  # fmt: skip
    write_atomic(path, table.getvalue())


def evaluate(claims: Mapping[str, Any]) -> dict[str, Any]:
    """Every claim section from the data a report run keeps in ``claims.json``."""
    study = claims["monte_carlo_study"]
    return claims_mod.evaluate(claims["runs"], claims["ablation"], claims["noise"], study,
                               claims["generated"]["stop_time"], PRESETS, claims.get("monte_carlo_auto_study"),
                               claims.get("tuning"), resolution=claims["generated"]["step_size"],
                               steps=steps_mod.evaluate(claims.get("step_study")),
                               study_wide=claims.get("monte_carlo_wide_study"),
                               sensitivity=sensitivity_mod.evaluate(claims.get("sensitivity_runs")))  # fmt: skip


def generate(
    out: Path,
    docs: Path | None = None,
    stop_time: float = 100.0,
    step_size: float = 0.01,
    jobs: int | None = None,
    command: str = "",
    monte_carlo: Path | None = None,
    log=print,
    monte_carlo_auto: Path | None = None,
    tuning: Path | None = None,
    study_steps: Sequence[float] = steps_mod.STEPS,
    monte_carlo_wide: Path | None = None,
) -> dict[str, Any]:
    """Run everything and write the report under ``docs`` (default: ``out``); return the claims as written
    to ``claims.json``. ``monte_carlo``: the study's results file (None: no Monte Carlo section);
    ``monte_carlo_auto``: the same study with the ``auto`` presets; ``tuning``: the summary of the tuning that
    made them (``tune.json``, its ``convergence.png`` beside it); ``study_steps``: the steps of the step-size
    study on the C twins (empty: none)."""
    wall0 = time.perf_counter()
    out = Path(out)
    docs = Path(docs) if docs is not None else out
    started = _dt.datetime.now(_dt.UTC)
    git = runs.git_info()  # before this run rewrites its own outputs, which may be tracked files
    study = runs.read_monte_carlo(monte_carlo) if monte_carlo is not None else None
    study_auto = runs.read_monte_carlo(monte_carlo_auto) if monte_carlo_auto is not None else None
    study_wide = runs.read_monte_carlo(monte_carlo_wide) if monte_carlo_wide is not None else None
    tuned = runs.read_tuning(tuning) if tuning is not None else None
    data = docs / DATA_DIR
    if data.exists():
        shutil.rmtree(data)  # nothing of an older run may survive into this one
    data.mkdir(parents=True)
    matrix_dir = out / "matrix"
    log(f"comparison matrix into {matrix_dir}")
    matrix = runs.run_report_matrix(matrix_dir, stop_time, step_size, jobs, log)
    measured = runs.run_workers(stop_time, step_size, jobs, log)
    ablation = measured.ablation
    step_study = steps_mod.run_study(stop_time, jobs, log, study_steps) if study_steps else None
    sensitivity_runs = sensitivity_mod.sensitivity_runs()
    log(f"sensitivity: {len(sensitivity_runs)} runs on the C twins")
    sensitivity = run_parallel([(sensitivity_mod.run_sensitivity, (r, stop_time, step_size))
                                          for r in sensitivity_runs], jobs)  # fmt: skip

    extra_figures = {
        "roll": figures_mod.roll_figures(measured.ablation_results, docs),
        "chattering": figures_mod.chattering_figure(matrix_dir, docs, stop_time),
        "monte_carlo": None,
        "monte_carlo_auto": None,
        "monte_carlo_wide": None,
        "tuning": None,
    }
    from orchestrator.sweeps.store import meta_path

    for key, source, info in (
        ("monte_carlo", monte_carlo, study),
        ("monte_carlo_auto", monte_carlo_auto, study_auto),
        ("monte_carlo_wide", monte_carlo_wide, study_wide),
    ):
        if source is not None:
            shutil.copyfile(source, data / info["file"])
            shutil.copyfile(meta_path(source), meta_path(data / info["file"]))
            extra_figures[key] = figures_mod.monte_carlo_figure(data / info["file"], docs)
    if tuning is not None:
        shutil.copyfile(tuning, data / runs.TUNING_COPY)
        figure = Path(tuning).with_name("convergence.png")
        extra_figures["tuning"] = figures_mod.tuning_figure(figure, docs) if figure.is_file() else None
    log("multirate: the tuned DLISMC with its controller at 10, 20 and 50 ms")
    from auv_cosim.multirate import multirate_study

    multirate = multirate_study(data / "multirate", stop_time=stop_time)
    multirate["figure"] = f"{DATA_DIR}/multirate/{multirate['figure']}"
    shutil.copyfile(matrix_dir / "metrics.csv", data / "metrics.csv")
    write_ablation_csv(ablation, data / "ablation.csv")

    claims: dict[str, Any] = {
        "schema": SCHEMA,
        "generated": {
            "command": command,
            "date": started.isoformat(timespec="seconds"),
            "machine": runs.machine_info(),
            "git": git,
            "stop_time": stop_time,
            "step_size": step_size,
            "jobs": jobs or os.cpu_count(),
            "wall_time_s": time.perf_counter() - wall0,
            "monte_carlo_reason": None if monte_carlo is not None else "left out of this run (--no-monte-carlo)",
            "monte_carlo_auto_reason": None if monte_carlo_auto is not None else "not part of this run",
            "monte_carlo_wide_reason": None if monte_carlo_wide is not None else "not part of this run",
            "tuning_reason": None if tuning is not None else "no tuning summary given to this run",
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
            "oscillation_window": claims_mod.OSCILLATION_WINDOW,
        },
        "definitions": claims_mod.grid_description(),
        "noise_design": {
            "perturbation": noise_mod.PERTURBATION,
            "reruns": noise_mod.RERUNS,
            "seed": noise_mod.SEED,
        },  # fmt: skip
        "facts": claims_mod.preset_facts(),
        "matrix_parameters": runs.ALIKE,
        "runs": matrix,
        "figures": figures_mod.copy_scene_figures(matrix_dir, docs),
        "extra_figures": extra_figures,
        "ablation_design": {
            "reaction_torque_modes": list(ablation_mod.REACTION_TORQUE_MODES),
            "controllers": [list(c) for c in ablation_mod.CONTROLLER_PRESETS],
            "model_groups": {k: list(v) for k, v in ablation_mod.MODEL_GROUPS.items()},
            "model_factors": list(ablation_mod.MODEL_FACTORS),
            "eps_factors": list(ablation_mod.EPS_FACTORS),
        },
        "ablation": ablation,
        "noise": measured.noise,
        "monte_carlo_study": study,
        "monte_carlo_auto_study": study_auto,
        "monte_carlo_wide_study": study_wide,
        "tuning": tuned,
        "verification": measured.verification,
        "multirate": multirate,
        "relay_facts": steps_mod.relay_facts(study_steps or (step_size,)),
        "step_study": step_study,
        "sensitivity_runs": sensitivity,
    }
    # Evaluate what claims.json will hold, exactly as a reader of it would (NaN as null and back).
    stored = json.loads(json.dumps(jsonable(claims)))
    stored.update(jsonable(evaluate(stored)))
    text = json.dumps(stored, indent=1, sort_keys=False) + "\n"
    write_atomic(data / "claims.json", text)
    written = json.loads(text)  # the claims as a reader of claims.json gets them
    write_atomic(docs / REPORT_NAME, render(written))
    log(f"wrote {docs / REPORT_NAME} and {data} in {time.perf_counter() - wall0:.1f} s")
    return written


# ------------------------------------------------------------------------------------------------- CLI
def make_parser(prog: str = "python -m auv_cosim.verification.report") -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.splitlines()[0])
    add_arguments(parser)
    return parser


def run_from_args(args: argparse.Namespace, prog: str = "python -m auv_cosim.verification.report") -> int:
    """Build the FMUs (unless ``--no-build``), generate the report; 1 if a run of the matrix failed, 2 if the
    Monte Carlo results are missing where they are needed or ``--study-steps`` is not a list of steps."""
    try:
        study_steps(args.study_steps)
    except argparse.ArgumentTypeError as e:
        print(f"{prog}: error: {e}", file=sys.stderr)
        return 2
    monte_carlo = None if args.no_monte_carlo else Path(args.monte_carlo)
    if monte_carlo is not None and not monte_carlo.is_file():
        print(
            f"{prog}: error: {monte_carlo}: no results of the Monte Carlo study; run `auv-cosim sweep "
            "studies/robustness.toml` first (about 10 minutes on 2 cores), or pass --no-monte-carlo"
            + (" (not with --docs: the committed report is complete)" if args.docs else ""),
            file=sys.stderr,
        )
        return 2
    if args.docs and monte_carlo is None:
        print(f"{prog}: error: --docs needs the Monte Carlo study (drop --no-monte-carlo)", file=sys.stderr)
        return 2
    monte_carlo_auto = None if args.no_monte_carlo else Path(args.monte_carlo_auto)
    monte_carlo_wide = None if args.no_monte_carlo else Path(args.monte_carlo_wide)
    tuning = Path(args.tuning)
    for what, given, how in (("Monte Carlo study with the auto presets", monte_carlo_auto,
                              "`auv-cosim sweep studies/robustness.toml --preset auto`"),
                             ("wide Monte Carlo study", monte_carlo_wide,
                              "`auv-cosim sweep studies/robustness_wide_c.toml`"),
                             ("tuning summary", tuning, "`auv-cosim tune studies/tune.toml`")):  # fmt: skip
        if given is not None and not given.is_file():
            if args.docs:
                print(f"{prog}: error: {given}: no {what}; run {how} first (the committed report is complete)",
                      file=sys.stderr)  # fmt: skip
                return 2
            print(f"{prog}: warning: {given}: no {what} ({how}); the report goes without it", file=sys.stderr)
    monte_carlo_auto = monte_carlo_auto if monte_carlo_auto is not None and monte_carlo_auto.is_file() else None
    monte_carlo_wide = monte_carlo_wide if monte_carlo_wide is not None and monte_carlo_wide.is_file() else None
    tuning = tuning if tuning.is_file() else None
    if not args.no_build:
        from fmus.build import DEFAULT_DEST, build_all

        build_all(DEFAULT_DEST, log=None)
    claims = generate(Path(args.out), DEFAULT_DOCS if args.docs else None, args.stop_time, args.step, args.jobs,
                      command_line(prog, args), monte_carlo, monte_carlo_auto=monte_carlo_auto,
                      tuning=tuning, study_steps=study_steps(args.study_steps),
                      monte_carlo_wide=monte_carlo_wide)  # fmt: skip
    return 1 if any(r["status"] != "completed" for r in claims["runs"]) else 0


def main(argv: Sequence[str] | None = None) -> int:
    args = make_parser().parse_args(list(sys.argv[1:] if argv is None else argv))
    return run_from_args(args)


if __name__ == "__main__":
    sys.exit(main())
