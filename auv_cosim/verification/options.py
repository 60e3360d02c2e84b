"""The options of the report generator, kept free of heavy imports so that ``auv-cosim --help`` stays fast."""

from __future__ import annotations

import argparse
import shlex
from pathlib import Path

from ..project import DOCS_DIR, PROJECT_ROOT

DEFAULT_OUT = "results/report"
DEFAULT_DOCS = DOCS_DIR
DEFAULT_MONTE_CARLO = "results/sweeps/robustness.csv"
DEFAULT_MONTE_CARLO_AUTO = "results/sweeps/robustness_auto.csv"
DEFAULT_TUNING = "results/tune/tune/tune.json"
DEFAULT_MONTE_CARLO_WIDE = "results/sweeps/robustness_wide_c.csv"
DEFAULT_STUDY_STEPS = "10,5,2,1,0.5"


def study_steps(text: str) -> tuple[float, ...]:
    """``--study-steps`` as steps in seconds, coarsest first (``none``: no study)."""
    if text.strip().lower() == "none":
        return ()
    try:
        ms = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--study-steps {text!r}: not a comma-separated list of steps in ms") from None
    if not ms or any(not (m > 0) for m in ms):
        raise argparse.ArgumentTypeError(f"--study-steps {text!r}: every step must be a positive number of ms")
    return tuple(sorted({m / 1000.0 for m in ms}, reverse=True))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The generator's options on ``parser`` (``python -m auv_cosim.verification.report`` and ``auv-cosim report``)."""
    parser.add_argument(
        "-o",
        "--out",
        default=DEFAULT_OUT,
        help=f"folder for the runs and, without --docs, the report (default: {DEFAULT_OUT})",
    )
    parser.add_argument(
        "--docs",
        action="store_true",
        help="write the report over the committed docs/REPRODUCTION.md and docs/reproduction/ "
        "(default: OUT/REPRODUCTION.md and OUT/reproduction/)",
    )
    parser.add_argument(
        "--monte-carlo",
        default=DEFAULT_MONTE_CARLO,
        metavar="RESULTS.csv",
        help="results of `auv-cosim sweep studies/robustness.toml` (default: "
        f"{DEFAULT_MONTE_CARLO}); required with --docs",
    )
    parser.add_argument("--monte-carlo-auto", default=DEFAULT_MONTE_CARLO_AUTO, metavar="RESULTS.csv",
                        help="results of `auv-cosim sweep studies/robustness.toml --preset auto`, the same "
                             f"realisations with the auto gains (default: {DEFAULT_MONTE_CARLO_AUTO}); required "
                             "with --docs")  # fmt: skip
    parser.add_argument(
        "--monte-carlo-wide",
        default=DEFAULT_MONTE_CARLO_WIDE,
        metavar="RESULTS.csv",
        help="results of `auv-cosim sweep studies/robustness_wide_c.toml`, the wide study (both "
        "scenes; initial state, disturbance and plant drawn; default: "
        f"{DEFAULT_MONTE_CARLO_WIDE}); required with --docs",
    )
    parser.add_argument(
        "--tuning",
        default=DEFAULT_TUNING,
        metavar="tune.json",
        help="the summary of `auv-cosim tune studies/tune.toml` that made the auto presets (default: "
        f"{DEFAULT_TUNING}, with its convergence.png beside it); required with --docs",
    )
    parser.add_argument(
        "--no-monte-carlo", action="store_true", help="leave the Monte Carlo studies out (default: include them)"
    )
    parser.add_argument("--stop-time", type=float, default=100.0, help="length of every run [s] (default: 100)")
    parser.add_argument("--step", type=float, default=0.01, help="communication step [s] (default: 0.01)")
    parser.add_argument(
        "--study-steps",
        default=DEFAULT_STUDY_STEPS,
        metavar="MS,MS,...",
        help="the communication steps of the step-size study on the C twins, in ms, coarsest first "
        f"(default: {DEFAULT_STUDY_STEPS}; 'none' leaves the study out)",
    )
    parser.add_argument("--jobs", type=int, help="worker processes (default: one per core)")
    parser.add_argument("--no-build", action="store_true",
                        help="do not build missing or stale FMUs first (default: build them)")  # fmt: skip


def command_line(prog: str, args: argparse.Namespace) -> str:
    """The command that reproduces a run with ``args``, every option that matters spelled out (paths inside
    the project relative to it)."""

    def path(text: str) -> str:
        p = Path(text).resolve()
        return str(p.relative_to(PROJECT_ROOT)) if p.is_relative_to(PROJECT_ROOT) else text

    parts = [*shlex.split(prog), "--out", path(str(args.out)), "--stop-time", f"{args.stop_time:g}",
             "--step", f"{args.step:g}"]  # fmt: skip
    if args.docs:
        parts.append("--docs")
    if args.no_monte_carlo:
        parts.append("--no-monte-carlo")
    else:
        parts += ["--monte-carlo", path(str(args.monte_carlo))]
        if getattr(args, "monte_carlo_auto", None) and Path(args.monte_carlo_auto).is_file():
            parts += ["--monte-carlo-auto", path(str(args.monte_carlo_auto))]
        if getattr(args, "monte_carlo_wide", None) and Path(args.monte_carlo_wide).is_file():
            parts += ["--monte-carlo-wide", path(str(args.monte_carlo_wide))]
    if getattr(args, "tuning", None) and Path(args.tuning).is_file():
        parts += ["--tuning", path(str(args.tuning))]
    if getattr(args, "study_steps", DEFAULT_STUDY_STEPS) != DEFAULT_STUDY_STEPS:
        parts += ["--study-steps", args.study_steps]
    if args.jobs:
        parts += ["--jobs", str(args.jobs)]
    if args.no_build:
        parts.append("--no-build")
    return shlex.join(parts)
