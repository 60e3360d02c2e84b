"""What the execution does when a step goes wrong: roll back and retry a discarded step, watch for an FMI
call that never returns, and stop cleanly on a signal.

Retry (``fmi2Discard``: "I could not complete this step"), a wrapper around an algorithm
    When every FMU can get and set its state (``canGetAndSetFMUstate``) and handle a variable step, the
    execution saves all states every ``checkpoint_every`` communication points. A discarded step at
    t_n is then retried: every FMU goes back to the last checkpoint, the steps up to t_n are replayed
    exactly (FMUs are deterministic functions of their state and inputs), and the step from t_n is
    done in 2, 4, ... 2^k equal sub-steps, with values exchanged at each, until it passes. The sub-step
    points are not recorded; everything in between and after is as without the failure. An FMU that asks
    to end the run in a sub-step ends it as ``terminated``, as it would in a step of its own (with a last
    row only if it stopped at the base step's end). Otherwise the run stops cleanly with the Discard as its
    error.

Watchdog (``step_timeout``): the guard of every FMI call
    Every call into an FMU goes through a *call guard*: :data:`NO_GUARD` (calls run as they are) or a
    :class:`Watchdog`, a thread that notices a call running longer than the limit. An instance class
    (:class:`orchestrator.fmu.FmuInstance`, and any other FMI version's) takes the guard when it is made
    and routes each lifecycle call through :meth:`CallGuard.call`, instantiation and freeing included::

        status = self.guard.call(self, "fmi2Terminate", self.lib.Terminate, self.handle)

    The hot paths (each doStep, the value exchange at each communication point) arm and disarm it
    inline (:meth:`Watchdog.arm`, :meth:`Watchdog.disarm`: two attribute writes) instead of a call per
    FMI function. When a call overruns, the watchdog first raises an exception inside the caller's
    thread (that ends an FMU busy in Python code, which pythonfmu then reports as Fatal); if the call
    still has not returned after a grace period (an FMU blocked in native code), it saves what the run
    recorded, writes ``run.json`` and ends the process, since no API can take a thread back from native
    code, and an FMU in the middle of a call cannot be freed.

Stop requests (SIGINT, SIGTERM: :class:`orchestrator.signals.StopRequest`, where every signal handler is
    installed): the execution checks them between two communication steps and ends the run as ``interrupted``.
"""

from __future__ import annotations

import ctypes
import threading
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Any

from .errors import FmuCallError, StepTimeoutError
from .signals import StopRequest  # noqa: F401 (its old home; signal handling lives in orchestrator.signals)
from .status import DISCARD

if TYPE_CHECKING:  # orchestrator.fmu imports the call guard from here
    from .algorithms import StepRefused
    from .fmu import FmuInstance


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


class RetryOnDiscard:
    """An algorithm that retries a discarded step from a rolled-back state (module docstring): a wrapper
    around another algorithm of :mod:`orchestrator.algorithms`, made once that one is set up and initialized,
    so it has the protocol's ``start``, ``do_step`` and ``row`` (and ``close``, which frees its checkpoint)."""

    def __init__(self, inner, instances: Sequence[FmuInstance], every: int, max_halvings: int) -> None:
        self.inner = inner
        self.name = inner.name
        self.instances = list(instances)
        self.every = max(1, every)
        self.max_halvings = max_halvings
        self.checkpoint: list | None = None
        self.since: list[tuple[float, float, float]] = []  # the steps done since the checkpoint
        self.force = True  # a checkpoint at the first step
        self.retries: list[dict] = []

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

    @property
    def row(self):
        return self.inner.row

    def start(self, t0: float) -> None:
        self.inner.start(t0)

    def _save(self) -> list:
        return [inst.get_state() for inst in self.instances]

    def _restore(self, states: list) -> None:
        for inst, state in zip(self.instances, states, strict=True):
            inst.set_state(state)

    def _free(self, states: list) -> None:
        for inst, state in zip(self.instances, states, strict=True):
            if not inst.fatal:
                inst.free_state(state)

    def close(self) -> None:
        if self.checkpoint is not None:
            self._free(self.checkpoint)
            self.checkpoint = None

    def do_step(self, t: float, h: float, t_next: float):
        # A checkpoint every `every` steps, and right after a retry, so that a replay never passes through
        # a step that needed sub-steps.
        if self.force or len(self.since) >= self.every:
            self.force = False
            states = self._save()
            self.close()
            self.checkpoint, self.since = states, []
        refused = self.inner.do_step(t, h, t_next)
        if refused is None:
            self.since.append((t, h, t_next))
            return None
        if refused.terminated:
            return refused  # the FMU asks to end the run: nothing to retry
        factor = getattr(self.inner, "decimation", {}).get(refused.instance.name, 1)
        if factor > 1:
            inst = refused.instance
            raise discard_error(
                inst, t, f"for the step from t = {t:.9g} s; a component that steps every {factor} base steps is not "
                "retried in smaller steps (its step is fixed by its rate)" + inst.recent_messages(),
            )  # fmt: skip
        halvings, ended = self._retry(t, h, t_next, refused.instance)
        self.retries.append({"time": t, "component": refused.instance.name, "sub_steps": 2**halvings})
        return ended

    def _retry(self, t_n: float, h: float, t_next: float, discarding: FmuInstance) -> tuple[int, StepRefused | None]:
        """Bring every FMU from t_n to t_n + h after ``discarding`` refused the step; return the halvings used,
        and the refusal of an FMU that asked to end the run in a sub-step (else None)."""
        self._restore(self.checkpoint)
        for t, step, t_next in self.since:  # replay to t_n, exactly as it went the first time
            refused = self.inner.do_step(t, step, t_next)
            if refused is not None:
                raise discard_error(
                    refused.instance, t, "while replaying steps it had completed before: the FMU is not "
                    "deterministic, so the step cannot be retried",
                )  # fmt: skip
        at_n = self._save()
        try:
            for k in range(1, self.max_halvings + 1):
                parts = 2**k
                sub = h / parts
                for j in range(parts):
                    ts = t_n + j * sub
                    last = j + 1 == parts
                    refused = self.inner.do_step(ts, sub, t_next if last else t_n + (j + 1) * sub)
                    if refused is not None:
                        if refused.terminated:
                            # An FMU asks to end the run: a clean end, not a Discard to retry. The run records
                            # a last row only for values exchanged at the base point t_next, not a sub-step's.
                            return k, refused._replace(completed=refused.completed and last)
                        discarding = refused.instance
                        break
                else:
                    self.force = True
                    return k, None
                self._restore(at_n)
        finally:
            self._free(at_n)
        raise discard_error(
            discarding, t_n, f"for the step from t = {t_n:.9g} s even in {2**self.max_halvings} sub-steps of "
            f"{h / 2**self.max_halvings:.3g} s" + discarding.recent_messages(),
        )  # fmt: skip


def discard_error(inst: FmuInstance, t: float, why: str) -> FmuCallError:
    """The error of a doStep of ``inst`` from ``t`` that returned Discard and is not retried: "<fmi2 or
    fmi3>DoStep returned Discard <why>"."""
    function = inst.fmi + "DoStep"
    return FmuCallError(f"{function} returned Discard {why}", status=DISCARD, function=function,
                        file=inst.archive.path, component=inst.name, time=t)  # fmt: skip
