"""Stepping algorithms: each owns a whole communication step (in the spirit of libcosim's ``algorithm``).

The protocol (:class:`Algorithm`) is three calls the execution makes:

``setup(wiring, instances, record, file)``
    Compile the exchange plan (:mod:`orchestrator.exchange`) for this system, once.
``initialize(t0)``
    Exchange the initial values at t0 inside initialization mode, so every FMU initializes with its
    inputs set from its sources.
``start(t0)``
    Exchange the values at t0 once more, after initialization mode: every input at t0 then sees its
    source's initialized output (a feedthrough block's output computed from inputs that arrived in the
    first exchange), and :attr:`row` holds the recorded values at t0.
``do_step(t, h, t_next)``
    ``fmi2DoStep(t, h)`` on every FMU, then exchange the values at ``t_next`` (= t0 + (n+1) h, computed by
    the caller, never a running sum). Returns ``None`` when every FMU completed the step, or a
    :class:`StepRefused` naming the FMU that returned Discard (and whether it asked to end the run); raises
    :class:`~orchestrator.errors.FmuCallError` on Error, Fatal or a status outside the enumeration.
    After it returns, :attr:`row` holds the recorded values at ``t_next``.

An FMU that asks to end the run (fmi2Discard with fmi2Terminated true, as the Reference FMU ``Stair``
does) is honoured: the other FMUs complete the step, and if the stopping FMU's fmi2LastSuccessfulTime is
the step's end, the values there are exchanged once more (setting nothing in the stopped FMU, which FMI
2.0 allows only to be read in that state) so the run keeps a last row at that time, as fmpy's
``simulate_fmu`` does for one FMU. Otherwise the run ends at the last communication point every FMU
completed, with the stopping FMU's last successful time in the run record.

The two algorithms differ only in what an input sees at t_n:

``gauss-seidel`` (default)
    Values are propagated in the dependency order of the FMUs' direct feedthrough (``ModelStructure``):
    an FMU's outputs are read only after every input they depend on has been set. Every input sees its
    source at the same instant t_n, so a feedthrough block (our controllers) adds no delay: the
    sampled-data semantics of a Simulink model with a zero-order-hold controller (Broman et al., 2013,
    "Determinate composition of FMUs for co-simulation"). Algebraic loops are refused.
``jacobi``
    Every output is read first, then every input is set. A feedthrough block's output is read before its
    new input arrives, so each one adds exactly one communication step of delay; in exchange the order
    does not matter and loops need no special care.

Retrying a discarded step is a wrapper around an algorithm (:class:`orchestrator.faults.RetryOnDiscard`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from typing import Any, NamedTuple, Protocol

from .exchange import ExchangePlan
from .fmu import DISCARD, NOT_OK, FmuInstance
from .wiring import Wiring


class StepRefused(NamedTuple):
    """A doStep that returned Discard: the FMU, the communication point, whether it asked to end the run,
    the last time it reached, and whether the values at the step's end were exchanged for a last row."""

    instance: FmuInstance
    time: float
    terminated: bool
    last_successful_time: float | None
    completed: bool = False


class Algorithm(Protocol):
    name: str
    row: list[Any]

    def setup(self, wiring: Wiring, instances: Mapping[str, FmuInstance], record: Sequence[tuple[str, str]],
              file: str | None = None) -> None: ...  # fmt: skip

    def initialize(self, t0: float) -> None: ...

    def start(self, t0: float) -> None: ...

    def do_step(self, t: float, h: float, t_next: float) -> StepRefused | None: ...


class FixedStep:
    """Every FMU steps from t to t + h in the system's component order, then values are exchanged at
    t + h in the order the subclass chooses."""

    name = ""

    def __init__(self) -> None:
        self.plan: ExchangePlan | None = None
        self.row: list[Any] = []
        self.watchdog = None  # set by the execution before setup: a faults.Watchdog that watches each FMI call

    def exchange_plan(self, wiring: Wiring, instances: Mapping[str, FmuInstance], record, file,
                      row: list | None = None) -> ExchangePlan:  # fmt: skip
        raise NotImplementedError

    def setup(self, wiring: Wiring, instances: Mapping[str, FmuInstance], record: Sequence[tuple[str, str]],
              file: str | None = None) -> None:  # fmt: skip
        self.plan = self.exchange_plan(wiring, instances, record, file)
        self.plan.watchdog = self.watchdog
        self.row = self.plan.row
        self._setup = (wiring, instances, record, file)
        self._steppers = [(instances[c], instances[c].handle, instances[c].lib.DoStep) for c in wiring.components]

    def initialize(self, t0: float) -> None:
        self.plan.exchange(t0)

    def start(self, t0: float) -> None:
        self.plan.exchange(t0)

    def do_step(self, t: float, h: float, t_next: float) -> StepRefused | None:
        watchdog = self.watchdog
        if watchdog is None:
            for inst, handle, step in self._steppers:
                status = step(handle, t, h, 1)
                if status & NOT_OK:
                    return self._refused(inst, t, h, t_next, status)
            self.plan.exchange(t_next)
            return None
        for inst, handle, step in self._steppers:
            watchdog.arm(inst, t, "fmi2DoStep")
            status = step(handle, t, h, 1)
            watchdog.disarm()
            if status & NOT_OK:
                return self._refused(inst, t, h, t_next, status)
        self.plan.exchange(t_next)
        return None

    def _refused(self, inst: FmuInstance, t: float, h: float, t_next: float, status: int) -> StepRefused:
        inst.time = t
        if status != DISCARD:
            raise inst.fail("fmi2DoStep", status)
        if not inst.terminated():
            return StepRefused(inst, t, False, None)
        last = inst.last_successful_time()
        position = next(k for k, (other, _, _) in enumerate(self._steppers) if other is inst)
        for other, handle, step in self._steppers[position + 1 :]:  # the others finish this step
            status = other.guard.call(other, "fmi2DoStep", step, handle, t, h, 1)
            if status & NOT_OK:
                other.time = t
                if status == DISCARD and other.terminated():
                    return StepRefused(inst, t, True, last)
                raise other.fail("fmi2DoStep", status)
        if last is None or abs(last - t_next) > 1e-9 * max(1.0, abs(t_next)):
            return StepRefused(inst, t, True, last)
        wiring, instances, record, file = self._setup
        into_stopped = [link for link in wiring.links if link.dst == inst.name]
        final = replace(wiring, links=[link for link in wiring.links if link not in into_stopped])
        plan = self.exchange_plan(final, instances, record, file, row=self.row)
        plan.watchdog = self.watchdog
        plan.exchange(t_next)
        return StepRefused(inst, t, True, last, completed=True)


class GaussSeidel(FixedStep):
    """Exchange in direct-feedthrough dependency order; no delay through feedthrough blocks."""

    name = "gauss-seidel"

    def exchange_plan(self, wiring, instances, record, file, row=None) -> ExchangePlan:
        order = wiring.dependency_order(file)
        rank = {c: i for i, c in enumerate(order)}
        # Every input whose source comes earlier is set before the component's outputs are read: required
        # for the feedthrough ones, and for the rest it saves a second call (and a needless recomputation).
        early = {(link.dst, link.dst_var) for link in wiring.links if rank[link.src] < rank[link.dst]}
        return ExchangePlan(wiring, instances, order, early, record, row)


class Jacobi(FixedStep):
    """Read every output, then set every input: one step of delay per feedthrough block."""

    name = "jacobi"

    def exchange_plan(self, wiring, instances, record, file, row=None) -> ExchangePlan:
        return ExchangePlan(wiring, instances, wiring.components, set(), record, row)


ALGORITHMS: dict[str, type[FixedStep]] = {GaussSeidel.name: GaussSeidel, Jacobi.name: Jacobi}
"""The algorithms by name: the one list the system files, the command line and the execution use."""
DEFAULT_ALGORITHM = GaussSeidel.name
