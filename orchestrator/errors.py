"""Errors of the co-simulation master: each names the file, component, variable and time it concerns."""

from __future__ import annotations

from pathlib import Path


class CosimError(Exception):
    """Base of every error the master reports to a user.

    Parameters
    ----------
    message : str
        What went wrong and, where it helps, what to do.
    file, line : optional
        The system, parameter or FMU file (and line) the error is about.
    component, variable : optional
        The component (instance) name and the FMU variable.
    time : optional
        The simulation time (s) at which it happened.
    """

    def __init__(
        self,
        message: str,
        *,
        file: str | Path | None = None,
        line: int | None = None,
        component: str | None = None,
        variable: str | None = None,
        time: float | None = None,
    ) -> None:
        self.message = message
        self.file = str(file) if file is not None else None
        self.line = line
        self.component = component
        self.variable = variable
        self.time = time
        super().__init__(self.describe())

    def describe(self) -> str:
        where = []
        if self.file:
            where.append(f"{self.file}:{self.line}" if self.line else self.file)
        if self.component:
            where.append(f"component '{self.component}'")
        if self.variable:
            where.append(f"variable '{self.variable}'")
        if self.time is not None:
            where.append(f"t = {self.time:.9g} s")
        return (", ".join(where) + ": " if where else "") + self.message

    def as_dict(self) -> dict:
        return {
            "type": type(self).__name__,
            "message": self.message,
            "file": self.file,
            "line": self.line,
            "component": self.component,
            "variable": self.variable,
            "time": self.time,
            "text": self.describe(),
        }


class SystemFileError(CosimError):
    """A system (.ssd) or parameter (.ssv) file that is malformed, schema-invalid or does not resolve."""


class FmuLoadError(CosimError):
    """An FMU that is missing, not a valid FMU archive, or cannot be instantiated."""


class ParameterError(CosimError):
    """A parameter that does not exist, has the wrong type, or is rejected by the FMU."""


class FmuCallError(CosimError):
    """An FMU function returned Error or Fatal (or raised inside the FMU)."""

    def __init__(self, message: str, *, status: int | None = None, function: str | None = None, **kw) -> None:
        self.status = status
        self.function = function
        super().__init__(message, **kw)


class DivergenceError(CosimError):
    """A value exchanged or recorded by the master became NaN or infinite."""


class StepTimeoutError(CosimError):
    """An FMU's doStep did not return within the configured wall-clock limit."""


class InterruptedRun(CosimError):
    """The run was interrupted (Ctrl-C, a termination signal) before its stop time; ``signal`` is its number."""

    def __init__(self, message: str, *, signal: int = 2, **kw) -> None:
        self.signal = signal  # SIGINT unless told otherwise
        super().__init__(message, **kw)
