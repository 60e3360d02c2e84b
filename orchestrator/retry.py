"""Retrying a discarded step (``Discard``: "I could not complete this step") from a rolled-back state: a
wrapper around an algorithm that uses only the slave protocol (:mod:`orchestrator.slave`).

When every FMU can get and set its state (``canGetAndSetFMUstate``) and handle a variable step, the
execution saves all states every ``checkpoint_every`` communication points. A discarded step at t_n is
then retried: every FMU goes back to the last checkpoint, the steps up to t_n are replayed exactly (FMUs
are deterministic functions of their state and inputs), and the step from t_n is done in 2, 4, ... 2^k
equal sub-steps, with values exchanged at each, until it passes. The sub-step points are not recorded;
everything in between and after is as without the failure. An FMU that asks to end the run in a sub-step
ends it as ``terminated``, as it would in a step of its own (with a last row only if it stopped at the
base step's end). Otherwise the run stops cleanly with the Discard as its error.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from .algorithms import StepRefused
from .errors import FmuCallError
from .status import DISCARD

if TYPE_CHECKING:
    from .slave import Slave


class RetryOnDiscard:
    """An algorithm that retries a discarded step from a rolled-back state (module docstring): a wrapper
    around another algorithm of :mod:`orchestrator.algorithms`, made once that one is set up and initialized,
    so it has the protocol's ``start``, ``do_step`` and ``row`` (and ``close``, which frees its checkpoint)."""

    def __init__(self, inner, instances: Sequence[Slave], every: int, max_halvings: int) -> None:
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
    def possible(instances: Sequence[Slave]) -> str | None:
        """None if rollback works with these FMUs, else why not."""
        for inst in instances:
            why = inst.rollback_refusal()
            if why is not None:
                return why
        return None

    @property
    def row(self):
        return self.inner.row

    def row_fetch(self, columns):
        return self.inner.row_fetch(columns)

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
        if refused.__class__ is not StepRefused:
            self.since.append((t, refused, t_next))
            return refused
        if refused.terminated:
            return refused  # the FMU asks to end the run: nothing to retry
        factor = self.inner.factor(refused.instance.name)
        if factor > 1:
            inst = refused.instance
            raise discard_error(
                inst, t, f"for the step from t = {t:.9g} s; a component that steps every {factor} base steps is not "
                "retried in smaller steps (its step is fixed by its rate)" + inst.recent_messages(),
            )  # fmt: skip
        halvings, ended = self._retry(t, h, t_next, refused.instance)
        self.retries.append({"time": t, "component": refused.instance.name, "sub_steps": 2**halvings})
        return h if ended is None else ended

    def _retry(self, t_n: float, h: float, t_next: float, discarding: Slave) -> tuple[int, StepRefused | None]:
        """Bring every FMU from t_n to t_n + h after ``discarding`` refused the step; return the halvings used,
        and the refusal of an FMU that asked to end the run in a sub-step (else None)."""
        self._restore(self.checkpoint)
        for t, step, t_next in self.since:  # replay to t_n, exactly as it went the first time
            refused = self.inner.do_step(t, step, t_next)
            if refused.__class__ is StepRefused:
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
                    if refused.__class__ is StepRefused:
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


def discard_error(inst: Slave, t: float, why: str) -> FmuCallError:
    """The error of a doStep of ``inst`` from ``t`` that returned Discard and is not retried: "<fmi2 or
    fmi3>DoStep returned Discard <why>"."""
    function = inst.fmi + "DoStep"
    return FmuCallError(f"{function} returned Discard {why}", status=DISCARD, function=function,
                        file=inst.file, component=inst.name, time=t)  # fmt: skip
