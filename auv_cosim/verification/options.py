"""The options of the report generator, kept free of heavy imports so that ``auv-cosim --help`` stays fast."""

from __future__ import annotations

import argparse
import shlex
from pathlib import Path

from ..project import DOCS_DIR

DEFAULT_OUT = "results/report"
DEFAULT_DOCS = DOCS_DIR


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The generator's options on ``parser`` (``python -m auv_cosim.verification.report`` and ``auv-cosim report``)."""
    parser.add_argument("-o", "--out", default=DEFAULT_OUT, help=f"folder for the runs (default: {DEFAULT_OUT})")
    parser.add_argument(
        "--docs", default=str(DEFAULT_DOCS), help="where REPRODUCTION.md and reproduction/ go (default: docs/)"
    )
    parser.add_argument("--stop-time", type=float, default=100.0, help="length of every run [s] (default: 100)")
    parser.add_argument("--step", type=float, default=0.01, help="communication step [s] (default: 0.01)")
    parser.add_argument("--jobs", type=int, help="worker processes (default: one per core)")
    parser.add_argument("--no-build", action="store_true",
                        help="do not build missing or stale FMUs first (default: build them)")  # fmt: skip


def command_line(prog: str, args: argparse.Namespace) -> str:
    """The command that reproduces a run with ``args``, every option that matters spelled out."""
    parts = [
        *shlex.split(prog),
        "--out",
        str(args.out),
        "--stop-time",
        f"{args.stop_time:g}",
        "--step",
        f"{args.step:g}",
    ]
    if Path(args.docs).resolve() != DEFAULT_DOCS:
        parts += ["--docs", str(args.docs)]
    if args.jobs:
        parts += ["--jobs", str(args.jobs)]
    if args.no_build:
        parts.append("--no-build")
    return shlex.join(parts)
