"""The slave protocol: what an algorithm, ``RetryOnDiscard`` and the exchange plan may ask of an FMU instance.

In the spirit of libcosim's ``slave``: the stepping strategies (:mod:`orchestrator.algorithms`), the retry of a
discarded step (:mod:`orchestrator.retry`) and the exchange plan (:mod:`orchestrator.exchange`) see an
instance only through these methods, never through an FMI library. :class:`orchestrator.fmu.FmuInstance`
(FMI 2.0) and :class:`orchestrator.fmu.Fmi3Instance` implement it on ctypes; the pure-Python
:class:`orchestrator.fake_slave.FakeSlave` implements it for tests of the algorithms without an FMU.

The protocol keeps the master's fast path: the calls made at every communication point are *prepared* once
(``step_call``, ``get_call``, ``set_call`` give a function and its argument tuple; calling
``function(*arguments)`` returns an FMI status), so the hot loops make one call per FMU and buffer, with no
Python method frame in between. Everything else (state, status, messages) is a plain method.

Statuses are FMI's integers (:mod:`orchestrator.status`): OK 0, Warning 1, Discard 2, Error 3, Fatal 4.
"""

from __future__ import annotations

import ctypes
from pathlib import Path
from typing import Any, NamedTuple, Protocol, runtime_checkable


class TypedBuffer(NamedTuple):
    """Preallocated value references and values for repeated get/set of variables of one FMI type.

    ``names`` may be array elements (``y[2]``): an array is got and set whole, so its value reference is in
    ``vrs`` once and its elements are at ``positions[name]`` among the ``n`` values (``nvr`` references)."""

    kind: str  # the carrier type (orchestrator.types.carrier): Real, Integer, Float32, Int64 ...
    names: tuple[str, ...]
    vrs: ctypes.Array
    values: Any  # a ctypes array of the carrier's C type (a list of bytes for Binary)
    n: int
    nvr: int = 0
    positions: dict[str, int] | None = None


@runtime_checkable
class Slave(Protocol):
    """One co-simulation slave (an FMU instance, a component of the system)."""

    name: str  # the component
    fmi: str  # the prefix of its functions in messages: "fmi2", "fmi3"
    time: float | None  # the communication point it was last asked about (for messages)
    fatal: bool  # after Fatal nothing may be called any more (not even to free a state)
    guard: Any  # the call guard (orchestrator.guard): guard.call(slave, function_name, fn, *args)

    @property
    def file(self) -> Path | str: ...  # the FMU file, for messages

    # --- values: a buffer per carrier type, prepared get and set calls
    def kind_of(self, variable: str) -> str: ...  # its carrier type (orchestrator.types.carrier)

    def buffer(self, names: list[str], kind: str | None = None) -> TypedBuffer: ...

    def get_call(self, buffer: TypedBuffer) -> tuple[Any, tuple]: ...  # fn(*args) fills buffer.values -> status

    def set_call(self, buffer: TypedBuffer) -> tuple[Any, tuple]: ...  # fn(*args) sets buffer.values -> status

    def function_name(self, operation: str, kind: str) -> str: ...  # "fmi2GetReal", for messages

    def get_values(self, names: list[str]) -> list[Any]: ...

    def set_value(self, name: str, value: Any) -> None: ...

    # --- stepping
    def step_call(self, t: ctypes.c_double, h: ctypes.c_double) -> tuple[Any, tuple]: ...  # fn(*args) -> status

    def do_step(self, t: float, h: float) -> int: ...

    def terminated(self) -> bool: ...  # it asks to end the simulation

    def last_successful_time(self) -> float | None: ...

    # --- state, for a rollback
    def rollback_refusal(self) -> str | None: ...  # None if it can save and restore its state and vary its step

    def get_state(self) -> Any: ...

    def set_state(self, state: Any) -> None: ...

    def free_state(self, state: Any) -> None: ...

    # --- status and messages
    def fail(self, function: str, status: int, variable: str | None = None) -> Exception: ...

    def recent_messages(self, n: int = 3) -> str: ...


__all__ = ["Slave", "TypedBuffer"]
