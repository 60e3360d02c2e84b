"""A pure-Python slave (:mod:`orchestrator.slave`) for testing algorithms without an FMU (libcosim's
``mock_slave``): variables in a dict, a step function of your own, state save and restore, Discard and
asking to stop on demand.

    gain = FakeSlave("gain", {"u": ("Real", "input", 0.0), "y": ("Real", "output", 0.0)},
                     compute=lambda s, t, h: s.values.update(y=-0.5 * s.values["u"]), feedthrough={"y": {"u"}})

``compute(slave, t, h)`` is called by each step with the inputs already set; ``outputs(slave)`` (optional)
after every set, for an output that follows its inputs at once (direct feedthrough). :func:`wiring`
builds the :class:`~orchestrator.wiring.Wiring` of fake slaves and connections.
"""

from __future__ import annotations

import copy
import ctypes
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from . import types
from .errors import FmuCallError
from .guard import NO_GUARD
from .slave import TypedBuffer
from .ssp import Connection
from .status import DISCARD, FATAL, OK, STATUS
from .wiring import Link, Wiring


class FakeSlave:
    """One slave of plain Python values; see the module docstring. ``discard_when(t, h)`` true: the step
    returns Discard (``terminate`` true as well: the slave asks to end the run, having reached
    ``stop_at(t, h)``, default t + h)."""

    fmi = "fake"

    def __init__(
        self,
        name: str,
        variables: Mapping[str, tuple[str, str, Any]],
        compute: Callable[[FakeSlave, float, float], None] | None = None,
        outputs: Callable[[FakeSlave], None] | None = None,
        feedthrough: Mapping[str, set[str]] | None = None,
        discard_when: Callable[[float, float], bool] | None = None,
        terminate: bool = False,
        stop_at: Callable[[float, float], float] | None = None,
        can_roll_back: bool = True,
    ) -> None:
        self.name = name
        self.kinds = {v: kind for v, (kind, _, _) in variables.items()}
        self.causality = {v: causality for v, (_, causality, _) in variables.items()}
        self.values: dict[str, Any] = {v: start for v, (_, _, start) in variables.items()}
        self.compute, self.outputs = compute, outputs
        self.feedthrough = {k: set(v) for k, v in (feedthrough or {}).items()}
        self.discard_when, self.terminate, self.stop_at = discard_when, terminate, stop_at
        self.can_roll_back = can_roll_back
        self.time: float | None = None
        self.fatal = False
        self.guard = NO_GUARD
        self.file = f"<fake {name}>"
        self.steps: list[tuple[float, float]] = []  # every step taken, (t, h), replays and sub-steps included
        self.calls: list[str] = []  # every get and set, in order: "get y", "set u"
        self._asked_to_stop = False
        self._last: float | None = None

    # --- values
    def kind_of(self, variable: str) -> str:
        return types.carrier(self.kinds[variable], False)

    def buffer(self, names: Sequence[str], kind: str | None = None) -> TypedBuffer:
        kind = kind or self.kind_of(names[0])
        n = len(names)
        ctype = types.TYPES[kind].ctype2 or ctypes.c_double
        return TypedBuffer(kind, tuple(names), (ctypes.c_uint * n)(*range(n)), (ctype * n)(), n, n,
                           {name: k for k, name in enumerate(names)})  # fmt: skip

    def get_call(self, buffer: TypedBuffer) -> tuple[Any, tuple]:
        t = types.TYPES[buffer.kind]

        def get(values) -> int:
            for k, name in enumerate(buffer.names):
                self.calls.append(f"get {name}")
                values[k] = t.to_c(self.values[name])
            return OK

        return get, (buffer.values,)

    def set_call(self, buffer: TypedBuffer) -> tuple[Any, tuple]:
        t = types.TYPES[buffer.kind]

        def put(values) -> int:
            for k, name in enumerate(buffer.names):
                self.calls.append(f"set {name}")
                self.values[name] = t.from_c(values[k])
            if self.outputs is not None:
                self.outputs(self)
            return OK

        return put, (buffer.values,)

    def function_name(self, operation: str, kind: str) -> str:
        return f"fake{operation}{kind}"

    def get_values(self, names: Sequence[str]) -> list[Any]:
        return [self.values[n] for n in names]

    def set_value(self, name: str, value: Any) -> None:
        self.values[name] = value
        if self.outputs is not None:
            self.outputs(self)

    # --- stepping
    def step_call(self, t: ctypes.c_double, h: ctypes.c_double) -> tuple[Any, tuple]:
        def step(t_c, h_c) -> int:
            return self.do_step(t_c.value, h_c.value)

        return step, (t, h)

    def do_step(self, t: float, h: float) -> int:
        self.time = t
        self.steps.append((t, h))
        if self.discard_when is not None and self.discard_when(t, h):
            self._asked_to_stop = self.terminate
            self._last = self.stop_at(t, h) if (self.terminate and self.stop_at) else t + h if self.terminate else t
            return DISCARD
        if self.compute is not None:
            self.compute(self, t, h)
        self._last = t + h
        return OK

    def terminated(self) -> bool:
        return self._asked_to_stop

    def last_successful_time(self) -> float | None:
        return self._last

    # --- state
    def rollback_refusal(self) -> str | None:
        return None if self.can_roll_back else f"{self.name} cannot get and set its state"

    def get_state(self) -> Any:
        return copy.deepcopy((self.values, self._asked_to_stop, self._last))

    def set_state(self, state: Any) -> None:
        values, self._asked_to_stop, self._last = copy.deepcopy(state)
        self.values.clear()
        self.values.update(values)

    def free_state(self, state: Any) -> None:
        pass

    # --- status and messages
    def fail(self, function: str, status: int, variable: str | None = None) -> FmuCallError:
        if status == FATAL:
            self.fatal = True
        what = STATUS[status] if 0 <= status < len(STATUS) else str(status)
        return FmuCallError(f"{function} returned {what}", status=status, function=function, file=self.file,
                            component=self.name, variable=variable, time=self.time)  # fmt: skip

    def recent_messages(self, n: int = 3) -> str:
        return ""


def wiring(slaves: Sequence[FakeSlave], connections: Sequence[tuple[str, str, str, str]]) -> Wiring:
    """The wiring of fake slaves (components in the given order) and ``(src, output, dst, input)`` connections."""
    by_name = {s.name: s for s in slaves}
    links = []
    for src, out, dst, inp in connections:
        kind = by_name[src].kinds[out]
        links.append(Link(src, out, dst, inp, kind, Connection(src, out, dst, inp, None)))
    feedthrough = {s.name: set().union(*s.feedthrough.values()) if s.feedthrough else set() for s in slaves}
    return Wiring([s.name for s in slaves], links, {s.name: {} for s in slaves}, feedthrough)


__all__ = ["FakeSlave", "wiring"]
