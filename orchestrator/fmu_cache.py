"""The extraction cache: each FMU archive extracted once per user, keyed by its SHA-256, kept across runs.

Extracting an FMU on every run, and removing it afterwards, is a good part of a short run's start-up;
a Python FMU extracted afresh also compiles its modules again (its bytecode went with the folder). So
:class:`~orchestrator.fmu.FmuArchive` takes an archive's files from ``<cache>/<sha256>/`` when they are
there, and extracts them there first when they are not.

Where: ``$AUV_COSIM_FMU_CACHE`` if set (``off`` turns the cache off: every archive is then extracted
into a private temporary folder and removed after the run, as before), else
``$XDG_CACHE_HOME/auv-cosim/fmus``, else ``~/.cache/auv-cosim/fmus``. POSIX only (elsewhere: no cache).

Safety. The cache is input the next run trusts, so

- the key is the SHA-256 of the archive's bytes, computed on every open (a changed archive, whatever its
  name or date, has another entry); the archive itself is checked as untrusted input on every open, as
  without the cache (:func:`~orchestrator.fmu.check_entries`);
- the cache folder is created private (mode 0700) and used only if it is a real folder (not a link),
  owned by the user, and closed to group and others; otherwise nothing is cached (a debug message says
  why) and the archive is extracted privately;
- the cache folder and every folder above it must be closed to other users (:mod:`orchestrator.private_dirs`:
  whoever can write a parent could swap the cache for a link between a check and a use), or nothing is
  cached;
- an entry is used only after its tree is walked without following a link (a link anywhere refuses it)
  and holds exactly the archive's files (no more, no fewer; only Python's ``__pycache__`` folders and the
  manifests of their bytecode may be extra) with the archive's sizes and CRC-32s, read
  through descriptors opened with ``O_NOFOLLOW``: an entry that was changed, truncated or tampered with is
  moved away and extracted afresh;
- the bytecode of a Python FMU's modules is compiled by the cache itself when the entry is made
  (:func:`compile_bytecode`), and each ``.pyc`` this interpreter could load is checked at every use against
  the size and CRC-32 recorded then (a planted or changed one refuses the entry): every file that can run
  is checked;
- an entry appears atomically: the archive is extracted into a private temporary folder inside the
  cache and renamed to its key; two runs that extract the same archive at once both succeed, the second
  rename fails and that run uses the first one's entry (after checking it like any other).

Removal policy: an entry's folder time is set at every use; at every new extraction, entries unused for
:data:`MAX_AGE_DAYS` days and temporary folders older than a day (a run killed while extracting) are
removed (renamed away first, so no run ever sees half an entry). Nothing else removes entries: deleting
the cache folder at any time is safe (between runs; a running Python FMU may still import from it).
"""

from __future__ import annotations

import json
import logging
import os
import secrets
import shutil
import stat
import sys
import time
import zipfile
import zlib
from collections.abc import Callable, Sequence
from pathlib import Path, PurePosixPath

from .private_dirs import unsafe_because

ENV = "AUV_COSIM_FMU_CACHE"
MAX_AGE_DAYS = 30
PYCACHE = "__pycache__"
log = logging.getLogger("orchestrator.fmu_cache")


def cache_root() -> Path | None:
    """The cache folder (not created here), or None when the cache is off or unsupported."""
    value = os.environ.get(ENV, "")
    if value.lower() in ("off", "0", "no", "false"):
        return None
    if os.name != "posix":
        return None
    if value:
        return Path(value)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "auv-cosim" / "fmus"


def _private_folder(path: Path) -> str | None:
    """None if ``path`` is a real folder of this user closed to others, else why not."""
    try:
        st = os.lstat(path)
    except OSError as exc:
        return f"{path}: {exc.strerror}"
    if not stat.S_ISDIR(st.st_mode):
        return f"{path} is not a folder (a link?)"
    if st.st_uid != os.getuid():
        return f"{path} belongs to another user"
    if st.st_mode & 0o077:
        return f"{path} is open to group or others (mode {stat.S_IMODE(st.st_mode):o})"
    return None


def usable_root() -> Path | None:
    """The cache folder, created if needed, if it is safe to use (module docstring); else None."""
    root = cache_root()
    if root is None:
        return None
    try:
        root.mkdir(mode=0o700, parents=True, exist_ok=True)
    except OSError as exc:
        log.debug("no FMU cache: cannot create %s: %s", root, exc.strerror)
        return None
    why = _private_folder(root) or unsafe_because(root)
    if why is not None:
        log.debug("no FMU cache: %s", why)
        return None
    return root


def _matches(entry: Path, infos: Sequence[zipfile.ZipInfo]) -> bool:
    """Whether ``entry`` holds exactly the archive's files with their sizes and CRC-32s, with no link in it
    (only ``__pycache__`` folders extra)."""
    expected = {PurePosixPath(i.filename.replace("\\", "/")).as_posix(): i for i in infos}
    folders = {name for name, i in expected.items() if i.is_dir()}
    for name in list(expected):  # the folders that files imply
        parts = name.split("/")[:-1]
        folders.update("/".join(parts[: k + 1]) for k in range(len(parts)))
    seen: set[str] = set()
    pending = [("", entry)]
    while pending:
        prefix, folder = pending.pop()
        try:
            items = list(os.scandir(folder))
        except OSError:
            return False
        for item in items:
            name = prefix + item.name
            if item.is_symlink():
                return False
            if item.is_dir(follow_symlinks=False):
                if item.name == PYCACHE and name not in folders:
                    if not _only_files(Path(item.path)):
                        return False
                    continue  # its bytecode is checked against the manifest (_bytecode_matches)
                if name not in folders:
                    return False
                pending.append((name + "/", Path(item.path)))
            elif item.is_file(follow_symlinks=False) and name.startswith(".bytecode-") and name.endswith(".json"):
                continue  # a manifest of bytecode (compile_bytecode)
            elif item.is_file(follow_symlinks=False):
                info = expected.get(name)
                if info is None or info.is_dir() or not _same_content(Path(item.path), info):
                    return False
                seen.add(name)
            else:
                return False  # a device, a socket, a fifo
    return seen == {name for name, i in expected.items() if not i.is_dir()}


def _only_files(folder: Path) -> bool:
    try:
        return all(item.is_file(follow_symlinks=False) for item in os.scandir(folder))
    except OSError:
        return False


def _bytecode_manifest() -> str:
    return f".bytecode-{sys.implementation.cache_tag}.json"


def _ours(pyc: str) -> bool:
    """Whether a file of a ``__pycache__`` folder is bytecode this interpreter would load."""
    tag = sys.implementation.cache_tag
    return tag is not None and pyc.endswith(".pyc") and f".{tag}." in pyc


def compile_bytecode(entry: Path, infos: Sequence[zipfile.ZipInfo]) -> None:
    """Compile the archive's Python modules into ``entry`` (for this interpreter) and record each ``.pyc``
    file's size and CRC-32 in the entry's manifest: bytecode the check (:func:`_bytecode_matches`) can vouch
    for, written by the cache rather than lazily by an import it cannot watch."""
    import importlib.util
    import py_compile

    record: dict[str, list[int]] = {}
    for info in infos:
        name = info.filename.replace("\\", "/")
        if info.is_dir() or not name.endswith(".py"):
            continue
        source = entry / name
        target = Path(importlib.util.cache_from_source(str(source)))
        try:
            py_compile.compile(str(source), cfile=str(target), doraise=True)
        except (py_compile.PyCompileError, OSError, ValueError):
            continue  # a module Python cannot compile: no bytecode, and its import fails as it would anyway
        data = target.read_bytes()
        record[target.relative_to(entry).as_posix()] = [len(data), zlib.crc32(data)]
    manifest = entry / _bytecode_manifest()
    tmp = manifest.with_name(f"{manifest.name}.{secrets.token_hex(4)}")
    tmp.write_text(json.dumps(record, sort_keys=True))
    os.replace(tmp, manifest)


def _bytecode_matches(entry: Path) -> bool | None:
    """Whether every ``.pyc`` of ``entry`` this interpreter could load is in the manifest with its size and
    CRC-32 (None: there is no manifest for this interpreter yet)."""
    try:
        fd = os.open(entry / _bytecode_manifest(), os.O_RDONLY | os.O_NOFOLLOW)
    except FileNotFoundError:
        return None
    except OSError:
        return False
    try:
        with open(fd, "rb") as f:
            record = json.loads(f.read())
    except ValueError:
        return False
    for folder in entry.rglob(PYCACHE):
        for item in os.scandir(folder):
            if not _ours(item.name):
                continue  # another interpreter's bytecode: never loaded by this one
            name = Path(item.path).relative_to(entry).as_posix()
            size_crc = record.get(name)
            if size_crc is None or not _same_file(Path(item.path), *size_crc):
                return False
    return True


def _same_content(path: Path, info: zipfile.ZipInfo) -> bool:
    return _same_file(path, info.file_size, info.CRC)


def _same_file(path: Path, size: int, crc32: int) -> bool:
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW)
    except OSError:
        return False
    try:
        if os.fstat(fd).st_size != size:
            return False
        crc = 0
        while block := os.read(fd, 1 << 20):
            crc = zlib.crc32(block, crc)
        return crc == crc32
    finally:
        os.close(fd)


def _discard(path: Path) -> None:
    """Remove a folder of the cache, renaming it away first (no run sees it half removed)."""
    gone = path.with_name(f".gone-{secrets.token_hex(6)}")
    try:
        os.rename(path, gone)
    except OSError:
        return
    shutil.rmtree(gone, ignore_errors=True)


def prune(root: Path, keep: str, now: float | None = None) -> None:
    """The removal policy (module docstring): entries unused for MAX_AGE_DAYS, stale temporary folders."""
    now = time.time() if now is None else now
    try:
        items = list(os.scandir(root))
    except OSError:
        return
    for item in items:
        if item.name == keep or not item.is_dir(follow_symlinks=False):
            continue
        try:
            age = now - item.stat(follow_symlinks=False).st_mtime
        except OSError:
            continue
        if item.name.startswith(".gone-") or (item.name.startswith(".tmp-") and age > 86400):
            shutil.rmtree(item.path, ignore_errors=True)
        elif not item.name.startswith(".") and age > MAX_AGE_DAYS * 86400:
            _discard(Path(item.path))


def _bytecode_ready(entry: Path, infos: Sequence[zipfile.ZipInfo]) -> bool:
    """The entry's bytecode checked; compiled now for an interpreter that has no manifest there yet. An
    archive without Python modules has no bytecode and no manifest (any ``__pycache__`` refuses it)."""
    if not any(i.filename.endswith(".py") for i in infos):
        return not any(entry.rglob(PYCACHE))
    ok = _bytecode_matches(entry)
    if ok is None:
        try:
            compile_bytecode(entry, infos)
        except OSError:
            return False
        return True
    return ok


def cached_extraction(root: Path, sha256: str, infos: Sequence[zipfile.ZipInfo],
                      extract: Callable[[Path], None]) -> Path | None:  # fmt: skip
    """The folder ``<root>/<sha256>`` holding the archive's files, extracted there with ``extract(folder)``
    if it is not there yet (or was changed); None if no folder can be made in the cache (the caller
    extracts privately). ``infos`` are the archive's checked entries; what ``extract`` raises propagates."""
    entry = root / sha256
    if os.path.lexists(entry):
        if _private_folder(entry) is None and _matches(entry, infos) and _bytecode_ready(entry, infos):
            try:
                os.utime(entry)  # the time the removal policy reads
            except OSError:
                pass
            return entry
        log.warning("the cached extraction %s does not match its archive: extracting it again", entry)
        _discard(entry)
    tmp = root / f".tmp-{secrets.token_hex(8)}"
    try:
        tmp.mkdir(mode=0o700)
    except OSError as exc:
        log.debug("no FMU cache: cannot create %s: %s", tmp, exc.strerror)
        return None
    try:
        extract(tmp)
        if any(i.filename.endswith(".py") for i in infos):
            compile_bytecode(tmp, infos)
        os.rename(tmp, entry)
    except OSError:  # another run put the entry there first: use theirs, if it is whole
        shutil.rmtree(tmp, ignore_errors=True)
        if (
            os.path.lexists(entry)
            and _private_folder(entry) is None
            and _matches(entry, infos)
            and _bytecode_ready(entry, infos)
        ):
            return entry
        raise
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    prune(root, keep=sha256)
    return entry
