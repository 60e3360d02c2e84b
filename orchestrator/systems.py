"""Reading a system from what a user names: an SSP system file (``.ssd``) or one FMU on its own (``.fmu``).

:mod:`orchestrator.ssp` reads and writes SSP files and knows nothing of FMUs; a lone FMU becomes a system
here, from its model description. (An ``.ssp`` archive is opened by :class:`orchestrator.ssp_archive.SspArchive`,
which extracts it and reads its ``.ssd``.)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from lxml import etree

from . import types
from .ssp import VALUE_TYPES, Component, Experiment, ParameterValue, SystemDescription, read_ssd

SINGLE_FMU_STOP_TIME = 1.0
"""The stop time of a run of one FMU whose DefaultExperiment names none (fmpy's simulate_fmu takes 1 s too)."""


def single_fmu_system(fmu: str | Path) -> SystemDescription:
    """One FMU as a system of one component and no connections, built in memory (``auv-cosim run X.fmu``,
    ``simulate("X.fmu")``), as fmpy's ``simulate_fmu`` runs one: every input is held at its start value
    (bound explicitly, so run.json lists it) unless a later parameter gives it another.

    The component is named after the file (``AuvPlant.fmu`` -> ``AuvPlant``, any ``.`` made ``_``), so
    parameters are ``AuvPlant.m0``; the experiment is the FMU's ``DefaultExperiment`` (start, stop, step)
    with :data:`SINGLE_FMU_STOP_TIME` when it names no stop time. The archive itself is checked when the
    run loads it; an unreadable one gives the defaults here and its own error there.
    """
    import zipfile

    path = Path(fmu)
    name = path.stem.replace(".", "_") or "fmu"
    experiment = Experiment(stop_time=SINGLE_FMU_STOP_TIME)
    inputs: dict[str, ParameterValue] = {}
    try:
        with zipfile.ZipFile(path) as zf:
            root = etree.fromstring(zf.read("modelDescription.xml"), etree.XMLParser(resolve_entities=False,
                                                                                     no_network=True))  # fmt: skip
        default = root.find("DefaultExperiment")
        if default is not None:
            number = {k: float(v) for k, v in default.attrib.items() if k in ("startTime", "stopTime", "stepSize")}
            experiment = Experiment(
                number.get("startTime", 0.0), number.get("stopTime", SINGLE_FMU_STOP_TIME), number.get("stepSize")
            )
        for var, kind, text in _input_starts(root):
            key = f"{name}.{var.get('name')}"
            value: Any = {"Real": float, "Integer": int, "Enumeration": int, "String": str}.get(
                kind, lambda t: t.lower() in ("true", "1"))(text)  # fmt: skip
            inputs[key] = ParameterValue(key, kind, value, f"{path} (start value)", var.sourceline)
    except (OSError, KeyError, ValueError, zipfile.BadZipFile, etree.XMLSyntaxError):
        pass
    component = Component(name=name, source=path, source_text=str(path), line=None)
    return SystemDescription(path, name, {name: component}, [], inputs, experiment)


def _input_starts(root) -> list[tuple[Any, str, str]]:
    """(element, FMI 2.0 type name, start text) of each input of a model description that has a start value:
    FMI 2.0 ``ScalarVariable`` with a typed child; FMI 3.0 typed elements (``Float64`` -> ``Real``, by
    :mod:`orchestrator.types`, as the SSP value type of each), whose start is an attribute or, for a String, a
    ``Start`` child.
    An FMI 3.0 input of another type, or an array, is left out here; the archive refuses it when the run loads it."""
    if not root.get("fmiVersion", "").startswith("3"):
        found = []
        for var in root.iterfind("ModelVariables/ScalarVariable[@causality='input']"):
            typed = next((c for c in var if c.tag in VALUE_TYPES and c.get("start") is not None), None)
            if typed is not None:
                found.append((var, typed.tag, typed.get("start")))
        return found
    found = []
    for var in root.iterfind("ModelVariables/*[@causality='input']"):
        start = var.get("start")
        if start is None and var.tag == "String":
            start = next((c.get("value") for c in var if c.tag == "Start"), None)
        known = types.of_fmi3(var.tag)
        if known is None or known.ssp not in VALUE_TYPES or known.name == "Enumeration":
            continue  # a Clock, a Binary (no SSP 1.0 value), an enumeration (its start is a number, not an item)
        if start is not None and not any(c.tag == "Dimension" for c in var):
            found.append((var, known.ssp, start))
    return found


def read_system(path: str | Path) -> SystemDescription:
    """The system a path names: an ``.fmu`` as a system of one component (:func:`single_fmu_system`),
    anything else as an SSP system structure description (:func:`orchestrator.ssp.read_ssd`)."""
    if Path(path).suffix.lower() == ".fmu":
        return single_fmu_system(path)
    return read_ssd(path)
