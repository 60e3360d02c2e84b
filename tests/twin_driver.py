"""Drive a C twin, FMI 2.0 or 3.0, through fmpy's co-simulation slaves by variable name (the FMI 3.0 twin
tests and the source-FMU tests): the same calls in both versions, so their numbers can be compared."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave

H = 0.01
TYPES3 = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean", "String": "String"}


class Slave:
    """One instance of a C twin through fmpy's FMI 2.0 or 3.0 co-simulation slave, by variable name."""

    def __init__(self, path: Path, name: str = "twin", **instantiate) -> None:
        self.md = read_model_description(str(path))
        self.fmi3 = self.md.fmiVersion == "3.0"
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.unzip = str(path) if Path(path).is_dir() else extract(str(path))  # an FMU or its unzipped folder
        self.log: list[tuple[int, str]] = []
        cls = FMU3Slave if self.fmi3 else FMU2Slave
        self.slave = cls(guid=self.md.guid, unzipDirectory=self.unzip,
                         modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)  # fmt: skip
        if self.fmi3:
            self.slave.instantiate(logMessage=self._log3, **instantiate)
        else:
            self.slave.instantiate()
        self.t = 0.0
        self.n = 0

    def _log3(self, env, status, category, message) -> None:
        self.log.append((status, message.decode()))

    def init(self, parameters: dict, inputs: dict | None = None) -> None:
        if not self.fmi3:
            self.slave.setupExperiment(startTime=0.0)
        self.set(parameters)
        if self.fmi3:
            self.slave.enterInitializationMode(startTime=0.0)
        else:
            self.slave.enterInitializationMode()
        self.set(inputs or {})
        self.slave.exitInitializationMode()

    def set(self, values: dict) -> None:
        for name, value in values.items():
            var = self.vars[name]
            kind = TYPES3.get(var.type, var.type)
            setter = {"Real": ("setReal", "setFloat64"), "Integer": ("setInteger", "setInt32"),
                      "Boolean": ("setBoolean", "setBoolean"), "String": ("setString", "setString")}[kind]  # fmt: skip
            cast = {"Real": float, "Integer": int, "Boolean": bool, "String": str}[kind]
            getattr(self.slave, setter[self.fmi3])([var.valueReference], [cast(value)])

    def get(self, names: list[str]) -> list[float]:
        vrs = [self.vars[n].valueReference for n in names]
        return self.slave.getFloat64(vrs) if self.fmi3 else self.slave.getReal(vrs)

    def step(self) -> None:
        t = self.n * H  # t = n h, never a running sum
        if self.fmi3:
            event, terminate, early, last = self.slave.doStep(t, H)
            assert not (event or terminate or early) and last == t + H
        else:
            self.slave.doStep(t, H)
        self.n += 1

    def free(self) -> None:
        self.slave.freeInstance()


def io(path: Path) -> tuple[list[str], list[str]]:
    md = read_model_description(str(path))
    return ([v.name for v in md.modelVariables if v.causality == "input"],
            [v.name for v in md.modelVariables if v.causality == "output"])  # fmt: skip


def run(path: Path, parameters: dict, signal: dict, n: int, changes: dict | None = None) -> np.ndarray:
    s = Slave(path)
    try:
        s.init(parameters, {k: v[0] for k, v in signal.items()})
        outputs = io(path)[1]
        out = []
        for k in range(n + 1):
            if changes and k in changes:
                s.set(changes[k])
            s.set({key: v[k] for key, v in signal.items()})
            out.append(s.get(outputs))
            if k < n:
                s.step()
        return np.array(out)
    finally:
        s.free()
