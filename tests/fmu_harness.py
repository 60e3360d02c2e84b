"""A minimal standalone driver for one FMU through fmpy's FMU2Slave, for the FMU unit tests.

Deliberately independent of our orchestrator: these tests check the FMUs as any FMI 2.0 importer sees
them. Log messages are captured so that tests can assert on error texts.
"""

from __future__ import annotations

import shutil
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE


class StandaloneFmu:
    """One instance of an FMU: set parameters by name, initialize, step at t = n*h, read outputs by name."""

    def __init__(self, path: Path | str, instance_name: str = "fmu", unzip_dir: str | None = None, *,
                 logging_on: bool = True) -> None:  # fmt: skip
        self.path = Path(path)
        self.md = read_model_description(str(self.path))
        self.variables = {v.name: v for v in self.md.modelVariables}
        self._own_dir = unzip_dir is None
        self.unzip_dir = unzip_dir or extract(str(self.path))
        self.messages: list[tuple[int, str]] = []
        self.entries: list[tuple[int, str, str]] = []  # (status, category, message)
        self._logger = fmi2CallbackLoggerTYPE(self._log)
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = self._logger
        self._callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self._callbacks.freeMemory = defaultCallbacks.freeMemory
        self.slave = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self.unzip_dir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=instance_name,
        )
        self.slave.instantiate(callbacks=self._callbacks, loggingOn=logging_on)
        self.step_count = 0
        self.h = None
        self.start_time = 0.0
        self._freed = False

    def _log(self, env, instance, status, category, message) -> None:
        text = message.decode("utf-8", "replace") if message else ""
        self.messages.append((status, text))
        self.entries.append((status, category.decode("utf-8", "replace") if category else "", text))

    def errors(self, category: str = "logStatusError") -> list[str]:
        """The messages logged with status Error or Fatal in ``category``."""
        return [text for status, cat, text in self.entries if status >= 3 and cat == category]

    @property
    def log_text(self) -> str:
        return "\n".join(m for _, m in self.messages)

    def vr(self, name: str) -> int:
        return self.variables[name].valueReference

    def set(self, values: Mapping[str, Any]) -> None:
        for name, value in values.items():
            var = self.variables[name]
            if var.type == "Real":
                self.slave.setReal([var.valueReference], [float(value)])
            elif var.type in ("Integer", "Enumeration"):
                self.slave.setInteger([var.valueReference], [int(value)])
            elif var.type == "Boolean":
                self.slave.setBoolean([var.valueReference], [bool(value)])
            else:
                self.slave.setString([var.valueReference], [str(value)])

    def get(self, names: Iterable[str]) -> list[float]:
        return self.slave.getReal([self.vr(n) for n in names])

    def get1(self, name: str) -> float:
        return self.get([name])[0]

    def initialize(self, parameters: Mapping[str, Any] | None = None, start_time: float = 0.0) -> None:
        self.start_time = start_time
        self.slave.setupExperiment(startTime=start_time)
        if parameters:
            self.set(parameters)
        self.slave.enterInitializationMode()
        self.slave.exitInitializationMode()

    def step(self, h: float, n: int = 1) -> None:
        """n communication steps of size h; the communication points are t = start + k*h, never summed."""
        if self.h is None:
            self.h = h
        assert h == self.h, "the harness keeps one step size so that t = start + n*h stays exact"
        for _ in range(n):
            self.slave.doStep(self.start_time + self.step_count * h, h)
            self.step_count += 1

    @property
    def time(self) -> float:
        return self.start_time + self.step_count * (self.h or 0.0)

    @property
    def fatal(self) -> bool:
        """Whether the FMU reported fmi2Fatal (pythonfmu's own library does for every Python exception;
        our FMUs' library reports fmi2Error)."""
        return any(status == 4 for status, _ in self.messages)

    def free(self) -> None:
        if not self._freed:
            self._freed = True
            # After fmi2Fatal the standard allows no further call on the FMU (FMI 2.0 section 2.1.3), and
            # pythonfmu has already released the Python instance: freeing it again would release it twice.
            if not self.fatal:
                self.slave.freeInstance()
            if self._own_dir:
                shutil.rmtree(self.unzip_dir, ignore_errors=True)

    def __enter__(self) -> StandaloneFmu:
        return self

    def __exit__(self, *exc: object) -> None:
        self.free()
