"""Build the C FMU ``DisturbanceC.fmu`` (``fmus/disturbance_c/``) with the machine's gcc, reproducibly.

The FMU is a drop-in replacement for the pythonfmu ``Disturbance.fmu``: same variables, value
references, causalities, variabilities and start values, and the same function of time. What the C code
needs from the data (the variable table, the start values of ``auv_core/data/disturbances.toml``
``[paper]`` and the GUID) is generated here at build time into ``disturbance_model.h``, next to the
``modelDescription.xml`` generated from the same table, so nothing is typed twice.

gcc compiles against the FMI 2.0 headers that fmpy ships (``fmpy/c-code/``, found in the installed
package). The archive is written like ``fmus/build.py`` writes its own: sorted entries, fixed
timestamps, a GUID derived from the digest of everything that goes in (C source, generated table,
this builder, the FMI headers, the compiler's identity and flags). That digest is stored in
``resources/auvcosim_build.json``; an FMU whose stored digest matches is not rebuilt.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import struct
import subprocess
import sys
import tempfile
import uuid
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from xml.etree import ElementTree
from xml.etree.ElementTree import Element, SubElement

from .build import (
    BUILD_INFO,
    DEFAULT_DEST,
    GUID_NAMESPACE,
    BuildError,
    command_line,
    stored_digest,
    write_deterministic_zip,
)

HERE = Path(__file__).resolve().parent
SOURCE_DIR = HERE / "disturbance_c"
C_SOURCE = SOURCE_DIR / "disturbance.c"
GENERATED_HEADER = "disturbance_model.h"
MODEL_IDENTIFIER = "DisturbanceC"
PRESET = "paper"
PLATFORM = "linux64"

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

KEYS = ("amplitude", "omega", "phase", "bias", "noise_rms")
"""The per-axis coefficients in value-reference order (vr = len(KEYS) * axis + key), as in the Python FMU."""
MAX_NOISE_COMPONENTS = 100_000
"""Upper bound on ``noise_components``: each step evaluates 6 N sines, and the tables take 56 N bytes."""

LOG_CATEGORIES = (
    ("logStatusWarning", "Status queries the FMU cannot answer (fmi2Discard)"),
    ("logStatusError", "Errors: always passed to the logger, naming the instance, the function and the time"),
    ("logCalls", "Lifecycle calls: instantiate, initialization, terminate, reset, FMU state, free"),
)


@dataclass(frozen=True)
class Variable:
    """One scalar variable of the FMU; ``vr`` is its value reference (and its index - 1)."""

    name: str
    vr: int
    type: str
    causality: str
    variability: str
    description: str
    start: float | int | None = None
    initial: str | None = None


def model_variables(preset: str = PRESET) -> list[Variable]:
    """The variable table, with start values from ``disturbance_preset(preset)``."""
    from auv_core.disturbance import disturbance_preset
    from auv_core.names import AXES
    from auv_core.names import FORCE_UNITS as UNITS

    params = disturbance_preset(preset)
    out: list[Variable] = []

    def add(name, kind, causality, variability, description, start=None, initial=None):
        out.append(Variable(name, len(out), kind, causality, variability, description, start, initial))

    for j, axis in enumerate(AXES):
        unit = UNITS[axis]
        for key, unit_of in zip(KEYS, (unit, "rad/s", "rad", unit, unit), strict=True):
            description = f"{key.replace('_', ' ')} of tau_d_{axis} [{unit_of}]"
            add(f"{key}_{axis}", "Real", "parameter", "fixed", description, float(getattr(params, key)[j]))
    add("noise_bandwidth", "Real", "parameter", "fixed", "highest noise frequency [rad/s]", params.noise_bandwidth)
    add("noise_components", "Integer", "parameter", "fixed", "sinusoids in the noise sum [-]", params.noise_components)
    add("seed", "Integer", "parameter", "fixed", "seed of the noise phases [-]", params.seed)
    for axis in AXES:
        add(
            f"tau_d_{axis}",
            "Real",
            "output",
            "continuous",
            f"disturbance, {axis} axis [{UNITS[axis]}]",
            None,
            "calculated",
        )
    return out


def _layout(variables: list[Variable]) -> dict[str, int]:
    """The value references the C code relies on, checked against the table."""
    from auv_core.names import AXES

    vr = {v.name: v.vr for v in variables}
    for j, axis in enumerate(AXES):
        for k, key in enumerate(KEYS):
            assert vr[f"{key}_{axis}"] == len(KEYS) * j + k
    reals = [v.vr for v in variables if v.causality == "parameter" and v.type == "Real"]
    assert reals == list(range(len(reals))) and vr["noise_bandwidth"] == len(reals) - 1
    outputs = [vr[f"tau_d_{axis}"] for axis in AXES]
    assert outputs == list(range(outputs[0], outputs[0] + len(AXES))) and outputs[-1] == len(variables) - 1
    return {
        "DC_N_AXES": len(AXES),
        "DC_N_KEYS": len(KEYS),
        "DC_N_REAL_PARAMETERS": len(reals),
        "DC_VR_NOISE_BANDWIDTH": vr["noise_bandwidth"],
        "DC_VR_NOISE_COMPONENTS": vr["noise_components"],
        "DC_VR_SEED": vr["seed"],
        "DC_VR_OUTPUT0": outputs[0],
        "DC_N_VARIABLES": len(variables),
        "DC_MAX_NOISE_COMPONENTS": MAX_NOISE_COMPONENTS,
    }


def generated_header(variables: list[Variable], guid: str) -> str:
    """``disturbance_model.h``: GUID, layout, names and start values for disturbance.c."""
    layout = _layout(variables)
    by_name = {v.name: v for v in variables}
    lines = [
        f"/* Generated by fmus/build_c.py from auv_core/data/disturbances.toml [{PRESET}]: do not edit. */",
        "#ifndef DISTURBANCE_MODEL_H",
        "#define DISTURBANCE_MODEL_H",
        "",
        f'#define DC_GUID "{guid}"',
        *(f"#define {name} {value}" for name, value in layout.items()),
        "",
        "/* Coefficient keys: value reference = DC_N_KEYS * axis + key. */",
        "enum { " + ", ".join(f"DC_{key.upper()} = {k}" for k, key in enumerate(KEYS)) + " };",
        "",
        "static const char *const dc_names[DC_N_VARIABLES] = {",
        *(f'    "{v.name}",' for v in variables),
        "};",
        "",
        "static const double dc_real_start[DC_N_REAL_PARAMETERS] = {",
        *(f"    {v.start!r}, /* {v.name} */" for v in variables[: layout["DC_N_REAL_PARAMETERS"]]),
        "};",
        f"static const int dc_noise_components_start = {by_name['noise_components'].start};",
        f"static const int dc_seed_start = {by_name['seed'].start};",
        "",
        "#endif",
        "",
    ]
    return "\n".join(lines)


def model_description(variables: list[Variable], guid: str) -> bytes:
    """``modelDescription.xml`` (FMI 2.0 co-simulation) for the variable table."""
    root = Element(
        "fmiModelDescription",
        fmiVersion="2.0",
        modelName=MODEL_IDENTIFIER,
        guid=guid,
        description="Ocean disturbance of Ju et al., JMSE 2024, Section 4.1, with optional seeded noise (in C)",
        author="auv-cosim",
        license="MIT",
        generationTool="auv-cosim fmus/build_c.py",
        variableNamingConvention="structured",
        numberOfEventIndicators="0",
    )
    cs = SubElement(
        root,
        "CoSimulation",
        modelIdentifier=MODEL_IDENTIFIER,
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
    SubElement(SubElement(cs, "SourceFiles"), "File", name=C_SOURCE.name)
    categories = SubElement(root, "LogCategories")
    for name, description in LOG_CATEGORIES:
        SubElement(categories, "Category", name=name, description=description)
    model_variables_node = SubElement(root, "ModelVariables")
    for v in variables:
        attributes = {
            "name": v.name,
            "valueReference": str(v.vr),
            "description": v.description,
            "causality": v.causality,
            "variability": v.variability,
        }
        if v.initial is not None:
            attributes["initial"] = v.initial
        sv = SubElement(model_variables_node, "ScalarVariable", attributes)
        typed = SubElement(sv, v.type)
        if v.start is not None:
            typed.set("start", repr(float(v.start)) if v.type == "Real" else str(int(v.start)))
    structure = SubElement(root, "ModelStructure")
    outputs = [v for v in variables if v.causality == "output"]
    parameters = " ".join(str(v.vr + 1) for v in variables if v.causality == "parameter")
    node = SubElement(structure, "Outputs")
    for v in outputs:
        SubElement(node, "Unknown", index=str(v.vr + 1), dependencies="")  # a function of time only
    node = SubElement(structure, "InitialUnknowns")
    for v in outputs:
        SubElement(node, "Unknown", index=str(v.vr + 1), dependencies=parameters)
    ElementTree.indent(root, space="  ")
    return ElementTree.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def fmi_headers_dir() -> Path:
    """The FMI 2.0 headers shipped with the installed fmpy (``fmpy/c-code``)."""
    import fmpy

    headers = Path(fmpy.__file__).resolve().parent / "c-code"
    missing = [
        h for h in ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h") if not (headers / h).is_file()
    ]
    if missing:
        raise BuildError(f"the installed fmpy {fmpy.__version__} has no FMI 2.0 headers {missing} in {headers}")
    return headers


def compiler_identity(compiler: str = "gcc") -> str:
    """``<first line of --version> / <target triple>`` of the compiler; BuildError if it is missing."""
    path = shutil.which(compiler)
    if path is None:
        raise BuildError(
            f"C compiler {compiler!r} not found on PATH: {MODEL_IDENTIFIER}.fmu ({C_SOURCE}) is compiled with the "
            "machine's gcc; install it (e.g. `apt-get install gcc`) or skip the C FMU"
        )
    try:
        version = subprocess.run([path, "--version"], capture_output=True, text=True, check=True).stdout
        target = subprocess.run([path, "-dumpmachine"], capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as exc:
        raise BuildError(f"C compiler {path} does not run: {exc}") from exc
    target = target.strip()
    if "linux" not in target or struct.calcsize("P") != 8:
        raise BuildError(f"{MODEL_IDENTIFIER}.fmu is built for {PLATFORM} only; compiler {path} targets {target!r}")
    return f"{version.splitlines()[0].strip()} / {target}"


def source_digest(variables: list[Variable], compiler_id: str, headers: Path) -> str:
    """Digest of everything that determines the FMU's bytes."""
    h = hashlib.sha256()
    h.update(f"{MODEL_IDENTIFIER} {PLATFORM}\n{compiler_id}\n{json.dumps([*CFLAGS, *LDLIBS])}\n".encode())
    for path in (C_SOURCE, Path(__file__).resolve(), HERE / "build.py"):
        h.update(path.name.encode() + b"\0" + hashlib.sha256(path.read_bytes()).digest())
    for path in sorted(headers.glob("fmi2*.h")):
        h.update(path.name.encode() + b"\0" + hashlib.sha256(path.read_bytes()).digest())
    h.update(json.dumps([asdict(v) for v in variables]).encode())
    return h.hexdigest()


def _compile(work: Path, headers: Path, compiler: str) -> bytes:
    """Compile disturbance.c in ``work`` (relative paths, so no build folder leaks into the binary)."""
    library = f"{MODEL_IDENTIFIER}.so"
    cmd = [compiler, *CFLAGS, "-I.", f"-I{headers}", C_SOURCE.name, "-o", library, *LDLIBS]
    proc = subprocess.run(cmd, cwd=work, capture_output=True, text=True)
    if proc.returncode != 0:
        raise BuildError(f"{compiler} failed to compile {C_SOURCE} ({' '.join(cmd)}):\n{proc.stdout}{proc.stderr}")
    return (work / library).read_bytes()


def build_c_fmu(dest_dir: Path | str = DEFAULT_DEST, force: bool = False, compiler: str = "gcc") -> tuple[Path, bool]:
    """Build ``DisturbanceC.fmu`` into ``dest_dir``; return its path and whether it was (re)built."""
    import fmpy

    dest_dir = Path(dest_dir)
    dest = dest_dir / f"{MODEL_IDENTIFIER}.fmu"
    compiler_id = compiler_identity(compiler)
    headers = fmi_headers_dir()
    variables = model_variables()
    digest = source_digest(variables, compiler_id, headers)
    if not force and dest.exists() and stored_digest(dest) == digest:
        return dest, False
    guid = "{" + str(uuid.uuid5(GUID_NAMESPACE, digest)) + "}"
    header = generated_header(variables, guid).encode()
    source = C_SOURCE.read_bytes()
    with tempfile.TemporaryDirectory(prefix="auvcosim_build_c_") as tmp:
        work = Path(tmp)
        (work / C_SOURCE.name).write_bytes(source)
        (work / GENERATED_HEADER).write_bytes(header)
        library = _compile(work, headers, compiler)
    info = {
        "model_identifier": MODEL_IDENTIFIER,
        "source_digest": digest,
        "compiler": compiler_id,
        "flags": [*CFLAGS, *LDLIBS],
        "fmi_headers": f"fmpy {fmpy.__version__} c-code",
        "start_values_from": f"auv_core/data/disturbances.toml [{PRESET}]",
    }
    entries = {
        "modelDescription.xml": model_description(variables, guid),
        f"binaries/{PLATFORM}/{MODEL_IDENTIFIER}.so": library,
        f"sources/{C_SOURCE.name}": source,
        f"sources/{GENERATED_HEADER}": header,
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
) -> list[Path]:
    """Build every C FMU of the project (today ``DisturbanceC.fmu``) into ``dest_dir``; return their paths."""
    path, rebuilt = build_c_fmu(dest_dir, force, compiler)
    if log is not None:
        log(f"{'built' if rebuilt else 'up to date'}: {path}")
    return [path]


def main(argv: list[str] | None = None) -> int:
    return command_line("python -m fmus.build_c", __doc__.splitlines()[0], build_c_fmus, argv)


if __name__ == "__main__":
    sys.exit(main())
