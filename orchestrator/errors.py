"""Errors of the co-simulation master: each names the file, component, variable and time it concerns."""

from __future__ import annotations

import difflib
from collections.abc import Iterable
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
    """An FMU function returned Error or Fatal (or raised inside the FMU).

    Shown as ``AuvPlant.fmu (component 'plant', t = 0 s): <message>``: the FMU by its file name (the full
    path is in :attr:`file` and in ``run.json``), the message in the FMU's own words where it gave them;
    :attr:`function` and :attr:`status` say which call failed and how.
    """

    def __init__(self, message: str, *, status: int | None = None, function: str | None = None, **kw) -> None:
        self.status = status
        self.function = function
        super().__init__(message, **kw)

    def describe(self) -> str:
        if not self.file:
            return super().describe()
        where = [f"component '{self.component}'"] if self.component else []
        if self.variable:
            where.append(f"variable '{self.variable}'")
        if self.time is not None:
            where.append(f"t = {self.time:.9g} s")
        return f"{Path(self.file).name}" + (f" ({', '.join(where)})" if where else "") + f": {self.message}"

    def as_dict(self) -> dict:
        return {**super().as_dict(), "function": self.function, "status": self.status}


class DivergenceError(CosimError):
    """A value exchanged or recorded by the master became NaN or infinite."""


class StepTimeoutError(CosimError):
    """An FMU's doStep did not return within the configured wall-clock limit."""


class InterruptedRun(CosimError):
    """The run was interrupted (Ctrl-C, a termination signal) before its stop time; ``signal`` is its number."""

    def __init__(self, message: str, *, signal: int = 2, **kw) -> None:
        self.signal = signal  # SIGINT unless told otherwise
        super().__init__(message, **kw)


def did_you_mean(name: str, candidates: Iterable[str], n: int = 3) -> str:
    """``" (did you mean 'Kp_x'?)"`` with the candidates closest to ``name``, or ``""`` when none is close.

    The one suggestion that every "unknown name" error appends (variables, components, parameters,
    recorded patterns, a study's keys and metrics): a name that differs only in case comes first, then
    :func:`difflib.get_close_matches` (similarity ratio >= 0.6), at most ``n`` in all.
    """
    pool = [c for c in dict.fromkeys(candidates) if c != name]
    close = [c for c in pool if c.lower() == name.lower()]
    close += [c for c in difflib.get_close_matches(name, pool, n=n) if c not in close]
    close = [repr(c) for c in close[:n]]
    if not close:
        return ""
    listed = close[0] if len(close) == 1 else ", ".join(close[:-1]) + " or " + close[-1]
    return f" (did you mean {listed}?)"
