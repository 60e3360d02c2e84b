"""Which FMUs of a folder (e.g. the Modelica Association's Reference FMUs, built for FMI 3.0 with cmake from
github:modelica/Reference-FMUs) the master runs, against fmpy's ``simulate_fmu``, and how far apart the two
are where both run. Prints a table and the counts; asserts nothing.

Usage: ``.venv/bin/python benchmarks/reference_fmus.py FOLDER [--root CHECKOUT]`` (``--root``: run another
checkout's ``orchestrator``, e.g. an export of the commit before a change, for a before/after count)
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", type=Path)
    parser.add_argument("--root", type=Path, help="a checkout whose orchestrator to run (default: this one)")
    args = parser.parse_args()
    if args.root:
        sys.path.insert(0, str(args.root.resolve()))
    import fmpy
    from fmpy import read_model_description

    from orchestrator.execution import simulate

    ours = theirs = both = 0
    rows = []
    for fmu in sorted(args.folder.glob("*.fmu")):
        md = read_model_description(str(fmu))
        if md.coSimulation is None:
            rows.append((fmu.stem, "no co-simulation", "", ""))
            print(fmu.stem, "| no co-simulation", flush=True)
            continue
        exp = md.defaultExperiment
        stop = float(exp.stopTime) if exp and exp.stopTime is not None else 1.0
        step = float(exp.stepSize) if exp and exp.stepSize else 0.01  # the master's default step
        try:  # fmpy on the same grid: its step and output interval the master's step
            ref = fmpy.simulate_fmu(str(fmu), fmi_type="CoSimulation", stop_time=stop, step_size=step,
                                    output_interval=step)  # fmt: skip
            theirs += 1
            fmpy_says = "runs"
        except Exception as exc:  # fmpy's own failure, reported as it is
            ref, fmpy_says = None, f"fails: {str(exc).splitlines()[0][:60]}"
        try:
            res = simulate(fmu, stop_time=stop, step_size=step)
            ours += 1
            we_say = "runs"
        except Exception as exc:
            res, we_say = None, f"refused: {str(exc).splitlines()[0][:90]}"
        diff = ""
        if ref is not None and res is not None:
            both += 1
            pairs = []  # (fmpy's values, ours) per scalar; an array of fmpy's as our name[i] / name[i,j] columns
            for n in ref.dtype.names:
                if n == "time" or ref.dtype[n].base.kind not in "fiub":
                    continue
                shape = ref.dtype[n].shape
                for index in np.ndindex(*shape) if shape else [()]:
                    ours_name = f"{fmu.stem}.{n}" + (f"[{','.join(str(i + 1) for i in index)}]" if shape else "")
                    if ours_name in res.dtype.names:
                        pairs.append((ref[n][(slice(None), *index)], res[ours_name]))
            if len(ref) == len(res) and pairs:
                diff = max(float(np.max(np.abs(np.asarray(a, float) - np.asarray(b, float)))) for a, b in pairs)
                diff = f"max |ours - fmpy| = {diff:.3g} over {len(pairs)} columns"
            else:
                diff = f"rows {len(res)} vs fmpy {len(ref)}"
        rows.append((fmu.stem, fmpy_says, we_say, diff))
        print(" | ".join(str(c) for c in rows[-1]), flush=True)
    print(f"co-simulation FMUs: auv-cosim runs {ours}, fmpy runs {theirs}, both {both}")


if __name__ == "__main__":
    main()
