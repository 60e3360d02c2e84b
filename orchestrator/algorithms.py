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

from .errors import DivergenceError
from .fmu import FmuInstance
from .wiring import Link, Wiring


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
        early_inputs: dict[str, list[str]] = {c: [] for c in self.order}
        late_inputs: dict[str, list[str]] = {c: [] for c in self.order}
        for link in real:
            (early_inputs if (link.dst, link.dst_var) in early else late_inputs)[link.dst].append(link.dst_var)

        self._steps = []  # per component in order: (instance, early buffer, fetch buffer, fetch names, routes)
        buffers_in: dict[tuple[str, str], tuple] = {}
        self._late = []
        for comp in self.order:
            inst = instances[comp]
            early_buf = inst.real_buffer(early_inputs[comp]) if early_inputs[comp] else None
            late_buf = inst.real_buffer(late_inputs[comp]) if late_inputs[comp] else None
            for names, buf in ((early_inputs[comp], early_buf), (late_inputs[comp], late_buf)):
                for pos, name in enumerate(names):
                    buffers_in[comp, name] = (buf[1], pos)
            if late_buf is not None:
                self._late.append((inst, late_buf))
            self._steps.append(
                [inst, early_buf, inst.real_buffer(fetch[comp]) if fetch[comp] else None, fetch[comp], []]
            )
        index = {comp: i for i, comp in enumerate(self.order)}
        for link in real:
            step = self._steps[index[link.src]]
            array, pos = buffers_in[link.dst, link.dst_var]
            step[4].append((step[3].index(link.src_var), array, pos))
        self.row = [0.0] * len(self.record)
        self._row_routes = []  # per step: list of (row index, position in fetch buffer)
        for step in self._steps:
            comp = step[0].name
            self._row_routes.append([(k, step[3].index(var)) for k, (c, var) in enumerate(self.record) if c == comp])

    def exchange(self, time: float) -> None:
        """Move every connected value at communication point ``time`` and fill :attr:`row`."""
        row = self.row
        late: list = []
        for (inst, early_buf, fetch_buf, names, routes), row_routes in zip(self._steps, self._row_routes, strict=True):
            inst.time = time
            if early_buf is not None:
                inst.set_reals(early_buf)
            if fetch_buf is None:
                continue
            values = inst.get_reals(fetch_buf)
            total = sum(values)
            if total - total != 0.0:  # NaN or infinite somewhere (inf - inf is NaN)
                self._diverged(inst, names, values, time)
            for src_pos, array, dst_pos in routes:
                array[dst_pos] = values[src_pos]
            for k, pos in row_routes:
                row[k] = values[pos]
            if self.other_links:
                self._exchange_other(inst.name, late)
        for inst, late_buf in self._late:
            inst.set_reals(late_buf)
        for link, value in late:
            self.instances[link.dst].set_value(link.dst_var, value)

    def _exchange_other(self, source: str, late: list) -> None:
        """Non-Real connections (rare): through fmpy's typed get/set, early or late like the Real ones."""
        for link in self.other_links:
            if link.src == source:
                value = self.instances[link.src].get_values([link.src_var])[0]
                if (link.dst, link.dst_var) in self.early:
                    self.instances[link.dst].set_value(link.dst_var, value)
                else:
                    late.append((link, value))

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


class GaussSeidel:
    """Exchange in direct-feedthrough dependency order; no delay through feedthrough blocks."""

    name = "gauss-seidel"

    def plan(
        self, wiring: Wiring, instances: Mapping[str, FmuInstance], record, file: str | None = None
    ) -> ExchangePlan:
        order = wiring.dependency_order(file)
        early = {(link.dst, link.dst_var) for link in wiring.links if wiring.feedthrough_link(link)}
        return ExchangePlan(wiring, instances, order, early, record)


class Jacobi:
    """Read every output, then set every input: one step of delay per feedthrough block."""

    name = "jacobi"

    def plan(
        self, wiring: Wiring, instances: Mapping[str, FmuInstance], record, file: str | None = None
    ) -> ExchangePlan:
        return ExchangePlan(wiring, instances, wiring.components, set(), record)


ALGORITHMS = {GaussSeidel.name: GaussSeidel, Jacobi.name: Jacobi}
