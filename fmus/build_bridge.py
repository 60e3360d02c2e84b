"""Compile the FMI 2.0 library of the Python FMUs (``fmus/pybridge/fmi2_python.c``) with the machine's C compiler.

``fmus/build.py`` packs it as ``binaries/linux64/<modelIdentifier>.so`` of every Python FMU instead of
pythonfmu's prebuilt library (why: the C file's header and docs/DECISIONS.md, "FMUs and pythonfmu"). It
is built against the Python that runs the build: its headers, and its shared libpython, which the library
names as a dependency (with an rpath to it) so that a host without Python can load the FMU as it is.
The same inputs give the same bytes; :func:`bridge_digest` names them all.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from dataclasses import asdict, dataclass
from functools import lru_cache
from pathlib import Path

from .errors import BuildError
from .packaging import PLATFORM, compiler_identity, fmi_headers_dir, rewrite_entry

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "pybridge" / "fmi2_python.c"
COMPILER = "gcc"

# -fvisibility=hidden: only the fmi2* functions (FMI2_Export in the FMI headers) are exported.
# --no-undefined: every symbol resolves at link time (libpython is a dependency, not something the host
# must happen to provide).
CFLAGS = ("-std=c11", "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-Wextra", "-Werror")
LDFLAGS = ("-Wl,--no-undefined", "-ldl", "-lpthread")


@dataclass(frozen=True)
class PythonLink:
    """The Python the library is built against."""

    version: str  # "3.11"
    home: str  # sys.base_prefix: the standard library an interpreter started in a C host uses
    include: str  # the folder of Python.h
    libdir: str  # the folder of the shared libpython
    soname: str  # "libpython3.11.so.1.0": what the library depends on and makes global in a C host
    link_name: str  # "python3.11": for -l


def python_link() -> PythonLink:
    """The running Python's headers and shared library; BuildError if it has none."""
    version = f"{sys.version_info.major}.{sys.version_info.minor}"
    include = sysconfig.get_paths()["include"]
    if not (Path(include) / "Python.h").is_file():
        raise BuildError(
            f"no Python.h in {include}: the Python FMUs' library is compiled against Python {version}'s headers "
            f"(Debian/Ubuntu: apt-get install python{version}-dev)"
        )
    ldversion = sysconfig.get_config_var("LDVERSION") or version
    soname = sysconfig.get_config_var("INSTSONAME") or f"libpython{ldversion}.so.1.0"
    candidates = [sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LIBPL")]
    multiarch = sysconfig.get_config_var("MULTIARCH")
    if multiarch and candidates[0]:
        candidates.append(str(Path(candidates[0]) / multiarch))
    for libdir in filter(None, candidates):
        if (Path(libdir) / soname).is_file():
            return PythonLink(version, sys.base_prefix, include, libdir, soname, f"python{ldversion}")
    raise BuildError(
        f"no shared library {soname} of Python {version} (looked in {', '.join(filter(None, candidates))}): "
        "the Python FMUs' library links to it; use a Python built with --enable-shared "
        f"(Debian/Ubuntu: apt-get install libpython{version}-dev)"
    )


def _command(link: PythonLink, headers: Path, output: str, compiler: str) -> list[str]:
    defines = [
        f'-DPYBRIDGE_LIBPYTHON="{link.soname}"',
        f'-DPYBRIDGE_PYTHON_VERSION="{link.version}"',
        f'-DPYBRIDGE_PYTHON_HOME="{link.home}"',
    ]
    return [
        compiler, *CFLAGS, *defines, f"-I{headers}", f"-I{link.include}", SOURCE.name, "-o", output,
        f"-L{link.libdir}", f"-l{link.link_name}", f"-Wl,-rpath,{link.libdir}", *LDFLAGS,
    ]  # fmt: skip


def bridge_info(compiler: str = COMPILER) -> dict:
    """What the library is built from: compiler, Python, flags (recorded in each FMU's build info)."""
    return {
        "source": "fmus/pybridge/fmi2_python.c",
        "platform": PLATFORM,
        "compiler": compiler_identity(compiler, f"the Python FMUs' FMI library ({SOURCE}, built with them)", ""),
        "python": asdict(python_link()),
        "flags": [*CFLAGS, *LDFLAGS],
    }


def bridge_digest(compiler: str = COMPILER) -> str:
    """Digest of everything that determines the library's bytes."""
    h = hashlib.sha256(json.dumps(bridge_info(compiler), sort_keys=True).encode())
    for path in (SOURCE, Path(__file__).resolve(), HERE / "packaging.py", *sorted(fmi_headers_dir().glob("fmi2*.h"))):
        h.update(path.name.encode() + b"\0" + hashlib.sha256(path.read_bytes()).digest())
    return h.hexdigest()


@lru_cache(maxsize=4)
def _compiled(digest: str, compiler: str) -> bytes:
    link = python_link()
    with tempfile.TemporaryDirectory(prefix="auvcosim_pybridge_") as tmp:
        work = Path(tmp)
        shutil.copyfile(SOURCE, work / SOURCE.name)  # compiled by relative name: no build folder in the binary
        cmd = _command(link, fmi_headers_dir(), "bridge.so", compiler)
        proc = subprocess.run(cmd, cwd=work, capture_output=True, text=True)
        if proc.returncode != 0:
            raise BuildError(f"{compiler} failed on {SOURCE} ({' '.join(cmd)}):\n{proc.stdout}{proc.stderr}")
        return (work / "bridge.so").read_bytes()


def bridge_library(compiler: str = COMPILER) -> bytes:
    """The compiled library (compiled once per process and set of inputs)."""
    return _compiled(bridge_digest(compiler), compiler)


def pythonfmu_library() -> Path:
    """The prebuilt linux64 library of the installed pythonfmu, which our FMUs no longer carry."""
    import pythonfmu

    return Path(pythonfmu.__file__).resolve().parent / "resources" / "binaries" / PLATFORM / "libpythonfmu-export.so"


def with_library(fmu: Path, library: bytes, dest: Path) -> Path:
    """A copy of ``fmu`` at ``dest`` whose linux64 library is ``library`` (e.g. to compare with pythonfmu's)."""
    return rewrite_entry(fmu, dest, f"binaries/{PLATFORM}/{Path(fmu).stem}.so", lambda _: library)
