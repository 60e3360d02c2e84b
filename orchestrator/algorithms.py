"""Stepping algorithms: in which order values cross the connections at a communication point.

Both algorithms exchange values at t_n = t0 + n h and then step every FMU from t_n to t_n+1; they
differ in what an input sees at t_n.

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

:class:`ExchangePlan` compiles one of them, once, into preallocated buffers and index routes, so an
exchange allocates nothing.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

from .errors import CosimError, DivergenceError
from .fmu import WARNING, FmuInstance
from .wiring import Link, Wiring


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


class ExchangePlan:
    """Buffers and routes of one algorithm for one wired system.

    Parameters
    ----------
    wiring : Wiring
    instances : mapping component -> FmuInstance
    order : components in the order their outputs are read
    early : (component, input) pairs set right before that component's outputs are read; all other
        connected inputs are set after every output was read
    record : (component, variable) Real variables whose values :attr:`row` carries after an exchange

    The exchange calls the FMUs' fmi2GetReal/fmi2SetReal directly on preallocated ctypes arrays, copies
    values between them by slices, and allocates nothing but one list per component read.
    """

    def __init__(
        self,
        wiring: Wiring,
        instances: Mapping[str, FmuInstance],
        order: Sequence[str],
        early: set[tuple[str, str]],
        record: Sequence[tuple[str, str]],
    ) -> None:
        self.order = list(order)
        self.instances = instances
        real = [link for link in wiring.links if link.type == "Real"]
        self.other_links: list[Link] = [link for link in wiring.links if link.type != "Real"]
        self.early = early
        self.record = list(record)

        fetch: dict[str, list[str]] = {c: [] for c in self.order}
        for link in real:
            if link.src_var not in fetch[link.src]:
                fetch[link.src].append(link.src_var)
        for comp, var in self.record:
            if var not in fetch[comp]:
                fetch[comp].append(var)
        inputs: dict[tuple[str, bool], list[str]] = {(c, e): [] for c in self.order for e in (True, False)}
        for link in real:
            inputs[link.dst, (link.dst, link.dst_var) in early].append(link.dst_var)
        buffers = {key: instances[key[0]].real_buffer(names) for key, names in inputs.items() if names}

        self.row = [0.0] * len(self.record)
        row_index = {cv: k for k, cv in enumerate(self.record)}
        self._fetch_names: dict[str, list[str]] = fetch
        # Per component in order: (instance, early set buffer or None, fetch buffer or None, copies, row runs)
        # where copies = [(destination ctypes array, [(src, dst, n) runs])].
        self._steps = []
        for comp in self.order:
            inst = instances[comp]
            names = fetch[comp]
            copies: dict[int, tuple] = {}
            for link in real:
                if link.src != comp:
                    continue
                key = (link.dst, (link.dst, link.dst_var) in early)
                buf = buffers[key]
                entry = copies.setdefault(id(buf), (buf[1], []))
                entry[1].append((names.index(link.src_var), inputs[key].index(link.dst_var)))
            copy_runs = [(array, _runs(pairs)) for array, pairs in copies.values()]
            row_runs = _runs([(names.index(v), row_index[c, v]) for c, v in self.record if c == comp])
            early_buf = buffers.get((comp, True))
            fetch_buf = inst.real_buffer(names) if names else None
            self._steps.append(
                (
                    inst,
                    inst.handle,
                    inst.raw_set_real,
                    early_buf,
                    inst.raw_get_real,
                    fetch_buf,
                    copy_runs,
                    row_runs,
                )
            )
        self._late = [
            (instances[c], instances[c].handle, instances[c].raw_set_real, buffers[c, False])
            for c in self.order
            if (c, False) in buffers
        ]

    def exchange(self, time: float) -> None:
        """Move every connected value at communication point ``time`` and fill :attr:`row`."""
        row = self.row
        late: list = []
        try:
            # The FMI calls are made on the raw ctypes functions: this loop runs 10,000 times per simulated
            # 100 s and a Python method frame per call is a measurable part of it.
            for inst, handle, set_real, early, get_real, fetch, copies, row_runs in self._steps:
                if early is not None:
                    status = set_real(handle, early[0], early[2], early[1])
                    if status > WARNING:
                        raise inst.fail("fmi2SetReal", status)
                if fetch is None:
                    continue
                status = get_real(handle, fetch[0], fetch[2], fetch[1])
                if status > WARNING:
                    raise inst.fail("fmi2GetReal", status)
                values = fetch[1][:]
                total = sum(values)
                if total - total != 0.0:  # NaN or infinite somewhere (inf - inf is NaN)
                    self._diverged(inst, values, time)
                for array, runs in copies:
                    for src, dst, n in runs:
                        array[dst : dst + n] = values[src : src + n]
                for src, dst, n in row_runs:
                    row[dst : dst + n] = values[src : src + n]
                if self.other_links:
                    self._exchange_other(inst.name, late)
            for inst, handle, set_real, buf in self._late:
                status = set_real(handle, buf[0], buf[2], buf[1])
                if status > WARNING:
                    raise inst.fail("fmi2SetReal", status)
            for link, value in late:
                self.instances[link.dst].set_value(link.dst_var, value)
        except CosimError as exc:
            exc.time = time  # every call of an exchange happens at this communication point
            exc.args = (exc.describe(),)
            raise

    def _exchange_other(self, source: str, late: list) -> None:
        """Non-Real connections (rare): through fmpy's typed get/set, early or late like the Real ones."""
        for link in self.other_links:
            if link.src == source:
                value = self.instances[link.src].get_values([link.src_var])[0]
                if (link.dst, link.dst_var) in self.early:
                    self.instances[link.dst].set_value(link.dst_var, value)
                else:
                    late.append((link, value))

    def _diverged(self, inst: FmuInstance, values: Sequence[float], time: float) -> None:
        for name, value in zip(self._fetch_names[inst.name], values, strict=True):
            if not math.isfinite(value):
                raise DivergenceError(
                    f"output is {value!r}: the run diverged",
                    file=inst.archive.path,
                    component=inst.name,
                    variable=name,
                    time=time,
                )


class GaussSeidel:
    """Exchange in direct-feedthrough dependency order; no delay through feedthrough blocks."""

    name = "gauss-seidel"

    def plan(
        self, wiring: Wiring, instances: Mapping[str, FmuInstance], record, file: str | None = None
    ) -> ExchangePlan:
        order = wiring.dependency_order(file)
        rank = {c: i for i, c in enumerate(order)}
        # Every input whose source comes earlier is set before the component's outputs are read: required
        # for the feedthrough ones, and for the rest it saves a second call (and a needless recomputation).
        early = {(link.dst, link.dst_var) for link in wiring.links if rank[link.src] < rank[link.dst]}
        return ExchangePlan(wiring, instances, order, early, record)


class Jacobi:
    """Read every output, then set every input: one step of delay per feedthrough block."""

    name = "jacobi"

    def plan(
        self, wiring: Wiring, instances: Mapping[str, FmuInstance], record, file: str | None = None
    ) -> ExchangePlan:
        return ExchangePlan(wiring, instances, wiring.components, set(), record)


ALGORITHMS = {GaussSeidel.name: GaussSeidel, Jacobi.name: Jacobi}
