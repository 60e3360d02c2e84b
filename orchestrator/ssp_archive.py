"""SSP archives (``.ssp``): export a system as other SSP tools read it, and open one as untrusted input.

:func:`export_ssp` writes a standard SSP 1.0 archive of a system: ``SystemStructure.ssd`` at the root, each
FMU once under ``resources/``, and every parameter value where other tools apply them: a parameter set per
component (``resources/<component>.ssv``, names without the component prefix) bound at the component
(libcosim ignores system-level bindings). Every component declares its connectors (name, kind, type, from
the FMU's modelDescription: libcosim and pyssp-standard refuse connections to undeclared ones), and the base
step is written where libcosim reads it (an ``osp:FixedStepAlgorithm`` annotation of the DefaultExperiment)
as well as in our own master annotation; a component's own step (multirate) also goes into libcosim's
``osp:StepSizeHint``. Every component's parameter set carries the same name (``set_name``): Ecos applies a
parameter set only when it is named on its command line (``--parameterSet NAME``).

:class:`SspArchive` opens an ``.ssp`` as :class:`~orchestrator.fmu.FmuArchive` opens an FMU: the zip is
checked before anything is extracted (:func:`orchestrator.fmu.check_entries`), extracted into a private
folder, and its system file may refer to nothing outside that folder.
"""

from __future__ import annotations

import os
import shutil
import tempfile
import zipfile
import zlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from lxml import etree

from . import types
from .errors import FmuLoadError, SystemFileError
from .fmu import check_entries, extract_entries
from .ssp import NS, OSP_NS, ParameterValue, SystemDescription, parameter_overrides, read_ssd, write_ssd, write_ssv

SYSTEM_FILE = "SystemStructure.ssd"
CONNECTOR_KINDS = ("input", "output", "parameter", "calculatedParameter")
SSP_TYPES = types.SSP_VALUE_TYPES


def fmu_connectors(fmu: str | Path) -> list[tuple[str, str, str]]:
    """The connectors of an FMU as an SSP component declares them: (name, kind, type) of every input,
    output, parameter and calculated parameter, in the order of its modelDescription (each FMI 3.0 type as
    the SSP 1.0 type :mod:`orchestrator.types` gives it: Float32 as Real, Int8 as Integer; types SSP 1.0 has
    no connector for are left out)."""
    from fmpy import read_model_description

    md = read_model_description(str(fmu), validate=False)
    out = []
    for var in md.modelVariables:
        known = types.of_fmi3(var.type) if md.fmiVersion.startswith("3") else types.TYPES.get(var.type)
        kind = known.ssp if known is not None else None
        if var.causality in CONNECTOR_KINDS and kind in SSP_TYPES and not getattr(var, "dimensions", None):
            out.append((var.name, var.causality, kind))
    return out


def export_ssp(
    system: str | Path,
    out: str | Path,
    parameter_sets: Sequence[str | Path] = (),
    parameters: Mapping[str, Any] | None = None,
    set_name: str = "default",
) -> Path:
    """Write ``system`` (an ``.ssd``) with the values of its own bindings, then ``parameter_sets`` (system-level
    ``.ssv`` files, later ones win), then ``parameters`` (``{"controller.alpha1_x": 1.0}``) into the SSP archive
    ``out``; returns its path. The FMUs must exist (they are copied into the archive)."""
    description = read_ssd(system)
    values = _values(description, parameter_sets, parameters or {})
    out = Path(out)
    with tempfile.TemporaryDirectory(prefix="auvcosim_ssp_") as tmp:
        root = Path(tmp)
        (root / "resources").mkdir()
        sources: dict[Path, str] = {}  # FMU file -> its entry, each FMU once
        components, connectors, bindings = {}, {}, {}
        for name, component in description.components.items():
            fmu = component.source.resolve()
            if not fmu.is_file():
                raise SystemFileError(f"FMU {component.source_text!r} ({fmu}) not found", file=description.path,
                                      line=component.line, component=name)  # fmt: skip
            if fmu not in sources:
                entry = f"resources/{fmu.name}"
                taken = set(sources.values())
                k = 1
                while entry in taken:
                    k += 1
                    entry = f"resources/{fmu.stem}_{k}{fmu.suffix}"
                shutil.copyfile(fmu, root / entry)
                sources[fmu] = entry
            components[name] = sources[fmu]
            connectors[name] = fmu_connectors(fmu)
            if values.get(name):
                if not _plain_file_name(name):
                    raise SystemFileError(f"component name {name!r} cannot name its parameter set in the archive "
                                          "(resources/<component>.ssv): rename the component", file=description.path,
                                          line=component.line, component=name)  # fmt: skip
                ssv = f"resources/{name}.ssv"
                write_ssv(root / ssv, set_name, {k: v.value for k, v in values[name].items()},
                          f"parameters of component {name} of {description.name}, exported by auv-cosim")  # fmt: skip
                bindings[name] = [ssv]
        exp = description.experiment
        links = [(c.start_element, c.start_connector, c.end_element, c.end_connector) for c in description.connections]
        write_ssd(root / SYSTEM_FILE, description.name, components, links,
                  parameter_sources=bindings, start_time=exp.start_time, stop_time=exp.stop_time,
                  step_size=exp.step_size, algorithm=exp.algorithm, component_steps=exp.component_steps,
                  connectors=connectors)  # fmt: skip
        if exp.component_steps:
            _step_size_hints(root / SYSTEM_FILE, exp.component_steps)
        out.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.write(root / SYSTEM_FILE, SYSTEM_FILE)
            for path in sorted((root / "resources").iterdir()):
                zf.write(path, f"resources/{path.name}")
    return out


def _values(system: SystemDescription, parameter_sets: Sequence[str | Path],
            parameters: Mapping[str, Any]) -> dict[str, dict[str, ParameterValue]]:  # fmt: skip
    """Per component, every value bound to it (its own bindings, the system's, then the extra sets)."""
    extra = parameter_overrides(parameter_sets, parameters)
    out: dict[str, dict[str, ParameterValue]] = {}
    for name in system.components:
        values = system.component_parameters(name)
        prefix = name + "."
        values.update({k[len(prefix) :]: v for k, v in extra.items() if k.startswith(prefix)})
        out[name] = values
    unknown = sorted(k for k in extra if k.split(".", 1)[0] not in system.components or "." not in k)
    if unknown:
        value = extra[unknown[0]]
        raise SystemFileError(f"parameter {unknown[0]!r} names no component of the system", file=value.file,
                              line=value.line)  # fmt: skip
    return out


def _plain_file_name(name: str) -> bool:
    return bool(name) and name not in (".", "..") and not any(c in name for c in "/\\\0:") and len(name.encode()) < 250


def _step_size_hints(ssd: Path, steps: Mapping[str, float]) -> None:
    """libcosim's per-component step: an ``osp:StepSizeHint`` annotation of the component."""
    tree = etree.parse(str(ssd))
    for component in tree.iterfind(".//ssd:Component", NS):
        step = steps.get(component.get("name"))
        if step is None:
            continue
        annotations = etree.SubElement(component, f"{{{NS['ssd']}}}Annotations")
        annotation = etree.SubElement(annotations, f"{{{NS['ssc']}}}Annotation", type="com.opensimulationplatform")
        etree.SubElement(annotation, f"{{{OSP_NS}}}StepSizeHint", value=repr(float(step)))
    tree.write(str(ssd), pretty_print=True, xml_declaration=True, encoding="UTF-8")


class SspArchive:
    """An ``.ssp`` file, checked as untrusted input and extracted into a private folder; :attr:`ssd` is its
    system file. Use as a context manager, or call :meth:`close` (removes the folder)."""

    def __init__(self, path: str | Path, workdir: str | Path | None = None) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise FmuLoadError("SSP archive not found", file=self.path)
        if not zipfile.is_zipfile(self.path):
            raise FmuLoadError("not a zip archive: not an SSP archive", file=self.path)
        self.root = Path(tempfile.mkdtemp(prefix="auvcosim_ssp_", dir=workdir))
        self.warnings: list[str] = []  # what the checks accepted with a warning (an entry packed twice)
        try:
            try:
                with zipfile.ZipFile(self.path) as zf:
                    infos = check_entries(zf, self.path, required=SYSTEM_FILE, what="an SSP archive",
                                          warnings=self.warnings)  # fmt: skip
                    extract_entries(zf, infos, self.root, self.path)
            except (zipfile.BadZipFile, zlib.error, EOFError, NotImplementedError, RuntimeError) as exc:
                raise FmuLoadError(f"damaged archive: {exc}", file=self.path) from None
            except OSError as exc:  # a name too long for this file system, a full disk
                raise FmuLoadError(f"cannot extract the archive: {exc.strerror or exc}", file=self.path) from None
            self.ssd = self.root / SYSTEM_FILE
            self._check_references()
            self.system = read_ssd(self.ssd)
            self._check_inside()
        except BaseException:
            self.close()
            raise

    def _check_references(self) -> None:
        """Every file the system file names (each ``source`` attribute: FMUs, parameter sets) lies inside the
        archive, checked on the names alone before anything they name is opened: nothing outside is read,
        and the error does not tell whether such a file exists."""
        from .ssp import _resolve_source

        try:
            tree = etree.parse(str(self.ssd), etree.XMLParser(resolve_entities=False, no_network=True))
        except (etree.XMLSyntaxError, OSError):
            return  # read_ssd says what is wrong with the file itself
        inside = os.path.normpath(self.root)
        base = self.ssd.parent
        for element in tree.iter():
            source = element.get("source") if isinstance(element.tag, str) else None
            if source is None:
                continue
            path = os.path.normpath(_resolve_source(base, source, self.ssd, element.sourceline))
            if not path.startswith(inside + os.sep):
                raise SystemFileError(
                    f"{source!r} lies outside the archive {self.path.name}: an SSP archive must be self-contained",
                    file=self.path,
                    line=element.sourceline,
                    component=element.get("name") if element.tag.endswith("Component") else None,
                )

    def _check_inside(self) -> None:
        """Every FMU and parameter set the system file names lies inside the archive."""
        root = self.root.resolve()
        named = [(c.source, c.name, c.line) for c in self.system.components.values()]
        values = [*self.system.parameters.values()]
        for c in self.system.components.values():
            values += c.parameters.values()
        named += [(Path(v.file), None, v.line) for v in values]
        for path, component, line in named:
            if root not in Path(path).resolve().parents:
                raise SystemFileError(f"{path} lies outside the archive {self.path.name}: an SSP archive must be "
                                      "self-contained", file=self.path, line=line, component=component)  # fmt: skip

    def close(self) -> None:
        shutil.rmtree(self.root, ignore_errors=True)

    def __enter__(self) -> SspArchive:
        return self

    def __exit__(self, *exc) -> None:
        self.close()
