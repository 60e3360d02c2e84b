"""What every FMU builder shares (``build.py`` for the Python FMUs, ``build_c.py`` for the C twins,
``build_bridge.py`` for the Python FMUs' library): the deterministic archive and its build record, the
platform, the C compiler's identity and the FMI headers. It imports no builder, so no builder imports
another in a circle.
"""

from __future__ import annotations

import json
import os
import shutil
import struct
import subprocess
import tempfile
import uuid
import zipfile
from functools import lru_cache
from pathlib import Path

from .errors import BuildError

BUILD_INFO = "resources/auvcosim_build.json"
"""The entry of every FMU we build that records what it was built from (its ``source_digest`` first)."""
ZIP_DATE = (1980, 1, 1, 0, 0, 0)
GUID_NAMESPACE = uuid.UUID("5f1d0c4e-6a52-4c55-9d0e-5a0b1f2c3d4e")
PLATFORM = "linux64"


def stored_digest(fmu: Path) -> str | None:
    """The source digest recorded in a built FMU, or None if absent or unreadable."""
    try:
        with zipfile.ZipFile(fmu) as zf:
            return json.loads(zf.read(BUILD_INFO))["source_digest"]
    except (OSError, KeyError, ValueError, zipfile.BadZipFile):
        return None


def write_deterministic_zip(entries: dict[str, bytes], dest: Path) -> None:
    """Write an archive whose bytes depend only on ``entries``: sorted names, fixed timestamps and
    permissions, deflate level 9; atomically (a partial file never has the final name)."""
    # A private temporary name: two builds of the same FMU at once must not write into one file.
    fd, name = tempfile.mkstemp(dir=dest.parent, prefix=f".{dest.name}.", suffix=".part")
    os.close(fd)
    tmp = Path(name)
    with zipfile.ZipFile(tmp, "w") as out:
        for entry in sorted(entries):
            zinfo = zipfile.ZipInfo(entry, date_time=ZIP_DATE)
            zinfo.compress_type = zipfile.ZIP_DEFLATED
            zinfo.external_attr = 0o644 << 16
            zinfo.create_system = 3
            out.writestr(zinfo, entries[entry], compresslevel=9)
    os.chmod(tmp, 0o644)
    tmp.replace(dest)


def rewrite_entry(archive: Path, dest: Path, name: str, change) -> Path:
    """A copy of ``archive`` at ``dest`` whose entry ``name`` is ``change(its bytes)`` (for comparisons, tests)."""
    with zipfile.ZipFile(archive) as zin, zipfile.ZipFile(dest, "w") as zout:
        if name not in zin.namelist():
            raise KeyError(f"{archive} has no entry {name}")
        for item in zin.infolist():
            data = zin.read(item.filename)
            zout.writestr(item, change(data) if item.filename == name else data)
    return dest


# ------------------------------------------------------------------------------------- compiling
def fmi_headers_dir() -> Path:
    """The FMI 2.0 and 3.0 headers shipped with the installed fmpy (``fmpy/c-code``)."""
    import fmpy

    headers = Path(fmpy.__file__).resolve().parent / "c-code"
    names = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h", "fmi3Functions.h",
             "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")  # fmt: skip
    missing = [h for h in names if not (headers / h).is_file()]
    if missing:
        raise BuildError(f"the installed fmpy {fmpy.__version__} has no FMI headers {missing} in {headers}")
    return headers


@lru_cache(maxsize=8)
def _ask_compiler(path: str) -> tuple[str, str]:
    """(``--version`` output, ``-dumpmachine`` target) of a compiler, asked once per process: every twin's
    staleness check needs the identity, and two processes per twin were most of ``auv-cosim run``'s check."""
    version = subprocess.run([path, "--version"], capture_output=True, text=True, check=True).stdout
    target = subprocess.run([path, "-dumpmachine"], capture_output=True, text=True, check=True).stdout
    return version, target.strip()


def compiler_identity(compiler: str = "gcc", what: str = "the C twins (fmus/*_c/)",
                      hint: str = " or skip the C FMUs") -> str:  # fmt: skip
    """``<first line of --version> / <target triple>`` of the compiler; BuildError if it is missing, naming
    ``what`` needs it and ending with ``hint`` (what else the user can do, after "install it")."""
    path = shutil.which(compiler)
    if path is None:
        raise BuildError(
            f"C compiler {compiler!r} not found on PATH: {what} is compiled with the machine's gcc; "
            f"install it (e.g. `apt-get install gcc`){hint}"
        )
    try:
        version, target = _ask_compiler(path)
    except (OSError, subprocess.CalledProcessError) as exc:
        raise BuildError(f"C compiler {path} does not run: {exc}") from exc
    if "linux" not in target or struct.calcsize("P") != 8:
        raise BuildError(f"{what} is built for {PLATFORM} only; compiler {path} targets {target!r}")
    return f"{version.splitlines()[0].strip()} / {target}"
