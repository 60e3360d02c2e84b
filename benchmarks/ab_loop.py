"""A/B of the stepping loop between two checkouts of the project. Prints figures, never asserts.

CPU time (thread time) of the stepping loop of the closed loop (Scene 1, DLISMC paper gains, 100 s at 10 ms,
nothing recorded), each run in a fresh process with one checkout's ``orchestrator`` first on ``sys.path``,
the two alternating ``--repeats`` times; medians and their ratio B/A. Both use this checkout's system
files and built FMUs (``auv-cosim build``).

Usage: ``.venv/bin/python benchmarks/ab_loop.py ROOT_A ROOT_B [--repeats 7] [--system c/dlismc.ssd]
[--record '*']`` (e.g. ROOT_A an export of ``git archive main``, ROOT_B this checkout); ``--record``: the
variables recorded (and sampled at every step by the timing observer), none by default.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
from pathlib import Path

SYSTEMS = Path(__file__).resolve().parent.parent / "systems"
SCRIPT = r"""
import sys, time
sys.path.insert(0, {root!r})
from pathlib import Path
from orchestrator.execution import Execution, RunSettings, parameter_overrides
from orchestrator.observers import Observer

class Timer(Observer):
    def sample(self, n, t, row):
        if n == 0:
            self.t0 = time.thread_time()

    def finish(self, status):
        self.seconds = time.thread_time() - self.t0

systems = Path({systems!r})
timer = Timer()
sets = parameter_overrides([systems / "parameters/scene1.ssv", systems / "parameters/dlismc_paper.ssv"])
Execution(systems / {system!r}, RunSettings(stop_time=100.0, record={record!r}), sets, [timer]).run()
print(timer.seconds)
"""


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("roots", nargs=2, metavar="ROOT")
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--system", default="dlismc.ssd", help="under systems/ (c/dlismc.ssd: the C twins)")
    parser.add_argument("--record", action="append", default=[], help="a pattern to record (repeatable)")
    args = parser.parse_args()
    seconds: dict[str, list[float]] = {root: [] for root in args.roots}
    for _ in range(args.repeats):
        for root in args.roots:
            code = SCRIPT.format(root=str(Path(root).resolve()), systems=str(SYSTEMS), system=args.system,
                               record=tuple(args.record))  # fmt: skip
            done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd="/")
            if done.returncode:
                sys.exit(done.stderr)
            seconds[root].append(float(done.stdout.split()[-1]))
    for label, root in zip("AB", args.roots, strict=True):
        print(f"{label} {root}: median {statistics.median(seconds[root]):.3f} s "
              f"({', '.join(f'{s:.3f}' for s in seconds[root])})")  # fmt: skip
    a, b = (statistics.median(seconds[r]) for r in args.roots)
    print(f"ratio B/A {b / a:.3f}")


if __name__ == "__main__":
    main()
