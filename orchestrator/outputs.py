"""Output folders: where a run may write, who writes there, and how files are written.

Everything a run or a sweep writes goes through this module, so the policy is in one place:

- :func:`check_destination` refuses the file-system root and system folders (``/etc``, ``/usr``, ...) and
  a path that names an existing file where a folder is meant;
- :class:`FolderLock` is an exclusive ``flock`` on ``<folder>/.auv-cosim.lock`` holding the owner's pid: a
  second run on the same folder is refused with that pid, and the lock goes away with its process
  (no stale lock survives a crash);
- :func:`previous_run_files` and :func:`remove_files` let ``--force`` replace only the files a run writes,
  never a folder tree or anything else;
- :func:`open_new` opens an output file without following a symbolic link planted in its place, and
  :func:`write_atomic` writes a private temporary file (created exclusively, so never through a link)
  and renames it over the target (which replaces a link, never its target).
"""

from __future__ import annotations

import errno
import os
import secrets
from collections.abc import Iterable, Sequence
from pathlib import Path

from .errors import CosimError

RUN_FILES = ("results.csv", "run.json", "fmu.log")
"""The files a run writes into its output folder (and the only ones ``--force`` removes)."""
LOCK_NAME = ".auv-cosim.lock"
SYSTEM_FOLDERS = ("/bin", "/boot", "/dev", "/etc", "/lib", "/lib32", "/lib64", "/libx32", "/proc", "/sbin", "/sys",
                  "/usr", "/System", "/Library", "/private/etc", "C:\\Windows")  # fmt: skip
"""Folders (and everything under them) no output is written into. Top-level folders such as ``/var`` or
``/home`` themselves are refused too, their subfolders are not."""


class OutputError(CosimError):
    """An output folder or file that cannot or must not be written."""


def _describe_os_error(exc: OSError) -> str:
    if exc.errno == errno.ENOSPC:
        return "no space left on the device"
    if exc.errno == errno.EDQUOT:
        return "disk quota exceeded"
    if exc.errno in (errno.EACCES, errno.EPERM):
        return "permission denied"
    if exc.errno == errno.EROFS:
        return "read-only file system"
    if exc.errno == errno.ELOOP:
        return "it is a symbolic link: refusing to write through it"
    if exc.errno == errno.EFBIG:
        return "file too large (a file-size limit)"
    return exc.strerror or str(exc)


def os_error(exc: OSError, path: str | Path, doing: str = "writing") -> OutputError:
    """An :class:`OutputError` naming the file and what the operating system said, in one line."""
    error = OutputError(f"{doing} failed: {_describe_os_error(exc)}", file=path)
    error.errno = exc.errno
    return error


def check_destination(folder: str | Path, option: str = "--out") -> Path:
    """The folder, checked: not the root or a system folder, not an existing file. Nothing is created."""
    path = Path(folder)
    resolved = Path(os.path.realpath(path))
    if resolved == Path(resolved.anchor):
        raise OutputError(f"{option} {folder}: refusing to write into the root of the file system")
    if resolved.parent == Path(resolved.anchor):  # /var, /home, /tmp, /opt ... themselves
        raise OutputError(f"{option} {folder}: refusing to write into the top-level folder {resolved}")
    for system in SYSTEM_FOLDERS:
        if resolved == Path(system) or Path(system) in resolved.parents:
            raise OutputError(f"{option} {folder}: refusing to write into the system folder {system}")
    for source, exact in PROTECTED:
        if resolved == source or (not exact and source in resolved.parents):
            raise OutputError(
                f"{option} {folder}: refusing to write into the project's own source folder {source} "
                "(its files go into FMUs and releases): use results/ or a folder of your own"
            )
    if path.exists() and not path.is_dir():
        raise OutputError(f"{option} {folder}: is an existing file, not a folder")
    return path


PROTECTED: list[tuple[Path, bool]] = []
"""Folders no output goes into (resolved, and whether only the folder itself, not what is under it): the
application registers its source tree (:func:`protect`)."""


def protect(folder: str | Path, exact: bool = False) -> None:
    """Refuse ``folder`` (and, unless ``exact``, everything under it) as an output folder."""
    entry = (Path(os.path.realpath(folder)), exact)
    if entry not in PROTECTED:
        PROTECTED.append(entry)


def previous_run_files(folder: Path, names: Sequence[str] = RUN_FILES) -> list[Path]:
    """The files of a previous run in ``folder`` (symbolic links in their place included)."""
    return [folder / n for n in names if os.path.lexists(folder / n)]


def remove_files(paths: Iterable[Path]) -> None:
    """Remove these files (a link is removed, not its target); a folder among them is refused."""
    for path in paths:
        if path.is_dir() and not path.is_symlink():
            raise OutputError("is a folder: --force replaces a run's files, never a folder", file=path)
        try:
            path.unlink(missing_ok=True)
        except OSError as exc:
            raise os_error(exc, path, "removing the previous run's file") from None


def make_folder(folder: Path) -> None:
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise OutputError("is an existing file, not a folder", file=folder) from None
    except OSError as exc:
        raise os_error(exc, folder, "creating the output folder") from None


_NOFOLLOW = getattr(os, "O_NOFOLLOW", 0)
_BINARY = getattr(os, "O_BINARY", 0)


def open_new(path: str | Path, append: bool = False) -> int:
    """A file descriptor of ``path`` opened for writing (truncated unless ``append``) without following a
    symbolic link in its place (an :class:`OutputError` if there is one)."""
    flags = os.O_WRONLY | os.O_CREAT | _NOFOLLOW | _BINARY | (os.O_APPEND if append else os.O_TRUNC)
    try:
        return os.open(path, flags, 0o644)
    except OSError as exc:
        raise os_error(exc, path) from None


def open_text(path: str | Path, append: bool = False, buffering: int = -1):
    """:func:`open_new` as a text file (UTF-8, no newline translation)."""
    return open(open_new(path, append), "w", encoding="utf-8", newline="", buffering=buffering)


def open_exclusive(path: str | Path):
    """A new binary file at ``path``, created exclusively (never through a link, never over a file)."""
    try:
        return open(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW | _BINARY, 0o644), "wb")
    except OSError as exc:
        raise os_error(exc, path) from None


def private_name(path: str | Path) -> Path:
    """A temporary name beside ``path`` that no one can have planted (random)."""
    path = Path(path)
    return path.with_name(f".{path.name}.{secrets.token_hex(6)}.tmp")


def write_atomic(path: str | Path, text: str | bytes, reserve: int = 0) -> None:
    """Write ``text`` (UTF-8) or bytes to ``path`` through a private temporary file renamed over it (a link
    planted at ``path`` is replaced, never written through).

    ``reserve``: when the rename cannot be done for lack of space (a full disk), ``path`` is overwritten in
    place instead, provided the new text fits in the blocks it already holds (:func:`reserve_space` made
    them); that write is not atomic, but it is the only one a full disk allows.
    """
    path = Path(path)
    data = text if isinstance(text, bytes) else text.encode("utf-8")
    tmp = private_name(path)
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | _NOFOLLOW | _BINARY, 0o644)
        try:
            _write_all(fd, data)
        finally:
            os.close(fd)
        os.replace(tmp, path)
        return
    except OSError as exc:
        try:
            tmp.unlink(missing_ok=True)
        except OSError:
            pass
        if exc.errno not in (errno.ENOSPC, errno.EDQUOT) or not _overwrite_in_place(path, data):
            raise os_error(exc, path) from None


def reserve_space(path: str | Path, size: int) -> None:
    """Make ``path`` hold at least ``size`` bytes of disk (its text followed by blanks, still valid JSON):
    a later :func:`write_atomic` can then overwrite it in place on a full disk."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | _NOFOLLOW | _BINARY)
    except OSError:
        return
    try:
        missing = size - os.fstat(fd).st_size
        if missing > 0:
            _write_all(fd, b" " * (missing - 1) + b"\n")
    except OSError:
        pass  # a reserve is a precaution: the disk may already be full
    finally:
        os.close(fd)


def _overwrite_in_place(path: Path, data: bytes) -> bool:
    try:
        fd = os.open(path, os.O_WRONLY | _NOFOLLOW | _BINARY)
    except OSError:
        return False
    try:
        if os.fstat(fd).st_size < len(data):
            return False
        _write_all(fd, data)
        os.ftruncate(fd, len(data))
        return True
    except OSError:
        return False
    finally:
        os.close(fd)


def _write_all(fd: int, data: bytes) -> None:
    view = memoryview(data)
    while view:
        view = view[os.write(fd, view) :]


class FolderLock:
    """An exclusive lock on an output folder for the life of this process (and of the children that
    inherit the descriptor): ``flock`` on ``<folder>/.auv-cosim.lock``, which holds the owner's pid."""

    def __init__(self, folder: str | Path, what: str = "run", name: str = LOCK_NAME) -> None:
        self.folder = Path(folder)
        self.path = self.folder / name
        self.what = what
        self.fd: int | None = None

    def acquire(self) -> FolderLock:
        try:
            import fcntl
        except ImportError:  # pragma: no cover - Windows: no advisory locks here
            return self
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT | _NOFOLLOW, 0o644)
            except OSError as exc:
                raise os_error(exc, self.path, "locking the output folder") from None
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = os.pread(fd, 200, 0).decode("utf-8", "replace").strip() or "unknown"
                os.close(fd)
                raise OutputError(
                    f"another {self.what} is writing here (pid {holder}): wait for it to end or choose another --out",
                    file=self.folder,
                ) from None
            # The holder before us may have removed the file after we opened it: lock the file that is there.
            try:
                same = os.path.samestat(os.fstat(fd), os.stat(self.path, follow_symlinks=False))
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        self.fd = fd
        return self

    def release(self) -> None:
        """Remove the lock file and release the lock (the removal first, under the lock: see acquire)."""
        if self.fd is None:
            return
        try:
            if os.path.samestat(os.fstat(self.fd), os.stat(self.path, follow_symlinks=False)):
                self.path.unlink()
        except OSError:
            pass
        os.close(self.fd)
        self.fd = None

    def __enter__(self) -> FolderLock:
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


def prepare_folder(folder: str | Path, force: bool = False, files: Sequence[str] = RUN_FILES, what: str = "run",
                   option: str = "--out") -> FolderLock:  # fmt: skip
    """Check, create and lock an output folder for a run; refuse (without ``force``) or remove (with it)
    the files of a previous run there. The lock is held until :meth:`FolderLock.release` or process exit."""
    path = check_destination(folder, option)
    make_folder(path)
    lock = FolderLock(path, what).acquire()
    try:
        previous = previous_run_files(path, files)
        if previous and not force and not (what == "run" and only_a_failed_start(path)):
            raise OutputError(
                f"holds the results of another run ({', '.join(p.name for p in previous)}): --force to replace "
                f"them, or {option} another folder",
                file=path,
            )
        remove_files(previous)
    except BaseException:
        lock.release()
        raise
    return lock


def only_a_failed_start(folder: Path) -> bool:
    """Whether the run files in ``folder`` are only the record of a run that failed before its first step
    (``run.json`` says ``failed`` after 0 steps, ``results.csv`` holds no row): nothing computed is lost by
    replacing them, so they never block the next run."""
    import json

    try:
        fd = os.open(folder / "run.json", os.O_RDONLY | _NOFOLLOW)
        with open(fd, "rb") as f:
            record = json.loads(f.read(1 << 20))
    except (OSError, ValueError):
        return False
    if not isinstance(record, dict) or record.get("status") != "failed" or record.get("steps") not in (0, None):
        return False
    csv = folder / "results.csv"
    if os.path.lexists(csv):
        try:
            fd = os.open(csv, os.O_RDONLY | _NOFOLLOW)
            with open(fd, "rb") as f:
                rows = f.read(1 << 16).count(b"\n")
        except OSError:
            return False
        if rows > 1:
            return False
    return True
