"""The C twins as source FMUs (docs/C_FMU.md): every FMU, FMI 2.0 and 3.0, compiled from nothing but what is
inside its archive gives the shipped binary's results bit for bit.

The compiler follows what the archive says and nothing of our build: for FMI 3.0 ``sources/buildDescription.xml``
(checked against the standard's schema by fmpy; its language, source files, include directories,
definitions and libraries), for FMI 2.0 the ``<SourceFiles>`` of modelDescription.xml (with libm, as any C
importer links it). gcc runs with none of our flags (no -O2, no -ffp-contract=off, no visibility): the
numbers must not depend on them. One FMI 3.0 twin is also built by CMake from the CMakeLists.txt that the
fmi-bd2cmake package (a third-party reader of buildDescription.xml) generates.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from xml.etree import ElementTree

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.model_description import read_build_description
from twin_driver import io, run

from fmus.build_c import PLATFORMS, c_twins, fmi_headers_dir

TWINS = list(c_twins())
STANDARDS = {"C89": "c89", "C90": "c90", "C99": "c99", "C11": "c11", "C17": "c17"}


def compile_command(unzipped: Path, fmi_version: str, model_identifier: str) -> list[str]:
    """gcc following the archive's own build information (see the module docstring)."""
    sources = unzipped / "sources"
    output = str(unzipped / "binaries" / PLATFORMS[fmi_version]["linux64"] / f"{model_identifier}.so")
    if fmi_version == "3.0":
        [config] = read_build_description(str(unzipped))  # validated against fmi3BuildDescription.xsd
        assert config.modelIdentifier == model_identifier
        command = ["gcc", "-shared", "-fPIC", f"-I{fmi_headers_dir()}"]
        for files in config.sourceFileSets:
            assert files.compilerOptions is None and files.compiler is None  # nothing compiler-specific
            command += [f"-std={STANDARDS[files.language]}"]
            command += [f"-I{sources / d}" for d in files.includeDirectories]
            command += [f"-D{d.name}" + (f"={d.value}" if d.value else "") for d in files.preprocessorDefinitions]
            command += [str(sources / f) for f in files.sourceFiles]
        root = ElementTree.parse(sources / "buildDescription.xml").getroot()
        libraries = [lib.get("name") for lib in root.iter("Library")]
        return [*command, "-o", output, *(f"-l{name}" for name in libraries)]
    root = ElementTree.parse(unzipped / "modelDescription.xml").getroot()
    files = [str(sources / f.get("name")) for f in root.iterfind("CoSimulation/SourceFiles/File")]
    return ["gcc", "-shared", "-fPIC", f"-I{sources}", f"-I{fmi_headers_dir()}", *files, "-o", output, "-lm"]


def from_sources(fmu: Path, dest: Path) -> Path:
    """The FMU unzipped into ``dest`` with its binary deleted and compiled again from its sources."""
    md = read_model_description(str(fmu))
    unzipped = Path(extract(str(fmu), unzipdir=str(dest / fmu.stem)))
    library = unzipped / "binaries" / PLATFORMS[md.fmiVersion]["linux64"] / f"{md.coSimulation.modelIdentifier}.so"
    library.unlink()
    command = compile_command(unzipped, md.fmiVersion, md.coSimulation.modelIdentifier)
    proc = subprocess.run(command, capture_output=True, text=True)
    assert proc.returncode == 0, f"{fmu.name}: {' '.join(command)}\n{proc.stderr}"
    assert library.is_file()
    return unzipped


@pytest.fixture(scope="module")
def rebuilt(c_fmus, tmp_path_factory) -> dict[str, Path]:
    """Every C twin compiled from its own archive, two at a time (once per session)."""
    dest = tmp_path_factory.mktemp("source_fmus")
    with ThreadPoolExecutor(max_workers=2) as pool:
        folders = pool.map(lambda twin: from_sources(c_fmus[twin], dest), TWINS)
    return dict(zip(TWINS, folders, strict=True))


def results(path: Path) -> np.ndarray:
    """Outputs over 200 steps under random inputs, via fmpy (twin_driver)."""
    inputs, _ = io(path)
    rng = np.random.default_rng(3)
    return run(path, {}, {n: rng.normal(0.0, 0.3, 201) for n in inputs}, 200)


@pytest.mark.parametrize("twin", TWINS)
def test_an_fmu_compiled_from_its_own_archive_gives_the_shipped_binarys_results(c_fmus, rebuilt, twin):
    shipped, again = results(c_fmus[twin]), results(rebuilt[twin])
    assert np.ptp(shipped, axis=0).max() > 0.0  # the outputs move
    assert np.array_equal(again, shipped), f"{twin}: max |rebuilt - shipped| = {np.max(np.abs(again - shipped)):.3g}"


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake is not installed")
def test_fmi_bd2cmake_reads_the_build_description_and_cmake_builds_the_same_fmu(c_fmus, tmp_path):
    twin = "AuvPlantC3"
    unzipped = Path(extract(str(c_fmus[twin]), unzipdir=str(tmp_path / twin)))
    library = unzipped / "binaries" / "x86_64-linux" / f"{twin}.so"
    library.unlink()
    for command in (["fmi-bd2cmake", "-i", "sources/buildDescription.xml", "-o", "CMakeLists.txt"],
                    ["cmake", "-S", ".", "-B", "cmake-build", f"-DFMI_HEADERS_DIR={fmi_headers_dir()}"],
                    ["cmake", "--build", "cmake-build"]):  # fmt: skip
        exe = shutil.which(command[0]) or str(Path(sys.executable).parent / command[0])  # the venv's, unactivated
        proc = subprocess.run([exe, *command[1:]], cwd=unzipped, capture_output=True, text=True)
        assert proc.returncode == 0, f"{' '.join(command)}:\n{proc.stdout[-2000:]}{proc.stderr[-2000:]}"
    [built] = (unzipped / "cmake-build").rglob(f"{twin}.so")
    shutil.copy(built, library)
    assert np.array_equal(results(unzipped), results(c_fmus[twin]))
