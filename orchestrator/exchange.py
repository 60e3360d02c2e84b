"""How values cross the connections at a communication point: an exchange plan compiled once per run.

An :class:`ExchangePlan` visits the components in a given order. For each it first sets the inputs marked
*early* (those whose source was read before, in this same exchange), then reads the outputs that feed
links or are recorded, copies them into the destination buffers, and, once every component was read, sets
the remaining (*late*) inputs. The algorithms (:mod:`orchestrator.algorithms`) choose the order and which
inputs are early: that is all that distinguishes Gauss-Seidel from Jacobi.

For a multirate system, :meth:`ExchangePlan.restricted` gives the same plan at a point where only some
components have reached it: their outputs are read (and copied into every destination buffer, so a
component that steps later finds its inputs' latest values there), only their inputs are set, and the
recorded values of the others stay as they were at their last point.

Every link is exchanged whatever its type: Real, Integer (and Enumeration), Boolean and String values travel
through preallocated buffers of their FMI type, one get and one set call per component and type. Real
values are checked to be finite. A recorded variable is read in the same get call as its component's
linked outputs, into the same buffer; the plan builds no row. An observer's row is a :class:`RowFetch`
(:meth:`ExchangePlan.row_fetch`), compiled once per set of recorded variables and filled when the row is
sampled, from the buffers (which hold each value at the last exchange that read it): an ``array('d')``
when every column is Real, else a list of Python floats, ints, bools and strs.

Real values never become Python objects on their way (this runs at every communication point; with C
FMUs the master's own work is most of a step): they are copied between the buffers' memory with
``memoryview`` slice assignments (a memcpy), and where a source's outputs map in order onto consecutive
inputs of one destination buffer, the get call reads them straight into that buffer (no copy at all).
"""

from __future__ import annotations

import copy
import ctypes
import math
from array import array
from collections.abc import Collection, Mapping, Sequence
from typing import Any, NamedTuple

from . import types
from .errors import CosimError, DivergenceError
from .slave import Slave, TypedBuffer
from .status import NOT_OK
from .wiring import Link, Wiring

KINDS = types.ORDER  # the carrier types, in the order an exchange visits a component's buffers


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


def _doubles(values: ctypes.Array) -> memoryview:
    """A ctypes double array as a memoryview of format 'd' (ctypes exports '<d', which a slice assignment
    from another view does not take as the same format)."""
    return memoryview(values).cast("B").cast("d")


def _onto(runs: list[tuple[TypedBuffer, list[tuple[int, int, int]]]], n: int) -> int | None:
    """Where in its one destination buffer a fetch of ``n`` values lands, if all of them go there in order
    to consecutive inputs (one run from source position 0 of length n); else None."""
    if len(runs) == 1 and len(runs[0][1]) == 1:
        src, dst, k = runs[0][1][0]
        if src == 0 and k == n:
            return dst
    return None


class Copy(NamedTuple):
    """Slices of a fetched value list copied into one destination buffer's values."""

    values: Any  # the destination: a 'd' memoryview of its ctypes array (Real), else the ctypes array
    runs: list[tuple[int, int, int]]  # (source start, destination start, length)


class Narrowed:
    """The destination of narrowing links (docs/TYPES.md): a slice assigned to it is checked value by value to
    fit the input's type (never wrapped, never rounded) before it reaches the buffer. A plan without such
    links has none, and pays nothing for them."""

    def __init__(self, values: Any, file, links: dict[int, tuple[types.FmiType, Link]]) -> None:
        self.values, self.file, self.links = values, file, links

    def __setitem__(self, where: slice, values: Sequence[Any]) -> None:
        for position, value in zip(range(where.start, where.stop), values, strict=True):
            kind, link = self.links[position]
            try:
                self.values[position] = types.narrowed(kind, value)
            except ValueError as exc:
                raise CosimError(  # the exchange adds the time
                    f"connection {link.connection} narrows {link.type} to {kind.name}, and the value does not fit: "
                    f"{exc}",
                    file=self.file,
                    component=link.dst,
                    variable=link.dst_var,
                ) from None


class Fetch(NamedTuple):
    """One get call: the outputs of one type of one component, where they go, and which are recorded.
    The buffer's fields are spread out so that the hot loop unpacks them without attribute lookups."""

    get: Any  # bare fmi2Get<kind> or fmi3Get<type>
    args: tuple  # its arguments (Slave.get_call): one call, whatever the FMI version
    view: memoryview | None  # Real: the values as a 'd' memoryview; other types: None (copied as Python values)
    copies: list[Copy]
    keep: tuple[list[Any], Any] | None  # String, Binary: (text kept for rows, to_row) (their memory is the FMU's)
    buffer: TypedBuffer
    function: str  # fmi2GetReal ..., for the watchdog and errors


class RowRead(NamedTuple):
    """Slices of one fetch buffer copied into a row."""

    source: Any  # Real: the fetch's 'd' memoryview; String, Binary: the text kept; others: the ctypes array
    runs: list[tuple[int, int, int]]  # (buffer position, row position, length)
    python: bool  # the source's values become Python objects first (a ctypes array)
    convert: Any  # Boolean, String and Binary values become bool, str and hex text for the row; else None


class RowFetch:
    """The row of some of the variables an exchange plan reads (an observer's columns), compiled once per
    set of columns: :meth:`fill` copies their values from the plan's buffers, as the last exchange that read
    each left them (a multirate component's at its last point). The row is an ``array('d')`` when every
    column is Real (each run one memcpy), else a list."""

    def __init__(self, columns: list[str], real: bool, reads: list[RowRead]) -> None:
        self.columns = columns
        n = len(columns)
        self.row: array | list[Any] = array("d", bytes(8 * n)) if real else [None] * n
        self._target = _doubles(self.row) if real else self.row
        self._reads = reads

    def fill(self) -> array | list[Any]:
        """The row, with the values of the last exchange (the same object every time: copy what you keep)."""
        row = self._target
        for source, runs, python, convert in self._reads:
            if python:
                source = source[:] if convert is None else [convert(v) for v in source[:]]
            for src, dst, k in runs:
                row[dst : dst + k] = source[src : src + k]
        return self.row


class Put(NamedTuple):
    """One set call: inputs of one type of one component, from a buffer that fetches fill."""

    inst: Slave
    set: Any  # bare fmi2Set<kind> or fmi3Set<type>
    args: tuple  # its arguments (Slave.set_call)
    function: str


def _put(inst: Slave, buffer: TypedBuffer) -> Put:
    return Put(inst, *inst.set_call(buffer), inst.function_name("Set", buffer.kind))


class Visit(NamedTuple):
    """What the exchange does at one component, in order: early puts, then fetches."""

    inst: Slave
    early: list[Put]
    fetches: list[Fetch]


class ExchangePlan:
    """Buffers and routes of one exchange order for one wired system.

    Parameters
    ----------
    wiring : Wiring
    instances : mapping component -> Slave
    order : components in the order their outputs are read
    early : (component, input) pairs set right before that component's outputs are read; every other
        connected input is set after every output was read
    record : (component, variable) pairs read at every exchange besides the links' sources: every variable
        any observer records (a :meth:`row_fetch` of them gives a row)
    watchdog : a :class:`~orchestrator.guard.Watchdog` armed around each call, or None
    """

    def __init__(
        self,
        wiring: Wiring,
        instances: Mapping[str, Slave],
        order: Sequence[str],
        early: set[tuple[str, str]],
        record: Sequence[tuple[str, str]],
        watchdog=None,
    ) -> None:
        self.order = list(order)
        self.instances = instances
        self.watchdog = watchdog  # a guard.Watchdog that watches each get and set call, if the run has a time limit
        self.record = list(record)
        kinds: dict[tuple[str, str], str] = {}

        def kind_of(component: str, variable: str) -> str:
            key = (component, variable)
            kind = kinds.get(key)
            if kind is None:
                kind = kinds[key] = instances[component].kind_of(variable)
            return kind

        # What each component's fetches read, per carrier type, in first-use order.
        fetch: dict[tuple[str, str], dict[str, int]] = {}
        for link in wiring.links:
            fetch.setdefault((link.src, kind_of(link.src, link.src_var)), {}).setdefault(link.src_var, 0)
        for comp, var in self.record:
            fetch.setdefault((comp, kind_of(comp, var)), {}).setdefault(var, 0)
        self._kind_of = kind_of
        fetch_buffers = {key: instances[key[0]].buffer(list(names), key[1]) for key, names in fetch.items()}
        for key, names in fetch.items():
            names.update(fetch_buffers[key].positions)  # an array element sits at its array's offset + index
        # Destination buffers: per (component, type, early?) the inputs they set, positions by name.
        puts: dict[tuple[str, str, bool], dict[str, int]] = {}
        for link in wiring.links:
            key = (link.dst, kind_of(link.dst, link.dst_var), (link.dst, link.dst_var) in early)
            puts.setdefault(key, {}).setdefault(link.dst_var, 0)
        buffers = {key: instances[key[0]].buffer(list(names), key[1]) for key, names in puts.items()}
        for key, names in puts.items():
            names.update(buffers[key].positions)
        # Per (component, type): the fetched variables' positions, the values they are read into, and how a
        # value becomes a row's (for RowFetch).
        self._read: dict[tuple[str, str], tuple[dict[str, int], Any, Any]] = {}

        self._visits: list[Visit] = []
        for comp in self.order:
            inst = instances[comp]
            early_puts = [_put(inst, buffers[comp, kind, True]) for kind in KINDS if (comp, kind, True) in buffers]
            fetches = []
            for kind in KINDS:
                names = fetch.get((comp, kind))
                if not names:
                    continue
                pairs: dict[int, tuple[TypedBuffer, list[tuple[int, int]]]] = {}
                checked: dict[int, tuple[TypedBuffer, list]] = {}
                for link in wiring.links:
                    if link.src != comp or kind_of(comp, link.src_var) != kind:
                        continue
                    key = (link.dst, kind_of(link.dst, link.dst_var), (link.dst, link.dst_var) in early)
                    buf = buffers[key]
                    position = (names[link.src_var], puts[key][link.dst_var])
                    if link.narrowing:
                        entry = checked.setdefault(id(buf), (buf, []))
                        entry[1].append((*position, types.TYPES[link.dst_type], link))
                    else:
                        pairs.setdefault(id(buf), (buf, []))[1].append(position)
                buf = fetch_buffers[comp, kind]
                runs = [(dst, _runs(p)) for dst, p in pairs.values()]
                if kind == "Real":
                    whole = buf.n == len(names) and runs and runs[0][0].kind == "Real"  # no arrays, Real into Real
                    start = _onto(runs, len(names)) if whole else None
                    if start is not None:  # the get reads straight into the destination buffer
                        offset = start * ctypes.sizeof(ctypes.c_double)
                        buf = buf._replace(values=(ctypes.c_double * buf.n).from_buffer(runs[0][0].values, offset))
                        runs = []
                    # A Real destination takes a memcpy; a widened one (none: Real is the widest float) or another
                    # type's buffer takes the values one by one through ctypes, which converts them exactly.
                    copies = [Copy(_doubles(dst.values) if dst.kind == "Real" else dst.values, r) for dst, r in runs]
                    view = _doubles(buf.values)
                else:
                    copies = [Copy(dst.values, r) for dst, r in runs]
                    view = None
                for dst, items in checked.values():  # each narrowing link a run of one, into a checking target
                    links = {d: (k, link) for _, d, k, link in items}
                    target = Narrowed(dst.values, instances[items[0][3].dst].file, links)
                    copies.append(Copy(target, [(src, d, 1) for src, d, _, _ in items]))
                convert = types.TYPES[kind].to_row if kind in ("Boolean", "String", "Binary") else None
                keep = None
                if kind in ("String", "Binary") and any(c == comp and kind_of(c, v) == kind for c, v in self.record):
                    # FMI: a string (binary) an FMU returns is valid until the next call into it; a row filled
                    # later reads the text taken here.
                    keep, convert = ([None] * buf.n, convert), None
                self._read[comp, kind] = (names, view if view is not None else keep[0] if keep else buf.values, convert)
                fetches.append(Fetch(*inst.get_call(buf), view, copies, keep, buf, inst.function_name("Get", kind)))
            self._visits.append(Visit(inst, early_puts, fetches))
        self._late = [_put(instances[c], buffers[c, kind, False])
                      for c in self.order for kind in KINDS if (c, kind, False) in buffers]  # fmt: skip

    def row_fetch(self, columns: Sequence[tuple[str, str]]) -> RowFetch:
        """A row of ``columns`` ((component, variable) pairs, each read by this plan: a link's source or one
        of ``record``), compiled once and filled from this plan's buffers (and those of its
        :meth:`restricted` and :meth:`without_inputs_of` variants, which share them)."""
        per: dict[tuple[str, str], list[tuple[int, int]]] = {}
        kinds = []
        for k, (comp, var) in enumerate(columns):
            kind = self._kind_of(comp, var)
            kinds.append(kind)
            read = self._read.get((comp, kind))
            if read is None or var not in read[0]:
                raise ValueError(f"{comp}.{var} is not read by this exchange plan: name it in its record")
            per.setdefault((comp, kind), []).append((read[0][var], k))
        reads = []
        for key, pairs in per.items():
            _, source, convert = self._read[key]
            reads.append(RowRead(source, _runs(pairs), not isinstance(source, (memoryview, list)), convert))
        return RowFetch([f"{c}.{v}" for c, v in columns], all(k == "Real" for k in kinds), reads)

    def restricted(self, active: Collection[str]) -> ExchangePlan:
        """This plan at a point that only the ``active`` components have reached (the others are inside a
        longer step of their own): the same buffers and row, with the fetches of the active components and
        the puts into them only."""
        plan = copy.copy(self)
        plan._visits = [v for v in self._visits if v.inst.name in active]
        plan._late = [p for p in self._late if p.inst.name in active]
        return plan

    def without_inputs_of(self, component: str) -> ExchangePlan:
        """This plan setting nothing in ``component`` (an FMU that ended the run: FMI 2.0 allows only reads
        in that state): the same buffers and row, its outputs still read, no put into it."""
        plan = copy.copy(self)
        plan._visits = [v._replace(early=[]) if v.inst.name == component else v for v in self._visits]
        plan._late = [p for p in self._late if p.inst.name != component]
        return plan

    def exchange(self, time: float) -> None:
        """Move every connected value at communication point ``time`` (and read every recorded one)."""
        arm = self.watchdog.arm if self.watchdog is not None else None
        try:
            # The FMI calls go to the bare ctypes functions with prebuilt arguments: this loop runs at every
            # communication point, and a Python method frame or an argument conversion per call would be a
            # measurable part of it.
            for inst, early, fetches in self._visits:
                for _, set_values, args, function in early:
                    if arm is not None:
                        arm(inst, time, function)
                    status = set_values(*args)
                    if status & NOT_OK:
                        raise inst.fail(function, status)
                for get, args, values, copies, keep, buf, function in fetches:
                    if arm is not None:
                        arm(inst, time, function)
                    status = get(*args)
                    if status & NOT_OK:
                        raise inst.fail(function, status)
                    if values is not None:  # Real: slices of memoryviews, no Python float made but by sum
                        total = sum(values)
                        if total - total != 0.0:  # NaN or infinite somewhere (inf - inf is NaN)
                            self._diverged(inst, buf.names, values, time)
                    else:
                        values = buf.values[:]
                        if keep is not None:
                            keep[0][:] = map(keep[1], values)
                    for target, runs in copies:
                        for src, dst, k in runs:
                            target[dst : dst + k] = values[src : src + k]
            for inst, set_values, args, function in self._late:
                if arm is not None:
                    arm(inst, time, function)
                status = set_values(*args)
                if status & NOT_OK:
                    raise inst.fail(function, status)
        except CosimError as exc:
            exc.time = time  # every call of an exchange happens at this communication point
            exc.args = (exc.describe(),)
            raise
        finally:
            if arm is not None:
                self.watchdog.disarm()

    @staticmethod
    def _diverged(inst: Slave, names: Sequence[str], values: Sequence[float], time: float) -> None:
        for name, value in zip(names, values, strict=True):
            if not math.isfinite(value):
                raise DivergenceError(
                    f"output is {value!r}: the run diverged",
                    file=inst.file,
                    component=inst.name,
                    variable=name,
                    time=time,
                )


__all__ = ["ExchangePlan", "RowFetch", "Wiring"]
