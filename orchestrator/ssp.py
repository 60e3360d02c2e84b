"""System description: read SSP 1.0 system structure (``.ssd``) and parameter value (``.ssv``) files.

The reader checks each file against the SSP 1.0 XML schemas (as shipped with fmpy), then builds plain
data: components with their FMU source, connections, parameter bindings and the experiment settings.
It imports nothing of FMUs or stepping: one FMU run as a system is :mod:`orchestrator.systems`' job,
resolving connections against the model descriptions :mod:`orchestrator.wiring`'s, and checking the
algorithm's name :mod:`orchestrator.settings`'.

Supported subset (errors name the file and line of anything outside it): one flat system of FMU
components; connections between component connectors; parameter bindings with a ``source`` ``.ssv``
file or inline ``ParameterValues``, on the system (names ``component.variable``) or on a component
(names ``variable``, with an optional ``prefix``); ``DefaultExperiment`` start and stop time; and an
annotation of type ``org.auv-cosim.master`` with ``stepSize`` and ``algorithm`` attributes and, for a
multirate system, one ``<ComponentStep component="controller" stepSize="0.05"/>`` child per component that
steps slower than the base step (a whole multiple of it: libcosim's decimation factor). Unlike the
SSP standard, which ignores parameters that match no variable, we report them: a misspelt gain must not
be silently dropped.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from urllib.parse import unquote, urlparse

from lxml import etree
from lxml.builder import ElementMaker

from . import types
from .errors import SystemFileError, did_you_mean

NS = {
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
}
MASTER_ANNOTATION = "org.auv-cosim.master"
OSP_NS = "http://opensimulationplatform.com/SSP/OSPAnnotations"
AUV_NS = "urn:auv-cosim:master"
VALUE_TYPES = types.SSP_VALUE_TYPES


@dataclass(frozen=True)
class ParameterValue:
    """One parameter value from an SSV parameter set or inline binding."""

    name: str
    type: str
    value: Any
    file: str
    line: int | None


@dataclass
class Connector:
    name: str
    kind: str
    type: str | None
    line: int | None


@dataclass
class Component:
    name: str
    source: Path
    source_text: str
    line: int | None
    connectors: dict[str, Connector] = field(default_factory=dict)
    parameters: dict[str, ParameterValue] = field(default_factory=dict)


@dataclass(frozen=True)
class Connection:
    start_element: str
    start_connector: str
    end_element: str
    end_connector: str
    line: int | None

    def __str__(self) -> str:
        return f"{self.start_element}.{self.start_connector} -> {self.end_element}.{self.end_connector}"


@dataclass
class Experiment:
    start_time: float = 0.0
    stop_time: float | None = None
    step_size: float | None = None
    algorithm: str | None = None
    component_steps: dict[str, float] = field(default_factory=dict)  # component -> its own step [s]
    algorithm_line: int | None = field(default=None, compare=False)  # where the system file names the algorithm
    narrowing: set[str] = field(default_factory=set)  # connections ("a.y -> b.u") allowed to narrow a type


@dataclass
class SystemDescription:
    """A flat SSP system: components, connections, parameters (``component.variable`` -> value)."""

    path: Path
    name: str
    components: dict[str, Component]
    connections: list[Connection]
    parameters: dict[str, ParameterValue]
    experiment: Experiment

    def component_parameters(self, component: str) -> dict[str, ParameterValue]:
        """Every value bound to ``component``: its own bindings, then the system's (which take precedence)."""
        values = dict(self.components[component].parameters)
        prefix = component + "."
        for name, value in self.parameters.items():
            if name.startswith(prefix):
                values[name[len(prefix) :]] = value
        return values


_SCHEMAS: dict[str, etree.XMLSchema] = {}


def _schema(name: str) -> etree.XMLSchema:
    if name not in _SCHEMAS:
        import fmpy.ssp

        path = Path(fmpy.ssp.__file__).parent / "schema" / name
        _SCHEMAS[name] = etree.XMLSchema(etree.parse(str(path)))
    return _SCHEMAS[name]


def _parse(path: Path, schema: str, what: str) -> etree._Element:
    if not path.is_file():
        raise SystemFileError(f"{what} not found", file=path)
    try:
        tree = etree.parse(str(path), etree.XMLParser(remove_blank_text=True, resolve_entities=False, no_network=True))
    except etree.XMLSyntaxError as exc:
        raise SystemFileError(f"malformed XML: {exc.msg}", file=path, line=exc.lineno) from None
    except OSError as exc:  # lxml reports bytes that are not in the declared encoding (invalid UTF-8) so
        raise SystemFileError(f"cannot be read: {str(exc).removeprefix(f'Error reading file {str(path)!r}: ')}",
                              file=path) from None  # fmt: skip
    validator = _schema(schema)
    if not validator.validate(tree):
        err = validator.error_log[0]
        raise SystemFileError(f"not a valid SSP 1.0 {what}: {err.message}", file=path, line=err.line) from None
    return tree.getroot()


def _resolve_source(base: Path, source: str, file: Path, line: int | None) -> Path:
    url = urlparse(source)
    if url.scheme in ("", "file"):
        raw = unquote(url.path if url.scheme == "file" else source)
        path = Path(raw)
        return path if path.is_absolute() else (base / path)
    raise SystemFileError(f"unsupported source URI {source!r} (use a relative or file: path)", file=file, line=line)


def _typed_value(element: etree._Element, name: str, file: Path) -> ParameterValue:
    for kind in VALUE_TYPES:
        child = element.find(f"ssv:{kind}", NS)
        if child is None:
            continue
        text = child.get("value")
        try:
            if kind == "Real":
                value: Any = float(text)
                if math.isinf(value) and "inf" not in text.lower():
                    raise SystemFileError(f"parameter {name!r}: {text} is outside the range of a Real (a 64-bit "
                                          "float: at most 1.8e308)", file=file, line=child.sourceline)  # fmt: skip
            elif kind in ("Integer",):
                value = int(text)
            elif kind == "Boolean":
                if text not in ("true", "false", "1", "0"):
                    raise ValueError(text)
                value = text in ("true", "1")
            else:
                value = text
        except (TypeError, ValueError):
            raise SystemFileError(
                f"parameter {name!r}: {text!r} is not a valid {kind} value", file=file, line=child.sourceline
            ) from None
        return ParameterValue(name, kind, value, str(file), child.sourceline)
    raise SystemFileError(f"parameter {name!r} has no value element", file=file, line=element.sourceline)


def _parameter_set(root: etree._Element, file: Path, prefix: str = "") -> dict[str, ParameterValue]:
    values: dict[str, ParameterValue] = {}
    for p in root.iterfind("ssv:Parameters/ssv:Parameter", NS):
        name = prefix + p.get("name")
        if name in values:
            raise SystemFileError(f"parameter {name!r} is given twice", file=file, line=p.sourceline)
        values[name] = _typed_value(p, name, file)
    return values


def read_ssv(path: str | Path, prefix: str = "") -> dict[str, ParameterValue]:
    """The parameters of an SSV parameter set, keyed by ``prefix + name``."""
    path = Path(path)
    root = _parse(path, "SystemStructureParameterValues.xsd", "parameter set (.ssv)")
    return _parameter_set(root, path, prefix)


def _bindings(element: etree._Element, file: Path, base: Path) -> dict[str, ParameterValue]:
    values: dict[str, ParameterValue] = {}
    for binding in element.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        prefix = binding.get("prefix", "")
        source = binding.get("source")
        inline = binding.find("ssd:ParameterValues/ssv:ParameterSet", NS)
        if source and inline is not None:
            raise SystemFileError(
                "a ParameterBinding has both a source and inline values", file=file, line=binding.sourceline
            )
        if binding.find("ssd:ParameterMapping", NS) is not None:
            raise SystemFileError("ParameterMapping is not supported", file=file, line=binding.sourceline)
        if source:
            ssv = _resolve_source(base, source, file, binding.sourceline)
            if not ssv.is_file():
                raise SystemFileError(f"parameter set {source!r} ({ssv}) not found", file=file, line=binding.sourceline)
            values.update(read_ssv(ssv, prefix))
        elif inline is not None:
            values.update(_parameter_set(inline, file, prefix))
        else:
            raise SystemFileError(
                "a ParameterBinding has neither a source nor inline values", file=file, line=binding.sourceline
            )
    return values


def _connectors(element: etree._Element) -> dict[str, Connector]:
    out = {}
    for c in element.iterfind("ssd:Connectors/ssd:Connector", NS):
        kind_el = next((k for k in c if etree.QName(k).localname in VALUE_TYPES), None)
        out[c.get("name")] = Connector(
            c.get("name"), c.get("kind"), etree.QName(kind_el).localname if kind_el is not None else None, c.sourceline
        )
    return out


def _experiment(root: etree._Element, file: Path, components: dict[str, Component]) -> Experiment:
    exp = Experiment()
    default = root.find("ssd:DefaultExperiment", NS)
    if default is not None:
        exp.start_time = float(default.get("startTime", "0"))
        if default.get("stopTime") is not None:
            exp.stop_time = float(default.get("stopTime"))
    for annotation in root.iterfind("ssd:Annotations/ssc:Annotation", NS):
        if annotation.get("type") != MASTER_ANNOTATION:
            continue
        master = next(iter(annotation), None)
        if master is None:
            continue
        if master.get("stepSize") is not None:
            try:
                exp.step_size = float(master.get("stepSize"))
            except ValueError:
                raise SystemFileError(
                    f"stepSize {master.get('stepSize')!r} is not a number", file=file, line=master.sourceline
                ) from None
        for child in master:
            if isinstance(child.tag, str) and etree.QName(child).localname == "Narrowing":
                if not child.get("connection"):
                    raise SystemFileError("a Narrowing needs a connection (\"a.y -> b.u\")", file=file,
                                          line=child.sourceline)  # fmt: skip
                exp.narrowing.add(" ".join(child.get("connection").split()))
                continue
            if not isinstance(child.tag, str) or etree.QName(child).localname != "ComponentStep":
                continue
            component, text = child.get("component"), child.get("stepSize")
            if not component or text is None:
                raise SystemFileError("a ComponentStep needs a component and a stepSize", file=file,
                                      line=child.sourceline)  # fmt: skip
            if component not in components:
                raise SystemFileError(f"ComponentStep names unknown component {component!r}", file=file,
                                      line=child.sourceline)  # fmt: skip
            if component in exp.component_steps:
                raise SystemFileError(f"the step of component {component!r} is given twice", file=file,
                                      line=child.sourceline)  # fmt: skip
            try:
                exp.component_steps[component] = float(text)
            except ValueError:
                raise SystemFileError(f"ComponentStep of {component!r}: stepSize {text!r} is not a number",
                                      file=file, line=child.sourceline) from None  # fmt: skip
        if master.get("algorithm") is not None:
            # Checked against the algorithm registry with the other settings (orchestrator.settings), which
            # names this line: the file format does not depend on which algorithms the engine has.
            exp.algorithm = master.get("algorithm")
            exp.algorithm_line = master.sourceline
    return exp


def read_ssd(path: str | Path) -> SystemDescription:
    """Read and check a system structure description; FMU sources are resolved relative to the file."""
    path = Path(path)
    root = _parse(path, "SystemStructureDescription.xsd", "system structure description (.ssd)")
    base = path.resolve().parent
    system = root.find("ssd:System", NS)
    elements = system.find("ssd:Elements", NS)
    components: dict[str, Component] = {}
    for element in elements if elements is not None else ():
        tag = etree.QName(element).localname
        if tag != "Component":
            raise SystemFileError(
                f"element <{tag}> is not supported (only a flat system of FMU components)",
                file=path,
                line=element.sourceline,
            )
        name = element.get("name")
        if name in components:
            raise SystemFileError(f"component {name!r} is defined twice", file=path, line=element.sourceline)
        kind = element.get("type", "application/x-fmu-sharedlibrary")
        if kind != "application/x-fmu-sharedlibrary":
            raise SystemFileError(
                f"component {name!r} has type {kind!r}; only FMUs are supported", file=path, line=element.sourceline
            )
        if "." in name:
            raise SystemFileError(f"component name {name!r} must not contain '.'", file=path, line=element.sourceline)
        source_text = element.get("source")
        components[name] = Component(
            name=name,
            source=_resolve_source(base, source_text, path, element.sourceline),
            source_text=source_text,
            line=element.sourceline,
            connectors=_connectors(element),
            parameters=_bindings(element, path, base),
        )
    connections = []
    for c in system.iterfind("ssd:Connections/ssd:Connection", NS):
        start, end = c.get("startElement"), c.get("endElement")
        if start is None or end is None:
            raise SystemFileError("connections to system connectors are not supported", file=path, line=c.sourceline)
        for element_name in (start, end):
            if element_name not in components:
                raise SystemFileError(
                    f"connection refers to unknown component {element_name!r}" + did_you_mean(element_name, components),
                    file=path,
                    line=c.sourceline,
                )
        if any(etree.QName(child).localname.endswith("Transformation") for child in c):
            raise SystemFileError("connection transformations are not supported", file=path, line=c.sourceline)
        connections.append(Connection(start, c.get("startConnector"), end, c.get("endConnector"), c.sourceline))
    seen: dict[tuple[str, str], Connection] = {}
    for c in connections:
        key = (c.end_element, c.end_connector)
        if key in seen:
            raise SystemFileError(
                f"input {c.end_element}.{c.end_connector} is connected twice (line {seen[key].line} and here)",
                file=path,
                line=c.line,
            )
        seen[key] = c
    parameters = _bindings(system, path, base)
    experiment = _experiment(root, path, components)
    for name, value in parameters.items():
        if name.split(".", 1)[0] not in components or "." not in name:
            raise SystemFileError(
                f"system-level parameter {name!r} must be named component.variable with a known component"
                + did_you_mean(name.split(".", 1)[0], components),
                file=value.file,
                line=value.line,
            )
    return SystemDescription(
        path=path,
        name=system.get("name"),
        components=components,
        connections=connections,
        parameters=parameters,
        experiment=experiment,
    )


def preset_parameter_set(system: str | Path, preset: str) -> Path:
    """The naming convention for a system's named parameter presets: ``<folder>/parameters/<stem>_<preset>.ssv``
    beside the system file (``systems/dlismc.ssd`` + ``tuned`` -> ``systems/parameters/dlismc_tuned.ssv``)."""
    system = Path(system)
    return system.parent / "parameters" / f"{system.stem}_{preset}.ssv"


def value_type(value: Any) -> tuple[str, str]:
    """The SSV type of a Python value and its text: bool/int/float/str -> Boolean/Integer/Real/String."""
    if isinstance(value, bool):
        return "Boolean", "true" if value else "false"
    if isinstance(value, int):
        return "Integer", str(value)
    if isinstance(value, float):
        return "Real", repr(value)
    return "String", str(value)


def parameter_overrides(
    parameter_sets: Iterable[str | Path] = (), values: Mapping[str, Any] | None = None, source: str = "parameters"
) -> dict[str, ParameterValue]:
    """``component.variable`` values from SSV files (later ones win), then from a plain mapping; ``source``
    names where the mapping came from in error messages (the command line passes ``--set``)."""
    out: dict[str, ParameterValue] = {}
    for path in parameter_sets:
        out.update(read_ssv(path))
    for name, value in (values or {}).items():
        out[name] = ParameterValue(name, value_type(value)[0], value, source, None)
    return out


def _parameters(V: ElementMaker, values: dict[str, Any]) -> list:
    """``<ssv:Parameter>`` elements for a mapping of names to Python values."""
    params = []
    for key, value in values.items():
        kind, text = value_type(value)
        params.append(V.Parameter(getattr(V, kind)(value=text), name=key))
    return params


def write_ssv(path: str | Path, name: str, values: dict[str, Any], description: str = "") -> None:
    """Write a parameter set; Python bool/int/float/str map to Boolean/Integer/Real/String."""
    E = ElementMaker(namespace=NS["ssv"], nsmap={"ssv": NS["ssv"]})
    params = _parameters(E, values)
    attrs = {"version": "1.0", "name": name}
    if description:
        attrs["description"] = description
    root = E.ParameterSet(E.Parameters(*params), **attrs)
    Path(path).write_bytes(etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8"))


def write_ssd(
    path: str | Path,
    name: str,
    components: dict[str, str],
    connections: list[tuple[str, str, str, str]],
    parameters: dict[str, dict[str, Any]] | None = None,
    parameter_sources: dict[str, list[str]] | None = None,
    start_time: float = 0.0,
    stop_time: float | None = None,
    step_size: float | None = None,
    algorithm: str | None = None,
    component_steps: dict[str, float] | None = None,
    connectors: dict[str, list[tuple[str, str, str]]] | None = None,
    narrowing: Iterable[str] = (),
) -> None:
    """Write a flat SSP 1.0 system: ``components`` name -> FMU source (relative to ``path``'s folder or
    absolute), ``connections`` (start element, start connector, end element, end connector),
    ``parameters`` component -> {variable: value} inline, ``parameter_sources`` component (or "" for the
    system) -> .ssv files bound there, ``component_steps`` component -> its own step (a multiple of
    ``step_size``), ``connectors`` component -> its connectors (name, kind, type) as other SSP tools need
    them (:func:`orchestrator.ssp_archive.fmu_connectors` reads them from an FMU), ``narrowing`` the connections
    (``"a.y -> b.u"``) allowed to narrow a type (docs/TYPES.md).

    The base step also goes where libcosim reads it (a ``com.opensimulationplatform`` annotation of the
    DefaultExperiment), so that an OSP tool steps the system as the master does."""
    # Every namespace on the root: libcosim reads an annotation's children as a property tree, where a namespace
    # declared on the element itself would count as one more child ("Unknown algorithm: <xmlattr>").
    E = ElementMaker(namespace=NS["ssd"], nsmap={"ssd": NS["ssd"], "ssc": NS["ssc"], "ssv": NS["ssv"], "osp": OSP_NS,
                                                 "auv": AUV_NS})  # fmt: skip
    V = ElementMaker(namespace=NS["ssv"])
    C = ElementMaker(namespace=NS["ssc"])
    parameters = parameters or {}
    parameter_sources = parameter_sources or {}

    def bindings(key: str):
        items = [E.ParameterBinding(source=src) for src in parameter_sources.get(key, [])]
        values = parameters.get(key)
        if values:
            params = _parameters(V, values)
            items.append(
                E.ParameterBinding(
                    E.ParameterValues(V.ParameterSet(V.Parameters(*params), version="1.0", name=key or name))
                )
            )
        return [E.ParameterBindings(*items)] if items else []

    def declared(comp: str):
        items = []
        for name_, kind, type_ in (connectors or {}).get(comp, []):
            attrs = {"name": type_} if type_ == "Enumeration" else {}
            items.append(E.Connector(getattr(C, type_)(**attrs), name=name_, kind=kind))
        return [E.Connectors(*items)] if items else []

    elements = [E.Component(*declared(comp), *bindings(comp), name=comp, source=source)
                for comp, source in components.items()]  # fmt: skip
    links = [E.Connection(startElement=a, startConnector=b, endElement=c, endConnector=d) for a, b, c, d in connections]
    system = E.System(*bindings(""), E.Elements(*elements), *([E.Connections(*links)] if links else []), name=name)
    children = [system]
    experiment = {"startTime": repr(float(start_time))}
    if stop_time is not None:
        experiment["stopTime"] = repr(float(stop_time))
    osp = []
    if step_size is not None:
        P = ElementMaker(namespace=OSP_NS)
        algorithm_el = P.Algorithm(P.FixedStepAlgorithm(baseStepSize=repr(float(step_size))))
        osp = [E.Annotations(C.Annotation(algorithm_el, type="com.opensimulationplatform"))]
    children.append(E.DefaultExperiment(*osp, **experiment))
    master = {}
    if step_size is not None:
        master["stepSize"] = repr(float(step_size))
    if algorithm is not None:
        master["algorithm"] = algorithm
    narrowing = list(narrowing)
    if master or component_steps or narrowing:
        M = ElementMaker(namespace=AUV_NS)
        steps = [M.ComponentStep(component=c, stepSize=repr(float(s))) for c, s in (component_steps or {}).items()]
        steps += [M.Narrowing(connection=c) for c in narrowing]
        children.append(E.Annotations(C.Annotation(M.Master(*steps, **master), type=MASTER_ANNOTATION)))
    root = E.SystemStructureDescription(*children, version="1.0", name=name)
    Path(path).write_bytes(etree.tostring(root, pretty_print=True, xml_declaration=True, encoding="UTF-8"))
