"""What the execution does when a step goes wrong: roll back and retry a discarded step, and watch for a
doStep that never returns.

Rollback (``fmi2Discard``: "I could not complete this step")
    When every FMU can get and set its state (``canGetAndSetFMUstate``) and handle a variable step, the
    execution saves all states every ``checkpoint_every`` communication points. A discarded step at
    t_n is then retried: every FMU goes back to the last checkpoint, the steps up to t_n are replayed
    exactly (FMUs are deterministic functions of their state and inputs), and the step from t_n is
    done in 2, 4, ... 2^k equal sub-steps, with values exchanged at each, until it passes. The sub-step
    points are not recorded; everything in between and after is as without the failure. Otherwise the
    run stops cleanly with the Discard as its error.

Watchdog (``step_timeout``)
    A thread that notices a doStep running longer than the limit. It first raises an exception inside
    the FMU's thread (that ends an FMU busy in Python code, which pythonfmu then reports as Fatal);
    if the call still has not returned after a grace period (an FMU blocked in native code), it saves
    what the run recorded, writes ``run.json`` and ends the process, since no API can take a thread
    back from native code, and an FMU in the middle of a call cannot be freed.
"""

from __future__ import annotations

import ctypes
import threading
import time
from collections.abc import Callable, Sequence

from .errors import FmuCallError, StepTimeoutError
from .fmu import DISCARD, WARNING, FmuInstance


class StepTimeoutInterrupt(BaseException):
    """Raised asynchronously in the stepping thread by the watchdog (a BaseException: FMUs' own
    ``except Exception`` must not swallow it)."""


class Watchdog(threading.Thread):
    """Watches the doStep in progress; see the module docstring."""

    def __init__(self, limit: float, on_stuck: Callable[[StepTimeoutError], None], grace: float | None = None) -> None:
        super().__init__(name="auv-cosim-watchdog", daemon=True)
        self.limit = limit
        self.grace = grace if grace is not None else max(1.0, limit)
        self.on_stuck = on_stuck
        self.target = threading.get_ident()
        self.current: tuple[FmuInstance, float] | None = None
        self.deadline = 0.0
        self.fired: StepTimeoutError | None = None
        self._halt = threading.Event()

    def arm(self, inst: FmuInstance, t: float) -> None:
        self.current = (inst, t)
        self.deadline = time.monotonic() + self.limit

    def disarm(self) -> None:
        self.current = None

    def stop(self) -> None:
        self._halt.set()

    def run(self) -> None:
        poll = min(0.05, self.limit / 4)
        while not self._halt.wait(poll):
            current = self.current
            if current is None or time.monotonic() < self.deadline:
                continue
            inst, t = current
            self.fired = StepTimeoutError(
                f"fmi2DoStep did not return within the wall-clock limit of {self.limit:g} s",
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


class Rollback:
    """Checkpoints of every FMU's state and the retry of a discarded step (module docstring)."""

    def __init__(
        self, instances: Sequence[FmuInstance], every: int, max_halvings: int, watchdog: Watchdog | None = None
    ) -> None:
        self.instances = list(instances)
        self.watchdog = watchdog
        self.every = max(1, every)
        self.max_halvings = max_halvings
        self.checkpoint: tuple[int, list] | None = None
        self.force = False

    @staticmethod
    def possible(instances: Sequence[FmuInstance]) -> str | None:
        """None if rollback works with these FMUs, else why not."""
        for inst in instances:
            cs = inst.md.coSimulation
            if not cs.canGetAndSetFMUstate:
                return f"{inst.name} cannot get and set its FMU state"
            if not cs.canHandleVariableCommunicationStepSize:
                return f"{inst.name} cannot handle a variable communication step"
        return None

    def _save(self) -> list:
        return [inst.call("getFMUstate") for inst in self.instances]

    def _restore(self, states: list) -> None:
        for inst, state in zip(self.instances, states, strict=True):
            inst.call("setFMUstate", state)

    def _free(self, states: list) -> None:
        for inst, state in zip(self.instances, states, strict=True):
            if not inst.fatal:
                inst.call("freeFMUstate", state)

    def maybe_checkpoint(self, n: int) -> None:
        """Save every state at communication point n when it is a checkpoint (or right after a retry, so
        that a replay never passes through a step that needed sub-steps)."""
        if n % self.every == 0 or self.force:
            self.force = False
            states = self._save()
            if self.checkpoint is not None:
                self._free(self.checkpoint[1])
            self.checkpoint = (n, states)

    def close(self) -> None:
        if self.checkpoint is not None:
            self._free(self.checkpoint[1])
            self.checkpoint = None

    def retry(self, n: int, t0: float, h: float, exchange: Callable[[float], None], discarding: FmuInstance) -> int:
        """Bring every FMU from t_n to t_n+1 after ``discarding`` refused the step; return the halvings used."""
        c, states = self.checkpoint
        self._restore(states)
        for m in range(c, n):  # replay to t_n, exactly as it went the first time
            t = t0 + m * h
            exchange(t)
            failed = step_all(self.instances, t, h, self.watchdog)
            if failed is not None:
                raise FmuCallError(
                    "fmi2DoStep returned Discard while replaying steps it had completed before: the FMU is "
                    "not deterministic, so the step cannot be retried",
                    status=DISCARD, function="fmi2DoStep", file=failed.archive.path, component=failed.name, time=t,
                )  # fmt: skip
        at_n = self._save()
        t_n = t0 + n * h
        try:
            for k in range(1, self.max_halvings + 1):
                parts = 2**k
                sub = h / parts
                for j in range(parts):
                    ts = t_n + j * sub
                    exchange(ts)
                    failed = step_all(self.instances, ts, sub, self.watchdog)
                    if failed is not None:
                        discarding = failed
                        break
                else:
                    self.force = True
                    return k
                self._restore(at_n)
        finally:
            self._free(at_n)
        raise FmuCallError(
            f"fmi2DoStep returned Discard for the step from t = {t_n:.9g} s even in {2**self.max_halvings} "
            f"sub-steps of {h / 2**self.max_halvings:.3g} s" + discarding._last_messages(),
            status=DISCARD, function="fmi2DoStep", file=discarding.archive.path, component=discarding.name, time=t_n,
        )  # fmt: skip


def step_all(
    instances: Sequence[FmuInstance], t: float, h: float, watchdog: Watchdog | None = None
) -> FmuInstance | None:
    """doStep every instance; return the first that discarded (the rest were not stepped), raise on Error."""
    for inst in instances:
        if watchdog is not None:
            watchdog.arm(inst, t)
        status = inst.raw_do_step(inst.handle, t, h, 1)
        if watchdog is not None:
            watchdog.disarm()
        if status > WARNING:
            inst.time = t
            if status == DISCARD:
                return inst
            raise inst.fail("fmi2DoStep", status)
    return None
