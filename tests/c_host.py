"""Drive the project's plain C host (fmus/c_fmu/host.c) from the tests: compile it, write its plan for a
system file and parameter sets, run it (optionally under valgrind) and read the rows it prints.

The plan is made from the same SSP files our master reads, with the parameter values resolved the same way
(the system's bindings, then the parameter sets in order), so that a host run and a master run of a system
can be compared number for number.
"""

from __future__ import annotations

import shutil
import subprocess
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description

from fmus.build_c import HERE, fmi_headers_dir
from orchestrator.execution import parameter_overrides
from orchestrator.ssp import read_ssd

HOST_SOURCE = HERE / "c_fmu" / "host.c"
VALGRIND = ("valgrind", "--leak-check=full", "--errors-for-leak-kinds=definite,indirect", "--error-exitcode=99")


def compile_host(dest: Path) -> Path:
    host = dest / "host"
    subprocess.run(
        ["gcc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-I{fmi_headers_dir()}", str(HOST_SOURCE),
         "-o", str(host), "-ldl"],
        check=True, capture_output=True, text=True,
    )  # fmt: skip
    return host


@dataclass
class Unzipped:
    """An FMU extracted for the host: its folder, identifier, GUID and variables by name."""

    folder: str
    model_identifier: str
    guid: str
    variables: dict

    @classmethod
    def of(cls, fmu: Path, dest: Path) -> Unzipped:
        md = read_model_description(str(fmu))
        folder = extract(str(fmu), unzipdir=str(dest / fmu.stem))
        return cls(folder, md.coSimulation.modelIdentifier, md.guid, {v.name: v for v in md.modelVariables})

    def set_line(self, component: str, name: str, value) -> str:
        var = self.variables[name]
        kind = var.type.lower()
        if kind == "real":
            text = repr(float(value))
        elif kind in ("integer", "boolean"):
            text = str(int(value))
        else:
            text = str(value)
        return f"set {component} {kind} {var.valueReference} {text}"


def plan_for_system(
    system: Path,
    parameter_sets: Sequence[Path],
    unzip_dir: Path,
    stop_time: float,
    step: float,
    algorithm: str = "gauss-seidel",
    record: Sequence[str] = ("plant.x", "plant.y", "plant.z", "plant.phi", "plant.theta", "plant.psi"),
    checks: bool = False,
) -> tuple[str, list[str], dict[str, Unzipped]]:
    """The host's plan for a closed loop of ``system`` (components in file order), and its columns."""
    ssd = read_ssd(system)
    fmus = {name: Unzipped.of(c.source, unzip_dir) for name, c in ssd.components.items()}
    lines = [f"load {name} {u.folder} {u.model_identifier} {u.guid}" for name, u in fmus.items()]
    values = {**ssd.parameters, **parameter_overrides(parameter_sets)}
    for key, value in values.items():
        component, _, variable = key.partition(".")
        lines.append(fmus[component].set_line(component, variable, value.value))
    for c in ssd.connections:
        src, dst = fmus[c.start_element], fmus[c.end_element]
        lines.append(
            f"connect {c.start_element} {src.variables[c.start_connector].valueReference} "
            f"{c.end_element} {dst.variables[c.end_connector].valueReference}"
        )
    for column in record:
        component, _, variable = column.partition(".")
        lines.append(f"record {component} {fmus[component].variables[variable].valueReference}")
    lines.append(f"init {ssd.experiment.start_time!r}")
    lines.append(f"run {step!r} {round(stop_time / step)} {algorithm}")
    if checks:
        for name, u in fmus.items():
            outputs = " ".join(str(v.valueReference) for v in u.variables.values() if v.causality == "output")
            lines.append(f"check-state {name} {step!r} 50 {outputs}")
    lines.append("free")
    return "\n".join(lines) + "\n", list(record), fmus


def run_host(host: Path, plan: str, work: Path, valgrind: bool = False, timeout: float = 600) -> tuple[str, str]:
    """Run a plan; returns (stdout, stderr); raises AssertionError with the output if the host failed."""
    path = work / "plan.txt"
    path.write_text(plan)
    command = [str(host), str(path)]
    if valgrind:
        command = [*VALGRIND, *command]
    proc = subprocess.run(command, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, f"host exited {proc.returncode}:\n{proc.stderr[-4000:]}"
    return proc.stdout, proc.stderr


def rows(stdout: str) -> np.ndarray:
    """The printed rows (time, then the recorded values) as an array."""
    return np.array([[float(x) for x in line.split()[1:]] for line in stdout.splitlines() if line.startswith("row ")])


def have_valgrind() -> bool:
    return shutil.which("valgrind") is not None
