"""Builder of Fmi3Types.fmu (tests/test_fmus/fmi3_types.c): an FMI 3.0 co-simulation FMU in C with an input and
an output of every FMI 3.0 type the master exchanges, arrays of two shapes and an array sized by a structural
parameter; see the C file's header for what it computes."""

from __future__ import annotations

import functools
import subprocess
import tempfile
import zipfile
from pathlib import Path

import fmpy

SOURCE = Path(__file__).resolve().parent / "test_fmus" / "fmi3_types.c"
TOKEN = "{2b0b7a8e-3f64-4f7e-9c1e-5b2d0f3a9e71}"
TYPES = ("Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64", "Boolean",
         "String", "Binary")  # fmt: skip
"""In the order of the C file's enumeration: in_T has value reference 100 + k, out_T 200 + k."""
STARTS = {"Float32": "0.5", "Float64": "0.25", "Boolean": "false", "String": "", "Binary": ""}


def _variables() -> str:
    lines = ['    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>',
             '    <Int32 name="steps" valueReference="1" causality="output" variability="discrete"/>']  # fmt: skip
    for k, t in enumerate(TYPES):
        variability = "" if t in ("Float32", "Float64") else ' variability="discrete"'
        start = STARTS.get(t, "1")
        if t in ("String", "Binary"):
            lines.append(f'    <{t} name="in_{t}" valueReference="{100 + k}" causality="input"{variability}>'
                         f'<Start value="{start}"/></{t}>')  # fmt: skip
        else:
            lines.append(f'    <{t} name="in_{t}" valueReference="{100 + k}" causality="input"{variability} '
                         f'start="{start}"/>')  # fmt: skip
        lines.append(f'    <{t} name="out_{t}" valueReference="{200 + k}" causality="output"{variability}/>')
    lines += [
        '    <Float64 name="v_in" valueReference="300" causality="input" start="1 2 3">'
        '<Dimension start="3"/></Float64>',
        '    <Float64 name="v_out" valueReference="301" causality="output"><Dimension start="3"/></Float64>',
        '    <Float64 name="m_in" valueReference="302" causality="input" start="1 2 3 4 5 6">'
        '<Dimension start="2"/><Dimension start="3"/></Float64>',
        '    <Float64 name="m_out" valueReference="303" causality="output"><Dimension start="2"/>'
        '<Dimension start="3"/></Float64>',
        '    <UInt64 name="n" valueReference="304" causality="structuralParameter" variability="fixed" start="4" '
        'min="1" max="8"/>',
        '    <Float64 name="s_in" valueReference="305" causality="input" start="0 0 0 0">'
        '<Dimension valueReference="304"/></Float64>',
        '    <Float64 name="s_out" valueReference="306" causality="output"><Dimension valueReference="304"/></Float64>',
    ]  # fmt: skip
    return "\n".join(lines) + "\n"


def _structure() -> str:
    outputs = ['    <Output valueReference="1" dependencies=""/>']
    outputs += [f'    <Output valueReference="{200 + k}" dependencies="{100 + k}"/>' for k in range(len(TYPES))]
    outputs += [f'    <Output valueReference="{vr}" dependencies="{vr - 1}"/>' for vr in (301, 303, 306)]
    return "\n".join(outputs) + "\n"


def model_description() -> str:
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Fmi3Types" instantiationToken="{TOKEN}"
    description="Every FMI 3.0 type the auv-cosim master exchanges (tests/test_fmus/fmi3_types.c)"
    generationTool="auv-cosim tests/fmi3_types.py" variableNamingConvention="structured">
  <CoSimulation modelIdentifier="Fmi3Types" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUState="true" canSerializeFMUState="false" canReturnEarlyAfterIntermediateUpdate="false"
      providesIntermediateUpdate="false" hasEventMode="false"/>
  <DefaultExperiment startTime="0" stopTime="0.3" stepSize="0.1"/>
  <ModelVariables>
{_variables()}  </ModelVariables>
  <ModelStructure>
{_structure()}  </ModelStructure>
</fmiModelDescription>
"""


@functools.lru_cache(maxsize=1)
def _library() -> bytes:
    headers = Path(fmpy.__file__).resolve().parent / "c-code"
    with tempfile.TemporaryDirectory() as tmp:
        so = Path(tmp) / "Fmi3Types.so"
        cmd = ["gcc", "-std=c99", "-O1", "-fPIC", "-shared", "-Wall", "-Wextra", "-Werror", f"-I{headers}",
               str(SOURCE), "-o", str(so)]  # fmt: skip
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            raise RuntimeError(f"gcc failed on {SOURCE}:\n{done.stderr}")
        return so.read_bytes()


def build_fmi3_types(dest_dir: Path) -> Path:
    fmu = Path(dest_dir) / "Fmi3Types.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("modelDescription.xml", model_description())
        zf.writestr(f"binaries/{fmpy.platform_tuple}/Fmi3Types.so", _library())
    return fmu
