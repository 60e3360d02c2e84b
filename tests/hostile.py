"""Builders of hostile FMUs and archives for the robustness tests (all made here, from nothing but gcc and zip)."""

from __future__ import annotations

import shutil
import stat
import subprocess
import tempfile
import zipfile
from pathlib import Path

import fmpy

TEST_FMUS = Path(__file__).resolve().parent / "test_fmus"

HOSTILE_MD = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="Hostile" guid="{8d3d9f3e-1c11-4a6e-9f6e-0e0b6c0a1f01}"
    generationTool="auv-cosim tests" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="Hostile" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUstate="false" canSerializeFMUstate="false"/>
  <ModelVariables>
    <ScalarVariable name="mode" valueReference="0" causality="parameter" variability="fixed">
      <Integer start="0"/>
    </ScalarVariable>
    <ScalarVariable name="trigger_time" valueReference="1" causality="parameter" variability="fixed">
      <Real start="INF"/>
    </ScalarVariable>
    <ScalarVariable name="max_step" valueReference="2" causality="parameter" variability="fixed">
      <Real start="INF"/>
    </ScalarVariable>
    <ScalarVariable name="y" valueReference="3" causality="output" initial="calculated">
      <Real/>
    </ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="4" dependencies=""/></Outputs>
    <InitialUnknowns><Unknown index="4" dependencies=""/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


INTEGRATOR_MD = """<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="CIntegrator" guid="{5b0f3c1e-77a4-4f0e-9d51-7f2c1a9e0b02}"
    generationTool="auv-cosim tests" variableNamingConvention="flat">
  <CoSimulation modelIdentifier="CIntegrator" canHandleVariableCommunicationStepSize="true"
      canGetAndSetFMUstate="true" canSerializeFMUstate="false"/>
  <ModelVariables>
    <ScalarVariable name="x0" valueReference="0" causality="parameter" variability="fixed"><Real start="1.0"/>
    </ScalarVariable>
    <ScalarVariable name="discard_at" valueReference="1" causality="parameter" variability="fixed">
      <Real start="INF"/>
    </ScalarVariable>
    <ScalarVariable name="max_step" valueReference="2" causality="parameter" variability="fixed">
      <Real start="0.0"/>
    </ScalarVariable>
    <ScalarVariable name="u" valueReference="3" causality="input"><Real start="0.0"/></ScalarVariable>
    <ScalarVariable name="x" valueReference="4" causality="output" initial="calculated"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="5" dependencies=""/></Outputs>
    <InitialUnknowns><Unknown index="5" dependencies="1"/></InitialUnknowns>
  </ModelStructure>
</fmiModelDescription>
"""


def build_c_fmu(dest: Path, source: str, model_identifier: str, model_description: str) -> Path:
    """``<model_identifier>.fmu`` from ``tests/test_fmus/<source>`` and a model description, with gcc."""
    headers = Path(fmpy.__file__).resolve().parent / "c-code"
    with tempfile.TemporaryDirectory() as tmp:
        so = Path(tmp) / f"{model_identifier}.so"
        cmd = ["gcc", "-std=c99", "-D_DEFAULT_SOURCE", "-O1", "-fPIC", "-shared", "-Wall", "-Werror",
               f"-I{headers}", str(TEST_FMUS / source), "-o", str(so), "-lm"]  # fmt: skip
        subprocess.run(cmd, check=True, capture_output=True, text=True)
        fmu = dest / f"{model_identifier}.fmu"
        with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("modelDescription.xml", model_description)
            zf.write(so, f"binaries/{fmpy.platform}/{model_identifier}.so")
    return fmu


def build_hostile_c_fmu(dest: Path) -> Path:
    """Hostile.fmu from tests/test_fmus/hostile.c (see its header for the modes)."""
    return build_c_fmu(dest, "hostile.c", "Hostile", HOSTILE_MD)


def build_c_integrator_fmu(dest: Path) -> Path:
    """CIntegrator.fmu from tests/test_fmus/integrator.c: x' = u, with state rollback and a Discard that
    does not ask to terminate."""
    return build_c_fmu(dest, "integrator.c", "CIntegrator", INTEGRATOR_MD)


def rewrite(source: Path, dest: Path, *, drop: str | None = None, replace: dict[str, bytes] | None = None,
            add: dict[str, bytes] | None = None) -> Path:  # fmt: skip
    """A copy of an FMU archive with entries dropped, replaced or added."""
    with zipfile.ZipFile(source) as zin, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            if drop is not None and item.filename.startswith(drop):
                continue
            data = (replace or {}).get(item.filename, zin.read(item.filename))
            zout.writestr(item, data)
        for name, data in (add or {}).items():
            zout.writestr(name, data)
    return dest


def with_symlink(source: Path, dest: Path, name: str, target: str) -> Path:
    shutil.copy(source, dest)
    with zipfile.ZipFile(dest, "a") as zf:
        info = zipfile.ZipInfo(name)
        info.create_system = 3
        info.external_attr = (stat.S_IFLNK | 0o777) << 16
        zf.writestr(info, target)
    return dest


def zip_bomb(source: Path, dest: Path, megabytes: int = 64) -> Path:
    """An FMU with one entry of zeros that deflates ~1000:1: small on disk, huge when extracted."""
    shutil.copy(source, dest)
    block = b"\0" * (1 << 20)
    with (
        zipfile.ZipFile(dest, "a", zipfile.ZIP_DEFLATED) as zf,
        zf.open("resources/zeros.bin", "w", force_zip64=True) as f,
    ):
        for _ in range(megabytes):
            f.write(block)
    return dest


def claims_huge_size(source: Path, dest: Path, entries: int = 1100) -> Path:
    """An FMU whose central directory claims ``entries`` files of 1 MiB each (without storing them): more
    than the extraction limit in all, though no single entry looks like a bomb."""
    claims = {f"resources/claim_{k:04d}.bin": b"x" * 64 for k in range(entries)}
    rewrite(source, dest, add=claims)
    data = bytearray(dest.read_bytes())
    at = data.find(b"PK\x01\x02")
    while at != -1:
        name_length = int.from_bytes(data[at + 28 : at + 30], "little")
        name = bytes(data[at + 46 : at + 46 + name_length])
        if name.startswith(b"resources/claim_"):
            data[at + 24 : at + 28] = (1 << 20).to_bytes(4, "little")  # uncompressed size: 1 MiB
        at = data.find(b"PK\x01\x02", at + 4)
    dest.write_bytes(bytes(data))
    return dest


def hostile_system(path: Path, fmu: Path, mode: int = 0, trigger: float = 0.25, stop: float = 1.0, step: float = 0.1,
                   **extra) -> Path:  # fmt: skip
    """A system of one Hostile instance ``h`` in the given mode (see tests/test_fmus/hostile.c)."""
    from orchestrator.ssp import write_ssd

    write_ssd(path, "hostile", {"h": str(fmu)}, [], {"h": {"mode": mode, "trigger_time": trigger, **extra}},
              stop_time=stop, step_size=step)  # fmt: skip
    return path


def _patch_headers(path: Path, name: str, edit) -> Path:
    """Apply ``edit(data, offset, header_kind)`` to the local and central headers of entry ``name``."""
    data = bytearray(path.read_bytes())
    encoded = name.encode()
    for signature, kind, name_at in ((b"PK\x03\x04", "local", 30), (b"PK\x01\x02", "central", 46)):
        at = data.find(signature)
        while at != -1:
            n_at = at + (26 if kind == "local" else 28)
            length = int.from_bytes(data[n_at : n_at + 2], "little")
            if bytes(data[at + name_at : at + name_at + length]) == encoded:
                edit(data, at, kind)
            at = data.find(signature, at + 4)
    path.write_bytes(bytes(data))
    return path


def with_bad_crc(source: Path, dest: Path, name: str = "modelDescription.xml") -> Path:
    """A copy whose entry ``name`` has a wrong CRC-32 in both headers (its data is intact)."""
    shutil.copy(source, dest)

    def edit(data, at, kind):
        field = at + (14 if kind == "local" else 16)
        data[field] ^= 0xFF

    return _patch_headers(dest, name, edit)


def with_method(source: Path, dest: Path, method: int, name: str = "modelDescription.xml") -> Path:
    """A copy whose entry ``name`` claims compression method ``method`` (e.g. 99, AES; 14, LZMA)."""
    shutil.copy(source, dest)

    def edit(data, at, kind):
        field = at + (8 if kind == "local" else 10)
        data[field : field + 2] = method.to_bytes(2, "little")

    return _patch_headers(dest, name, edit)


def encrypted(source: Path, dest: Path, name: str = "modelDescription.xml") -> Path:
    """A copy whose entry ``name`` has the "encrypted" flag set (zipfile then asks for a password)."""
    shutil.copy(source, dest)

    def edit(data, at, kind):
        data[at + (6 if kind == "local" else 8)] |= 0x01

    return _patch_headers(dest, name, edit)
