"""The guard every FMI call goes through: :data:`NO_GUARD` (calls run as they are) or the :class:`Watchdog`
of ``--step-timeout``, a thread that notices a call running longer than the limit.

An instance class (:class:`orchestrator.fmu.FmuInstance`, and any other FMI version's) takes the guard
when it is made and routes each lifecycle call through :meth:`CallGuard.call`, instantiation and freeing
included::

    status = self.guard.call(self, "fmi2Terminate", self.lib.Terminate, self.handle)

The hot paths (each doStep, the value exchange at each communication point) arm and disarm it inline
(:meth:`Watchdog.arm`, :meth:`Watchdog.disarm`: two attribute writes) instead of a call per FMI function.
When a call overruns, the watchdog first raises an exception inside the caller's thread (that ends an FMU
busy in Python code, which pythonfmu then reports as Fatal); if the call still has not returned after a
grace period (an FMU blocked in native code), it hands the error to ``on_stuck`` (the execution saves what
the run recorded, writes ``run.json`` and ends the process: no API can take a thread back from native
code, and an FMU in the middle of a call cannot be freed). This module imports nothing of the engine but
its errors, so that :mod:`orchestrator.fmu` depends on it alone.
"""

from __future__ import annotations

import ctypes
import threading
import time
from collections.abc import Callable
from typing import Any

from .errors import StepTimeoutError


class StepTimeoutInterrupt(BaseException):
    """Raised asynchronously in the stepping thread by the watchdog (a BaseException: FMUs' own
    ``except Exception`` must not swallow it)."""


class CallGuard:
    """Runs FMI calls as they are: the guard of an instance when no time limit is set."""

    fired = None

    def call(self, inst, function: str, fn: Callable[..., Any], *args) -> Any:
        """``fn(*args)``: the FMI call ``function`` of instance ``inst``."""
        return fn(*args)

    def arm(self, inst, t: float | None, function: str) -> None:
        pass

    def disarm(self) -> None:
        pass


NO_GUARD = CallGuard()


class Watchdog(CallGuard, threading.Thread):
    """Watches the FMI call in progress; see the module docstring."""

    def __init__(self, limit: float, on_stuck: Callable[[StepTimeoutError], None], grace: float | None = None) -> None:
        threading.Thread.__init__(self, name="auv-cosim-watchdog", daemon=True)
        self.limit = limit
        self.grace = grace if grace is not None else max(1.0, limit)
        self.on_stuck = on_stuck
        self.target = threading.get_ident()
        self.current: tuple[Any, float | None, str] | None = None
        self.deadline = 0.0
        self.fired: StepTimeoutError | None = None
        self._halt = threading.Event()

    def arm(self, inst, t: float | None, function: str) -> None:
        # The deadline first: a poll between the two writes must not see a new call with an old deadline.
        self.deadline = time.monotonic() + self.limit
        self.current = (inst, t, function)

    def disarm(self) -> None:
        self.current = None

    def call(self, inst, function: str, fn: Callable[..., Any], *args) -> Any:
        if self.fired is not None:  # after a timeout, the clean-up's calls are not watched again
            return fn(*args)
        self.arm(inst, inst.time, function)
        try:
            return fn(*args)
        finally:
            self.current = None

    def stop(self) -> None:
        self._halt.set()

    def run(self) -> None:
        poll = min(0.05, self.limit / 4)
        while not self._halt.wait(poll):
            current = self.current
            if current is None or time.monotonic() < self.deadline:
                continue
            inst, t, function = current
            self.fired = StepTimeoutError(
                f"{function} did not return within the wall-clock limit of {self.limit:g} s",
                file=inst.archive.path,
                component=inst.name,
                time=t,
            )
            ctypes.pythonapi.PyThreadState_SetAsyncExc(
                ctypes.c_ulong(self.target), ctypes.py_object(StepTimeoutInterrupt)
            )
            end = time.monotonic() + self.grace
            while time.monotonic() < end:
                if self.current is not current or self._halt.is_set():
                    return  # the call came back (an FMU busy in Python code)
                time.sleep(0.01)
            self.on_stuck(self.fired)  # blocked in native code: save and end the process
            return
