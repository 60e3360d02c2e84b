"""Our exported SSP archive in three other SSP engines, against the master's own run. Prints figures, never asserts.

The tuned DLISMC system, Scene 1, 20 s at 10 ms, exported with ``auv-cosim export`` (every component's set
named ``tuned``); the reference is the master's Jacobi run of the same archive. For each engine: the largest
difference over the run of the plant's outputs (x, y, z, psi, u). libcosim (libcosimpy) and Ecos (ecospy,
in-process) run the archive as it is; FMPy's ``simulate_ssp`` three ways (its rows labelled t hold the
values after the step from t, so they are compared with ours at t + h): as it is (it applies no parameter
binding of the archive), with the archive's parameter sets passed as its ``parameter_set`` argument (their
text as FMPy's own ``read_ssv`` gives it; String parameters left out, which it cannot set, and which equal
the FMU's defaults here), and with the Boolean texts turned into Python bools. What remains is its first
step, taken with every input at 0.0 (no initial exchange).

Usage: ``.venv/bin/python benchmarks/ssp_tools.py``
"""

from __future__ import annotations

import sys
import tempfile
import zipfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from ssp_engines import ecos_rows, libcosim_series  # noqa: E402

from auv_cosim.scenarios import Scenario  # noqa: E402
from orchestrator.execution import simulate  # noqa: E402
from orchestrator.ssp_archive import SYSTEM_FILE, export_ssp  # noqa: E402

NAMES = ("x", "y", "z", "psi", "u")


def libcosim(folder: Path) -> np.ndarray:
    series = libcosim_series(folder, [("plant", n) for n in NAMES], 20.0, 2001)
    return np.array([series["plant", n][1][:2000] for n in NAMES]).T


def ecos(ssp: Path, parameter_set: str | None) -> np.ndarray:
    rows, clock = ecos_rows(ssp, [f"plant::{n}" for n in NAMES], 2000, 0.01, parameter_set)
    print(f"  Ecos's clock after 2000 steps: {clock!r} s")
    return rows


def fmpy_runs(ssp: Path) -> dict[str, np.ndarray]:
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import ParameterSet, read_ssv

    given = ParameterSet()
    with zipfile.ZipFile(ssp) as zf:
        entries = [n for n in zf.namelist() if n.endswith(".ssv")]
    for entry in entries:
        component = Path(entry).stem
        for p in read_ssv(str(ssp), resource=entry).parameters:
            if p.type != "String":
                p.name = f"{component}.{p.name}"
                given.parameters.append(p)
    runs = {"FMPy simulate_ssp, as it is": simulate_ssp(str(ssp), stop_time=20.0, step_size=0.01)}
    runs["FMPy, the archive's sets as parameter_set"] = simulate_ssp(str(ssp), stop_time=20.0, step_size=0.01,
                                                                     parameter_set=given)  # fmt: skip
    for p in given.parameters:
        if p.type == "Boolean":
            p.value = p.value in ("true", "1")
    runs["FMPy, and Booleans as bools"] = simulate_ssp(str(ssp), stop_time=20.0, step_size=0.01, parameter_set=given)
    return {k: np.column_stack([r[f"plant.{n}"] for n in NAMES]) for k, r in runs.items()}


def main() -> None:
    scenario = Scenario(1, "dlismc", "tuned")
    with tempfile.TemporaryDirectory() as tmp:
        ssp = export_ssp(scenario.system(), Path(tmp) / "dlismc_tuned.ssp", scenario.parameter_sets(), set_name="tuned")
        folder = Path(tmp) / "unpacked"
        with zipfile.ZipFile(ssp) as zf:
            zf.extractall(folder)
        ours_run = simulate(folder / SYSTEM_FILE, stop_time=20.0, algorithm="jacobi", record=["plant.*"])
        ours = np.column_stack([ours_run[f"plant.{n}"] for n in NAMES])
        print(f"largest difference from the master's Jacobi run over 20 s ({', '.join(NAMES)} of the plant):")

        def report(label: str, theirs: np.ndarray, against: np.ndarray) -> None:
            diff = np.max(np.abs(theirs - against), axis=0)
            print(f"  {label:48} " + "  ".join(f"{n} {d:.2g}" for n, d in zip(NAMES, diff, strict=True)))

        report("libcosim (from_ssp_file, our base-step annotation)", libcosim(folder), ours[:2000])
        report("Ecos, --parameterSet tuned", ecos(ssp, "tuned"), ours)
        report("Ecos, no parameter set named", ecos(ssp, None), ours)
        for label, theirs in fmpy_runs(ssp).items():
            report(label, theirs, ours[1:])


if __name__ == "__main__":
    main()
