"""The ``auv-cosim`` command line: build, run, export, compare, plot, animate, validate, systems, sweep,
multirate, report.

Every subcommand takes ``-q/--quiet`` (errors only) and ``-v/--verbose`` (``-vv``: debug), mapped to the
levels of the ``logging`` module, configured once in :func:`main`; the engine logs its warnings to the
``orchestrator`` logger. Every subcommand ends with one of the exit codes of :class:`Exit` (listed in
``auv-cosim --help`` and the README), and every failure the user can act on is one line naming the file,
component, variable or option; a traceback only with ``--debug`` (or for a bug: a bug is not dressed up as
a user error).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import logging
import shutil
import signal
import sys
import textwrap
import traceback
from enum import IntEnum
from pathlib import Path

from orchestrator.errors import CosimError, InterruptedRun, StepTimeoutError
from orchestrator.limits import DEFAULT_MAX_STEPS, EXIT_STUCK, MAX_SAMPLES

from .arguments import (
    MAX_WORKERS_PER_CORE,
    check_workers,
    file_system_error,
    positive_number,
    positive_seconds,
    workers,
)
from .project import FMU_BUILD_DIR, SYSTEMS_DIR
from .scenarios import CONTROLLERS, PRESETS, SCENES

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
    """A --set value: int, float, true/false, or else a string (numbers as an .ssv writes them: arguments)."""
    from .arguments import is_integer_text, is_real_text

    if is_integer_text(text):
        return int(text)
    try:
        value = float(text) if is_real_text(text) else None
    except ValueError:
        value = None
    if value is not None:
        if value in (float("inf"), float("-inf")) and "inf" not in text.lower():
            raise ValueError(f"{text} is outside the range of a Real (a 64-bit float: at most 1.8e308)")
        return value
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    return text


def _assignments(items: list[str], component: str | None = None) -> dict:
    """``--set`` items as ``{component.variable: value}``; with ``component`` (a run of one FMU) a bare
    ``variable=value`` names a variable of that component."""
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if component is not None and sep and not name.startswith(component + "."):
            name = f"{component}.{name}"
        if not sep or "." not in name:
            raise CosimError(f"--set {item!r}: expected component.variable=value")
        try:
            out[name] = _value(value.strip())
        except ValueError as exc:
            raise CosimError(f"--set {item!r}: {exc}") from None
    return out


def _component_steps(items: list[str]) -> dict[str, float]:
    """--component-step COMPONENT=SECONDS values."""
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            sep = ""
        if not sep or not name.strip():
            raise CosimError(f"--component-step {item!r}: expected component=seconds, e.g. controller=0.05")
    return out


def _build(out: Path | None = None, force: bool = False, quiet: bool = False) -> list[Path]:
    from fmus.build import build_all
    from fmus.build_c import build_c_fmus

    dest = Path(out) if out else FMU_BUILD_DIR
    log = None if quiet else print
    paths = build_all(dest, force=force, log=log)
    return [*paths, *build_c_fmus(dest, force=force, log=log)]


def _build_for(system: str | Path, quiet: bool = False) -> list[Path]:
    """Build the project's FMUs a system file names (in ``build/fmus``) if they are missing or stale, and
    only those (a C twin brings its Python twin, whose interface it copies); a foreign system (or a
    single FMU file) runs as it is. Checking all eleven FMUs before every run would cost more than a
    short run."""
    from orchestrator.ssp import read_ssd

    if Path(system).suffix.lower() == ".fmu":
        return []
    root = FMU_BUILD_DIR.resolve()
    named = {c.source.resolve() for c in read_ssd(system).components.values()}
    named = sorted(p.name for p in named if p.parent == root)
    if not named:
        return []
    from fmus.build import build_fmu, discover
    from fmus.build_c import build_c_fmu, c_twins

    python = {s.filename: s for s in discover()}
    twins = {t.filename: t for t in c_twins().values()}
    paths = []
    for name in named:
        if name in python:
            path, rebuilt = build_fmu(python[name], FMU_BUILD_DIR)
        elif name in twins:
            path, rebuilt = build_c_fmu(twins[name], FMU_BUILD_DIR)
        else:  # not one of ours (a file someone put there): the run says if it is missing
            continue
        if not quiet:
            print(f"{'built' if rebuilt else 'up to date'}: {path}")
        paths.append(path)
    return paths


def _say(args: argparse.Namespace, text: str) -> None:
    """A result line on stdout, unless ``-q``."""
    if not args.quiet:
        print(text)


def cmd_build(args: argparse.Namespace) -> int:
    _build(args.out, args.force, quiet=args.quiet)
    return 0


def cmd_systems(args: argparse.Namespace) -> int:
    from .systems import write_all, write_all_parameter_sets

    if args.refresh and args.dir is not None:
        raise CosimError("--refresh rewrites the committed systems/; it takes no --dir")
    folder = SYSTEMS_DIR if args.refresh else Path(args.dir or DEFAULT_SYSTEMS_OUT)
    if not args.parameters_only and not args.no_build:
        _build(quiet=args.verbose < 1)  # the system files declare the FMUs' connectors
    paths = write_all_parameter_sets(folder) if args.parameters_only else write_all(folder)
    if args.refresh and not args.parameters_only:
        from .c_studies import write_c_studies

        paths += write_c_studies()  # the studies on the C systems, from the Python ones
    for p in paths:
        _say(args, f"wrote {p}")
    return 0


def default_run_out(system: str | Path, parameter_sets, assignments) -> Path:
    """``results/<system>``, or ``results/<system>_<digest>`` for a run with parameter sets or --set values:
    runs of one system with different parameters do not share a folder."""
    stem = Path(system).stem
    if not parameter_sets and not assignments:
        return Path("results") / stem
    given = {
        "parameter_sets": [str(Path(p).resolve()) for p in parameter_sets],
        "set": sorted((k, repr(v)) for k, v in assignments.items()),
    }
    digest = hashlib.sha256(json.dumps(given, sort_keys=True).encode()).hexdigest()[:8]
    return Path("results") / f"{stem}_{digest}"


def _simulate(system, settings, overrides, parameter_sets, out, csv_process, progress, quiet, log_setup, real_time,
              heartbeat):  # fmt: skip
    """The child side of ``auv-cosim run`` (see orchestrator.supervision): the run, and what to print. The
    child logs to the stderr it shares with its parent, at the parent's levels (``log_setup``). ``real_time``:
    (factor, strict) to pace the run against the wall clock (orchestrator.realtime), or None."""
    from orchestrator.execution import Execution
    from orchestrator.observers import FmuMessages, ProgressBar, output_observers

    configure_logging(*log_setup)
    execution = Execution(system, settings, overrides, parameter_sets=parameter_sets)
    outputs = output_observers(out, csv_process=csv_process)
    pacer = None
    if real_time is not None:  # before the run record (the last), which writes what the pacer measured
        from orchestrator.realtime import RealTime

        pacer = RealTime(*real_time, record=outputs[-1])
        outputs.insert(len(outputs) - 1, pacer)
    execution.observers = [*outputs, FmuMessages(), heartbeat]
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
    paced = pacer.summary if pacer is not None else {}
    if paced.get("achieved_factor"):
        line += (f"; {paced['achieved_factor']:.3g} x real time (target {paced['factor']:g}, largest lag "
                 f"{paced['largest_lag_s']:.3g} s)")  # fmt: skip
    return int(Exit.DONE), {"out": line}


class RunCrashed(CosimError):
    """The simulating process died (a signal, or an exit inside an FMU) before it could say how it ended."""


def cmd_run(args: argparse.Namespace) -> int:
    if Path(args.system).suffix.lower() == ".ssp":
        from orchestrator.ssp_archive import SspArchive

        with SspArchive(args.system) as archive:  # checked as untrusted input, removed after the run
            for text in archive.warnings:  # the FMUs' own warnings reach run.json; the archive's are said here
                print(f"auv-cosim run: warning: {text}", file=sys.stderr)
            return _run(args, archive.ssd)
    if not args.no_build:
        _build_for(args.system, quiet=args.verbose < 1)
    return _run(args, args.system)


def _run(args: argparse.Namespace, system: str | Path) -> int:
    """A supervised run (orchestrator.supervision): the simulation in a child process that this one watches,
    so that a crash of an FMU is recorded as such."""
    from orchestrator.execution import Execution, RunSettings, parameter_overrides
    from orchestrator.outputs import prepare_folder
    from orchestrator.supervision import Supervisor

    component = None
    if Path(system).suffix.lower() == ".fmu":  # one FMU on its own, as a system of one component
        from orchestrator.systems import single_fmu_system

        system = single_fmu_system(system)
        component = next(iter(system.components))
    settings = RunSettings(
        start_time=args.start_time,
        stop_time=args.stop_time,
        step_size=args.step,
        algorithm=args.algorithm,
        record=tuple(args.record or ("*",)),
        record_every=args.record_every,
        on_discard=args.on_discard,
        step_timeout=args.step_timeout,
        strict=args.strict,
        component_steps=_component_steps(args.component_step or []),
        max_steps=args.max_steps,
        tolerance=args.tolerance,
        lenient=args.lenient,
    )
    assignments = _assignments(args.set or [], component)
    sets = [str(p) for p in args.parameter_set or ()]
    overrides = parameter_overrides(sets, assignments, source="--set")
    real_time = None
    if args.real_time is not None or args.real_time_strict:
        from orchestrator.realtime import RealTime

        factor = 1.0 if args.real_time is None else args.real_time
        RealTime(factor)  # checks the factor before any output
        real_time = (factor, args.real_time_strict)
    check = Execution(system, settings, overrides, parameter_sets=sets)  # the arguments, checked before any output
    from orchestrator.prechecks import check_arguments_against_fmus

    check_arguments_against_fmus(check, sets)  # against the FMUs too: a bad --set or --record makes no folder
    out = Path(args.out) if args.out else default_run_out(args.system, sets, assignments)
    lock = prepare_folder(out, force=args.force)
    shown, out = out, out.absolute()  # absolute before any FMU loads: an FMU may chdir()
    log.info("%s: %s to t = %g s, step %g s, %s; results in %s", check.system.path, check.system.name,
             check.stop_time, check.step_size, check.algorithm_name, out)  # fmt: skip
    try:
        with Supervisor() as supervisor:
            child = supervisor.start(
                _simulate,
                (system if component is not None else str(system), settings, overrides, sets, str(out),
                 not args.inline_csv, not args.no_progress and not args.quiet, args.quiet,
                 (args.command, args.quiet, args.verbose), real_time),
                out_dir=out,
                record={"system": str(args.system), "parameter_sets": sets},
            )  # fmt: skip
            supervisor.wait_all()
    finally:
        lock.release()
    if child.crash is not None and "interrupted_by" in child.crash:  # the user's signal ended it before its result
        print(f"auv-cosim run: {child.crash['message']}; results in {shown}", file=sys.stderr)
        return int(exit_for_signal(supervisor.signals[0]))
    if child.crash is not None:
        raise RunCrashed(child.crash["message"], file=args.system)
    payload = child.payload or {}
    if not child.received:  # it wrote its final status, but an FMU closed the pipe of its summary
        from orchestrator.supervision import recorded_outcome

        line, good = recorded_outcome(out)
        payload = {"out": f"{line}; results in {shown}"} if good else {"error": line, "code": Exit.ERROR}
    if payload.get("out"):
        _say(args, payload["out"])
    if payload.get("error"):
        interrupted = payload["code"] in (Exit.INTERRUPTED, Exit.TERMINATED)
        print(f"auv-cosim run: {'' if interrupted else 'error: '}{payload['error']}; results in {shown}",
              file=sys.stderr)  # fmt: skip
    return child.exitcode


def cmd_export(args: argparse.Namespace) -> int:
    from orchestrator.ssp_archive import export_ssp

    if not args.no_build:
        _build_for(args.system, quiet=args.verbose < 1)
    out = export_ssp(args.system, args.out, args.parameter_set or (), _assignments(args.set or []), args.set_name)
    _say(args, f"wrote {out}")
    return 0


def cmd_compare(args: argparse.Namespace) -> int:
    import time

    from .compare import compare

    started = time.perf_counter()
    if not args.no_build:
        _build(quiet=args.verbose < 1)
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
        log=None if args.quiet else print,
        force=args.force,
        parameters=_assignments(args.set or []) or None,
    )
    if args.animate:
        from .animate import animate_runs

        scenes: dict[Path, list[Path]] = {}
        for o in outcomes:
            if o.status == "completed":
                scenes.setdefault(Path(o.task.out_dir).parent, []).append(Path(o.task.out_dir))
        for k, (folder, runs) in enumerate(scenes.items(), 1):
            _say(args, f"animation [{k}/{len(scenes)}]: {folder} ({len(runs)} runs, {args.frames} frames)")
            for path in animate_runs(runs, folder / "animation", fps=args.fps, frames=args.frames,
                                     progress=not args.quiet):  # fmt: skip
                _say(args, f"wrote {path}")
    _say(args, f"compare done in {time.perf_counter() - started:.1f} s in all")
    return 0 if all(o.status == "completed" for o in outcomes) else 1


def cmd_plot(args: argparse.Namespace) -> int:
    from .plots import plot_results

    for path in plot_results(Path(args.results), Path(args.out) if args.out else None):
        _say(args, f"wrote {path}")
    return 0


def cmd_animate(args: argparse.Namespace) -> int:
    from .animate import animate_runs

    runs = [Path(r) for r in args.runs]
    out = Path(args.out) if args.out else (runs[0] if len(runs) == 1 else runs[0].parent) / "animation"
    _say(args, f"animating {len(runs)} run(s), {args.frames} frames, into {out}.gif")
    for path in animate_runs(runs, out, fps=args.fps, frames=args.frames, mp4=not args.no_mp4,
                             progress=not args.quiet):  # fmt: skip
        _say(args, f"wrote {path}")
    return 0


def cmd_validate(args: argparse.Namespace) -> int:
    from orchestrator.validate import validate_paths

    paths = [Path(p) for p in args.paths] or [
        *sorted(FMU_BUILD_DIR.glob("*.fmu")),
        *sorted(SYSTEMS_DIR.glob("*.ssd")),
        *sorted((SYSTEMS_DIR / "c").glob("*.ssd")),
    ]
    problems = validate_paths(paths, log=None if args.quiet else print)
    _say(args, f"{len(paths)} file(s) checked, {problems} with problems")
    return 1 if problems else 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from auv_cosim.sweep_plots import box_plots
    from orchestrator.sweeps import load_study, run_sweep

    check_workers(args.workers, args.oversubscribe)
    if not args.no_build:
        _build(quiet=args.verbose < 1)
    from .metrics import TRACKING

    study = load_study(args.spec, samples=args.samples, analysis=TRACKING, max_samples=args.max_samples,
                       preset=args.preset)  # fmt: skip
    summary = run_sweep(study, args.out, scheduler=args.scheduler, workers=args.workers, resume=args.resume,
                        force=args.force, progress=not args.no_progress, quiet=args.verbose < 1,
                        quiet_progress=args.quiet, log=None if args.quiet else print)  # fmt: skip
    if summary.interrupted:  # it said so in one line
        return int(exit_for_signal(summary.signal))
    if args.plot and summary.completed + summary.skipped:
        box_plots(summary.out, log=None if args.quiet else print)
    return 0 if summary.finished else 1


def cmd_sweep_plot(args: argparse.Namespace) -> int:
    from auv_cosim.sweep_plots import box_plots

    box_plots(args.results, args.out, args.metrics, log=None if args.quiet else print)
    return 0


def cmd_tune(args: argparse.Namespace) -> int:
    import shlex

    from .tuning import tune

    check_workers(args.workers, args.oversubscribe)
    if not args.no_build:
        _build(quiet=args.verbose < 1)
    command = shlex.join(["auv-cosim", "tune", *sys.argv[2:]]) if sys.argv[1:2] == ["tune"] else "auv-cosim tune"
    tune(args.spec, args.out, scheduler=args.scheduler, workers=args.workers, resume=args.resume, force=args.force,
         quick=args.quick, evaluate=not args.no_evaluate, write=args.write_preset, progress=not args.no_progress,
         quiet=args.verbose < 1, quiet_progress=args.quiet, command=command)  # fmt: skip
    return 0


def cmd_report(args: argparse.Namespace) -> int:
    import contextlib
    import io

    from .verification.report import run_from_args

    # The report's generator prints its progress: -q silences it (errors still reach stderr).
    with contextlib.redirect_stdout(io.StringIO()) if args.quiet else contextlib.nullcontext():
        return run_from_args(args, "auv-cosim report")


ABOUT = {
    "build": (
        "Build every FMU of the project into build/fmus: the Python FMUs with pythonfmu, their C twins (plant, "
        "disturbance, reference and the controllers that have one) with gcc. The same sources give the same "
        "bytes, and an FMU whose sources have not changed is not rebuilt; run, compare and sweep build what "
        "they need themselves.",
        ["auv-cosim build", "auv-cosim build --force -o /tmp/fmus"],
    ),
    "run": (
        "Run one co-simulation: a system structure file (.ssd) with its FMUs, or one FMU on its own (.fmu: "
        "its inputs keep their start values unless --set gives them, like fmpy simulate; --set takes bare "
        "variable names there). Writes results.csv (the recorded variables at every communication point), "
        "run.json (what ran, with checksums and parameters, and how it ended) and fmu.log (the FMUs' "
        "messages) into the output folder.",
        [
            "auv-cosim run systems/dlismc.ssd",
            "auv-cosim run systems/pid.ssd -p systems/parameters/scene2.ssv --set controller.Kp_x=500 -o results/mine",
            "auv-cosim run build/fmus/AuvPlant.fmu --set tau_u=50 --stop-time 10",
        ],
    ),
    "compare": (
        "The paper's comparison matrix: scenes x controllers (DLISMC, PID, DLPID and any other of the registry, "
        "docs/EXTENDING.md) x gain presets, in parallel worker processes; then metrics.csv, metrics.md and the "
        "paper's figure set for each scene (Figures 7-13 for Scene 1, 14-20 for Scene 2), and with --animate "
        "the controllers side by side as a GIF.",
        [
            "auv-cosim compare --presets paper tuned",
            "auv-cosim compare --scenes 2 --stop-time 20 --animate -o results/quick",
        ],
    ),
    "plot": (
        "The paper's figure set (trajectory, errors, control input, reaction torque) from saved results: "
        "a run folder, or a folder of runs such as compare writes.",
        ["auv-cosim plot results/paper/scene1"],
    ),
    "animate": (
        "Animate saved runs: the vehicle drawn as a body whose attitude follows phi, theta and psi, moving "
        "along the reference path, with the simulation time shown; several run folders are drawn side by "
        "side. Writes a GIF (with Pillow) and, where ffmpeg is installed, an MP4.",
        [
            "auv-cosim animate results/dlismc",
            "auv-cosim animate results/paper/scene1/dlismc results/paper/scene1/pid results/paper/scene1/dlpid",
        ],
    ),
    "validate": (
        "Check FMUs (the archive, modelDescription.xml against the FMI 2.0 schema, a binary for this "
        "platform) and system files (schema, FMUs, connections, parameters) without running them.",
        ["auv-cosim validate", "auv-cosim validate build/fmus/DisturbanceC.fmu systems/pid.ssd"],
    ),
    "systems": (
        "Write the paper's block diagram as SSP files: <controller>.ssd and the parameter sets generated "
        "from auv_core/data/controllers.toml, into results/systems (ready to edit and run); --refresh "
        "rewrites the committed systems/ instead (a test checks that they are current).",
        ["auv-cosim systems", "auv-cosim systems --parameters-only --refresh"],
    ),
    "sweep": (
        "A parameter sweep or Monte Carlo study (a TOML study file, docs/SWEEPS.md) on Dask: every sample "
        "is one run, and its metrics one row of the results file, written as samples finish; --resume "
        "goes on with an interrupted study.",
        [
            "auv-cosim sweep studies/robustness.toml --plot",
            "auv-cosim sweep studies/robustness.toml --samples 10 -o results/sweeps/quick.csv",
        ],
    ),
    "sweep-plot": (
        "Box plots (one box per case and grid point) and a median/IQR summary table per case from the results "
        "file of a sweep, written beside it; `sweep --plot` draws the same at the end of a sweep.",
        ["auv-cosim sweep-plot results/sweeps/robustness.csv"],
    ),
    "export": (
        "Write a system as a standard SSP archive (.ssp): SystemStructure.ssd at the root, each FMU once and "
        "the parameter values under resources/, bound on each component where other SSP tools apply them "
        "(libcosim, Ecos; FMPy's simulate_ssp ignores them, see the README). `auv-cosim run NAME.ssp` runs "
        "the archive.",
        [
            "auv-cosim export systems/dlismc.ssd -o results/dlismc.ssp",
            "auv-cosim export systems/dlismc.ssd -p systems/parameters/dlismc_tuned.ssv --set-name tuned "
            "-o results/tuned.ssp",
        ],
    ),
    "multirate": (
        "DLISMC (tuned gains, Scene 1) with the controller sampling slower than the plant integrates (the "
        "plant every 10 ms): one figure of the tracking error and a table of metrics per controller step.",
        ["auv-cosim multirate", "auv-cosim multirate --controller-steps 0.01 0.1 -o results/multirate"],
    ),
    "tune": (
        "Tune controller gains by optimisation over co-simulation runs (a TOML tuning file, docs/TUNING.md): "
        "scipy's differential evolution on Dask, every controller with the same cost, budget and seed, "
        "seeded and resumable; the best gains are checked on the Python FMUs in both scenes, and "
        "--write-preset makes them a preset of auv_core/data/controllers.toml.",
        [
            "auv-cosim tune studies/tune.toml --quick -o results/tune/quick",
            "auv-cosim tune studies/tune.toml --write-preset auto",
        ],
    ),
    "report": (
        "The reproduction report: both scenes x three controllers with the paper's, the hand-tuned and the "
        "automatically tuned (auto) gains, "
        "plus an ablation, run afresh; then REPRODUCTION.md (see --docs), the paper's claims beside ours, "
        "every number computed by the run.",
        ["auv-cosim report", "auv-cosim report --stop-time 20 --jobs 2"],
    ),
}
"""Each subcommand's description (one paragraph) and examples, shown by ``auv-cosim <command> --help``."""
DEFAULT_SYSTEMS_OUT = Path("results") / "systems"
log = logging.getLogger("auv_cosim")


class _VersionAction(argparse.Action):
    """``--version``: the versions are looked up (importlib.metadata: tens of milliseconds) only when asked
    for, not each time the parser is made."""

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        print(_version())  # to stdout, as argparse's own version action
        parser.exit()


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    from . import __version__

    try:
        fmpy = version("fmpy")
    except PackageNotFoundError:
        fmpy = "not installed"
    return f"auv-cosim {__version__} (fmpy {fmpy}, Python {sys.version.split()[0]})"


def _add_verbosity(p: argparse.ArgumentParser) -> None:
    p.add_argument("-q", "--quiet", action="store_true",
                   help="errors only: no warnings, progress or result lines (default: warnings, progress and "
                        "results)")  # fmt: skip
    p.add_argument("-v", "--verbose", action="count", default=0,
                   help="more messages; -v: what is done, and the FMUs' warnings; -vv: every FMU message "
                        "(default: warnings only)")  # fmt: skip


def cmd_multirate(args: argparse.Namespace) -> int:
    from .multirate import multirate_study

    if not args.no_build:
        _build(quiet=args.verbose < 1)
    summary = multirate_study(args.out, args.controller_steps, args.stop_time)
    for row in summary["runs"]:
        _say(args, f"controller every {row['controller_step'] * 1e3:g} ms: {row['status']}, position RMSE "
                   f"{row['position.rmse']:.4g} m, tau_u chattering {row['tau_u.chattering']:.4g} N")  # fmt: skip
    _say(args, f"wrote {Path(args.out) / summary['figure']}, multirate.csv and multirate.json")
    return 0


class _Parser(argparse.ArgumentParser):
    """argparse's parser, with a suggestion for a mistyped option (``--stop-tme``: did you mean --stop-time?)."""

    _argv: list[str] = []

    def parse_args(self, args=None, namespace=None):  # the top-level parser's: the whole command line
        self._argv = list(sys.argv[1:] if args is None else args)
        return super().parse_args(args, namespace)

    def _options(self) -> list[str]:
        """The option strings of the command being parsed (this parser's when it is a subcommand's)."""
        subparsers = [a for a in self._actions if isinstance(a, argparse._SubParsersAction)]
        parser: argparse.ArgumentParser = self
        for action in subparsers:
            command = next((a for a in self._argv if a in action.choices), None)
            if command is not None:
                parser = action.choices[command]
        return [o for a in parser._actions for o in a.option_strings if o.startswith("--")]

    def error(self, message: str):
        import difflib

        if message.startswith("unrecognized arguments: "):
            hints = []
            for token in message.removeprefix("unrecognized arguments: ").split():
                if token.startswith("--"):
                    close = difflib.get_close_matches(token.split("=", 1)[0], self._options(), n=1)
                    hints += [f"{token}: did you mean {close[0]}?"] if close else []
            if hints:
                message += " (" + "; ".join(hints) + ")"
        super().error(message)


def _add_worker_options(p: argparse.ArgumentParser) -> None:
    """``--workers`` and ``--oversubscribe``, as ``sweep`` and ``tune`` take them."""
    p.add_argument(
        "--workers",
        type=workers,
        help="worker processes of the local cluster, at least 1 (default: one "
        f"per core; more than {MAX_WORKERS_PER_CORE} per core only with --oversubscribe)",
    )
    p.add_argument("--oversubscribe", action="store_true", help=f"allow --workers above {MAX_WORKERS_PER_CORE} per "
                   "core (default: refused)")  # fmt: skip


def make_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="auv-cosim",
        description="Co-simulation of a 6-DOF AUV with DLISMC, PID and DLPID: FMI 2.0 co-simulation FMUs\n"
        "(FMI 3.0 ones too) wired by SSP system files.",
        epilog="`auv-cosim COMMAND --help` describes each command, with examples.\n\n" + exit_codes_text(),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("-V", "--version", action=_VersionAction, nargs=0,
                        help="print the version (and fmpy's and Python's) and exit")  # fmt: skip
    parser.add_argument(
        "--debug", action="store_true", help="show the Python traceback of an error (default: one line)"
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("build", help="build every FMU into build/fmus (skips those that are current)")
    p.add_argument("-o", "--out", help="destination folder (default: build/fmus of the project)")
    p.add_argument("--force", action="store_true", help="rebuild even if current (default: only missing or stale FMUs)")
    p.set_defaults(func=cmd_build)

    p = sub.add_parser("run", help="run one system (.ssd), an .ssp archive, or one FMU (.fmu)")
    p.add_argument(
        "system", help="the system structure file, e.g. systems/dlismc.ssd, an .ssp archive, or one FMU file"
    )
    p.add_argument(
        "--stop-time",
        type=float,
        help="stop time [s] (default: the system's DefaultExperiment; for an FMU its own, else 1)",
    )
    p.add_argument("--start-time", type=float, help="start time [s] (default: the system's DefaultExperiment, else 0)")
    p.add_argument("--step", type=float, help="communication step [s] (default: the system's, else 0.01)")
    p.add_argument("--algorithm", choices=_AlgorithmNames(), metavar="NAME",
                   help="stepping algorithm: %(choices)s (default: the system file's, else the first)")  # fmt: skip
    p.add_argument("--component-step", action="append", metavar="COMPONENT=SECONDS",
                   help="a component that steps slower than the others, a whole multiple of --step "
                        "(e.g. controller=0.05); repeatable, over the system file's ComponentStep (default: "
                        "every component at --step)")  # fmt: skip
    p.add_argument("--parameter-set", "-p", action="append", metavar="FILE.ssv",
                   help="system-level parameter set (component.variable); repeatable, later ones win "
                        "(default: only the system's own bindings)")  # fmt: skip
    p.add_argument("--set", action="append", metavar="COMP.VAR=VALUE",
                   help="one parameter or input value; repeatable, applied last (default: none)")  # fmt: skip
    p.add_argument("--record", action="append", metavar="PATTERN",
                   help="recorded variables, e.g. 'plant.*' or 'controller.tau_*'; repeatable (default: every "
                        "output)")  # fmt: skip
    p.add_argument("--record-every", type=int, default=1, metavar="N",
                   help="record every N-th communication point (default: %(default)s, every one)")  # fmt: skip
    p.add_argument("-o", "--out",
                   help="output folder (default: results/<system or FMU file name>, with a digest of -p and --set "
                        "when given); refused if it holds another run's results, unless --force")  # fmt: skip
    p.add_argument("--force", action="store_true",
                   help="replace a previous run's results in --out (only results.csv, run.json, fmu.log; default: "
                        "refuse)")  # fmt: skip
    p.add_argument("--max-steps", type=int, default=DEFAULT_MAX_STEPS, metavar="N",
                   help=f"refuse a run of more communication steps (default: {DEFAULT_MAX_STEPS})")  # fmt: skip
    p.add_argument(
        "--no-progress",
        action="store_true",
        help="no progress reporting (default: a bar on a terminal, a line every few seconds otherwise)",
    )
    p.add_argument("--no-build", action="store_true",
                   help="do not build missing or stale FMUs first (default: build them for the project's "
                        "systems)")  # fmt: skip
    p.add_argument(
        "--on-discard",
        choices=("retry", "stop"),
        default="retry",
        help="a step an FMU discards: roll back and retry in smaller steps (if every FMU can), or stop "
        "(default: %(default)s)",
    )
    p.add_argument("--step-timeout", type=positive_seconds, metavar="SECONDS",
                   help="wall-clock limit of any one FMI call, from fmi2Instantiate to fmi2FreeInstance; exit status "
                        "3 when exceeded (default: none)")  # fmt: skip
    p.add_argument("--strict", action="store_true",
                   help="refuse an input that is neither connected nor given a value (default: it keeps its start "
                        "value, with a warning)")  # fmt: skip
    p.add_argument("--tolerance", type=positive_number, metavar="REL",
                   help="relative tolerance given to every FMU (fmi2SetupExperiment, fmi3EnterInitializationMode), "
                        "for FMUs with an inner solver; run.json records it (default: each FMU's DefaultExperiment "
                        "tolerance, or none defined, as fmpy simulate)")  # fmt: skip
    p.add_argument("--lenient", action="store_true",
                   help="accept the model description slips of older exports whose meaning is clear "
                        "(initial=\"calculated\" with a start value; an Integer declared continuous) with a "
                        "warning each; a missing value reference, a duplicated name or an unknown type stay errors "
                        "(default: strict)")  # fmt: skip
    p.add_argument("--real-time", type=float, nargs="?", const=1.0, metavar="FACTOR",
                   help="pace the run against the wall clock, FACTOR times real time (soft real time, for "
                        "hardware in the loop and demonstrations; FACTOR defaults to 1); run.json records the "
                        "achieved factor and the largest lag; a run that cannot keep up says so once and goes on "
                        "(default: as fast as it can)")  # fmt: skip
    p.add_argument("--real-time-strict", action="store_true",
                   help="with --real-time: stop the run (as failed) when it falls more than 0.1 s behind the "
                        "wall clock (default: go on)")  # fmt: skip
    p.add_argument("--inline-csv", action="store_true",
                   help="format results.csv in this process (default: a writer process on a spare core)")  # fmt: skip
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("export", help="a system as a standard SSP archive (.ssp) that other SSP tools run")
    p.add_argument("system", help="the system structure file, e.g. systems/dlismc.ssd")
    p.add_argument("-o", "--out", required=True, metavar="NAME.ssp", help="the archive to write (required: no default)")
    p.add_argument("--parameter-set", "-p", action="append", metavar="FILE.ssv",
                   help="system-level parameter set whose values go into the archive; repeatable, later ones "
                        "win (default: the system's own bindings only)")  # fmt: skip
    p.add_argument("--set", action="append", metavar="COMP.VAR=VALUE",
                   help="one parameter; repeatable (default: none)")  # fmt: skip
    p.add_argument("--set-name", default="default",
                   help="the name of every component's parameter set (Ecos applies it with --parameterSet "
                        "NAME; default: %(default)s)")  # fmt: skip
    p.add_argument("--no-build", action="store_true",
                   help="do not build missing or stale FMUs first (default: build them)")  # fmt: skip
    p.set_defaults(func=cmd_export)

    p = sub.add_parser("compare", help="the paper's matrix: scenes x controllers (x presets), in parallel")
    p.add_argument("-o", "--out", default="results", help="output folder (default: %(default)s)")
    p.add_argument("--scenes", type=int, nargs="+", default=list(SCENES), choices=SCENES, metavar="K",
                   help=f"scenes to run, of auv_core/data/scenes.toml: {' '.join(map(str, SCENES))} (default: "
                        "all)")  # fmt: skip
    p.add_argument("--controllers", nargs="+", default=list(CONTROLLERS), choices=CONTROLLERS, metavar="KIND",
                   help=f"controllers to run, of auv_core/data/controllers.toml: {' '.join(CONTROLLERS)} (default: "
                        "all)")  # fmt: skip
    p.add_argument("--presets", nargs="+", default=["paper"], choices=PRESETS,
                   help="gain presets; a controller without the preset runs its 'paper' gains (default: "
                        "paper)")  # fmt: skip
    p.add_argument("--stop-time", type=float, default=100.0, help="length of every run [s] (default: %(default)g)")
    p.add_argument("--step", type=float, default=0.01, help="communication step [s] (default: %(default)g)")
    p.add_argument("--jobs", type=int, help="worker processes (default: one per core)")
    p.add_argument("--systems", help="folder of the system files (default: the project's systems/)")
    p.add_argument("--force", action="store_true",
                   help="replace a previous compare's output in --out: its metrics, compare.json, figures, "
                        "animations and run folders' files, nothing else (default: refuse)")  # fmt: skip
    p.add_argument("--no-plots", action="store_true", help="no figures (default: the figure set of every scene)")
    p.add_argument("--no-build", action="store_true", help="do not build missing or stale FMUs first (default: build)")
    p.add_argument("--set", action="append", metavar="COMP.VAR=VALUE",
                   help="a parameter of every run, over the scene's and the preset's sets; repeatable (default: "
                        "none; the report's matrix: controller.compensate_reaction_torque=true)")  # fmt: skip
    p.add_argument("--animate", action="store_true",
                   help="also animate the controllers of each scene side by side, OUT/<preset>/scene<k>/animation.gif "
                        "(default: no animation)")  # fmt: skip
    p.add_argument("--fps", type=float, default=10.0, help="frames per second of the animation (default: %(default)g)")
    p.add_argument("--frames", type=int, default=120, help="frames of the animation (default: %(default)s)")
    p.set_defaults(func=cmd_compare)

    p = sub.add_parser("plot", help="the figure set from saved results (a run folder or a compare folder)")
    p.add_argument("results", help="a run folder (results.csv, run.json) or a folder of run folders")
    p.add_argument(
        "-o",
        "--out",
        help="where to write the figures, mirroring the folders of the runs (default: "
        "beside the results: the run folder itself, or the folder holding the runs of one scene)",
    )
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser("animate", help="a GIF (and MP4) of the vehicle along its path from saved runs")
    p.add_argument("runs", nargs="+", metavar="RUN_DIR",
                   help="run folders (results.csv, run.json); several are drawn side by side")  # fmt: skip
    p.add_argument("-o", "--out",
                   help="the animation's path without suffix; .gif and .mp4 are added (default: RUN_DIR/animation, "
                        "or beside the run folders for several)")  # fmt: skip
    p.add_argument("--fps", type=float, default=10.0, help="frames per second (default: %(default)g)")
    p.add_argument("--frames", type=int, default=120,
                   help="frames, spread evenly over the run, at most one per recorded point (default: "
                        "%(default)s)")  # fmt: skip
    p.add_argument("--no-mp4", action="store_true", help="only the GIF (default: an MP4 too where ffmpeg exists)")
    p.set_defaults(func=cmd_animate)

    p = sub.add_parser("validate", help="check FMUs and system files")
    p.add_argument(
        "paths", nargs="*", help=".fmu and .ssd files (default: build/fmus/*.fmu, systems/*.ssd and systems/c/*.ssd)"
    )
    p.set_defaults(func=cmd_validate)

    p = sub.add_parser("systems", help="write the paper's systems (.ssd) and parameter sets from the data files")
    p.add_argument("--dir", help=f"output folder (default: {DEFAULT_SYSTEMS_OUT})")
    p.add_argument("--no-build", action="store_true",
                   help="do not build missing or stale FMUs first; the connectors are read from them (default: "
                        "build them)")  # fmt: skip
    p.add_argument("--refresh", action="store_true",
                   help="rewrite the committed systems/ of the project (default: leave them alone)")  # fmt: skip
    p.add_argument("--parameters-only", action="store_true",
                   help="only the parameter sets, parameters/*.ssv (default: the .ssd files too)")  # fmt: skip
    p.set_defaults(func=cmd_systems)

    p = sub.add_parser("sweep", help="a parameter sweep or Monte Carlo study (TOML) on Dask; docs/SWEEPS.md")
    p.add_argument("spec", help="the study file, e.g. studies/robustness.toml")
    p.add_argument("-o", "--out", help="results file: .csv or .parquet (default: results/sweeps/<name>.csv)")
    p.add_argument("--scheduler", metavar="tls://HOST:PORT", help="an existing Dask scheduler; its TLS credentials "
                   "from Dask's configuration, docs/SWEEPS.md; it must answer within 10 s (default: a local cluster "
                   "of one worker process per core, on TLS with temporary credentials)")  # fmt: skip
    _add_worker_options(p)
    p.add_argument("--samples", type=int, help="number of random draws (default: the study's `samples`)")
    p.add_argument("--preset", metavar="NAME", help="run every case with this gain preset instead of its own (the "
                   "same realisations; the study is named <name>_<NAME>, its results results/sweeps/<name>_<NAME>.csv "
                   "by default; default: every case its own preset)")  # fmt: skip
    p.add_argument("--resume", action="store_true",
                   help="keep the samples already done in --out, run the rest (default: start afresh)")  # fmt: skip
    p.add_argument("--force", action="store_true",
                   help="replace an existing results file (a .csv file and its .study.json, or the part files of a "
                        ".parquet folder; never anything else; default: refuse)")  # fmt: skip
    p.add_argument("--max-samples", type=int, default=MAX_SAMPLES, metavar="N",
                   help=f"refuse a study of more samples (default: {MAX_SAMPLES})")  # fmt: skip
    p.add_argument("--plot", action="store_true",
                   help="draw the box plots and the summary table at the end (default: no plots)")  # fmt: skip
    p.add_argument("--no-progress", action="store_true", help="no progress bar (default: a progress bar)")
    p.add_argument("--no-build", action="store_true", help="do not build missing or stale FMUs first (default: build)")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("sweep-plot", help="box plots and median/IQR table per case of a sweep's results")
    p.add_argument("results", help="the results file of `auv-cosim sweep` (.csv or .parquet)")
    p.add_argument("-o", "--out", help="folder for the PNG and the summary (default: beside the results)")
    p.add_argument("--metrics", nargs="+", help="metrics to plot (default: the study's [plot] metrics)")
    p.set_defaults(func=cmd_sweep_plot)

    p = sub.add_parser("multirate", help="DLISMC (tuned, Scene 1) with the controller slower than the plant")
    p.add_argument("-o", "--out", default="results/multirate",
                   help="folder of the figure and its data (default: %(default)s; the report's copy is "
                        "docs/reproduction/multirate)")  # fmt: skip
    p.add_argument("--controller-steps", type=float, nargs="+", default=[0.01, 0.02, 0.05], metavar="SECONDS",
                   help="the controller's communication steps [s] (default: 0.01 0.02 0.05)")  # fmt: skip
    p.add_argument("--stop-time", type=float, default=100.0, help="length of every run [s] (default: 100)")
    p.add_argument("--no-build", action="store_true",
                   help="do not build missing or stale FMUs first (default: build them)")  # fmt: skip
    p.set_defaults(func=cmd_multirate)

    p = sub.add_parser("tune", help="tune controller gains by optimisation over co-simulation runs (TOML) on Dask; "
                       "docs/TUNING.md")  # fmt: skip
    p.add_argument("spec", help="the tuning file, e.g. studies/tune.toml")
    p.add_argument("-o", "--out", help="folder of the evaluations, tune.json and convergence.png (default: "
                   "results/tune/<name>)")  # fmt: skip
    p.add_argument("--scheduler", metavar="tls://HOST:PORT", help="an existing Dask scheduler (as for sweep; its "
                   "workers need only this package: the FMUs are shipped to them; it must answer within 10 s; "
                   "default: a local cluster)")  # fmt: skip
    _add_worker_options(p)
    p.add_argument("--resume", action="store_true", help="go on from the evaluations on file (a killed tuning): "
                   "finished ones are read back, not run again (default: start afresh)")  # fmt: skip
    p.add_argument("--force", action="store_true",
                   help="start afresh, replacing the evaluations on file "
                        "(default: refuse when there are some)")  # fmt: skip
    p.add_argument("--quick", action="store_true", help="a few evaluations end to end: population 5, 2 "
                   "generations, 5-s runs (a test of the whole chain, not a tuning; default: the file's "
                   "budget)")  # fmt: skip
    p.add_argument("--no-evaluate", action="store_true",
                   help="skip the check of the best gains on the Python FMUs in every scene (default: "
                        "check)")  # fmt: skip
    p.add_argument("--write-preset", metavar="NAME", help="write the best gains as preset NAME (e.g. auto) into "
                   "auv_core/data/controllers.toml and regenerate the parameter sets (default: write "
                   "nothing)")  # fmt: skip
    p.add_argument("--no-progress", action="store_true", help="no progress bar (default: a progress bar)")
    p.add_argument("--no-build", action="store_true", help="do not build missing or stale FMUs first (default: build)")
    p.set_defaults(func=cmd_tune)

    p = sub.add_parser(
        "report",
        help="the reproduction report from a fresh run, under results/report (--docs: over "
        "the committed docs/REPRODUCTION.md)",
    )
    from .verification.options import add_arguments as add_report_arguments

    add_report_arguments(p)
    p.set_defaults(func=cmd_report)

    width = min(100, shutil.get_terminal_size().columns - 2)
    for name, p in sub.choices.items():
        description, examples = ABOUT[name]
        p.description = textwrap.fill(description, width)
        p.epilog = "examples:\n" + "\n".join(f"  {e}" for e in examples)
        p.formatter_class = argparse.RawDescriptionHelpFormatter
        _add_verbosity(p)
        # --debug after the subcommand too; SUPPRESS keeps a --debug given before it
        p.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS)
    return parser


class _CommandFormatter(logging.Formatter):
    """``auv-cosim run: warning: <message>``: log records in the shape of the command's error lines."""

    def __init__(self, command: str) -> None:
        super().__init__("%(message)s")
        self.prefix = f"auv-cosim {command}: "

    def format(self, record: logging.LogRecord) -> str:
        return f"{self.prefix}{record.levelname.lower()}: {super().format(record)}"


class _StderrHandler(logging.StreamHandler):
    """A handler on whatever ``sys.stderr`` is when a record comes (a test's capture, a redirected stream)."""

    @property
    def stream(self):
        return sys.stderr

    @stream.setter
    def stream(self, value) -> None:
        pass


OUR_LOGGERS = ("orchestrator", "auv_cosim")


class _Threshold(logging.Filter):
    """Our loggers' records from ``ours`` up, other libraries' (Dask logs at INFO) from ``others`` up."""

    def __init__(self, ours: int, others: int) -> None:
        super().__init__()
        self.ours, self.others = ours, others

    def filter(self, record: logging.LogRecord) -> bool:
        mine = record.name.split(".", 1)[0] in OUR_LOGGERS
        return record.levelno >= (self.ours if mine else self.others)


def configure_logging(command: str, quiet: bool = False, verbose: int = 0) -> int:
    """One handler on stderr for every logger; ``orchestrator`` and ``auv_cosim`` at the level -q/-v ask
    for (ERROR, WARNING, INFO, DEBUG), other libraries at WARNING (ERROR with -q). Returns the level."""
    level = logging.ERROR if quiet else (logging.WARNING, logging.INFO, logging.DEBUG)[min(verbose, 2)]
    root = logging.getLogger()
    for handler in [h for h in root.handlers if h.get_name() == "auv-cosim"]:
        root.removeHandler(handler)
    handler = _StderrHandler()
    handler.set_name("auv-cosim")
    handler.setFormatter(_CommandFormatter(command))
    handler.addFilter(_Threshold(level, max(level, logging.WARNING)))
    root.addHandler(handler)
    root.setLevel(max(level, logging.WARNING))
    for name in OUR_LOGGERS:
        logging.getLogger(name).setLevel(level)
    return level


def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    configure_logging(args.command, args.quiet, args.verbose)
    from fmus.errors import BuildError  # not fmus.build: it imports pythonfmu
    from orchestrator import signals

    # SIGTERM outside a run unwinds as Terminated (a run handles it itself); a handler a caller installed stays
    sigterm = signals.Handlers({signal.SIGTERM: _raise_terminated}, over_custom=False).__enter__()
    try:
        return int(args.func(args))
    except (CosimError, BuildError) as exc:  # our errors: one line; anything else is a bug and shows as one
        if args.debug:
            traceback.print_exc()
        print(f"auv-cosim {args.command}: error: {exc}", file=sys.stderr)
        return int(exit_for_error(exc))
    except OSError as exc:  # the file system said no (read-only, a name too long, a file missing): not a bug
        if args.debug:
            traceback.print_exc()
        print(f"auv-cosim {args.command}: error: {file_system_error(exc)}", file=sys.stderr)
        return int(Exit.ERROR)
    except KeyboardInterrupt as exc:  # Ctrl-C, SIGTERM (Terminated), or an interrupted compare or sweep
        if args.debug:
            traceback.print_exc()
        code = exit_for_signal(signal.SIGTERM if isinstance(exc, Terminated) else getattr(exc, "signum", signal.SIGINT))
        signals.ignore(signal.SIGINT)  # a late Ctrl-C while the interpreter exits must not change the code
        print(f"auv-cosim {args.command}: {'terminated' if code == Exit.TERMINATED else 'interrupted'}",
              file=sys.stderr)  # fmt: skip
        return int(code)
    finally:
        sigterm.__exit__()


if __name__ == "__main__":
    sys.exit(main())
