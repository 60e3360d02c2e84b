"""Build every FMU under ``fmus/`` into ``build/fmus/``, reproducibly, skipping the ones that are current.

Each FMU is one slave script ``fmus/<block>/<name>_fmu.py`` whose class derives from ``auvfmu.AuvSlave``.
pythonfmu packs it with the bundled ``auv_core`` package and ``auvfmu`` module; we then re-pack the
archive so that the same sources give the same bytes: sorted entries, fixed timestamps, a GUID derived
from the sources' digest, no generation date. The linux64 library is our own (``fmus/build_bridge.py``)
instead of pythonfmu's prebuilt one; the win64 one stays pythonfmu's. The digest of everything that goes
into an FMU is stored in ``resources/auvcosim_build.json``; an FMU whose stored digest matches is not
rebuilt.
"""

from __future__ import annotations

import argparse
import ast
import hashlib
import json
import os
import subprocess
import sys
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree

from .auvfmu import tree_digest
from .errors import BuildError
from .packaging import BUILD_INFO, GUID_NAMESPACE, PLATFORM, stored_digest, write_deterministic_zip

HERE = Path(__file__).resolve().parent
PROJECT_ROOT = HERE.parent
CORE_DIR = PROJECT_ROOT / "auv_core"
COMMON_MODULE = HERE / "auvfmu.py"
PACKAGING = HERE / "packaging.py"  # how the archive is written: part of every FMU's digest
DEFAULT_DEST = PROJECT_ROOT / "build" / "fmus"


@dataclass(frozen=True)
class FmuSource:
    """One FMU to build: its slave script and the model identifier (class name) it defines."""

    script: Path
    model_identifier: str

    @property
    def filename(self) -> str:
        return f"{self.model_identifier}.fmu"


SLAVE_BASES = ("AuvSlave", "ControllerSlave")
"""The base classes of auvfmu that an FMU's slave class derives from."""


def _slave_class(script: Path) -> str:
    """The name of the class in ``script`` that derives from an auvfmu base (read with ast, not imported)."""
    tree = ast.parse(script.read_text(), filename=str(script))
    names = [
        node.name
        for node in tree.body
        if isinstance(node, ast.ClassDef) and any(isinstance(b, ast.Name) and b.id in SLAVE_BASES for b in node.bases)
    ]
    if len(names) != 1:
        bases = " or ".join(SLAVE_BASES)
        raise BuildError(f"{script}: expected exactly one class deriving from {bases}, found {names or 'none'}")
    return names[0]


def discover(root: Path = HERE) -> list[FmuSource]:
    """Every ``<block>/*_fmu.py`` under ``root``, sorted; slave module names must be unique."""
    scripts = sorted(root.glob("*/*_fmu.py"))
    stems = [s.stem for s in scripts]
    duplicates = {s for s in stems if stems.count(s) > 1}
    if duplicates:
        raise BuildError(f"slave module names must be unique across FMUs (pythonfmu keys them by name): {duplicates}")
    return [FmuSource(s, _slave_class(s)) for s in scripts]


def source_digest(source: FmuSource) -> str:
    """Digest of everything that determines the FMU's bytes."""
    import pythonfmu

    h = hashlib.sha256()
    h.update(f"pythonfmu {pythonfmu.__version__}\n".encode())
    for path in sorted((Path(pythonfmu.__file__).parent / "resources" / "binaries").rglob("*")):
        if path.is_file():
            h.update(hashlib.sha256(path.read_bytes()).digest())
    for part in (source.script, CORE_DIR, COMMON_MODULE, Path(__file__).resolve(), PACKAGING):
        h.update(part.name.encode() + b"\0" + tree_digest(part).encode() + b"\n")
    from .build_bridge import bridge_digest  # here: it compiles a library on first use

    h.update(f"bridge {bridge_digest()}\n".encode())
    return h.hexdigest()


def _pythonfmu_build(source: FmuSource, workdir: Path) -> Path:
    """Run pythonfmu's builder in a fresh interpreter, with the bundled modules importable by name."""
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(HERE), str(PROJECT_ROOT), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    code = (
        "import sys; from pythonfmu.builder import FmuBuilder; "
        "FmuBuilder.build_FMU(sys.argv[1], dest=sys.argv[2], project_files=sys.argv[3:], "
        "canGetAndSetFMUstate=True, canSerializeFMUstate=True)"
    )
    cmd = [sys.executable, "-c", code, str(source.script), str(workdir), str(CORE_DIR), str(COMMON_MODULE)]
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=workdir)
    if proc.returncode != 0:
        raise BuildError(f"pythonfmu failed to build {source.script}:\n{proc.stdout}{proc.stderr}")
    built = workdir / source.filename
    if not built.exists():
        raise BuildError(f"pythonfmu did not produce {built} from {source.script}")
    return built


CORE_FILES = (".py", ".toml")
"""What the bundled auv_core is made of: its modules and its data files. pythonfmu copies the whole folder,
so anything else that lies there (a run's results.csv, a .pyc, an editor's backup) is left out."""


def _made_of(entry: str) -> bool:
    """Whether an entry of pythonfmu's archive is one of the files the FMU is made of."""
    if entry.startswith("resources/auv_core/"):
        return entry.endswith(CORE_FILES) and "/__pycache__/" not in entry
    return "/__pycache__/" not in entry and not entry.endswith(".pyc")


def _repack(raw: Path, dest: Path, source: FmuSource, digest: str) -> None:
    """Rewrite pythonfmu's archive deterministically, with a digest-derived GUID and the build info."""
    with zipfile.ZipFile(raw) as zf:
        entries = {info.filename: zf.read(info.filename) for info in zf.infolist()
                   if not info.is_dir() and _made_of(info.filename)}  # fmt: skip
    root = ElementTree.fromstring(entries["modelDescription.xml"])
    root.set("guid", "{" + str(uuid.uuid5(GUID_NAMESPACE, digest)) + "}")
    root.attrib.pop("generationDateAndTime", None)
    ElementTree.indent(root, space="  ")
    entries["modelDescription.xml"] = ElementTree.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"
    from .build_bridge import bridge_info, bridge_library

    library = f"binaries/{PLATFORM}/{source.model_identifier}.so"
    if library not in entries:
        raise BuildError(f"pythonfmu's archive of {source.script} has no {library} to replace")
    entries[library] = bridge_library()
    import pythonfmu

    info = {
        "model_identifier": source.model_identifier,
        "slave_module": source.script.stem,
        "source_digest": digest,
        "pythonfmu": pythonfmu.__version__,
        "bundled": ["auv_core", "auvfmu", source.script.stem, "pythonfmu"],
        "binaries": {PLATFORM: bridge_info(), "win64": f"pythonfmu {pythonfmu.__version__}"},
    }
    entries[BUILD_INFO] = (json.dumps(info, indent=2, sort_keys=True) + "\n").encode()
    write_deterministic_zip(entries, dest)


def build_fmu(source: FmuSource, dest_dir: Path, force: bool = False) -> tuple[Path, bool]:
    """Build one FMU into ``dest_dir``; return its path and whether it was (re)built."""
    dest_dir.mkdir(parents=True, exist_ok=True)
    dest = dest_dir / source.filename
    digest = source_digest(source)
    if not force and dest.exists() and stored_digest(dest) == digest:
        return dest, False
    with tempfile.TemporaryDirectory(prefix="auvcosim_build_") as tmp:
        raw = _pythonfmu_build(source, Path(tmp))
        _repack(raw, dest, source, digest)
    return dest, True


def build_all(dest_dir: Path | str = DEFAULT_DEST, force: bool = False, log=print) -> list[Path]:
    """Build every FMU of the project into ``dest_dir`` (default ``build/fmus``); return their paths."""
    dest_dir = Path(dest_dir)
    paths = []
    for source in discover():
        path, rebuilt = build_fmu(source, dest_dir, force)
        if log is not None:
            log(f"{'built' if rebuilt else 'up to date'}: {path}")
        paths.append(path)
    return paths


def command_line(prog: str, description: str, build, argv: list[str] | None = None) -> int:
    """``python -m fmus.build`` and ``python -m fmus.build_c``: ``build(dest_dir, force)`` with --out, --force."""
    parser = argparse.ArgumentParser(prog=prog, description=description)
    parser.add_argument("--out", default=str(DEFAULT_DEST), help="destination folder (default build/fmus)")
    parser.add_argument("--force", action="store_true", help="rebuild even if up to date")
    args = parser.parse_args(argv)
    try:
        build(args.out, args.force)
    except BuildError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    return 0


def main(argv: list[str] | None = None) -> int:
    return command_line("python -m fmus.build", __doc__.splitlines()[0], build_all, argv)


if __name__ == "__main__":
    sys.exit(main())
