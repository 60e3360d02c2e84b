"""Build the C twins of the FMUs (``DisturbanceC.fmu``, ``ReferenceC.fmu``, ...) with the machine's gcc, reproducibly.

A C twin is its Python twin's block in C with no Python inside: the same variables, value references,
causalities, variabilities, start values, units and ModelStructure, and the same function of its inputs.
It is three parts: the generic FMI 2.0 co-simulation layer (``fmus/c_fmu/fmi2_layer.c``), the block's glue
(``fmus/<block>_c/*.c``, over the numerical cores of ``fmus/c_core/`` where the block has one) and a
variable table that this builder generates from the Python twin, the one source of the interface: it
builds the Python FMU (``fmus.build``, skipped when current), reads its ``modelDescription.xml`` and writes
both the C twin's ``modelDescription.xml`` (its ModelVariables, ModelStructure, UnitDefinitions and
TypeDefinitions copied element for element) and ``fmu_table.h``/``fmu_table.c`` (layout, names, start values,
and the block's data tables such as the paper's scenes) that the C code compiles with. Nothing of the
interface is typed twice.

gcc compiles against the FMI 2.0 headers that fmpy ships (``fmpy/c-code/``, found in the installed
package). The archive is written like ``fmus/build.py`` writes its own: sorted entries, fixed
timestamps, a GUID derived from the digest of everything that goes in (C sources, generated table, this
builder, the FMI headers, the compiler's identity and flags). That digest is stored in
``resources/auvcosim_build.json``; an FMU whose stored digest matches is not rebuilt.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
import shutil
import subprocess
import sys
import tempfile
import uuid
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree
from xml.etree.ElementTree import Element, SubElement

from .auvfmu import _xml_double
from .build import DEFAULT_DEST, build_fmu, command_line, discover
from .errors import BuildError
from .packaging import (
    BUILD_INFO,
    GUID_NAMESPACE,
    PLATFORM,
    _ask_compiler,
    compiler_identity,
    fmi_headers_dir,
    stored_digest,
    write_deterministic_zip,
)

HERE = Path(__file__).resolve().parent
ENGINE = ("c_fmu/fmu_layer.c", "c_fmu/fmu_layer.h", "c_core/params.c", "c_core/params.h", "c_core/internal.h")
"""The generic co-simulation engine every C twin is compiled with (paths relative to ``fmus/``), with the C
cores' messages it spells numbers with (``auv_format_repr``, Python's repr)."""
API = {"2.0": "c_fmu/fmi2_layer.c", "3.0": "c_fmu/fmi3_layer.c"}
"""The FMI API over the engine, by FMI version: a twin is compiled with one."""
FMI_VERSIONS = tuple(API)
TABLE_HEADER, TABLE_SOURCE = "fmu_table.h", "fmu_table.c"
BUILD_DESCRIPTION = "buildDescription.xml"
PLATFORMS = {
    "2.0": {"linux64": "linux64", "win64": "win64"},
    "3.0": {"linux64": "x86_64-linux", "win64": "x86_64-windows"},
}
"""The binaries/ folder of each target (named as in FMI 2.0) in each FMI version (FMI 3.0 section 2.5.1.1)."""

# -ffp-contract=off: no fused multiply-add, so every operation rounds as in the Python model.
# -fvisibility=hidden: only the fmi2* functions (declared FMI2_Export by the headers) are exported.
CFLAGS = (
    "-std=c99",
    "-O2",
    "-fPIC",
    "-shared",
    "-fvisibility=hidden",
    "-ffp-contract=off",
    "-Wall",
    "-Wextra",
    "-Werror",
)
LDLIBS = ("-lm",)
WINDOWS_COMPILER = "x86_64-w64-mingw32-gcc"
"""The MinGW-w64 cross compiler (Debian's gcc-mingw-w64-x86-64, ``make os-deps``) that builds the win64 DLLs."""
# -static: libgcc (and winpthread, were it used) linked in, so the DLL imports only KERNEL32 and msvcrt;
# --no-insert-timestamp: no link time in the PE header, so the DLL is reproducible byte for byte. No
# -fvisibility: a DLL exports what is declared __declspec(dllexport), the fmi* functions only.
WINDOWS_CFLAGS = ("-std=c99", "-O2", "-shared", "-ffp-contract=off", "-Wall", "-Wextra", "-Werror", "-static")
WINDOWS_LDLIBS = ("-lm", "-Wl,--no-insert-timestamp")
WINDOWS_MISSING = (
    f"win64: the MinGW-w64 cross compiler {WINDOWS_COMPILER} is not on PATH, so the C twins carry linux64 "
    "binaries only; install it with `make os-deps` (apt-get install gcc-mingw-w64-x86-64) and rebuild"
)

LOG_CATEGORIES = (
    ("logStatusWarning", "Status queries the FMU cannot answer (fmi2Discard)"),
    ("logStatusError", "Errors: always passed to the logger, naming the instance, the function and the time"),
    ("logCalls", "Lifecycle calls: instantiate, initialization, terminate, reset, FMU state, free"),
)
COPIED_ELEMENTS = ("UnitDefinitions", "TypeDefinitions", "DefaultExperiment", "ModelVariables", "ModelStructure")
"""What the C twin's modelDescription takes from its Python twin unchanged (in the schema's order, with the
C twin's own CoSimulation before and LogCategories after the type definitions)."""

CAUSALITIES = {"parameter": "FMU_PARAMETER", "input": "FMU_INPUT", "output": "FMU_OUTPUT"}
VARIABILITIES = {"fixed": "FMU_FIXED", "tunable": "FMU_TUNABLE", "discrete": "FMU_DISCRETE",
                 "continuous": "FMU_CONTINUOUS"}  # fmt: skip
TYPES = {"Real": "FMU_REAL", "Integer": "FMU_INTEGER", "Boolean": "FMU_BOOLEAN", "String": "FMU_STRING"}


@dataclass(frozen=True)
class Variable:
    """One scalar variable as the Python twin declares it; ``start`` is the XML text (None if absent)."""

    name: str
    vr: int
    type: str
    causality: str
    variability: str
    description: str
    start: str | None = None
    initial: str | None = None


@dataclass(frozen=True)
class CTwin:
    """One C twin: its model identifier, its Python twin and what it is compiled from.

    ``sources`` are C files (and headers) relative to ``fmus/``, compiled with the layer and the table;
    ``blocks`` are runs of variables the glue addresses as ``VR_<first> + k`` (checked consecutive here);
    ``clock`` is the communication-point tolerance (relative, and the time below which it is absolute);
    ``data`` returns more generated C: (declarations for fmu_table.h, definitions for fmu_table.c).
    """

    model_identifier: str
    python_twin: str
    sources: tuple[str, ...]
    blocks: tuple[tuple[str, ...], ...] = ()
    clock: tuple[str, str] = ("1e-12", "1.0")
    data: Callable[[], tuple[str, str]] | None = field(default=None, compare=False)
    fmi_version: str = "2.0"

    @property
    def filename(self) -> str:
        return f"{self.model_identifier}.fmu"

    @property
    def layer(self) -> tuple[str, ...]:
        """The engine and the FMI API of this twin's version (paths relative to ``fmus/``)."""
        return (*ENGINE, API[self.fmi_version])

    @property
    def c_files(self) -> list[str]:
        """The translation units, in compile order: the layer, the table, the block's sources."""
        return [*(s for s in (*self.layer, TABLE_SOURCE, *self.sources) if s.endswith(".c"))]


# ---------------------------------------------------------------------------------------- the twins
def _disturbance_data() -> tuple[str, str]:
    return (
        "/* Upper bound on noise_components: each step evaluates 6 N sines, and the tables take 56 N bytes. */\n"
        f"#define MAX_NOISE_COMPONENTS {MAX_NOISE_COMPONENTS}\n",
        "",
    )


MAX_NOISE_COMPONENTS = 100_000


def _scene_data() -> tuple[str, str]:
    """The paper's scenes of ``auv_core/data/scenes.toml`` as the C core's AuvSceneTable (fmus/c_core/reference.h)."""
    from auv_core.names import COORDINATES
    from auv_core.reference import COEFFICIENTS, available_scenes, scene

    entries = []
    for number in available_scenes():
        fields = [f".scene = {number}"]
        for name, coordinate in zip(COORDINATES, scene(number).coordinates, strict=True):
            fields += [f".{name}_d_{key} = {_c_double(float(getattr(coordinate, key)))}" for key in COEFFICIENTS]
        entries.append("    {" + ", ".join(fields) + "},")
    header = '#include "reference.h"\n\nextern const AuvSceneTable fmu_scene_table; /* scenes.toml */\n'
    source = (
        f"static const AuvReferenceParams scenes[{len(entries)}] = {{\n" + "\n".join(entries) + "\n};\n"
        f"const AuvSceneTable fmu_scene_table = {{{len(entries)}, scenes}};\n"
    )
    return header, source


def _names(pattern: str, keys) -> tuple[str, ...]:
    return tuple(pattern.format(k) for k in keys)


def _core(glue: str) -> tuple[str, ...]:
    """A block's glue over the C cores: the glue, the parameter helper and every file of fmus/c_core/ (those
    the layer brings are not listed twice)."""
    core = sorted(p.relative_to(HERE).as_posix() for p in (HERE / "c_core").glob("*.[ch]"))
    core = [c for c in core if c not in ENGINE]
    if not any(c.endswith(".c") for c in core):
        raise BuildError(f"the C cores are missing: no .c file in {HERE / 'c_core'}")
    return (glue, "c_fmu/core_glue.c", "c_fmu/core_glue.h", *core)


FMI3_SUFFIX = "3"
"""An FMI 3.0 twin's model identifier is its FMI 2.0 twin's with this suffix (AuvPlantC3): both can sit in one
folder, one system file and one process."""


def c_twins(fmi_version: str | None = None) -> dict[str, CTwin]:
    """Every C twin of the project, by model identifier: the FMI 2.0 and the FMI 3.0 twin of each block (the
    same sources, interface and numbers), or those of one ``fmi_version``."""
    if fmi_version is not None and fmi_version not in API:
        raise BuildError(f"no FMI version {fmi_version!r} for the C twins (have {', '.join(API)})")
    from auv_core.control.common import MEASURED, REFERENCE
    from auv_core.control.registry import controllers
    from auv_core.names import AXES, COORDINATES
    from auv_core.params import STATE_NAMES
    from auv_core.reference import COEFFICIENTS

    disturbance_keys = ("amplitude", "omega", "phase", "bias", "noise_rms")
    twins = (
        CTwin(
            "DisturbanceC",
            "Disturbance",
            ("disturbance_c/disturbance.c",),
            blocks=(
                tuple(f"{key}_{a}" for a in AXES for key in disturbance_keys),
                _names("tau_d_{}", AXES),
            ),
            clock=("(4.0 * DBL_EPSILON)", "0.0"),  # as DisturbanceC always had: a few ulps
            data=_disturbance_data,
        ),
        CTwin(
            "ReferenceC",
            "Reference",
            _core("reference_c/reference_fmu.c"),
            blocks=(
                tuple(f"{c}_d_{key}" for c in COORDINATES for key in COEFFICIENTS),
                _names("{}_d", COORDINATES) + _names("{}_d_dot", COORDINATES) + _names("{}_d_ddot", COORDINATES),
            ),
            data=_scene_data,
        ),
        CTwin(
            "AuvPlantC",
            "AuvPlant",
            _core("auv_plant_c/plant_fmu.c"),
            blocks=(_names("tau_{}", AXES), _names("tau_d_{}", AXES), STATE_NAMES, _names("tau_applied_{}", AXES)),
        ),
        *(  # every controller of the registry (auv_core/data/controllers.toml) with c_twin = true
            CTwin(
                f"{c.fmu}C",
                c.fmu,
                _core(f"controllers_c/{c.kind}_fmu.c") + ("controllers_c/controller_glue.h",),
                blocks=(
                    MEASURED,
                    REFERENCE,
                    _names("tau_{}", AXES),
                    *([_names("{}_d", AXES)] if "u_d" in c.module.OUTPUT_DEPENDENCIES else []),
                ),
            )
            for c in controllers().values()
            if c.c_twin
        ),
    )
    twins += tuple(dataclasses.replace(t, model_identifier=t.model_identifier + FMI3_SUFFIX, fmi_version="3.0")
                   for t in twins)  # fmt: skip
    return {t.model_identifier: t for t in twins if fmi_version in (None, t.fmi_version)}


# ------------------------------------------------------------------------ the Python twin's interface
def python_model_description(twin: CTwin, dest_dir: Path) -> Element:
    """The Python twin's modelDescription, building (or finding current) its FMU in ``dest_dir``."""
    import zipfile

    sources = {s.model_identifier: s for s in discover()}
    if twin.python_twin not in sources:
        raise BuildError(f"{twin.model_identifier}: no Python FMU {twin.python_twin!r} under {HERE}")
    path, _ = build_fmu(sources[twin.python_twin], dest_dir)
    with zipfile.ZipFile(path) as zf:
        return ElementTree.fromstring(zf.read("modelDescription.xml"))


def model_variables(root: Element, where: str) -> list[Variable]:
    """The ScalarVariables of a modelDescription, checked to be what the C layer supports."""
    out = []
    for k, sv in enumerate(root.iter("ScalarVariable")):
        typed = [child for child in sv if child.tag in TYPES]
        if len(typed) != 1:
            raise BuildError(f"{where}: variable {sv.get('name')!r} has no single Real/Integer/Boolean/String element")
        v = Variable(
            name=sv.get("name"),
            vr=int(sv.get("valueReference")),
            type=typed[0].tag,
            causality=sv.get("causality", "local"),
            variability=sv.get("variability", "continuous"),
            description=sv.get("description", ""),
            start=typed[0].get("start"),
            initial=sv.get("initial"),
        )
        if v.vr != k:
            raise BuildError(f"{where}: variable {v.name} has value reference {v.vr}, expected {k} (listed in order)")
        if v.causality not in CAUSALITIES or v.variability not in VARIABILITIES:
            raise BuildError(
                f"{where}: variable {v.name} is {v.causality}/{v.variability}; the C layer supports "
                f"causality {'/'.join(CAUSALITIES)} and variability {'/'.join(VARIABILITIES)}"
            )
        if not v.name.replace("_", "a").isalnum() or not v.name[0].isalpha():
            raise BuildError(f"{where}: variable name {v.name!r} is not a C identifier (needed for VR_{v.name})")
        out.append(v)
    return out


def feedthrough(root: Element) -> bool:
    """Whether any output depends on an input at the same instant (ModelStructure/Outputs)."""
    outputs = root.find("ModelStructure/Outputs")
    return outputs is not None and any((u.get("dependencies") or "").strip() for u in outputs)


# ----------------------------------------------------------------------------------- generated C
def _c_double(x: float) -> str:
    """A double as C text that reads back exactly (math.h's NAN and INFINITY for the special values)."""
    text = _xml_double(x)
    return {"NaN": "NAN", "INF": "INFINITY", "-INF": "-INFINITY"}.get(text, text)


def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def _start_real(v: Variable) -> str:
    return _c_double(float(v.start)) if v.type == "Real" and v.start is not None else "0.0"


def _start_integer(v: Variable) -> str:
    if v.start is None or v.type not in ("Integer", "Boolean"):
        return "0"
    if v.type == "Boolean":
        return "1" if v.start in ("true", "1") else "0"
    return str(int(v.start))


def _check_blocks(twin: CTwin, variables: list[Variable]) -> None:
    vr = {v.name: v.vr for v in variables}
    for block in twin.blocks:
        missing = [n for n in block if n not in vr]
        if missing:
            raise BuildError(f"{twin.model_identifier}: the Python twin has no variable(s) {missing}")
        refs = [vr[n] for n in block]
        if refs != list(range(refs[0], refs[0] + len(refs))):
            raise BuildError(
                f"{twin.model_identifier}: variables {block[0]} ... {block[-1]} must have consecutive value "
                f"references (the C glue addresses them as VR_{block[0]} + k), found {refs}"
            )


def generated_table(twin: CTwin, variables: list[Variable], has_feedthrough: bool, guid: str) -> tuple[str, str]:
    """``fmu_table.h`` and ``fmu_table.c``: GUID, layout, names and start values for the layer and the glue."""
    _check_blocks(twin, variables)
    strings = [v for v in variables if v.type == "String"]
    slot = {v.name: k for k, v in enumerate(strings)}
    data_h, data_c = twin.data() if twin.data is not None else ("", "")
    origin = f"Generated by fmus/build_c.py from {twin.python_twin}.fmu: do not edit."
    header = [
        f"/* {origin} */",
        "#ifndef FMU_TABLE_H",
        "#define FMU_TABLE_H",
        "",
        f'#define FMU_MODEL_NAME "{twin.model_identifier}"',
        f'#define FMU_GUID "{guid}"',
        f"#define FMU_N_VARIABLES {len(variables)}",
        f"#define FMU_N_STRING_SLOTS {len(strings)}",
        f"#define FMU_FEEDTHROUGH {int(has_feedthrough)}",
        f"#define FMU_CLOCK_TOLERANCE {twin.clock[0]}",
        f"#define FMU_CLOCK_FLOOR {twin.clock[1]}",
        "",
        "/* Value references by variable name. */",
        *(f"#define VR_{v.name} {v.vr}" for v in variables),
        "",
        data_h.rstrip(),
        "",
        "#endif",
        "",
    ]
    source = [
        f"/* {origin} */",
        "#include <math.h>",
        "",
        '#include "fmu_layer.h"',
        "",
        "const FmuVariable fmu_variables[FMU_N_VARIABLES] = {",
        *(
            f'    {{"{v.name}", {TYPES[v.type]}, {CAUSALITIES[v.causality]}, {VARIABILITIES[v.variability]}, '
            f"{slot.get(v.name, -1)}}},"
            for v in variables
        ),
        "};",
        "",
        "const double fmu_real_start[FMU_N_VARIABLES] = {",
        *(f"    {_start_real(v)}, /* {v.name} */" for v in variables),
        "};",
        "",
        "const int32_t fmu_integer_start[FMU_N_VARIABLES] = {",
        *(f"    {_start_integer(v)}, /* {v.name} */" for v in variables),
        "};",
        "",
        "const char *const fmu_string_start[FMU_N_STRING_SLOTS > 0 ? FMU_N_STRING_SLOTS : 1] = {",
        *(f"    {_c_string(v.start or '')}, /* {v.name} */" for v in strings),
        *(['    ""'] if not strings else []),
        "};",
        "",
        data_c.rstrip(),
        "",
    ]
    return "\n".join(header), "\n".join(source)


# ------------------------------------------------------------------------------- modelDescription
def model_description(twin: CTwin, python_root: Element, guid: str) -> bytes:
    """The C twin's ``modelDescription.xml``: the Python twin's interface, this FMU's capabilities."""
    if twin.fmi_version == "3.0":
        return fmi3_model_description(twin, python_root, guid)
    root = Element("fmiModelDescription", dict(python_root.attrib))
    root.attrib.pop("generationDateAndTime", None)
    root.set("modelName", twin.model_identifier)
    root.set("guid", guid)
    root.set("generationTool", "auv-cosim fmus/build_c.py")
    root.set("description", f"{python_root.get('description', twin.python_twin)} (in C)")
    cs = SubElement(
        root,
        "CoSimulation",
        modelIdentifier=twin.model_identifier,
        needsExecutionTool="false",
        canHandleVariableCommunicationStepSize="true",
        canInterpolateInputs="false",
        maxOutputDerivativeOrder="0",
        canRunAsynchronuously="false",
        canBeInstantiatedOnlyOncePerProcess="false",
        canNotUseMemoryManagementFunctions="true",
        canGetAndSetFMUstate="true",
        canSerializeFMUstate="true",
        providesDirectionalDerivative="false",
    )
    files = SubElement(cs, "SourceFiles")
    for name in twin.c_files:
        SubElement(files, "File", name=Path(name).name)
    for tag in COPIED_ELEMENTS:
        if tag == "DefaultExperiment":
            categories = SubElement(root, "LogCategories")
            for name, description in LOG_CATEGORIES:
                SubElement(categories, "Category", name=name, description=description)
        node = python_root.find(tag)
        if node is not None:
            root.append(copy.deepcopy(node))
    ElementTree.indent(root, space="  ")
    return ElementTree.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}
"""The FMI 3.0 element that carries each FMI 2.0 type of the Python twin."""
FMI3_TYPE_ATTRIBUTES = ("declaredType", "quantity", "unit", "displayUnit", "relativeQuantity", "min", "max", "nominal",
                        "unbounded", "start", "reinit")  # fmt: skip


def _xml_bool(value: bool) -> str:
    return "true" if value else "false"


def fmi3_model_description(twin: CTwin, python_root: Element, guid: str) -> bytes:
    """The FMI 3.0 twin's ``modelDescription.xml``, translated element for element from the Python twin's FMI
    2.0 one: the same variables (value references, causalities, variabilities, ``initial``, start values,
    descriptions, units, min/max), Float64 for Real and Int32 for Integer, the same units, default experiment
    and ModelStructure (FMI 2.0's 1-based indices become value references), and the independent variable
    ``time`` FMI 3.0 requires, after them."""
    where = f"{twin.python_twin}.fmu (Python twin of {twin.model_identifier})"
    attributes = {k: v for k, v in python_root.attrib.items()
                  if k not in ("fmiVersion", "guid", "generationDateAndTime", "numberOfEventIndicators")}  # fmt: skip
    root = Element("fmiModelDescription", {"fmiVersion": "3.0", **attributes})
    root.set("modelName", twin.model_identifier)
    root.set("instantiationToken", guid)
    root.set("generationTool", "auv-cosim fmus/build_c.py")
    root.set("description", f"{python_root.get('description', twin.python_twin)} (in C, FMI 3.0)")
    SubElement(
        root,
        "CoSimulation",
        modelIdentifier=twin.model_identifier,
        needsExecutionTool="false",
        canBeInstantiatedOnlyOncePerProcess="false",
        canGetAndSetFMUState="true",
        canSerializeFMUState="true",
        providesDirectionalDerivatives="false",
        providesAdjointDerivatives="false",
        providesPerElementDependencies="false",
        canHandleVariableCommunicationStepSize="true",
        maxOutputDerivativeOrder="0",
        providesIntermediateUpdate="false",
        mightReturnEarlyFromDoStep="false",
        canReturnEarlyAfterIntermediateUpdate="false",
        hasEventMode="false",
        providesEvaluateDiscreteStates="false",
    )
    units = python_root.find("UnitDefinitions")
    if units is not None:  # Unit, BaseUnit and DisplayUnit read the same in FMI 3.0
        root.append(copy.deepcopy(units))
    types = python_root.find("TypeDefinitions")
    if types is not None and len(types):
        out = SubElement(root, "TypeDefinitions")
        for simple in types:
            typed = [c for c in simple if c.tag in FMI3_TYPES]
            if not typed:
                raise BuildError(f"{where}: type {simple.get('name')!r} has no Real/Integer/Boolean/String element")
            SubElement(out, f"{FMI3_TYPES[typed[0].tag]}Type", {**simple.attrib, **typed[0].attrib})
    categories = SubElement(root, "LogCategories")
    for name, description in LOG_CATEGORIES:
        SubElement(categories, "Category", name=name, description=description)
    experiment = python_root.find("DefaultExperiment")
    if experiment is not None:
        root.append(copy.deepcopy(experiment))
    variables = SubElement(root, "ModelVariables")
    vr_of_index = {}
    for index, sv in enumerate(python_root.iter("ScalarVariable"), start=1):
        vr_of_index[str(index)] = sv.get("valueReference")
        typed = next(c for c in sv if c.tag in FMI3_TYPES)
        element = SubElement(variables, FMI3_TYPES[typed.tag])
        for key in ("name", "valueReference", "description", "causality", "variability", "initial"):
            if sv.get(key) is not None:
                element.set(key, sv.get(key))
        for key in FMI3_TYPE_ATTRIBUTES:
            if typed.get(key) is not None and not (typed.tag == "String" and key == "start"):
                element.set(key, typed.get(key))
        if typed.get("derivative") is not None:
            raise BuildError(f"{where}: variable {sv.get('name')!r} is a derivative: the C twins have no states")
        if typed.tag == "String" and typed.get("start") is not None:
            SubElement(element, "Start", value=typed.get("start"))
    # FMI 3.0 requires exactly one independent variable; it takes the first free value reference (the table's
    # FMU_N_VARIABLES), which fmi3GetFloat64 answers with the FMU's time.
    time = SubElement(variables, "Float64", name="time", valueReference=str(len(vr_of_index)),
                      causality="independent", variability="continuous", description="simulation time [s]")  # fmt: skip
    if units is not None and any(u.get("name") == "s" for u in units):
        time.set("unit", "s")

    def refs(indices: str | None) -> str | None:
        return None if indices is None else " ".join(vr_of_index[i] for i in indices.split())

    structure = SubElement(root, "ModelStructure")
    for group, tag in (("Outputs", "Output"), ("Derivatives", "ContinuousStateDerivative"),
                       ("InitialUnknowns", "InitialUnknown")):  # fmt: skip
        for unknown in python_root.iterfind(f"ModelStructure/{group}/Unknown"):
            element = SubElement(structure, tag, valueReference=vr_of_index[unknown.get("index")])
            if unknown.get("dependencies") is not None:
                element.set("dependencies", refs(unknown.get("dependencies")))
            if unknown.get("dependenciesKind") is not None:
                element.set("dependenciesKind", unknown.get("dependenciesKind"))
    ElementTree.indent(root, space="  ")
    return ElementTree.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def build_description(twin: CTwin) -> bytes:
    """``sources/buildDescription.xml`` (FMI 3.0 section 2.5.1.3): one C99 source file set, the flat
    ``sources/`` folder as include directory, libm; the FMI 3.0 headers are the importer's."""
    root = Element("fmiBuildDescription", fmiVersion="3.0")
    description = "Portable C99 with libc and libm only (fmus/build_c.py; docs/C_FMU.md)"
    config = SubElement(root, "BuildConfiguration", modelIdentifier=twin.model_identifier, description=description)
    files = SubElement(config, "SourceFileSet", language="C99")
    for name in twin.c_files:
        SubElement(files, "SourceFile", name=Path(name).name)
    SubElement(files, "IncludeDirectory", name=".")
    SubElement(config, "Library", name="m", description="the C math library (sin, cos, exp, sqrt, ...)")
    ElementTree.indent(root, space="  ")
    return ElementTree.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


# ------------------------------------------------------------------------------------- compiling
def windows_compiler_identity(compiler: str = WINDOWS_COMPILER) -> str | None:
    """``<--version> / <target>`` of the MinGW-w64 cross compiler, or None if it is not installed (the twins
    are then built for linux64 only, and :func:`build_c_fmus` says so); BuildError if it does not run or
    targets anything but 64-bit Windows."""
    path = shutil.which(compiler)
    if path is None:
        return None
    try:
        version, target = _ask_compiler(path)
    except (OSError, subprocess.CalledProcessError) as exc:
        raise BuildError(f"C compiler {path} does not run: {exc}") from exc
    if not target.startswith("x86_64") or "mingw" not in target:
        raise BuildError(f"{compiler} is to build the win64 DLLs, but {path} targets {target!r}")
    return f"{version.splitlines()[0].strip()} / {target}"


def source_files(twin: CTwin) -> dict[str, bytes]:
    """The hand-written C files of a twin (layer and block), by their flat name in ``sources/``."""
    out: dict[str, bytes] = {}
    for rel in (*twin.layer, *twin.sources):
        path = HERE / rel
        if not path.is_file():
            raise BuildError(f"{twin.model_identifier}: source file {path} is missing")
        if path.name in out or path.name in (TABLE_HEADER, TABLE_SOURCE):
            raise BuildError(f"{twin.model_identifier}: two source files are named {path.name}")
        out[path.name] = path.read_bytes()
    return out


def source_digest(twin: CTwin, files: dict[str, bytes], table: tuple[str, str], xml: bytes, compiler_id: str,
                  headers: Path, windows_id: str | None = None) -> str:  # fmt: skip
    """Digest of everything that determines the FMU's bytes (the table and XML with a placeholder GUID); with
    the cross compiler's identity when the archive carries win64 binaries."""
    h = hashlib.sha256()
    h.update(f"{twin.model_identifier} {PLATFORM}\n{compiler_id}\n{json.dumps([*CFLAGS, *LDLIBS])}\n".encode())
    if windows_id is not None:
        h.update(f"win64\n{windows_id}\n{json.dumps([*WINDOWS_CFLAGS, *WINDOWS_LDLIBS])}\n".encode())
    for name, content in sorted(files.items()):
        h.update(name.encode() + b"\0" + hashlib.sha256(content).digest())
    for path in (
        Path(__file__).resolve(),
        HERE / "build.py",
        HERE / "packaging.py",
        *sorted(headers.glob(f"fmi{twin.fmi_version[0]}*.h")),
    ):
        h.update(path.name.encode() + b"\0" + hashlib.sha256(path.read_bytes()).digest())
    for part in (*table, xml.decode()):
        h.update(hashlib.sha256(part.encode()).digest())
    return h.hexdigest()


def compile_command(twin: CTwin, headers: Path | str, compiler: str = "gcc", target: str = PLATFORM) -> list[str]:
    """The gcc command that builds the twin's library for ``target`` (linux64, or win64 with MinGW-w64) in a
    folder holding its flat sources."""
    names = [Path(f).name for f in twin.c_files]
    if target == "win64":
        output = f"{twin.model_identifier}.dll"
        return [compiler, *WINDOWS_CFLAGS, "-I.", f"-I{headers}", *names, "-o", output, *WINDOWS_LDLIBS]
    return [compiler, *CFLAGS, "-I.", f"-I{headers}", *names, "-o", f"{twin.model_identifier}.so", *LDLIBS]


def _compile(work: Path, headers: Path, compiler: str, twin: CTwin, target: str = PLATFORM) -> bytes:
    """Compile a twin in ``work`` (relative paths, so no build folder leaks into the binary)."""
    cmd = compile_command(twin, headers, compiler, target)
    proc = subprocess.run(cmd, cwd=work, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(
            f"{compiler} failed to compile {twin.model_identifier} for {target} ({' '.join(cmd)}):\n"
            f"{proc.stdout}{proc.stderr}"
        )
    return (work / cmd[cmd.index("-o") + 1]).read_bytes()


# ------------------------------------------------------------------------------------------ build
GUID_PLACEHOLDER = "{00000000-0000-0000-0000-000000000000}"


def build_c_fmu(
    twin: CTwin | str,
    dest_dir: Path | str = DEFAULT_DEST,
    force: bool = False,
    compiler: str = "gcc",
    windows_compiler: str | None = WINDOWS_COMPILER,
) -> tuple[Path, bool]:
    """Build one C twin (a :class:`CTwin` or its model identifier) into ``dest_dir``; return its path and
    whether it was (re)built. Its Python twin is built (or found current) in ``dest_dir`` first. The archive
    carries the linux64 binary, and the win64 DLL when ``windows_compiler`` (MinGW-w64) is installed (None:
    linux64 only)."""
    import fmpy

    if isinstance(twin, str):
        twins = c_twins()
        if twin not in twins:
            raise BuildError(f"no C twin {twin!r} (have: {', '.join(twins)})")
        twin = twins[twin]
    dest_dir = Path(dest_dir)
    dest = dest_dir / twin.filename
    compiler_id = compiler_identity(compiler, f"{twin.filename} (fmus/*_c/)")
    windows_id = windows_compiler_identity(windows_compiler) if windows_compiler else None
    headers = fmi_headers_dir()
    python_root = python_model_description(twin, dest_dir)
    where = f"{twin.python_twin}.fmu (Python twin of {twin.model_identifier})"
    variables = model_variables(python_root, where)
    has_feedthrough = feedthrough(python_root)
    files = source_files(twin)
    digest = source_digest(
        twin,
        files,
        generated_table(twin, variables, has_feedthrough, GUID_PLACEHOLDER),
        model_description(twin, python_root, GUID_PLACEHOLDER),
        compiler_id,
        headers,
        windows_id,
    )
    if not force and dest.exists() and stored_digest(dest) == digest:
        return dest, False
    guid = "{" + str(uuid.uuid5(GUID_NAMESPACE, digest)) + "}"
    table_h, table_c = generated_table(twin, variables, has_feedthrough, guid)
    sources = {**files, TABLE_HEADER: table_h.encode(), TABLE_SOURCE: table_c.encode()}
    with tempfile.TemporaryDirectory(prefix="auvcosim_build_c_") as tmp:
        work = Path(tmp)
        for name, content in sources.items():
            (work / name).write_bytes(content)
        library = _compile(work, headers, compiler, twin)
        dll = _compile(work, headers, windows_compiler, twin, "win64") if windows_id else None
    info = {
        "model_identifier": twin.model_identifier,
        "python_twin": twin.python_twin,
        "source_digest": digest,
        "compiler": compiler_id,
        "flags": [*CFLAGS, *LDLIBS],
        "compile": " ".join(compile_command(twin, "<fmpy>/c-code")),
        "fmi_headers": f"fmpy {fmpy.__version__} c-code",
        "interface_from": f"{twin.python_twin}.fmu modelDescription.xml",
        **(
            {
                "win64": {
                    "compiler": windows_id,
                    "flags": [*WINDOWS_CFLAGS, *WINDOWS_LDLIBS],
                    "compile": " ".join(compile_command(twin, "<fmpy>/c-code", WINDOWS_COMPILER, "win64")),
                }
            }
            if windows_id
            else {}
        ),  # fmt: skip
    }
    platforms = PLATFORMS[twin.fmi_version]
    entries = {
        "modelDescription.xml": model_description(twin, python_root, guid),
        f"binaries/{platforms[PLATFORM]}/{twin.model_identifier}.so": library,
        **({f"binaries/{platforms['win64']}/{twin.model_identifier}.dll": dll} if dll is not None else {}),
        **{f"sources/{name}": content for name, content in sources.items()},
        **({f"sources/{BUILD_DESCRIPTION}": build_description(twin)} if twin.fmi_version == "3.0" else {}),
        BUILD_INFO: (json.dumps(info, indent=2, sort_keys=True) + "\n").encode(),
    }
    dest_dir.mkdir(parents=True, exist_ok=True)
    write_deterministic_zip(entries, dest)
    return dest, True


def build_c_fmus(
    dest_dir: Path | str = DEFAULT_DEST,
    force: bool = False,
    log: Callable[[str], object] | None = print,
    compiler: str = "gcc",
    jobs: int = 2,
) -> list[Path]:
    """Build every C twin of the project, FMI 2.0 and 3.0, into ``dest_dir`` (their Python twins too, when not
    current) for linux64, and for win64 where MinGW-w64 is installed (``log`` says when it is not); return
    their paths."""
    from concurrent.futures import ThreadPoolExecutor

    if log is not None and windows_compiler_identity() is None:
        log(f"note: {WINDOWS_MISSING}")
    twins = list(c_twins().values())
    for twin in {t.python_twin: t for t in twins}.values():  # the Python twins first, one at a time (shared)
        python_model_description(twin, Path(dest_dir))
    # The compilers are processes: two twins at a time halve the build on two cores (each writes its own file).
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        built = list(pool.map(lambda twin: build_c_fmu(twin, dest_dir, force, compiler), twins))
    for path, rebuilt in built:
        if log is not None:
            log(f"{'built' if rebuilt else 'up to date'}: {path}")
    return [path for path, _ in built]


def main(argv: list[str] | None = None) -> int:
    return command_line("python -m fmus.build_c", __doc__.splitlines()[0], build_c_fmus, argv)


if __name__ == "__main__":
    sys.exit(main())
