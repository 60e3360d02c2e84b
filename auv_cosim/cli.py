"""The ``auv-cosim`` command line: build, run, compare, plot, validate, systems."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from orchestrator.errors import CosimError

from .project import FMU_BUILD_DIR, SYSTEMS_DIR

# Every command imports what it needs inside its function: importing the engine (fmpy, numpy, lxml) or the
# builders (pythonfmu) is a good part of a short command's start-up, and most commands need only some of it.


class _AlgorithmNames:
    """``--algorithm``'s choices, the engine's own list (orchestrator.algorithms.ALGORITHMS), read only when
    argparse checks a given value or prints the help (so the option has a metavar: argparse would list the
    choices to make one)."""

    @staticmethod
    def _names() -> tuple[str, ...]:
        from orchestrator.algorithms import ALGORITHMS

        return tuple(ALGORITHMS)

    def __contains__(self, name: object) -> bool:
        return name in self._names()

    def __iter__(self):
        return iter(self._names())


def _value(text: str):
    """A --set value: int, float, true/false, or else a string."""
    for convert in (int, float):
        try:
            return convert(text)
        except ValueError:
            pass
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    return text


def _assignments(items: list[str]) -> dict:
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or "." not in name:
            raise CosimError(f"--set {item!r}: expected component.variable=value")
        out[name.strip()] = _value(value.strip())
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


def cmd_run(args: argparse.Namespace) -> int:
    from orchestrator.execution import Execution, RunSettings, parameter_overrides
    from orchestrator.observers import ProgressBar, output_observers

    if not args.no_build and _uses_project_fmus(args.system):
        _build(quiet=True)
    out = Path(args.out) if args.out else Path("results") / Path(args.system).stem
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
    )
    execution = Execution(
        args.system,
        settings,
        parameter_overrides(args.parameter_set or (), _assignments(args.set or [])),
        parameter_sets=args.parameter_set or (),
    )
    execution.observers = output_observers(out, csv_process=not args.inline_csv)
    if not args.no_progress:
        execution.observers.append(ProgressBar(execution.n_steps, label=execution.system.name))
    summary = execution.run()  # warnings (e.g. an input left at its start value) go to the "orchestrator" logger
    ended = summary.status
    if execution.terminated:
        who = execution.terminated
        ended += f" by {who['component']} at t = {who['time']:g} s"
    print(f"{ended}: {summary.steps} steps to t = {summary.time:g} s in {summary.wall_time:.2f} s "
          f"({summary.steps / max(summary.wall_time, 1e-9):.0f} steps/s); results in {out}")  # fmt: skip
    return 0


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
    from orchestrator.results import read_results, read_run_info

    from .plots import scene_figures
    from .scenarios import CONTROLLERS

    root = Path(args.results)
    runs = sorted(p.parent for p in root.rglob("results.csv"))
    if not runs:
        raise CosimError("no results.csv under this folder", file=root)
    groups: dict[tuple[Path, int], dict] = {}
    for run in runs:
        info = read_run_info(run)
        scene = int(info.get("parameters", {}).get("reference", {}).get("scene", 1))
        label = CONTROLLERS.get(run.name, run.name)
        groups.setdefault((run.parent, scene), {})[label] = read_results(run)
    for (folder, scene), group in groups.items():
        for path in scene_figures(group, scene, Path(args.out) if args.out else folder):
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

    study = load_study(args.spec, samples=args.samples, analysis=TRACKING)
    try:
        summary = run_sweep(study, args.out, scheduler=args.scheduler, workers=args.workers, resume=args.resume,
                            force=args.force, progress=not args.no_progress, quiet=not args.verbose)  # fmt: skip
    except KeyboardInterrupt:
        return 130
    if summary.interrupted:
        return 130
    if args.plot and summary.completed + summary.skipped:
        box_plots(summary.out)
    return 0 if summary.finished else 1


def cmd_sweep_plot(args: argparse.Namespace) -> int:
    from auv_cosim.sweep_plots import box_plots

    box_plots(args.results, args.out, args.metrics)
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    from .verification.report import run_from_args

    return run_from_args(args, "auv-cosim report")


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="auv-cosim", description="Co-simulation of a 6-DOF AUV with DLISMC, PID and DLPID (FMI 2.0)."
    )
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
    p.add_argument("--algorithm", choices=_AlgorithmNames(), metavar="NAME",
                   help="stepping algorithm: %(choices)s (default: the system file's, else the first)")  # fmt: skip
    p.add_argument("--parameter-set", "-p", action="append", metavar="FILE.ssv",
                   help="system-level parameter set (component.variable); repeatable, later ones win")  # fmt: skip
    p.add_argument("--set", action="append", metavar="COMP.VAR=VALUE", help="one parameter; repeatable")
    p.add_argument("--record", action="append", metavar="PATTERN",
                   help="recorded variables, e.g. 'plant.*' or 'controller.tau_*' (default: every output)")  # fmt: skip
    p.add_argument("--record-every", type=int, default=1, metavar="N", help="record every N-th step")
    p.add_argument("--out", help="output folder (default: results/<system name>)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-build", action="store_true", help="do not build missing or stale FMUs first")
    p.add_argument(
        "--on-discard",
        choices=("retry", "stop"),
        default="retry",
        help="a step an FMU discards: roll back and retry in smaller steps (if every FMU can), or stop",
    )
    p.add_argument("--step-timeout", type=float, metavar="SECONDS",
                   help="wall-clock limit of one doStep (default: none)")  # fmt: skip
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
    p.add_argument("--presets", nargs="+", default=["paper"], choices=["paper", "tuned"],
                   help="gain presets; a controller without a 'tuned' preset runs its 'paper' gains")  # fmt: skip
    p.add_argument("--stop-time", type=float, default=100.0)
    p.add_argument("--step", type=float, default=0.01)
    p.add_argument("--jobs", type=int, help="worker processes (default: one per core)")
    p.add_argument("--systems", help="folder of the system files (default: the project's systems/)")
    p.add_argument("--no-plots", action="store_true")
    p.add_argument("--no-build", action="store_true")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("plot", help="the figure set from saved results (a compare or run folder)")
    p.add_argument("results", help="folder with run folders (each with results.csv and run.json)")
    p.add_argument("--out", help="where to write the figures (default: beside the runs)")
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
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", help="an existing Dask scheduler (default: a local "
                   "cluster of one worker process per core)")  # fmt: skip
    p.add_argument("--workers", type=int, help="worker processes of the local cluster (default: one per core)")
    p.add_argument("--samples", type=int, help="number of random draws, instead of the study's `samples`")
    p.add_argument("--resume", action="store_true", help="keep the samples already done in --out, run the rest")
    p.add_argument("--force", action="store_true", help="overwrite an existing results file")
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

    p = sub.add_parser("report", help="the reproduction report: docs/REPRODUCTION.md from a fresh run")
    from .verification.options import add_arguments as add_report_arguments

    add_report_arguments(p)
    p.set_defaults(func=cmd_report)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    try:
        return args.func(args)
    except CosimError as exc:
        print(f"auv-cosim {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except Exception as exc:  # the builders' and presets' own errors
        from fmus.build import BuildError

        if isinstance(exc, BuildError | KeyError | ValueError):
            print(f"auv-cosim {args.command}: error: {exc}", file=sys.stderr)
            return 1
        raise


if __name__ == "__main__":
    sys.exit(main())
