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

Multirate (``decimation``: libcosim's decimation factor)
    A component may step every k-th base step (k a whole number; its step is k h). At base point t_n it
    steps if k divides n, from t_n to t_(n+k); in between it is inside its own step, ahead of the base
    clock, and the master neither reads nor sets it. Values cross a connection only at the points its
    source has reached (k_src divides n): what a source's outputs say in between belong to the end of its
    step, not to t_n. A destination's inputs are *held*: each input keeps the latest value its source sent
    at or before the destination's own point (a zero-order hold at the source's rate), and they are set
    in the FMU at the destination's points, right before it steps again. A recorded variable of a
    component between two of its points shows its value at the last one (held as well). Both algorithms
    keep their semantics at every point, among the components that are at it: Gauss-Seidel in dependency
    order (a feedthrough block at a point shared with its source adds no delay), Jacobi with every output
    read first (one base step of delay per feedthrough block, the step of the block's own point). The
    pattern repeats every lcm(k) base steps, so the exchanges of each phase are compiled once; with every
    k = 1 the single-rate loop above runs unchanged. A retried step (:class:`~orchestrator.faults.
    RetryOnDiscard`) splits the base step of the factor-1 components; a component with k > 1 takes its
    whole step in the first sub-step (its inputs are held across it anyway), and a Discard of its own is
    not retried (its step is fixed by its rate).

Retrying a discarded step is a wrapper around an algorithm (:class:`orchestrator.faults.RetryOnDiscard`).
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple, Protocol

from .exchange import ExchangePlan
from .fmu import FmuInstance
from .status import DISCARD, NOT_OK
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

    def do_step(self, t: float, h: float, t_next: float) -> float | StepRefused: ...


class Stepper(NamedTuple):
    """One FMU's doStep as the stepping loop calls it: ``step(*args)``; ``function`` names it for the watchdog
    and errors (fmi2DoStep or fmi3DoStep), made once, not at every step."""

    inst: FmuInstance
    step: Any  # bare fmi2DoStep (or the FMI 3.0 instance's wrapper with the same signature)
    args: tuple  # ctypes objects (FmuInstance.step_call): the handle, the algorithm's t and h, fmi2True
    function: str


class FixedStep:
    """Every FMU steps from t to t + h in the system's component order, then values are exchanged at
    t + h in the order the subclass chooses.

    ``decimation`` (component -> k >= 1) makes it multirate: a component with k > 1 steps only at the base
    points t_n with n a multiple of k, by k h (``step_size`` is the base step h). See the module docstring.
    """

    name = ""

    def __init__(self, decimation: Mapping[str, int] | None = None, step_size: float | None = None) -> None:
        self.decimation = {c: int(k) for c, k in (decimation or {}).items() if k != 1}
        if any(k < 1 for k in self.decimation.values()):
            raise ValueError(f"decimation factors must be whole numbers >= 1: {self.decimation}")
        if self.decimation and not step_size:
            raise ValueError("a multirate algorithm needs the base step")
        self.step_size = step_size
        self.plan: ExchangePlan | None = None
        self.row: list[Any] = []
        self.watchdog = None  # set by the execution before setup: a faults.Watchdog that watches each FMI call
        self._t0 = 0.0
        # The communication point and step as every stepper's arguments hold them: do_step sets their values
        # once for all FMUs (the bare doStep takes ctypes objects, not floats).
        self._t, self._h = ctypes.c_double(), ctypes.c_double()

    def exchange_plan(self, wiring: Wiring, instances: Mapping[str, FmuInstance], record, file) -> ExchangePlan:
        raise NotImplementedError

    def setup(self, wiring: Wiring, instances: Mapping[str, FmuInstance], record: Sequence[tuple[str, str]],
              file: str | None = None) -> None:  # fmt: skip
        self.plan = self.exchange_plan(wiring, instances, record, file)
        self.plan.watchdog = self.watchdog
        self.row = self.plan.row
        self._steppers = [Stepper(instances[c], *instances[c].step_call(self._t, self._h), instances[c].fmi + "DoStep")
                          for c in wiring.components]  # fmt: skip
        if self.decimation:
            self._setup_multirate(wiring)

    def initialize(self, t0: float) -> None:
        self._t0 = t0
        self.plan.exchange(t0)

    def start(self, t0: float) -> None:
        self._t0 = t0
        self.plan.exchange(t0)

    def do_step(self, t: float, h: float, t_next: float) -> float | StepRefused:
        self._t.value = t
        self._h.value = h
        watchdog = self.watchdog
        if watchdog is None:
            for inst, step, args, _ in self._steppers:
                status = step(*args)
                if status & NOT_OK:
                    return self._refused(inst, t, h, t_next, status, self._steppers)
            self.plan.exchange(t_next)
            return h
        for inst, step, args, function in self._steppers:
            watchdog.arm(inst, t, function)
            status = step(*args)
            watchdog.disarm()
            if status & NOT_OK:
                return self._refused(inst, t, h, t_next, status, self._steppers)
        self.plan.exchange(t_next)
        return h

    # -------------------------------------------------------------------------------- multirate
    def _setup_multirate(self, wiring: Wiring) -> None:
        unknown = sorted(set(self.decimation) - set(wiring.components))
        if unknown:
            raise ValueError(f"decimation factors for unknown components: {', '.join(unknown)}")
        factor = {c: self.decimation.get(c, 1) for c in wiring.components}
        self.period = math.lcm(*factor.values())
        plans: dict[frozenset[str], ExchangePlan] = {}

        def plan_for(active: frozenset[str]) -> ExchangePlan:
            if active not in plans:
                plans[active] = self.plan if len(active) == len(factor) else self.plan.restricted(active)
            return plans[active]

        self._plan_for = plan_for  # the plan at a point that only some components reached (a last row's too)

        def at(r: int) -> frozenset[str]:  # the components at base point n with n = r (mod period)
            return frozenset(c for c in wiring.components if r % factor[c] == 0)

        h = self.step_size
        steppers = {s.inst.name: self._slow(s, factor[s.inst.name] * h) if factor[s.inst.name] > 1 else s
                    for s in self._steppers}  # fmt: skip
        self._active = [at(r) for r in range(self.period)]
        self._due = [[steppers[c] for c in wiring.components if c in self._active[r]] for r in range(self.period)]
        self._arrive = [plan_for(self._active[r]) for r in range(self.period)]
        fast = frozenset(c for c in wiring.components if factor[c] == 1)
        self._fast = [steppers[c] for c in wiring.components if c in fast]
        self._fast_plan = plan_for(fast)
        self._fast_active = fast
        # The loop calls do_step once per base step: an instance attribute, so that a single-rate run pays
        # nothing for multirate (not even a test per step).
        self.do_step = self._do_step_multirate

    @staticmethod
    def _slow(stepper: Stepper, span: float) -> Stepper:
        """A stepper that always takes its own step ``span`` (a c_double of its own in its arguments)."""
        step, args = stepper.inst.step_call(stepper.args[1], ctypes.c_double(span))
        return Stepper(stepper.inst, step, args, stepper.function)

    def _index(self, t: float) -> int | None:
        """n if ``t`` is the base point t0 + n h, else None (a sub-step point of a retried step)."""
        h = self.step_size
        n = round((t - self._t0) / h)
        return n if abs(t - (self._t0 + n * h)) <= 1e-9 * max(1.0, abs(t)) else None

    def active_at(self, t: float) -> frozenset[str] | None:
        """The components that are at communication point ``t`` (None: every one)."""
        if not self.decimation:
            return None
        n = self._index(t)
        return self._fast_active if n is None else self._active[n % self.period]

    def _do_step_multirate(self, t: float, h: float, t_next: float) -> float | StepRefused:
        # At a base point t_n, the components whose factor divides n step (a slow one by its own span); at a
        # sub-step point of a retried step (RetryOnDiscard) only those of factor 1 do: the others are inside
        # a step of their own. Then the values at t_next move from the components that reached it.
        n = self._index(t)
        due = self._fast if n is None else self._due[n % self.period]
        self._t.value = t
        self._h.value = h
        watchdog = self.watchdog
        for inst, step, args, function in due:
            if watchdog is not None:
                watchdog.arm(inst, t, function)
            status = step(*args)
            if watchdog is not None:
                watchdog.disarm()
            if status & NOT_OK:
                return self._refused(inst, t, h, t_next, status, due)
        n_next = self._index(t_next)
        (self._fast_plan if n_next is None else self._arrive[n_next % self.period]).exchange(t_next)
        return h

    # ----------------------------------------------------------------------------------- refusals
    def _refused(self, inst: FmuInstance, t: float, h: float, t_next: float, status: int,
                 steppers: Sequence[Stepper]) -> StepRefused:  # fmt: skip
        inst.time = t
        if status != DISCARD:
            raise inst.fail(inst.fmi + "DoStep", status)
        if not inst.terminated():
            return StepRefused(inst, t, False, None)
        last = inst.last_successful_time()
        position = next(k for k, other in enumerate(steppers) if other.inst is inst)
        for other, step, args, function in steppers[position + 1 :]:  # the others finish this step (t, h are set)
            status = other.guard.call(other, function, step, *args)
            if status & NOT_OK:
                other.time = t
                if status == DISCARD and other.terminated():
                    return StepRefused(inst, t, True, last)
                raise other.fail(function, status)
        if last is None or abs(last - t_next) > 1e-9 * max(1.0, abs(t_next)):
            return StepRefused(inst, t, True, last)
        # The plan of the run itself, not a new one: its destination buffers hold every source's latest value,
        # which an input of a multirate component at t_next takes from a source that is not at t_next.
        active = self.active_at(t_next)
        (self.plan if active is None else self._plan_for(active)).without_inputs_of(inst.name).exchange(t_next)
        return StepRefused(inst, t, True, last, completed=True)


class GaussSeidel(FixedStep):
    """Exchange in direct-feedthrough dependency order; no delay through feedthrough blocks."""

    name = "gauss-seidel"

    def exchange_plan(self, wiring, instances, record, file) -> ExchangePlan:
        order = wiring.dependency_order(file)
        rank = {c: i for i, c in enumerate(order)}
        # Every input whose source comes earlier is set before the component's outputs are read: required
        # for the feedthrough ones, and for the rest it saves a second call (and a needless recomputation).
        early = {(link.dst, link.dst_var) for link in wiring.links if rank[link.src] < rank[link.dst]}
        return ExchangePlan(wiring, instances, order, early, record)


class Jacobi(FixedStep):
    """Read every output, then set every input: one step of delay per feedthrough block."""

    name = "jacobi"

    def exchange_plan(self, wiring, instances, record, file) -> ExchangePlan:
        return ExchangePlan(wiring, instances, wiring.components, set(), record)


ALGORITHMS: dict[str, type[FixedStep]] = {GaussSeidel.name: GaussSeidel, Jacobi.name: Jacobi}
"""The algorithms by name: the one list the system files, the command line and the execution use."""
DEFAULT_ALGORITHM = GaussSeidel.name
