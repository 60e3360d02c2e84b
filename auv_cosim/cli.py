"""The ``auv-cosim`` command line: build, run, compare, plot, validate, systems.

Every subcommand ends with one of the exit codes of :class:`Exit` (listed in ``auv-cosim --help`` and the
README), and every failure the user can act on is one line naming the file, component, variable or
option; a traceback only with ``--debug`` (or for a bug: a bug is not dressed up as a user error).
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import json
import signal
import sys
import traceback
from enum import IntEnum
from pathlib import Path

from orchestrator.algorithms import ALGORITHMS
from orchestrator.errors import CosimError, InterruptedRun, StepTimeoutError
from orchestrator.execution import DEFAULT_MAX_STEPS, EXIT_STUCK
from orchestrator.sweeps.spec import MAX_SAMPLES

from .project import FMU_BUILD_DIR, SYSTEMS_DIR
from .scenarios import PRESETS


class Exit(IntEnum):
    """The exit codes of every subcommand: the one table (``--help`` and the README list it)."""

    DONE = 0
    ERROR = 1
    USAGE = 2  # argparse's own
    STEP_TIMEOUT = EXIT_STUCK  # an FMI call exceeded --step-timeout (the engine's watchdog exits with it)
    INTERRUPTED = 130  # Ctrl-C (SIGINT), 128 + 2 as a shell reports it
    TERMINATED = 143  # SIGTERM, 128 + 15


EXIT_MEANINGS = {
    Exit.DONE: "done (a run completed, or an FMU ended it as terminated)",
    Exit.ERROR: "error (a bad file, option or parameter, a failed or crashed run)",
    Exit.USAGE: "usage error (unknown option, missing argument)",
    Exit.STEP_TIMEOUT: "an FMI call exceeded --step-timeout",
    Exit.INTERRUPTED: "interrupted (Ctrl-C, SIGINT); what finished is on disk",
    Exit.TERMINATED: "terminated (SIGTERM); what finished is on disk",
}


def exit_codes_text() -> str:
    return "exit codes:\n" + "\n".join(f"  {int(code):<4d} {text}" for code, text in EXIT_MEANINGS.items())


def exit_for_signal(signum: int) -> Exit:
    return Exit.TERMINATED if signum == signal.SIGTERM else Exit.INTERRUPTED


def exit_for_error(exc: BaseException) -> Exit:
    if isinstance(exc, InterruptedRun):
        return exit_for_signal(exc.signal)
    if isinstance(exc, StepTimeoutError):
        return Exit.STEP_TIMEOUT
    return Exit.ERROR


class Terminated(KeyboardInterrupt):
    """SIGTERM outside a run (which handles it itself): unwinds like Ctrl-C, exits 143."""

    signum = signal.SIGTERM


def _raise_terminated(signum, frame) -> None:
    raise Terminated


def _value(text: str):
    """A --set value: int, float, true/false, or else a string."""
    try:
        return int(text)
    except ValueError:
        pass
    try:
        value = float(text)
    except ValueError:
        pass
    else:
        if value in (float("inf"), float("-inf")) and "inf" not in text.lower():
            raise ValueError(f"{text} is outside the range of a Real (a 64-bit float: at most 1.8e308)")
        return value
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    return text


def _assignments(items: list[str]) -> dict:
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or "." not in name:
            raise CosimError(f"--set {item!r}: expected component.variable=value")
        try:
            out[name.strip()] = _value(value.strip())
        except ValueError as exc:
            raise CosimError(f"--set {item!r}: {exc}") from None
    return out


def _build(out: Path | None = None, force: bool = False, quiet: bool = False) -> list[Path]:
    from fmus.build import build_all
    from fmus.build_c import build_c_fmus

    dest = Path(out) if out else FMU_BUILD_DIR
    log = None if quiet else print
    paths = build_all(dest, force=force, log=log)
    return [*paths, *build_c_fmus(dest, force=force, log=log)]


def _uses_project_fmus(system: str | Path) -> bool:
    """Whether a system file names FMUs this project builds (``build/fmus``): only then are they built
    before a run; a foreign system runs as it is."""
    from orchestrator.ssp import read_ssd

    root = FMU_BUILD_DIR.resolve()
    return any(root in c.source.resolve().parents for c in read_ssd(system).components.values())


def cmd_build(args: argparse.Namespace) -> int:
    _build(args.out, args.force)
    return 0


def cmd_systems(args: argparse.Namespace) -> int:
    from .systems import write_all, write_parameter_sets

    paths = write_parameter_sets(Path(args.dir) / "parameters") if args.parameters_only else write_all(Path(args.dir))
    for p in paths:
        print(f"wrote {p}")
    return 0


def default_run_out(system: str | Path, parameter_sets, assignments) -> Path:
    """``results/<system>``, or ``results/<system>_<digest>`` for a run with parameter sets or --set values:
    runs of one system with different parameters do not share a folder."""
    stem = Path(system).stem
    if not parameter_sets and not assignments:
        return Path("results") / stem
    given = {"parameter_sets": [str(Path(p).resolve()) for p in parameter_sets],
             "set": sorted((k, repr(v)) for k, v in assignments.items())}
    digest = hashlib.sha256(json.dumps(given, sort_keys=True).encode()).hexdigest()[:8]
    return Path("results") / f"{stem}_{digest}"


def _simulate(system, settings, overrides, parameter_sets, out, csv_process, progress, quiet, heartbeat):
    """The child side of ``auv-cosim run`` (see orchestrator.supervision): the run, and what to print."""
    from orchestrator.execution import Execution
    from orchestrator.observers import ProgressBar, output_observers

    execution = Execution(system, settings, overrides, parameter_sets=parameter_sets)
    execution.observers = [*output_observers(out, csv_process=csv_process), heartbeat]
    if progress:
        execution.observers.append(ProgressBar(execution.n_steps, label=execution.system.name, quiet=quiet))
    try:
        summary = execution.run()  # warnings (e.g. an input left at its start value) go to the "orchestrator" logger
    except CosimError as exc:
        return int(exit_for_error(exc)), {"error": str(exc), "code": int(exit_for_error(exc))}
    ended = summary.status
    if execution.terminated:
        who = execution.terminated
        ended += f" by {who['component']} at t = {who['time']:g} s"
    line = (f"{ended}: {summary.steps} steps to t = {summary.time:g} s in {summary.wall_time:.2f} s "
            f"({summary.steps / max(summary.wall_time, 1e-9):.0f} steps/s); results in {out}")  # fmt: skip
    return int(Exit.DONE), {"out": line}


class RunCrashed(CosimError):
    """The simulating process died (a signal, or an exit inside an FMU) before it could say how it ended."""


def cmd_run(args: argparse.Namespace) -> int:
    from orchestrator.execution import Execution, RunSettings, parameter_overrides
    from orchestrator.outputs import prepare_folder
    from orchestrator.supervision import Supervisor

    if not args.no_build and _uses_project_fmus(args.system):
        _build(quiet=True)
    settings = RunSettings(
        args.start_time,
        args.stop_time,
        args.step,
        args.algorithm,
        tuple(args.record or ("*",)),
        args.record_every,
        on_discard=args.on_discard,
        step_timeout=args.step_timeout,
        strict=args.strict,
        max_steps=args.max_steps,
    )
    assignments = _assignments(args.set or [])
    sets = [str(p) for p in args.parameter_set or ()]
    overrides = parameter_overrides(sets, assignments)
    Execution(args.system, settings, overrides, parameter_sets=sets)  # the arguments, checked before any output
    out = Path(args.out) if args.out else default_run_out(args.system, sets, assignments)
    lock = prepare_folder(out, force=args.force)
    try:
        with Supervisor() as supervisor:
            child = supervisor.start(
                _simulate,
                (str(args.system), settings, overrides, sets, str(out), not args.inline_csv, not args.no_progress,
                 getattr(args, "quiet", False)),
                out_dir=out,
                record={"system": str(args.system), "parameter_sets": sets},
            )  # fmt: skip
            supervisor.wait_all()
    finally:
        lock.release()
    if child.crash is not None:
        raise RunCrashed(child.crash["message"], file=args.system)
    payload = child.payload or {}
    if payload.get("out"):
        print(payload["out"])
    if payload.get("error"):
        interrupted = payload["code"] in (Exit.INTERRUPTED, Exit.TERMINATED)
        print(f"auv-cosim run: {'' if interrupted else 'error: '}{payload['error']}; results in {out}", file=sys.stderr)
    return child.exitcode


def cmd_compare(args: argparse.Namespace) -> int:
    from .compare import compare

    if not args.no_build:
        _build(quiet=True)
    outcomes = compare(
        args.out,
        scenes=args.scenes,
        controllers=args.controllers,
        presets=args.presets,
        stop_time=args.stop_time,
        step_size=args.step,
        jobs=args.jobs,
        systems_dir=Path(args.systems) if args.systems else SYSTEMS_DIR,
        plots=not args.no_plots,
    )
    return 0 if all(o.status == "completed" for o in outcomes) else 1


def cmd_plot(args: argparse.Namespace) -> int:
    from .plots import plot_results

    for path in plot_results(Path(args.results), Path(args.out) if args.out else None):
        print(f"wrote {path}")
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    from orchestrator.validate import validate_paths

    paths = [Path(p) for p in args.paths] or [
        *sorted(FMU_BUILD_DIR.glob("*.fmu")),
        *sorted(SYSTEMS_DIR.glob("*.ssd")),
    ]
    problems = validate_paths(paths, log=print)
    print(f"{len(paths)} file(s) checked, {problems} with problems")
    return 1 if problems else 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from auv_cosim.sweep_plots import box_plots
    from orchestrator.sweeps import load_study, run_sweep

    if not args.no_build:
        _build(quiet=True)
    from .metrics import TRACKING

    study = load_study(args.spec, samples=args.samples, analysis=TRACKING, max_samples=args.max_samples,
                       preset=args.preset)  # fmt: skip
    summary = run_sweep(study, args.out, scheduler=args.scheduler, workers=args.workers, resume=args.resume,
                        force=args.force, progress=not args.no_progress, quiet=not args.verbose,
                        quiet_progress=getattr(args, "quiet", False))  # fmt: skip
    if summary.interrupted:  # it said so in one line
        return int(exit_for_signal(summary.signal))
    if args.plot and summary.completed + summary.skipped:
        box_plots(summary.out)
    return 0 if summary.finished else 1


def cmd_sweep_plot(args: argparse.Namespace) -> int:
    from auv_cosim.sweep_plots import box_plots

    box_plots(args.results, args.out, args.metrics)
    return 0


def cmd_tune(args: argparse.Namespace) -> int:
    import shlex

    from .tuning import tune

    if not args.no_build:
        _build(quiet=True)
    command = shlex.join(["auv-cosim", "tune", *sys.argv[2:]]) if sys.argv[1:2] == ["tune"] else "auv-cosim tune"
    tune(args.spec, args.out, scheduler=args.scheduler, workers=args.workers, resume=args.resume, force=args.force,
         quick=args.quick, evaluate=not args.no_evaluate, write=args.write_preset, progress=not args.no_progress,
         quiet=not args.verbose, quiet_progress=getattr(args, "quiet", False), command=command)  # fmt: skip
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from .verification.report import run_from_args

    return run_from_args(args, "auv-cosim report")


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="auv-cosim",
        description="Co-simulation of a 6-DOF AUV with DLISMC, PID and DLPID (FMI 2.0).",
        epilog=exit_codes_text(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--debug", action="store_true", help="show the Python traceback of an error")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("build", help="build every FMU into build/fmus (skips those that are current)")
    p.add_argument("--out", help="destination folder (default: build/fmus of the project)")
    p.add_argument("--force", action="store_true", help="rebuild even if current")
    p.set_defaults(func=cmd_build)

    p = sub.add_parser("run", help="run one system (.ssd)")
    p.add_argument("system", help="the system structure file, e.g. systems/dlismc.ssd")
    p.add_argument("--stop-time", type=float, help="stop time [s] (default: the system's DefaultExperiment)")
    p.add_argument("--start-time", type=float, help="start time [s]")
    p.add_argument("--step", type=float, help="communication step [s] (default: the system's, else 0.01)")
    p.add_argument("--algorithm", choices=tuple(ALGORITHMS), help="stepping algorithm")
    p.add_argument("--parameter-set", "-p", action="append", metavar="FILE.ssv",
                   help="system-level parameter set (component.variable); repeatable, later ones win")  # fmt: skip
    p.add_argument("--set", action="append", metavar="COMP.VAR=VALUE", help="one parameter; repeatable")
    p.add_argument("--record", action="append", metavar="PATTERN",
                   help="recorded variables, e.g. 'plant.*' or 'controller.tau_*' (default: every output)")  # fmt: skip
    p.add_argument("--record-every", type=int, default=1, metavar="N", help="record every N-th step")
    p.add_argument("--out", help="output folder (default: results/<system name>, with a digest of -p and --set "
                   "when given); refused if it holds another run's results, unless --force")  # fmt: skip
    p.add_argument("--force", action="store_true",
                   help="replace a previous run's results in --out (only results.csv, run.json, fmu.log)")  # fmt: skip
    p.add_argument("--max-steps", type=int, default=DEFAULT_MAX_STEPS, metavar="N",
                   help=f"refuse a run of more communication steps (default: {DEFAULT_MAX_STEPS})")  # fmt: skip
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-build", action="store_true", help="do not build missing or stale FMUs first")
    p.add_argument(
        "--on-discard",
        choices=("retry", "stop"),
        default="retry",
        help="a step an FMU discards: roll back and retry in smaller steps (if every FMU can), or stop",
    )
    p.add_argument("--step-timeout", type=float, metavar="SECONDS",
                   help="wall-clock limit of any one FMI call, from fmi2Instantiate to fmi2FreeInstance; exit status "
                        "3 when exceeded (default: none)")  # fmt: skip
    p.add_argument("--strict", action="store_true",
                   help="refuse an input that is neither connected nor given a value (default: it keeps its start "
                        "value, with a warning)")  # fmt: skip
    p.add_argument("--inline-csv", action="store_true",
                   help="format results.csv in this process (default: a writer process on a spare core)")  # fmt: skip
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("compare", help="the paper's matrix: scenes x controllers (x presets), in parallel")
    p.add_argument("--out", default="results", help="output folder (default: results)")
    p.add_argument("--scenes", type=int, nargs="+", default=[1, 2])
    p.add_argument("--controllers", nargs="+", default=["dlismc", "pid", "dlpid"], choices=["dlismc", "pid", "dlpid"])
    p.add_argument("--presets", nargs="+", default=["paper"], choices=PRESETS,
                   help="gain presets; a controller without a 'tuned' preset runs its 'paper' gains")  # fmt: skip
    p.add_argument("--stop-time", type=float, default=100.0)
    p.add_argument("--step", type=float, default=0.01)
    p.add_argument("--jobs", type=int, help="worker processes (default: one per core)")
    p.add_argument("--systems", help="folder of the system files (default: the project's systems/)")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--no-build", action="store_true")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("plot", help="the figure set from saved results (a run folder or a compare folder)")
    p.add_argument("results", help="a run folder (results.csv, run.json) or a folder of run folders")
    p.add_argument("--out", help="where to write the figures, mirroring the folders of the runs (default: "
                   "beside the results: the run folder itself, or the folder holding the runs of one scene)")
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser("validate", help="check FMUs and system files")
    p.add_argument("paths", nargs="*", help=".fmu and .ssd files (default: build/fmus/*.fmu and systems/*.ssd)")
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("systems", help="rewrite systems/*.ssd and the parameter sets from the data files")
    p.add_argument("--dir", default=str(SYSTEMS_DIR))
    p.add_argument("--parameters-only", action="store_true", help="only systems/parameters/*.ssv")
    p.set_defaults(func=cmd_systems)

    p = sub.add_parser("sweep", help="a parameter sweep or Monte Carlo study (TOML) on Dask; docs/SWEEPS.md")
    p.add_argument("spec", help="the study file, e.g. studies/robustness.toml")
    p.add_argument("--out", help="results file: .csv (default) or .parquet (default: results/sweeps/<name>.csv)")
    p.add_argument("--scheduler", metavar="tls://HOST:PORT", help="an existing Dask scheduler; its TLS credentials "
                   "from Dask's configuration, docs/SWEEPS.md (default: a local cluster of one worker process per "
                   "core, on TLS with temporary credentials)")  # fmt: skip
    p.add_argument("--workers", type=int, help="worker processes of the local cluster (default: one per core)")
    p.add_argument("--samples", type=int, help="number of random draws, instead of the study's `samples`")
    p.add_argument("--preset", metavar="NAME", help="run every case with this gain preset instead of its own (the "
                   "same realisations; the study is named <name>_<NAME>, its results results/sweeps/<name>_<NAME>.csv "
                   "by default)")  # fmt: skip
    p.add_argument("--resume", action="store_true", help="keep the samples already done in --out, run the rest")
    p.add_argument("--force", action="store_true",
                   help="replace an existing results file (a .csv file and its .study.json, or the part files of a "
                        ".parquet folder; never anything else)")  # fmt: skip
    p.add_argument("--max-samples", type=int, default=MAX_SAMPLES, metavar="N",
                   help=f"refuse a study of more samples (default: {MAX_SAMPLES})")  # fmt: skip
    p.add_argument("--plot", action="store_true", help="draw the box plots and the summary table at the end")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-build", action="store_true", help="do not build missing or stale FMUs first")
    p.add_argument("--verbose", action="store_true", help="show the Dask cluster's warnings")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("sweep-plot", help="box plots and median/IQR table per case of a sweep's results")
    p.add_argument("results", help="the results file of `auv-cosim sweep` (.csv or .parquet)")
    p.add_argument("--out", help="folder for the PNG and the summary (default: beside the results)")
    p.add_argument("--metrics", nargs="+", help="metrics to plot (default: the study's [plot] metrics)")
    p.set_defaults(func=cmd_sweep_plot)

    p = sub.add_parser("tune", help="tune controller gains by optimisation over co-simulation runs (TOML) on Dask; "
                       "docs/TUNING.md")  # fmt: skip
    p.add_argument("spec", help="the tuning file, e.g. studies/tune.toml")
    p.add_argument("--out", help="folder of the evaluations, tune.json and convergence.png (default: "
                   "results/tune/<name>)")  # fmt: skip
    p.add_argument("--scheduler", metavar="tls://HOST:PORT", help="an existing Dask scheduler (as for sweep; its "
                   "workers need only this package: the FMUs are shipped to them)")  # fmt: skip
    p.add_argument("--workers", type=int, help="worker processes of the local cluster (default: one per core)")
    p.add_argument("--resume", action="store_true", help="go on from the evaluations on file (a killed tuning): "
                   "finished ones are read back, not run again")  # fmt: skip
    p.add_argument("--force", action="store_true", help="start afresh, replacing the evaluations on file")
    p.add_argument("--quick", action="store_true", help="a few evaluations end to end: population 5, 2 "
                   "generations, 5-s runs (a test of the whole chain, not a tuning)")  # fmt: skip
    p.add_argument("--no-evaluate", action="store_true",
                   help="skip the check of the best gains on the Python FMUs in every scene")  # fmt: skip
    p.add_argument("--write-preset", metavar="NAME", help="write the best gains as preset NAME (e.g. auto) into "
                   "auv_core/data/controllers.toml and regenerate the parameter sets")  # fmt: skip
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-build", action="store_true", help="do not build missing or stale FMUs first")
    p.add_argument("--verbose", action="store_true", help="show the Dask cluster's warnings")
    p.set_defaults(func=cmd_tune)

    p = sub.add_parser("report", help="the reproduction report from a fresh run, under results/report (--docs: over "
                       "the committed docs/REPRODUCTION.md)")
    from .verification.options import add_arguments as add_report_arguments

    add_report_arguments(p)
    p.set_defaults(func=cmd_report)
    for p in sub.choices.values():  # --debug after the subcommand too; SUPPRESS keeps a --debug given before it
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    import threading

    from fmus.build import BuildError

    previous = signal.getsignal(signal.SIGTERM) if threading.current_thread() is threading.main_thread() else 0
    if previous in (signal.SIG_DFL, None):
        signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        return int(args.func(args))
    except (CosimError, BuildError) as exc:  # our errors: one line; anything else is a bug and shows as one
        if args.debug:
            traceback.print_exc()
        print(f"auv-cosim {args.command}: error: {exc}", file=sys.stderr)
        return int(exit_for_error(exc))
    except KeyboardInterrupt as exc:  # Ctrl-C, SIGTERM (Terminated), or an interrupted compare or sweep
        if args.debug:
            traceback.print_exc()
        code = exit_for_signal(signal.SIGTERM if isinstance(exc, Terminated) else getattr(exc, "signum", signal.SIGINT))
        with contextlib.suppress(ValueError):  # a late Ctrl-C while the interpreter exits must not change the code
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        print(f"auv-cosim {args.command}: {'terminated' if code == Exit.TERMINATED else 'interrupted'}",
              file=sys.stderr)  # fmt: skip
        return int(code)
    finally:
        if previous in (signal.SIG_DFL, None):
            signal.signal(signal.SIGTERM, previous or signal.SIG_DFL)


if __name__ == "__main__":
    sys.exit(main())
