"""Cost of one FMI call as the master's hot path makes it, FMI 2.0 against FMI 3.0. Prints figures, never asserts.

Two C test FMUs with the same integrator (tests/test_fmus/integrator.c, FMI 2.0; tests/test_fmus/fmi3_block.c,
FMI 3.0): nanoseconds per get of one Float64/Real output as the exchange makes it (``get(*args)``, one raw
call; FMI 3.0's extra nValues argument is in the prebuilt tuple), and per doStep as the stepping loop makes
it (FMI 2.0: the bare function; FMI 3.0: :meth:`orchestrator.fmu.Fmi3Instance.step_call`, a Python wrapper that
passes the four result pointers and reads terminateSimulation). Medians of ``--repeats`` rounds.

Usage: ``.venv/bin/python benchmarks/fmi_call_benchmark.py [--calls 200000] [--repeats 5]``
"""

from __future__ import annotations

import argparse
import ctypes
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from fmi3_block import build_fmi3_block  # noqa: E402
from hostile import build_c_integrator_fmu  # noqa: E402

from orchestrator.fmu import FmuArchive, open_instance  # noqa: E402


def per_call(fn, calls: int, repeats: int) -> float:
    rounds = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        rounds.append((time.perf_counter() - t0) / calls * 1e9)
    return statistics.median(rounds)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--calls", type=int, default=200_000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        fmus = {"FMI 2.0": build_c_integrator_fmu(Path(tmp)), "FMI 3.0": build_fmi3_block(Path(tmp))}
        figures = {}
        for label, path in fmus.items():
            archive = FmuArchive(path)
            inst = open_instance(archive, "bench")
            inst.setup_experiment(0.0)
            inst.enter_initialization_mode()
            inst.exit_initialization_mode()
            get, call = inst.get_call(inst.buffer(["x"]))
            t, h = ctypes.c_double(), ctypes.c_double(1e-3)
            step, step_args = inst.step_call(t, h)
            clock = iter(range(10**9))

            def do_step(step=step, step_args=step_args, t=t, clock=clock):
                t.value = next(clock) * 1e-3  # as the algorithms set the communication point once per step
                return step(*step_args)

            figures[label] = (
                per_call(lambda get=get, call=call: get(*call), args.calls, args.repeats),
                per_call(do_step, args.calls, args.repeats),
            )
            inst.terminate()
            inst.free()
            archive.close()
    print(f"{'':8} {'get one value [ns]':>20} {'doStep [ns]':>14}")
    for label, (get_ns, step_ns) in figures.items():
        print(f"{label:8} {get_ns:20.0f} {step_ns:14.0f}")
    (g2, s2), (g3, s3) = figures["FMI 2.0"], figures["FMI 3.0"]
    print(f"ratio 3.0/2.0: get {g3 / g2:.2f}, doStep {s3 / s2:.2f}")


if __name__ == "__main__":
    main()
