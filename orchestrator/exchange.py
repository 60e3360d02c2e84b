"""How values cross the connections at a communication point: an exchange plan compiled once per run.

An :class:`ExchangePlan` visits the components in a given order. For each it first sets the inputs marked
*early* (those whose source was read before, in this same exchange), then reads the outputs that feed
links or are recorded, copies them into the destination buffers, and, once every component was read, sets
the remaining (*late*) inputs. The algorithms (:mod:`orchestrator.algorithms`) choose the order and which
inputs are early: that is all that distinguishes Gauss-Seidel from Jacobi.

Every link is exchanged whatever its type: Real, Integer (and Enumeration), Boolean and String values travel
through preallocated buffers of their FMI type, one get and one set call per component and type. Real
values are checked to be finite; :attr:`ExchangePlan.row` holds the recorded values after each exchange
as Python floats, ints, bools and strs.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

from .errors import CosimError, DivergenceError
from .fmu import KIND, NOT_OK, FmuInstance, TypedBuffer, from_c
from .wiring import Wiring

KINDS = ("Real", "Integer", "Boolean", "String")


def _runs(pairs: list[tuple[int, int]]) -> list[tuple[int, int, int]]:
    """Group (source position, destination position) pairs into runs (src start, dst start, length) where
    both advance by one: a run is copied with one slice assignment instead of one item at a time."""
    runs: list[list[int]] = []
    for src, dst in sorted(pairs, key=lambda p: p[1]):
        if runs and src == runs[-1][0] + runs[-1][2] and dst == runs[-1][1] + runs[-1][2]:
            runs[-1][2] += 1
        else:
            runs.append([src, dst, 1])
    return [tuple(r) for r in runs]


class Copy(NamedTuple):
    """Slices of a fetched value list copied into one destination buffer's values."""

    values: Any  # the destination ctypes array
    runs: list[tuple[int, int, int]]  # (source start, destination start, length)


class Fetch(NamedTuple):
    """One get call: the outputs of one type of one component, where they go, and which are recorded.
    The buffer's fields are spread out so that the hot loop unpacks them without attribute lookups."""

    get: Any  # raw fmi2Get<kind>
    vrs: Any
    n: int
    values: Any
    copies: list[Copy]
    row_runs: list[tuple[int, int, int]]
    convert: bool  # Boolean and String values are converted to bool and str for the row
    finite: bool  # Real values: check that none is NaN or infinite
    buffer: TypedBuffer


class Put(NamedTuple):
    """One set call: inputs of one type of one component, from a buffer that fetches fill."""

    inst: FmuInstance
    set: Any  # raw fmi2Set<kind>
    vrs: Any
    n: int
    values: Any
    buffer: TypedBuffer


def _put(inst: FmuInstance, buffer: TypedBuffer) -> Put:
    return Put(inst, inst.setter(buffer.kind), buffer.vrs, buffer.n, buffer.values, buffer)


class Visit(NamedTuple):
    """What the exchange does at one component, in order: early puts, then fetches."""

    inst: FmuInstance
    handle: Any
    early: list[Put]
    fetches: list[Fetch]


class ExchangePlan:
    """Buffers and routes of one exchange order for one wired system.

    Parameters
    ----------
    wiring : Wiring
    instances : mapping component -> FmuInstance
    order : components in the order their outputs are read
    early : (component, input) pairs set right before that component's outputs are read; every other
        connected input is set after every output was read
    record : (component, variable) pairs whose values :attr:`row` carries after an exchange
    row : the list to fill (another plan's, to continue its record); a new one by default
    """

    def __init__(
        self,
        wiring: Wiring,
        instances: Mapping[str, FmuInstance],
        order: Sequence[str],
        early: set[tuple[str, str]],
        record: Sequence[tuple[str, str]],
        row: list | None = None,
    ) -> None:
        self.order = list(order)
        self.instances = instances
        self.watchdog = None  # a faults.Watchdog that watches each get and set call, if the run has a time limit
        self.record = list(record)
        self.row: list[Any] = row if row is not None else [None] * len(self.record)

        kinds: dict[tuple[str, str], str] = {}

        def kind_of(component: str, variable: str) -> str:
            key = (component, variable)
            kind = kinds.get(key)
            if kind is None:
                kind = kinds[key] = KIND[instances[component].variables[variable].type]
            return kind

        # What each component's fetches read, per type, in first-use order (dicts: O(1) position lookups).
        fetch: dict[tuple[str, str], dict[str, int]] = {}
        for link in wiring.links:
            fetch.setdefault((link.src, kind_of(link.src, link.src_var)), {}).setdefault(link.src_var, 0)
        for comp, var in self.record:
            fetch.setdefault((comp, kind_of(comp, var)), {}).setdefault(var, 0)
        for names in fetch.values():
            for k, name in enumerate(names):
                names[name] = k
        # Destination buffers: per (component, type, early?) the inputs they set, positions by name.
        puts: dict[tuple[str, str, bool], dict[str, int]] = {}
        for link in wiring.links:
            key = (link.dst, kind_of(link.dst, link.dst_var), (link.dst, link.dst_var) in early)
            names = puts.setdefault(key, {})
            names[link.dst_var] = len(names)
        buffers = {key: instances[key[0]].buffer(list(names), key[1]) for key, names in puts.items()}
        row_index = {cv: k for k, cv in enumerate(self.record)}
        recorded: dict[tuple[str, str], list[str]] = {}
        for comp, var in self.record:
            recorded.setdefault((comp, kind_of(comp, var)), []).append(var)

        self._visits: list[Visit] = []
        for comp in self.order:
            inst = instances[comp]
            early_puts = [_put(inst, buffers[comp, kind, True]) for kind in KINDS if (comp, kind, True) in buffers]
            fetches = []
            for kind in KINDS:
                names = fetch.get((comp, kind))
                if not names:
                    continue
                pairs: dict[int, tuple[Any, list[tuple[int, int]]]] = {}
                for link in wiring.links:
                    if link.src != comp or kind_of(comp, link.src_var) != kind:
                        continue
                    key = (link.dst, kind, (link.dst, link.dst_var) in early)
                    buf = buffers[key]
                    entry = pairs.setdefault(id(buf), (buf.values, []))
                    entry[1].append((names[link.src_var], puts[key][link.dst_var]))
                copies = [Copy(values, _runs(p)) for values, p in pairs.values()]
                row_runs = _runs([(names[v], row_index[comp, v]) for v in recorded.get((comp, kind), ())])
                buf = inst.buffer(list(names), kind)
                fetches.append(Fetch(inst.getter(kind), buf.vrs, buf.n, buf.values, copies, row_runs,
                                     kind in ("Boolean", "String"), kind == "Real", buf))  # fmt: skip
            self._visits.append(Visit(inst, inst.handle, early_puts, fetches))
        self._late = [_put(instances[c], buffers[c, kind, False])
                      for c in self.order for kind in KINDS if (c, kind, False) in buffers]  # fmt: skip

    def exchange(self, time: float) -> None:
        """Move every connected value at communication point ``time`` and fill :attr:`row`."""
        row = self.row
        arm = self.watchdog.arm if self.watchdog is not None else None
        try:
            # The FMI calls go to the raw ctypes functions: this loop runs at every communication point, and
            # a Python method frame per call would be a measurable part of it.
            for inst, handle, early, fetches in self._visits:
                for _, set_values, vrs, n, array, buf in early:
                    if arm is not None:
                        arm(inst, time, f"fmi2Set{buf.kind}")
                    status = set_values(handle, vrs, n, array)
                    if status & NOT_OK:
                        raise inst.fail(f"fmi2Set{buf.kind}", status)
                for get, vrs, n, array, copies, row_runs, convert, finite, buf in fetches:
                    if arm is not None:
                        arm(inst, time, f"fmi2Get{buf.kind}")
                    status = get(handle, vrs, n, array)
                    if status & NOT_OK:
                        raise inst.fail(f"fmi2Get{buf.kind}", status)
                    values = array[:]
                    if finite:
                        total = sum(values)
                        if total - total != 0.0:  # NaN or infinite somewhere (inf - inf is NaN)
                            self._diverged(inst, buf.names, values, time)
                    for target, runs in copies:
                        for src, dst, k in runs:
                            target[dst : dst + k] = values[src : src + k]
                    if row_runs:
                        if convert:
                            values = [from_c(buf.kind, v) for v in values]
                        for src, dst, k in row_runs:
                            row[dst : dst + k] = values[src : src + k]
            for inst, set_values, vrs, n, array, buf in self._late:
                if arm is not None:
                    arm(inst, time, f"fmi2Set{buf.kind}")
                status = set_values(inst.handle, vrs, n, array)
                if status & NOT_OK:
                    raise inst.fail(f"fmi2Set{buf.kind}", status)
        except CosimError as exc:
            exc.time = time  # every call of an exchange happens at this communication point
            exc.args = (exc.describe(),)
            raise
        finally:
            if arm is not None:
                self.watchdog.disarm()

    @staticmethod
    def _diverged(inst: FmuInstance, names: Sequence[str], values: Sequence[float], time: float) -> None:
        for name, value in zip(names, values, strict=True):
            if not math.isfinite(value):
                raise DivergenceError(
                    f"output is {value!r}: the run diverged",
                    file=inst.archive.path,
                    component=inst.name,
                    variable=name,
                    time=time,
                )


def record_kinds(instances: Mapping[str, FmuInstance], record: Sequence[tuple[str, str]]) -> list[str]:
    """The FMI type (Real, Integer, Enumeration, Boolean, String) of each recorded column."""
    return [instances[c].variables[v].type for c, v in record]


__all__ = ["ExchangePlan", "Wiring", "record_kinds"]
