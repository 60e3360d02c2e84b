"""Start-up of the master against the number of FMU variables (issue 11). Prints figures, never asserts.

A probe FMU (tests/test_fmus/probe.c) with N extra parameters and N extra outputs is run for 5 steps,
every output recorded, as ``simulate`` does it. Printed per size, medians over repeats: the whole run,
fmpy's ``read_model_description`` of the archive alone (the part the master does not own), and the rest.
Before the rework the master took 2.2 s for 10,000 variables, 5.7 s for 20,000 and 164 s for 100,000
(quadratic lookups in the exchange plan and the wiring); the target is 100,000 in under 5 s.

Usage: ``.venv/bin/python benchmarks/startup_benchmark.py [--repeats 3] [--sizes 10000 20000 100000]``
"""

from __future__ import annotations

import argparse
import logging
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from probe import build_probe_fmu  # noqa: E402

from orchestrator.execution import simulate  # noqa: E402
from orchestrator.ssp import write_ssd  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--sizes", type=int, nargs="+", default=[10_000, 20_000, 100_000])
    args = parser.parse_args(argv)
    logging.getLogger("orchestrator").setLevel(logging.ERROR)  # the probe's open inputs warn
    from fmpy import read_model_description

    print(f"{'variables':>10} {'whole run [s]':>14} {'fmpy reads md [s]':>18} {'the rest [s]':>13}")
    with tempfile.TemporaryDirectory() as tmp:
        for size in args.sizes:
            folder = Path(tmp) / str(size)
            folder.mkdir()
            fmu = build_probe_fmu(folder, n_extra=(size - 26) // 2)
            system = folder / "s.ssd"
            write_ssd(system, "s", {"p": str(fmu)}, [], stop_time=0.5, step_size=0.1)
            whole, md = [], []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                read_model_description(str(fmu), validate=True)
                md.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                result = simulate(system)
                whole.append(time.perf_counter() - t0)
                assert len(result) == 6
            w, m = statistics.median(whole), statistics.median(md)
            print(f"{size:>10} {w:>14.2f} {m:>18.2f} {w - m:>13.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
