"""The ``auv-cosim`` command line."""

from __future__ import annotations

import argparse
import sys


def _cmd_build(args: argparse.Namespace) -> int:
    from fmus.build import BuildError, build_all

    try:
        build_all(args.out, force=args.force)
    except BuildError as exc:
        print(f"auv-cosim build: {exc}", file=sys.stderr)
        return 1
    return 0


def make_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="auv-cosim", description="Co-simulation of a 6-DOF AUV with DLISMC, PID and DLPID"
    )
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("build", help="build every FMU into build/fmus (skips those that are current)")
    p.add_argument("--out", default="build/fmus", help="destination folder (default: build/fmus)")
    p.add_argument("--force", action="store_true", help="rebuild even if current")
    p.set_defaults(func=_cmd_build)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
