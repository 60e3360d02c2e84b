"""Builder of Fmi3Block.fmu (tests/test_fmus/fmi3_block.c), a small FMI 3.0 co-simulation FMU in C, compiled
against the FMI 3.0 headers that fmpy ships; see the C file's header for what it does."""

from __future__ import annotations

import functools
import subprocess
import tempfile
import zipfile
from pathlib import Path

import fmpy

SOURCE = Path(__file__).resolve().parent / "test_fmus" / "fmi3_block.c"
TOKEN = "{6f1c3c52-8a0e-4e55-9a3b-3d6cf0e1b803}"

VARIABLES = """\
    <Float64 name="time" valueReference="0" causality="independent" variability="continuous"/>
    <Float64 name="x0" valueReference="1" causality="parameter" variability="fixed" start="1.0"/>
    <Float64 name="k" valueReference="2" causality="parameter" variability="tunable" start="-1.0"/>
    <Float64 name="terminate_at" valueReference="3" causality="parameter" variability="fixed" start="INF"/>
    <Float64 name="discard_at" valueReference="4" causality="parameter" variability="fixed" start="INF"/>
    <Float64 name="max_step" valueReference="5" causality="parameter" variability="fixed" start="0.0"/>
    <Float64 name="u" valueReference="6" causality="input" start="0.0"/>
    <Float64 name="x" valueReference="7" causality="output"/>
    <Float64 name="y" valueReference="8" causality="output"/>
    <Int32 name="i_in" valueReference="9" causality="input" start="0"/>
    <Int32 name="i_out" valueReference="10" causality="output"/>
    <Boolean name="b_in" valueReference="11" causality="input" start="false"/>
    <Boolean name="b_out" valueReference="12" causality="output"/>
    <String name="s_in" valueReference="13" causality="input"><Start value=""/></String>
    <String name="s_out" valueReference="14" causality="output"/>
    <Int32 name="steps" valueReference="15" causality="output"/>
"""
STRUCTURE = """\
    <Output valueReference="7" dependencies=""/>
    <Output valueReference="8" dependencies=""/>
    <Output valueReference="10" dependencies="9"/>
    <Output valueReference="12" dependencies="11"/>
    <Output valueReference="14" dependencies="13"/>
    <Output valueReference="15" dependencies=""/>
    <InitialUnknown valueReference="7" dependencies="1"/>
    <InitialUnknown valueReference="8" dependencies="1 2"/>
    <InitialUnknown valueReference="10" dependencies="9"/>
    <InitialUnknown valueReference="12" dependencies="11"/>
    <InitialUnknown valueReference="14" dependencies="13"/>
    <InitialUnknown valueReference="15" dependencies=""/>
"""


def model_description(extra_variables: str = "", extra_outputs: str = "") -> str:
    """modelDescription.xml; ``extra_outputs`` go after the Output elements (the schema orders Outputs first)."""
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="3.0" modelName="Fmi3Block" instantiationToken="{TOKEN}"
    description="The FMI 3.0 test block of the auv-cosim tests (tests/test_fmus/fmi3_block.c)"
    generationTool="auv-cosim tests/fmi3_block.py" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="Fmi3Block" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUState="true" canSerializeFMUState="false" canReturnEarlyAfterIntermediateUpdate="false"
      providesIntermediateUpdate="false" hasEventMode="false"/>
  <DefaultExperiment startTime="0" stopTime="1" stepSize="0.1"/>
  <ModelVariables>
{VARIABLES}{extra_variables}  </ModelVariables>
  <ModelStructure>
{_structure(extra_outputs)}  </ModelStructure>
</fmiModelDescription>
"""


def _structure(extra_outputs: str) -> str:
    outputs = [line for line in STRUCTURE.splitlines(keepends=True) if "<Output " in line]
    initial = [line for line in STRUCTURE.splitlines(keepends=True) if "<InitialUnknown " in line]
    return "".join(outputs) + extra_outputs + "".join(initial)


@functools.lru_cache(maxsize=1)
def _library() -> bytes:
    headers = Path(fmpy.__file__).resolve().parent / "c-code"
    with tempfile.TemporaryDirectory() as tmp:
        so = Path(tmp) / "Fmi3Block.so"
        cmd = ["gcc", "-std=c99", "-O1", "-fPIC", "-shared", "-Wall", "-Wextra", "-Werror", f"-I{headers}",
               str(SOURCE), "-o", str(so), "-lm"]  # fmt: skip
        done = subprocess.run(cmd, capture_output=True, text=True)
        if done.returncode != 0:
            raise RuntimeError(f"gcc failed on {SOURCE}:\n{done.stderr}")
        return so.read_bytes()


def build_fmi3_block(dest_dir: Path, name: str = "Fmi3Block", extra_variables: str = "",
                     extra_outputs: str = "") -> Path:  # fmt: skip
    """dest_dir/<name>.fmu; ``extra_variables`` (and their ``<Output>`` elements) are added to the model
    description only, for the tests of types the master refuses."""
    fmu = Path(dest_dir) / f"{name}.fmu"
    with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("modelDescription.xml", model_description(extra_variables, extra_outputs))
        zf.writestr(f"binaries/{fmpy.platform_tuple}/Fmi3Block.so", _library())
    return fmu
