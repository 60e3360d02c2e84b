"""Connections resolved against the FMUs' model descriptions, and their direct-feedthrough graph.

Checks every connection (both ends exist, output to input, same type, and declared where a component
declares its connectors), every declared connector (the variable exists with that type and causality),
every parameter binding (the
variable exists, may be set, and the value fits its type), notes every input that is neither connected nor
given a value (it keeps its start value, as FMI 2.0 and SSP allow; ``strict`` refuses it), and derives
from the FMUs' ``ModelStructure`` which inputs feed outputs through at the same instant. Nothing here
steps anything.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

from . import types
from .errors import ParameterError, SystemFileError, did_you_mean
from .fmu import ArrayElement, FmuArchive
from .ssp import Connection, ParameterValue, SystemDescription


@dataclass(frozen=True)
class Link:
    """A resolved connection: output ``src_var`` of component ``src`` feeds input ``dst_var`` of ``dst``."""

    src: str
    src_var: str
    dst: str
    dst_var: str
    type: str
    connection: Connection
    dst_type: str | None = None  # the input's type where it differs from the output's (a widening or a narrowing)
    narrowing: bool = False  # values are checked to fit the input's type at every exchange (docs/TYPES.md)


@dataclass
class Wiring:
    """The resolved system: components in declaration order, links, parameter values, feedthrough, and
    the inputs left at their start values."""

    components: list[str]
    links: list[Link]
    parameters: dict[str, dict[str, ParameterValue]]
    feedthrough_inputs: dict[str, set[str]]  # component -> inputs some output depends on directly
    open_inputs: list[tuple[str, str]] = field(default_factory=list)  # (component, input) at its start value

    def feedthrough_link(self, link: Link) -> bool:
        return link.dst_var in self.feedthrough_inputs[link.dst]

    def dependency_order(self, file: str | None = None) -> list[str]:
        """Components so that each comes after the sources of its feedthrough inputs (Kahn, stable)."""
        before: dict[str, set[str]] = {c: set() for c in self.components}
        for link in self.links:
            if self.feedthrough_link(link) and link.src != link.dst:
                before[link.dst].add(link.src)
        order: list[str] = []
        placed: set[str] = set()
        remaining = list(self.components)
        while remaining:
            ready = [c for c in remaining if before[c] <= placed]
            if not ready:
                raise SystemFileError(
                    "algebraic loop: the components " + ", ".join(remaining) + " feed each other through at the same "
                    "instant (direct feedthrough in ModelStructure); break the loop or use --algorithm jacobi",
                    file=file,
                )
            order.append(ready[0])
            placed.add(ready[0])
            remaining.remove(ready[0])
        for link in self.links:
            if link.src == link.dst and self.feedthrough_link(link):
                raise SystemFileError(
                    f"algebraic loop: {link.src}.{link.src_var} feeds its own input {link.dst_var} at the same instant",
                    file=file,
                    component=link.src,
                )
        return order


def _settable(var) -> bool:
    if var.causality in ("parameter", "input"):
        return var.variability != "constant"
    return var.variability != "constant" and var.initial in ("exact", "approx")


def resolve(
    system: SystemDescription,
    archives: Mapping[str, FmuArchive],
    overrides: Mapping[str, ParameterValue] | None = None,
    strict: bool = False,
) -> Wiring:
    """Check the system against its FMUs; ``overrides`` are ``component.variable`` values applied last.
    ``strict``: an input that is neither connected nor given a value is an error instead of a warning."""
    file = str(system.path)
    links: list[Link] = []
    for c in system.connections:
        ends = []
        for element, connector, causality in (
            (c.start_element, c.start_connector, "output"),
            (c.end_element, c.end_connector, "input"),
        ):
            variables = archives[element].variables
            if connector not in variables:
                same_causality = [v.name for v in variables.values() if v.causality == causality]
                raise SystemFileError(
                    f"connection {c}: {archives[element].path.name} has no variable {connector!r}"
                    + did_you_mean(connector, same_causality),
                    file=file,
                    line=c.line,
                    component=element,
                    variable=connector,
                )
            declared = system.components[element].connectors
            if declared and connector not in declared:
                raise SystemFileError(
                    f"connection {c}: component {element!r} declares its connectors, but not {connector!r} (SSP "
                    "tools such as libcosim refuse such a connection)" + did_you_mean(connector, declared),
                    file=file,
                    line=c.line,
                    component=element,
                    variable=connector,
                )
            var = variables[connector]
            if var.causality != causality:
                raise SystemFileError(
                    f"connection {c}: {element}.{connector} has causality {var.causality!r}, expected {causality!r}",
                    file=file,
                    line=c.line,
                    component=element,
                    variable=connector,
                )
            ends.append(var)
        links.extend(_links(c, ends, archives, system, file))

    for name, component in system.components.items():
        variables = archives[name].variables
        for connector in component.connectors.values():
            var = variables.get(connector.name)
            if var is None:
                raise SystemFileError(
                    f"connector {connector.name!r} is declared but {archives[name].path.name} has no such variable"
                    + did_you_mean(connector.name, variables),
                    file=file,
                    line=connector.line,
                    component=name,
                    variable=connector.name,
                )
            if connector.type is not None and connector.type not in (var.type, _ssp(var.type)):
                raise SystemFileError(
                    f"connector {connector.name!r} is declared {connector.type} but the FMU variable is {var.type}",
                    file=file,
                    line=connector.line,
                    component=name,
                    variable=connector.name,
                )
            if connector.kind != var.causality:
                raise SystemFileError(
                    f"connector {connector.name!r} is declared of kind {connector.kind!r} but the FMU variable has "
                    f"causality {var.causality!r}",
                    file=file,
                    line=connector.line,
                    component=name,
                    variable=connector.name,
                )

    parameters: dict[str, dict[str, ParameterValue]] = {}
    overrides = dict(overrides or {})
    for name in overrides:
        if "." not in name or name.split(".", 1)[0] not in system.components:
            value = overrides[name]
            raise ParameterError(
                f"parameter {name!r} must be named component.variable with a component of the system"
                + did_you_mean(name.split(".", 1)[0], system.components),
                file=value.file,
                line=value.line,
            )
    for name in system.components:
        values = system.component_parameters(name)
        prefix = name + "."
        values.update({k[len(prefix) :]: v for k, v in overrides.items() if k.startswith(prefix)})
        variables = archives[name].variables
        for var_name, value in values.items():
            var = variables.get(var_name)
            if var is None:
                raise ParameterError(
                    f"{archives[name].path.name} has no variable {var_name!r} to set"
                    + did_you_mean(var_name, [v.name for v in variables.values() if _settable(v)]),
                    file=value.file,
                    line=value.line,
                    component=name,
                    variable=var_name,
                )
            if not _settable(var):
                raise ParameterError(
                    f"{var_name!r} (causality {var.causality}, variability {var.variability}) cannot be set",
                    file=value.file,
                    line=value.line,
                    component=name,
                    variable=var_name,
                )
            if var.type not in types.TYPES or not types.settable(value.type, var.type):
                raise ParameterError(
                    f"a {value.type} value cannot set the {var.type} variable {var_name!r}",
                    file=value.file,
                    line=value.line,
                    component=name,
                    variable=var_name,
                )
            try:
                values[var_name] = replace(value, value=settle(archives[name], var, value))
            except ValueError as exc:
                raise ParameterError(
                    f"{var_name} = {value.value!r}: {exc}",
                    file=value.file,
                    line=value.line,
                    component=name,
                    variable=var_name,
                ) from None
        parameters[name] = values

    connected = {(link.dst, link.dst_var) for link in links}
    _refuse_values_a_whole_array_set_overwrites(archives, parameters, connected)
    open_inputs = []
    for name in system.components:
        for var in archives[name].scalars:
            if var.causality == "input" and (name, var.name) not in connected and var.name not in parameters[name]:
                if strict:
                    raise SystemFileError(
                        f"input {name}.{var.name} is neither connected nor given a value (strict mode)",
                        file=file,
                        component=name,
                        variable=var.name,
                    )
                open_inputs.append((name, var.name))

    feedthrough = {
        name: set().union(*archives[name].feedthrough.values()) if archives[name].feedthrough else set()
        for name in system.components
    }
    return Wiring(list(system.components), links, parameters, feedthrough, open_inputs)


def _ssp(type_name: str) -> str | None:
    known = types.TYPES.get(type_name)
    return known.ssp if known is not None else None


def _refuse_values_a_whole_array_set_overwrites(archives: Mapping[str, FmuArchive],
                                                parameters: Mapping[str, Mapping[str, ParameterValue]],
                                                connected: set[tuple[str, str]]) -> None:  # fmt: skip
    """An input array is set whole at every exchange once one of its elements is connected (the exchange
    plan fills the others from their start values), so a value given to another element would be lost
    after the first step: refused, naming the element, where it was given and the connected one."""
    wired = {(name, archives[name].variables[var].array.name): var for name, var in connected
             if isinstance(archives[name].variables.get(var), ArrayElement)}  # fmt: skip
    for name, values in parameters.items():
        for var_name, value in values.items():
            var = archives[name].variables.get(var_name)
            if not isinstance(var, ArrayElement) or (name, var_name) in connected:
                continue
            other = wired.get((name, var.array.name))
            if other is not None:
                raise ParameterError(
                    f"{name}.{var_name} = {value.value!r} cannot be held: {name}.{other} is connected, and the "
                    f"master sets the input array {var.array.name} whole at every exchange (its unconnected "
                    "elements at their start values); connect every element, or none",
                    file=value.file,
                    line=value.line,
                    component=name,
                    variable=var_name,
                )


def _links(c: Connection, ends: list, archives: Mapping[str, FmuArchive], system: SystemDescription,
           file: str) -> list[Link]:  # fmt: skip
    """The links of one connection: one, or one per element of two arrays of the same shape connected whole;
    its types checked by the registry (:func:`orchestrator.types.connection`)."""
    src, dst = ends

    def refuse(text: str) -> SystemFileError:
        return SystemFileError(f"connection {c}: {text}", file=file, line=c.line, component=c.end_element,
                               variable=c.end_connector)  # fmt: skip

    for var in ends:
        if var.type not in types.TYPES:
            raise refuse(f"{var.name} is of type {var.type}, which the master does not exchange")
    rule = types.connection(src.type, dst.type)
    if rule is None:
        raise refuse(f"incompatible types {src.type} -> {dst.type}")
    asked = " ".join(str(c).split()) in system.experiment.narrowing
    if rule == "narrowing" and not asked:
        raise refuse(
            f"{c.start_element}.{c.start_connector} ({src.type}) -> {c.end_element}.{c.end_connector} ({dst.type}) "
            f"narrows: a {src.type} value may not fit a {dst.type}. Ask for it in the system file "
            f'(<Narrowing connection="{c}"/> in the org.auv-cosim.master annotation, docs/TYPES.md): every value '
            "is then checked at run time"
        )
    extra = {"dst_type": dst.type} if src.type != dst.type else {}
    extra["narrowing"] = rule == "narrowing"
    src_shape = () if isinstance(src, ArrayElement) else tuple(getattr(src, "shape", ()) or ())
    dst_shape = () if isinstance(dst, ArrayElement) else tuple(getattr(dst, "shape", ()) or ())
    if src_shape != dst_shape:
        raise refuse(f"shapes differ: {c.start_connector} is {src_shape or 'a scalar'}, "
                     f"{c.end_connector} is {dst_shape or 'a scalar'}")  # fmt: skip
    if not src_shape:
        return [Link(c.start_element, c.start_connector, c.end_element, c.end_connector, src.type, c, **extra)]
    # Two arrays connected whole: element by element (each travels as its array's part of one get and one set).
    src_elements = [e for e in archives[c.start_element].scalars if isinstance(e, ArrayElement) and e.array is src]
    dst_elements = [e for e in archives[c.end_element].scalars if isinstance(e, ArrayElement) and e.array is dst]
    return [Link(c.start_element, a.name, c.end_element, b.name, src.type, c, **extra)
            for a, b in zip(src_elements, dst_elements, strict=True)]  # fmt: skip


def settle(archive: FmuArchive, var, value: ParameterValue) -> Any:
    """A parameter value as the FMU variable's type takes it (:mod:`orchestrator.types`): a float for a Real
    (the nearest Float32 for a Float32), an int in the variable's range, the item's integer for an
    Enumeration (given by name, as SSP writes it, or number), bool, str, bytes (hexadecimal text for a
    Binary); ValueError if it does not fit without loss."""
    raw = value.value
    if var.type == "Enumeration":
        return archive.enumeration_value(var.name, raw)
    if var.causality == "structuralParameter":
        raise ValueError("is a structural parameter: array sizes stay at their start values (the master does "
                         "not enter FMI 3.0 Configuration Mode)")  # fmt: skip
    return types.TYPES[var.type].check(raw)
