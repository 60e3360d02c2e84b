"""The Python FMUs' FMI library against pythonfmu 0.7's prebuilt one: the exit fault and the cost per call
(docs/DECISIONS.md, "FMUs and pythonfmu"). Prints figures, never asserts; ``tests/test_fmu_library.py``
holds the checks.

For each library (ours, as built into build/fmus, and pythonfmu's, packed into copies of the same FMUs):

1. exit statuses of N processes that load, run and free all six Python FMUs through fmpy, as a user does
   (pythonfmu's made 15 of 17 such processes abort with "corrupted double-linked list" on a user's
   machine; how often depends on the heap layout, so 0 aborts here proves little);
2. in how many of M valgrind runs of one such process valgrind reports the invalid read in
   ``finalizePythonInterpreter`` at exit (the reliable witness), and how many other errors it reports;
3. the time per call of AuvPlant's hot path (getReal of the 12 states, setReal of the 12 inputs, doStep),
   medians over alternating runs of both libraries.

Usage: ``.venv/bin/python benchmarks/fmu_library.py [--processes 20] [--valgrind 2] [--repeats 5]``
"""

from __future__ import annotations

import argparse
import collections
import shutil
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from fmu_library_hosts import LOADER_SUPPRESSION, USER_SCRIPT, error_reports  # noqa: E402

from fmus.build import build_all  # noqa: E402
from fmus.build_bridge import pythonfmu_library, with_library  # noqa: E402

CALLS = textwrap.dedent(
    """
    import ctypes, sys, time
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    md = read_model_description(sys.argv[1])
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(sys.argv[1]), instanceName="b",
                  modelIdentifier=md.coSimulation.modelIdentifier)
    s.instantiate(); s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()
    vr = {v.name: v.valueReference for v in md.modelVariables}
    f, c, n = s._functions, s.component, 2000
    outs = (ctypes.c_uint * 12)(*(vr[x] for x in "x y z phi theta psi u v w p q r".split()))
    ins = (ctypes.c_uint * 12)(*(vr[f"tau_{a}"] for a in "uvwpqr"), *(vr[f"tau_d_{a}"] for a in "uvwpqr"))
    values = (ctypes.c_double * 12)()
    timings = []
    for call in (lambda k: f["fmi2GetReal"](c, outs, 12, values), lambda k: f["fmi2SetReal"](c, ins, 12, values),
                 lambda k: f["fmi2DoStep"](c, k * 0.01, 0.01, 1)):
        start = time.perf_counter()
        for k in range(n):
            assert call(k) == 0
        timings.append((time.perf_counter() - start) / n * 1e6)
    print(*timings, flush=True)
    """
)


def run(script: Path, fmus: list[Path], valgrind: list[str] | None = None) -> tuple[int, float, str]:
    start = time.perf_counter()
    proc = subprocess.run([*(valgrind or []), sys.executable, str(script), *map(str, fmus)], capture_output=True,
                          text=True, timeout=900)  # fmt: skip
    return proc.returncode, time.perf_counter() - start, proc.stderr


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--processes", type=int, default=20, help="user processes per library (default 20)")
    parser.add_argument("--valgrind", type=int, default=2, help="valgrind runs per library (default 2; 0: none)")
    parser.add_argument("--repeats", type=int, default=5, help="timing runs per library (default 5)")
    args = parser.parse_args(argv)
    ours = [p for p in build_all(log=None) if p.stem != "DisturbanceC"]
    with tempfile.TemporaryDirectory(prefix="exit_fault_") as tmp:
        work = Path(tmp)
        theirs = [with_library(p, pythonfmu_library().read_bytes(), work / p.name) for p in ours]
        script = work / "user.py"
        script.write_text(USER_SCRIPT)
        suppressions = work / "loader.supp"
        suppressions.write_text(LOADER_SUPPRESSION)
        for label, fmus in (("ours", ours), ("pythonfmu 0.7.0", theirs)):
            with ThreadPoolExecutor(max_workers=2) as pool:
                outcomes = list(pool.map(lambda _, fmus=fmus: run(script, fmus), range(args.processes)))
            statuses = collections.Counter(code for code, _, _ in outcomes)
            wall = statistics.median(t for _, t, _ in outcomes)
            print(f"{label:16s} exit statuses of {args.processes} processes: {dict(statuses)}; median {wall:.2f} s")
            if args.valgrind and shutil.which("valgrind"):
                valgrind = ["valgrind", f"--suppressions={suppressions}", "--num-callers=30"]
                witnessed, others = 0, 0
                for _ in range(args.valgrind):
                    _, _, report = run(script, fmus[:1], valgrind)
                    errors = error_reports(report)
                    witnessed += any("finalizePythonInterpreter" in b for b in errors)
                    others += sum("finalizePythonInterpreter" not in b for b in errors)
                print(f"{'':16s} valgrind: exit fault in {witnessed} of {args.valgrind} runs, {others} other reports")
        calls = work / "calls.py"
        calls.write_text(CALLS)
        plant = {label: fmus[0] for label, fmus in (("ours", ours), ("pythonfmu 0.7.0", theirs))}
        times: dict[str, list[list[float]]] = {label: [] for label in plant}
        for _ in range(args.repeats):
            for label, path in plant.items():
                out = subprocess.run([sys.executable, str(calls), str(path)], capture_output=True, text=True).stdout
                times[label].append([float(x) for x in out.split()])
        medians = {label: [statistics.median(t[i] for t in runs) for i in range(3)] for label, runs in times.items()}
        print("us per call of AuvPlant (median of", args.repeats, "runs): getReal x12, setReal x12, doStep")
        for label, (get, set_, step) in medians.items():
            print(f"  {label:16s} {get:7.2f} {set_:7.2f} {step:7.2f}")
        ratios = [o / t for o, t in zip(medians["ours"], medians["pythonfmu 0.7.0"], strict=True)]
        print("  ratio ours/pythonfmu", " ".join(f"{r:7.2f}" for r in ratios))
    return 0


if __name__ == "__main__":
    sys.exit(main())
