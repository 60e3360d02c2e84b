"""Stepping algorithms: each owns a whole communication step (in the spirit of libcosim's ``algorithm``).

An algorithm talks to slaves (:mod:`orchestrator.slave`), never to an FMI library. The protocol
(:class:`Algorithm`) is the calls the execution makes: ``setup`` (compile the exchange plan once),
``initialize(t0)`` (the initial exchange inside initialization mode), ``start(t0)`` (the exchange at t0
after it), and ``do_step(t, h, t_next)``, which steps every slave from t by h, exchanges the values at
t_next and returns the step it took (or a :class:`StepRefused`); the execution advances its clock to it.
``factor(component)`` says how many base steps a component's own step spans (multirate).

Gauss-Seidel and Jacobi, single-rate or multirate (decimation factors), are registered in
:data:`ALGORITHMS` with the options each takes; a new algorithm is one module that calls
:func:`register`. Their semantics (feedthrough order, one step of delay per feedthrough block, held
inputs across a slower component's step, an FMU that asks to stop) are in docs/ARCHITECTURE.md,
"Algorithms".
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

from .exchange import ExchangePlan, RowFetch
from .slave import Slave
from .status import DISCARD, NOT_OK
from .wiring import Wiring


class StepRefused(NamedTuple):
    """A doStep that returned Discard: the FMU, the communication point, whether it asked to end the run,
    the last time it reached, and whether the values at the step's end were exchanged for a last row."""

    instance: Slave
    time: float
    terminated: bool
    last_successful_time: float | None
    completed: bool = False


class Algorithm(Protocol):
    name: str
    row: list[Any]  # the values of ``record`` after the last exchange (filled when asked)

    def setup(self, wiring: Wiring, instances: Mapping[str, Slave], record: Sequence[tuple[str, str]],
              file: str | None = None) -> None: ...  # fmt: skip

    def row_fetch(self, columns: Sequence[tuple[str, str]]) -> RowFetch: ...

    def initialize(self, t0: float) -> None: ...

    def start(self, t0: float) -> None: ...

    def do_step(self, t: float, h: float, t_next: float) -> float | StepRefused: ...

    def factor(self, component: str) -> int: ...


class Stepper(NamedTuple):
    """One FMU's doStep as the stepping loop calls it: ``step(*args)``; ``function`` names it for the watchdog
    and errors (fmi2DoStep or fmi3DoStep), made once, not at every step."""

    inst: Slave
    step: Any  # bare fmi2DoStep (or the FMI 3.0 instance's wrapper with the same signature)
    args: tuple  # ctypes objects (Slave.step_call): the handle, the algorithm's t and h, fmi2True
    function: str


class FixedStep:
    """Every FMU steps from t to t + h in the system's component order, then values are exchanged at
    t + h in the order the subclass chooses.

    ``decimation`` (component -> k >= 1) makes it multirate: a component with k > 1 steps only at the base
    points t_n with n a multiple of k, by k h (``step_size`` is the base step h). See the module docstring.
    """

    name = ""

    def __init__(self, decimation: Mapping[str, int] | None = None, step_size: float | None = None,
                 watchdog=None) -> None:  # fmt: skip
        self.decimation = {c: int(k) for c, k in (decimation or {}).items() if k != 1}
        if any(k < 1 for k in self.decimation.values()):
            raise ValueError(f"decimation factors must be whole numbers >= 1: {self.decimation}")
        if self.decimation and not step_size:
            raise ValueError("a multirate algorithm needs the base step")
        self.step_size = step_size
        self.plan: ExchangePlan | None = None
        self._row: RowFetch | None = None
        self.watchdog = watchdog  # a guard.Watchdog that watches each FMI call, or None
        self._t0 = 0.0
        # The communication point and step as every stepper's arguments hold them: do_step sets their values
        # once for all FMUs (the bare doStep takes ctypes objects, not floats).
        self._t, self._h = ctypes.c_double(), ctypes.c_double()

    def exchange_plan(self, wiring: Wiring, instances: Mapping[str, Slave], record, file) -> ExchangePlan:
        raise NotImplementedError

    def factor(self, component: str) -> int:
        """The component's step in base steps (1 but for a slower component of a multirate system)."""
        return self.decimation.get(component, 1)

    def setup(self, wiring: Wiring, instances: Mapping[str, Slave], record: Sequence[tuple[str, str]],
              file: str | None = None) -> None:  # fmt: skip
        self.plan = self.exchange_plan(wiring, instances, record, file)
        self._row = self.plan.row_fetch(record)
        self._steppers = [Stepper(instances[c], *instances[c].step_call(self._t, self._h), instances[c].fmi + "DoStep")
                          for c in wiring.components]  # fmt: skip
        if self.decimation:
            self._setup_multirate(wiring)

    @property
    def row(self) -> Any:
        """The values of ``record`` (given to :meth:`setup`) after the last exchange."""
        return self._row.fill() if self._row is not None else []

    def row_fetch(self, columns: Sequence[tuple[str, str]]) -> RowFetch:
        """A row of some of the recorded variables (an observer's), filled from the exchange's buffers."""
        return self.plan.row_fetch(columns)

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

    def _slow(self, stepper: Stepper, span: float) -> Stepper:
        """A stepper that always takes its own step ``span`` (a c_double of its own in its arguments)."""
        step, args = stepper.inst.step_call(self._t, ctypes.c_double(span))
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
    def _refused(self, inst: Slave, t: float, h: float, t_next: float, status: int,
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
        return ExchangePlan(wiring, instances, order, early, record, self.watchdog)


class Jacobi(FixedStep):
    """Read every output, then set every input: one step of delay per feedthrough block."""

    name = "jacobi"

    def exchange_plan(self, wiring, instances, record, file) -> ExchangePlan:
        return ExchangePlan(wiring, instances, wiring.components, set(), record, self.watchdog)


@dataclass(frozen=True)
class AlgorithmEntry:
    """An algorithm as the registry knows it: its name, what makes it, and the options it takes."""

    name: str
    make: Callable[..., Algorithm]
    options: tuple[str, ...]  # keyword options ``make`` takes (``decimation``, ``step_size``, ``watchdog``)
    summary: str


ALGORITHMS: dict[str, AlgorithmEntry] = {}
"""The algorithms by name: the one list the system files, the command line and the execution use."""
COMMON_OPTIONS = ("decimation", "step_size", "watchdog")
"""What the execution offers every algorithm: each component's decimation factor, the base step, the
watchdog of ``--step-timeout`` (None without one)."""


def register(name: str, make: Callable[..., Algorithm], options: Sequence[str] = COMMON_OPTIONS,
             summary: str = "") -> AlgorithmEntry:  # fmt: skip
    """Add an algorithm to :data:`ALGORITHMS`; ``options`` are the keywords ``make`` takes."""
    if name in ALGORITHMS:
        raise ValueError(f"algorithm {name!r} is registered already")
    entry = AlgorithmEntry(name, make, tuple(options), summary)
    ALGORITHMS[name] = entry
    return entry


def make_algorithm(name: str, **options: Any) -> Algorithm:
    """A new algorithm ``name`` with the options it declares (the others are refused: an option it ignores
    would change nothing, silently)."""
    entry = ALGORITHMS[name]
    given = {k: v for k, v in options.items() if v is not None and v != {}}
    unknown = sorted(set(given) - set(entry.options))
    if unknown:
        raise ValueError(f"algorithm {name!r} takes no option {', '.join(unknown)} "
                         f"(it takes {', '.join(entry.options)})")  # fmt: skip
    return entry.make(**{k: v for k, v in options.items() if k in entry.options})


register(GaussSeidel.name, GaussSeidel, summary="feedthrough order: no delay through feedthrough blocks")
register(Jacobi.name, Jacobi, summary="every output read first: one step of delay per feedthrough block")
DEFAULT_ALGORITHM = GaussSeidel.name
