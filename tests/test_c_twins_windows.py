"""The C twins' Windows binaries (binaries/win64/*.dll, fmus/build_c.py, docs/C_FMU.md) under Wine.

A win64 build of the project's plain C host (fmus/c_fmu/host.c with LoadLibrary/GetProcAddress) runs one
plan holding every C twin standalone and the all-C closed loop of each controller, 100 s at 10 ms; the
linux64 host runs the same plan on the linux64 binaries. Wine starts once per session (one plan, one
process). The DLLs import only Windows system DLLs and export the FMI functions only.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from c_host import Unzipped, plan_for_system, rows
from fmpy import read_model_description

from auv_cosim.scenarios import Scenario
from auv_cosim.systems import C_SYSTEMS
from fmus.build_c import HERE, PLATFORMS, WINDOWS_COMPILER, c_twins, fmi_headers_dir

ROOT = Path(__file__).resolve().parents[1]
SYSTEMS = ROOT / "systems"
H, STOP = 0.01, 100.0
N = round(STOP / H)
_DEBIAN_WINE = Path("/usr/lib/wine/wine64")
WINE = shutil.which("wine64") or shutil.which("wine") or (str(_DEBIAN_WINE) if _DEBIAN_WINE.is_file() else None)
OBJDUMP = shutil.which("x86_64-w64-mingw32-objdump")
MINGW = shutil.which(WINDOWS_COMPILER)
SYSTEM_DLLS = {"kernel32.dll", "msvcrt.dll"}
"""What a C twin's DLL may import: the Windows kernel and the C runtime every Windows has."""
LOOPS = [(1, "dlismc", "tuned"), (2, "pid", "paper"), (1, "dlpid", "tuned")]
"""The all-C closed loop of each controller with a smooth preset (a relay-like one amplifies a last-bit
difference of libm into a different switching sequence: docs/C_FMU.md)."""
RELATIVE = 1e-9
"""Windows against linux64: |win - linux| <= RELATIVE * max |linux| of the column, over 100 s."""

need_mingw = pytest.mark.skipif(MINGW is None, reason=f"{WINDOWS_COMPILER} is not installed (`make os-deps`)")


def dll_of(fmu: Path, twin: str, fmi_version: str, dest: Path) -> Path:
    path = dest / f"{twin}.dll"
    path.write_bytes(zipfile.ZipFile(fmu).read(f"binaries/{PLATFORMS[fmi_version]['win64']}/{twin}.dll"))
    return path


@need_mingw
@pytest.mark.skipif(OBJDUMP is None, reason="x86_64-w64-mingw32-objdump is not installed (binutils-mingw-w64)")
@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_every_dll_imports_only_windows_system_dlls_and_exports_the_fmi_functions(c_fmus, fmi_version, tmp_path):
    prefix = f"fmi{fmi_version[0]}"
    header = (fmi_headers_dir() / f"{prefix}Functions.h").read_text()
    declared = set(re.findall(rf"FMI{fmi_version[0]}_Export\s+{prefix}\w+TYPE\s+({prefix}\w+);", header))
    for twin in c_twins(fmi_version):
        dump = subprocess.run([OBJDUMP, "-p", str(dll_of(c_fmus[twin], twin, fmi_version, tmp_path))],
                              capture_output=True, text=True, check=True).stdout  # fmt: skip
        imports = {name.lower() for name in re.findall(r"DLL Name: (\S+)", dump)}
        assert imports <= SYSTEM_DLLS and "kernel32.dll" in imports, f"{twin}: imports {sorted(imports)}"
        table = dump.split("[Ordinal/Name Pointer] Table", 1)[1].split("\n\n", 1)[0]
        exported = set(re.findall(r"\]\s+(\w+)", table))
        assert exported == declared, f"{twin}: exports {sorted(exported ^ declared)} beyond/short of the FMI ones"


# ---------------------------------------------------------------------------------------- under Wine
def standalone_plan(u: Unzipped) -> str:
    """One twin alone, 100 s, its inputs held at fixed non-zero values, every output recorded."""
    lines = [f"mark {u.model_identifier}", f"load t {u.folder} {u.model_identifier} {u.guid}"]
    inputs = [v for v in u.variables.values() if v.causality == "input" and v.type == "Real"]
    lines += [u.set_line("t", v.name, 0.05 * (k % 7 + 1) * (-1) ** k) for k, v in enumerate(inputs)]
    lines += [f"record t {v.valueReference}" for v in u.variables.values() if v.causality == "output"]
    return "\n".join([*lines, "init 0.0", f"run {H!r} {N} gauss-seidel", "free"]) + "\n"


@pytest.fixture(scope="module")
def hosts(tmp_path_factory) -> tuple[Path, Path]:
    """The plain C host for linux64 and for win64 (MinGW-w64), compiled once."""
    dest = tmp_path_factory.mktemp("hosts")
    headers = fmi_headers_dir()
    source = HERE / "c_fmu" / "host.c"
    flags = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", f"-I{headers}", str(source)]
    subprocess.run(["gcc", *flags, "-o", str(dest / "host"), "-ldl"], check=True, capture_output=True)
    subprocess.run([MINGW, *flags, "-static", "-o", str(dest / "host.exe")], check=True, capture_output=True)
    return dest / "host", dest / "host.exe"


def sections(stdout: str) -> dict[str, np.ndarray]:
    out, name, lines = {}, None, []
    for line in [*stdout.splitlines(), "mark end"]:
        if line.startswith("mark "):
            if name is not None:
                out[name] = rows("\n".join(lines))
            name, lines = line.split(maxsplit=1)[1], []
        else:
            lines.append(line)
    return out


@pytest.fixture(scope="module")
def wine_runs(c_fmus, hosts, tmp_path_factory) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Section -> (linux64 rows, win64 rows under Wine) of one plan: every twin standalone, every loop."""
    if WINE is None:
        pytest.skip("wine64 is not installed (`make os-deps` installs it with apt-get)")
    work = tmp_path_factory.mktemp("wine")
    plan = "".join(standalone_plan(Unzipped.of(c_fmus[twin], work)) for twin in c_twins("2.0"))
    for scene, controller, preset in LOOPS:
        case = Scenario(scene, controller, preset)
        text, _, _ = plan_for_system(SYSTEMS / C_SYSTEMS / f"{controller}.ssd", case.parameter_sets(SYSTEMS),
                                     work / controller, STOP, H)  # fmt: skip
        plan += f"mark loop-s{scene}-{controller}-{preset}\n" + text
    path = work / "plan.txt"
    path.write_text(plan)
    linux, windows = hosts
    native = subprocess.run([str(linux), str(path)], capture_output=True, text=True, timeout=600)
    assert native.returncode == 0, native.stderr[-3000:]
    # A prefix kept in build/ across sessions: Wine's first start (creating it) is paid once per machine.
    prefix = ROOT / "build" / "wine-prefix"
    env = {**os.environ, "WINEPREFIX": str(prefix), "WINEDEBUG": "-all", "WINEDLLOVERRIDES": "mscoree,mshtml="}
    emulated = subprocess.run([WINE, str(windows), str(path)], capture_output=True, text=True, timeout=900, env=env)
    assert emulated.returncode == 0, f"Wine: the win64 host exited {emulated.returncode}:\n{emulated.stderr[-3000:]}"
    a, b = sections(native.stdout), sections(emulated.stdout)
    assert list(a) == list(b)
    return {k: (a[k], b[k]) for k in a}


def relative_difference(linux: np.ndarray, windows: np.ndarray) -> float:
    scale = np.maximum(np.max(np.abs(linux[:, 1:]), axis=0), 1e-300)
    return float(np.max(np.abs(windows[:, 1:] - linux[:, 1:]) / scale))


@need_mingw
@pytest.mark.parametrize("twin", list(c_twins("2.0")))
def test_every_c_twin_runs_standalone_on_windows_as_on_linux(wine_runs, twin):
    linux, windows = wine_runs[twin]
    assert linux.shape == windows.shape == (N + 1, linux.shape[1]) and linux.shape[1] > 1
    np.testing.assert_array_equal(windows[:, 0], linux[:, 0])
    assert np.ptp(linux[:, 1:], axis=0).max() > 0.0  # the outputs move
    difference = relative_difference(linux, windows)
    assert difference <= RELATIVE, f"{twin}: win64 against linux64 {difference:.3g} relative over {STOP} s"


@need_mingw
@pytest.mark.parametrize("scene,controller,preset", LOOPS, ids=[f"s{s}-{c}-{p}" for s, c, p in LOOPS])
def test_the_all_c_closed_loop_runs_on_windows_as_on_linux(wine_runs, scene, controller, preset):
    linux, windows = wine_runs[f"loop-s{scene}-{controller}-{preset}"]
    assert linux.shape == windows.shape == (N + 1, 7)
    difference = relative_difference(linux, windows)
    assert difference <= RELATIVE, f"win64 against linux64: {difference:.3g} relative (pose) over {STOP} s"


def test_a_missing_cross_compiler_still_builds_linux64_and_says_so(fmu_paths, tmp_path, monkeypatch):
    from fmus import build_c

    for path in fmu_paths.values():
        shutil.copy(path, tmp_path / path.name)
    messages = []
    monkeypatch.setattr(build_c, "WINDOWS_COMPILER", "no-such-mingw-gcc")
    monkeypatch.setattr(build_c, "windows_compiler_identity", lambda compiler="no-such-mingw-gcc": None)
    monkeypatch.setattr(build_c, "c_twins", lambda fmi_version=None: {"ReferenceC": c_twins("2.0")["ReferenceC"]})
    [path] = build_c.build_c_fmus(tmp_path, log=messages.append)
    assert "make os-deps" in messages[0] and "linux64 binaries only" in messages[0]
    names = zipfile.ZipFile(path).namelist()
    assert "binaries/linux64/ReferenceC.so" in names and not any(n.startswith("binaries/win64") for n in names)
    assert read_model_description(str(path)).coSimulation.modelIdentifier == "ReferenceC"
