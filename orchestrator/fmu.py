"""FMU archives and instances, with no assumption about who wrote the FMU.

:class:`FmuArchive` treats an ``.fmu`` as untrusted input: it is checked before anything is extracted
(a zip, no entry escaping the extraction folder, no links, no encrypted entry, only the stored and
deflated methods FMI 2.0 allows, no name that is both a file and a folder, a sane uncompressed size, every
entry's CRC, a ``modelDescription.xml`` that validates (fmpy's reader and schemas), co-simulation support, a plain model
identifier and a binary for this platform inside the archive), extracted once into a private folder and
removed by :meth:`FmuArchive.close`. :class:`FmuInstance` is one instance (a component) of an archive on
the raw FMI functions of :mod:`orchestrator.fmi2`: variables by name and type, typed buffers for the
master's hot path, the FMU's log captured, and every status other than OK and Warning (also one outside
the FMI enumeration) turned into :class:`~orchestrator.errors.FmuCallError` naming the component, the
function, the variable and the time, with the FMU's own last messages. Every FMI call of an instance goes
through its call guard (:mod:`orchestrator.faults`: none, or the watchdog of ``--step-timeout``).
"""

from __future__ import annotations

import ctypes
import hashlib
import math
import shutil
import stat
import tempfile
import zipfile
import zlib
from collections import deque
from collections.abc import Iterable, Sequence
from pathlib import Path, PurePosixPath
from typing import Any, NamedTuple

import fmpy
from fmpy import read_model_description
from fmpy.model_description import ModelDescription, ScalarVariable

from . import fmi2
from .errors import FmuCallError, FmuLoadError
from .faults import NO_GUARD, CallGuard

STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)
NOT_OK = -2
"""``status & NOT_OK`` is nonzero for every status but OK (0) and Warning (1), negative ones included:
the one test the hot path makes."""
MAX_UNCOMPRESSED = 1 << 30  # 1 GiB: far above any real FMU, far below a zip bomb's claim
MAX_RATIO = 1000  # uncompressed / compressed per entry
MAX_ENTRIES = 100_000
COMPRESSIONS = (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED)  # FMI 2.0 section 2.3 allows these two
instances_created = 0  # FMU instances this process has made (a process that loaded FMUs must not fork)


def sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _check_entries(zf: zipfile.ZipFile, path: Path, component: str | None) -> list[zipfile.ZipInfo]:
    infos = zf.infolist()
    if len(infos) > MAX_ENTRIES:
        raise FmuLoadError(f"archive has {len(infos)} entries (limit {MAX_ENTRIES})", file=path, component=component)
    total = 0
    files: set[PurePosixPath] = set()
    folders: set[PurePosixPath] = set()
    for info in infos:
        name = info.filename
        pure = PurePosixPath(name.replace("\\", "/"))
        if name.startswith(("/", "\\")) or (len(name) > 1 and name[1] == ":") or ".." in pure.parts:
            raise FmuLoadError(f"archive entry {name!r} escapes the extraction folder", file=path, component=component)
        mode = info.external_attr >> 16
        if stat.S_ISLNK(mode):
            raise FmuLoadError(f"archive entry {name!r} is a symbolic link", file=path, component=component)
        if info.flag_bits & 0x1:
            raise FmuLoadError(f"archive entry {name!r} is encrypted", file=path, component=component)
        if info.compress_type not in COMPRESSIONS:
            raise FmuLoadError(
                f"archive entry {name!r} uses compression method {info.compress_type}; an FMU may use only "
                "store (0) and deflate (8)",
                file=path,
                component=component,
            )
        folders.update(pure.parents)
        if info.is_dir():
            folders.add(pure)
        elif pure in files:
            raise FmuLoadError(f"archive entry {name!r} appears twice", file=path, component=component)
        else:
            files.add(pure)
        total += info.file_size
        if info.file_size > 1 << 20 and info.compress_size and info.file_size / info.compress_size > MAX_RATIO:
            raise FmuLoadError(
                f"archive entry {name!r} claims a compression ratio of {info.file_size / info.compress_size:.0f} "
                "(a zip bomb?)",
                file=path,
                component=component,
            )
    clash = sorted(files & folders)
    if clash:
        raise FmuLoadError(f"archive entry {str(clash[0])!r} is both a file and a folder", file=path,
                           component=component)  # fmt: skip
    if total > MAX_UNCOMPRESSED:
        raise FmuLoadError(
            f"archive would extract to {total / 2**20:.0f} MiB (limit {MAX_UNCOMPRESSED / 2**20:.0f} MiB)",
            file=path,
            component=component,
        )
    if "modelDescription.xml" not in {i.filename for i in infos}:
        raise FmuLoadError("archive has no modelDescription.xml: not an FMU", file=path, component=component)
    return infos


class FmuArchive:
    """One FMU file, checked, extracted once and shared by all its instances."""

    def __init__(self, path: str | Path, component: str | None = None, workdir: str | Path | None = None) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise FmuLoadError("FMU file not found", file=self.path, component=component)
        if not zipfile.is_zipfile(self.path):
            raise FmuLoadError("not a zip archive: not an FMU", file=self.path, component=component)
        self.sha256 = sha256_file(self.path)
        self.unzip_dir = Path(tempfile.mkdtemp(prefix="auvcosim_fmu_", dir=workdir))
        try:
            try:
                with zipfile.ZipFile(self.path) as zf:
                    infos = _check_entries(zf, self.path, component)
                    self._extract(zf, infos)
            except (zipfile.BadZipFile, zlib.error, EOFError, NotImplementedError, RuntimeError) as exc:
                raise FmuLoadError(f"damaged archive: {exc}", file=self.path, component=component) from None
            except OSError as exc:
                raise FmuLoadError(f"cannot extract the archive into {self.unzip_dir}: {exc.strerror or exc}",
                                   file=self.path, component=component) from None  # fmt: skip
            try:
                self.md: ModelDescription = read_model_description(str(self.unzip_dir), validate=True)
            except Exception as exc:  # fmpy raises its ValidationError or lxml errors
                detail = "; ".join(getattr(exc, "problems", []) or [str(exc)])
                raise FmuLoadError(
                    f"invalid modelDescription.xml: {detail}", file=self.path, component=component
                ) from None
            if self.md.fmiVersion != "2.0":
                raise FmuLoadError(f"FMI version {self.md.fmiVersion} is not 2.0", file=self.path, component=component)
            if self.md.coSimulation is None:
                raise FmuLoadError("the FMU does not support co-simulation", file=self.path, component=component)
            self.model_identifier = self.md.coSimulation.modelIdentifier
            if not _plain_name(self.model_identifier):
                raise FmuLoadError(
                    f"modelIdentifier {self.model_identifier!r} is not a plain file name (FMI 2.0 section 2.2.1)",
                    file=self.path,
                    component=component,
                )
            binary = fmi2.library_path(self.unzip_dir, self.model_identifier)
            if not binary.is_file() or self.unzip_dir.resolve() not in binary.resolve().parents:
                raise FmuLoadError(
                    f"no binary for this platform ({fmpy.platform}): binaries/{fmpy.platform}/"
                    f"{self.model_identifier}{fmpy.sharedLibraryExtension} is missing",
                    file=self.path,
                    component=component,
                )
        except BaseException:
            self.close()
            raise
        self.binary = binary
        self.variables: dict[str, ScalarVariable] = {v.name: v for v in self.md.modelVariables}
        # Direct feedthrough: output vr -> set of input vrs; no dependencies attribute means "all inputs".
        inputs = [v for v in self.md.modelVariables if v.causality == "input"]
        self.feedthrough: dict[str, set[str]] = {}
        for unknown in self.md.outputs:
            deps = unknown.dependencies
            names = {v.name for v in inputs} if deps is None else {d.name for d in deps if d.causality == "input"}
            self.feedthrough[unknown.variable.name] = names

    def _extract(self, zf: zipfile.ZipFile, infos: Iterable[zipfile.ZipInfo]) -> None:
        root = self.unzip_dir.resolve()
        for info in infos:
            target = (root / info.filename.replace("\\", "/")).resolve()
            if root not in target.parents and target != root:
                raise FmuLoadError(f"archive entry {info.filename!r} escapes the extraction folder", file=self.path)
            if info.is_dir():
                target.mkdir(parents=True, exist_ok=True)
                continue
            target.parent.mkdir(parents=True, exist_ok=True)
            with zf.open(info) as src, open(target, "wb") as dst:
                shutil.copyfileobj(src, dst, 1 << 20)

    def enumeration_value(self, variable: str, item: str | int) -> int:
        """The integer of an Enumeration variable's item, given by name (as SSP writes it) or number."""
        var = self.variables[variable]
        items = {i.name: int(i.value) for i in (var.declaredType.items if var.declaredType is not None else [])}
        if isinstance(item, int) and not isinstance(item, bool):
            if items and item not in items.values():
                raise ValueError(f"{item} is not a value of {var.declaredType.name} ({_listing(items)})")
            return item
        if item in items:
            return items[item]
        try:
            number = int(item)
        except (TypeError, ValueError):
            kind = var.declaredType.name if var.declaredType else "the enumeration"
            raise ValueError(f"{item!r} is not an item of {kind} ({_listing(items)})") from None
        return self.enumeration_value(variable, number)

    def close(self) -> None:
        """Remove the extraction folder."""
        shutil.rmtree(self.unzip_dir, ignore_errors=True)



class TypedBuffer(NamedTuple):
    """Preallocated value references and values for repeated get/set of variables of one FMI type."""

    kind: str  # Real, Integer, Boolean, String (Enumeration travels as Integer)
    names: tuple[str, ...]
    vrs: ctypes.Array
    values: ctypes.Array
    n: int


_CTYPE = {"Real": ctypes.c_double, "Integer": ctypes.c_int, "Boolean": ctypes.c_int, "String": ctypes.c_char_p}
KIND = {"Real": "Real", "Integer": "Integer", "Enumeration": "Integer", "Boolean": "Boolean", "String": "String"}
"""The FMI 2.0 function family that carries each variable type."""


def from_c(kind: str, raw: Any) -> Any:
    """A value read from a ctypes buffer as the Python value the master hands on (bool, str, int, float)."""
    if kind == "Boolean":
        return bool(raw)
    if kind == "String":
        return raw.decode("utf-8", "replace") if raw is not None else ""
    return raw


def to_c(kind: str, value: Any) -> Any:
    """A Python value as a ctypes buffer element of ``kind``; ValueError if it does not fit without loss."""
    if kind == "Real":
        return float(value)
    if kind == "Boolean":
        return 1 if value else 0
    if kind == "String":
        return str(value).encode("utf-8")
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"{value!r} is not an integer")
    if not INT32_MIN <= value <= INT32_MAX:
        raise ValueError(f"{value} is outside the 32-bit range of an FMI 2.0 Integer ({INT32_MIN} to {INT32_MAX})")
    return value


INT32_MIN, INT32_MAX = -(2**31), 2**31 - 1


class FmuInstance:
    """One instance of an FMU archive, named after its component, on the raw FMI functions.

    ``time`` is kept by the caller for error messages. The hot path uses :attr:`lib` (the bound raw
    functions, :class:`orchestrator.fmi2.Fmi2Library`), :attr:`handle` and :meth:`buffer`.
    """

    def __init__(self, archive: FmuArchive, name: str, log_sink=None, logging_on: bool = True,
                 guard: CallGuard = NO_GUARD) -> None:  # fmt: skip
        self.archive = archive
        self.guard = guard
        self.name = name
        self.md = archive.md
        self.variables = archive.variables
        self.messages: deque[tuple[int, str]] = deque(maxlen=50)
        self._log_sink = log_sink
        self.time: float | None = None
        self.fatal = False
        self.freed = False
        self.handle = None
        global instances_created
        instances_created += 1  # from here on the FMU's library may be loaded in this process
        try:
            self.lib = guard.call(self, "loading the binary", fmi2.Fmi2Library, archive.binary)
        except fmi2.LibraryError as exc:
            raise FmuLoadError(f"cannot load the FMU's binary: {exc}", file=archive.path, component=name) from None
        self._callbacks, self._log_key = fmi2.callbacks(self._log)
        resources = (archive.unzip_dir / "resources").as_uri()
        self.handle = guard.call(self, "fmi2Instantiate", fmi2.instantiate, self.lib, name, self.md.guid, resources,
                                 self._callbacks, logging_on)  # fmt: skip
        if not self.handle:
            self.freed = True  # no instance to free
            self.lib.unload()
            fmi2.release_callbacks(self._log_key)
            raise FmuLoadError("fmi2Instantiate failed" + self.recent_messages(), file=archive.path, component=name)

    # ------------------------------------------------------------------------------------ logging
    def _log(self, status: int, category: str, text: str) -> None:
        self.messages.append((status, text))
        if self._log_sink is not None:
            self._log_sink(self.name, status, category, text)

    def recent_messages(self, n: int = 3) -> str:
        """The FMU's last ``n`` messages (those of Warning or worse, if any), as ``": a | b"``, or ``""``."""
        relevant = [m for s, m in self.messages if s >= WARNING] or [m for _, m in self.messages]
        return (": " + " | ".join(relevant[-n:])) if relevant else ""

    # ----------------------------------------------------------------------------------- statuses
    def fail(self, function: str, status: int, variable: str | None = None) -> FmuCallError:
        """The error for a call that returned ``status``; marks the instance after Fatal (or after a status
        outside the enumeration, after which nothing the FMU says can be trusted)."""
        known = 0 <= status < len(STATUS)
        if status == FATAL or not known:
            self.fatal = True
        what = STATUS[status] if known else f"{status}, which is not an FMI 2.0 status"
        return FmuCallError(
            f"{function} returned {what}{self.recent_messages()}",
            status=status,
            function=function,
            file=self.archive.path,
            component=self.name,
            variable=variable,
            time=self.time,
        )

    def check(self, function: str, status: int, variable: str | None = None) -> int:
        """``status`` if it is OK or Warning, else raise :meth:`fail`."""
        if status & NOT_OK:
            raise self.fail(function, status, variable)
        return status

    # ------------------------------------------------------------------------------------ lifecycle
    # Every call goes through self.guard (orchestrator.faults): a hang in any of them is caught by the watchdog.
    def setup_experiment(self, start: float, stop: float | None = None, tolerance: float | None = None) -> None:
        status = self.guard.call(self, "fmi2SetupExperiment", self.lib.SetupExperiment, self.handle,
                                 tolerance is not None, tolerance or 0.0, start, stop is not None,
                                 stop if stop is not None else 0.0)  # fmt: skip
        self.check("fmi2SetupExperiment", status)

    def enter_initialization_mode(self) -> None:
        name = "fmi2EnterInitializationMode"
        self.check(name, self.guard.call(self, name, self.lib.EnterInitializationMode, self.handle))

    def exit_initialization_mode(self) -> None:
        name = "fmi2ExitInitializationMode"
        self.check(name, self.guard.call(self, name, self.lib.ExitInitializationMode, self.handle))

    def terminate(self) -> None:
        self.check("fmi2Terminate", self.guard.call(self, "fmi2Terminate", self.lib.Terminate, self.handle))

    def do_step(self, t: float, h: float) -> int:
        """fmi2DoStep; returns OK, Warning or Discard, raises on anything else."""
        self.time = t
        status = self.guard.call(self, "fmi2DoStep", self.lib.DoStep, self.handle, t, h, 1)
        if status == DISCARD:
            return status
        return self.check("fmi2DoStep", status)

    def terminated(self) -> bool:
        """Whether the FMU asks to end the simulation (fmi2GetBooleanStatus(fmi2Terminated)); False if it
        cannot say."""
        if self.lib.GetBooleanStatus is None:
            return False
        value = ctypes.c_int(0)
        status = self.guard.call(self, "fmi2GetBooleanStatus", self.lib.GetBooleanStatus, self.handle,
                                 fmi2.STATUS_KINDS["terminated"], ctypes.byref(value))  # fmt: skip
        return status in (OK, WARNING) and bool(value.value)

    def last_successful_time(self) -> float | None:
        """fmi2GetRealStatus(fmi2LastSuccessfulTime), or None if the FMU cannot say."""
        if self.lib.GetRealStatus is None:
            return None
        value = ctypes.c_double(math.nan)
        status = self.guard.call(self, "fmi2GetRealStatus", self.lib.GetRealStatus, self.handle,
                                 fmi2.STATUS_KINDS["lastSuccessfulTime"], ctypes.byref(value))  # fmt: skip
        return value.value if status in (OK, WARNING) and math.isfinite(value.value) else None

    def get_state(self) -> ctypes.c_void_p:
        state = ctypes.c_void_p()
        if self.lib.GetFMUstate is None:
            raise FmuCallError("the FMU does not export fmi2GetFMUstate", file=self.archive.path, component=self.name)
        name = "fmi2GetFMUstate"
        self.check(name, self.guard.call(self, name, self.lib.GetFMUstate, self.handle, ctypes.byref(state)))
        return state

    def set_state(self, state: ctypes.c_void_p) -> None:
        name = "fmi2SetFMUstate"
        self.check(name, self.guard.call(self, name, self.lib.SetFMUstate, self.handle, state))

    def free_state(self, state: ctypes.c_void_p) -> None:
        name = "fmi2FreeFMUstate"
        self.check(name, self.guard.call(self, name, self.lib.FreeFMUstate, self.handle, ctypes.byref(state)))

    def free(self) -> None:
        """Free the instance and drop the library; after Fatal call nothing (FMI 2.0 section 2.1.3), not
        even fmi2FreeInstance. Safe to call twice."""
        if self.freed:
            return
        self.freed = True
        if not self.fatal:
            self.guard.call(self, "fmi2FreeInstance", self.lib.FreeInstance, self.handle)
            self.lib.unload()
        fmi2.release_callbacks(self._log_key)

    # ----------------------------------------------------------------------------------- variables
    def variable(self, name: str) -> ScalarVariable:
        return self.variables[name]

    def buffer(self, names: Sequence[str], kind: str | None = None) -> TypedBuffer:
        """A preallocated buffer for these variables, all of one FMI type family (``kind``, or the first's)."""
        kind = kind or KIND[self.variables[names[0]].type]
        n = len(names)
        vrs = (ctypes.c_uint * n)(*(self.variables[name].valueReference for name in names))
        return TypedBuffer(kind, tuple(names), vrs, (_CTYPE[kind] * n)(), n)

    def getter(self, kind: str):
        return {"Real": self.lib.GetReal, "Integer": self.lib.GetInteger, "Boolean": self.lib.GetBoolean,
                "String": self.lib.GetString}[kind]  # fmt: skip

    def setter(self, kind: str):
        return {"Real": self.lib.SetReal, "Integer": self.lib.SetInteger, "Boolean": self.lib.SetBoolean,
                "String": self.lib.SetString}[kind]  # fmt: skip

    def read(self, buffer: TypedBuffer) -> list[Any]:
        """The buffer's variables read from the FMU, as Python values."""
        name = f"fmi2Get{buffer.kind}"
        status = self.guard.call(self, name, self.getter(buffer.kind), self.handle, buffer.vrs, buffer.n, buffer.values)
        self.check(name, status, buffer.names[0] if buffer.n == 1 else None)
        return [from_c(buffer.kind, v) for v in buffer.values[: buffer.n]]

    def write(self, buffer: TypedBuffer) -> None:
        """Set the buffer's current values in the FMU."""
        name = f"fmi2Set{buffer.kind}"
        status = self.guard.call(self, name, self.setter(buffer.kind), self.handle, buffer.vrs, buffer.n, buffer.values)
        self.check(name, status, buffer.names[0] if buffer.n == 1 else None)

    def get_values(self, names: Sequence[str]) -> list[Any]:
        """The values of any variables, one call per type family."""
        by_kind: dict[str, list[str]] = {}
        for name in names:
            by_kind.setdefault(KIND[self.variables[name].type], []).append(name)
        values: dict[str, Any] = {}
        for kind, group in by_kind.items():
            values.update(zip(group, self.read(self.buffer(group, kind)), strict=True))
        return [values[name] for name in names]

    def set_value(self, name: str, value: Any) -> None:
        kind = KIND[self.variables[name].type]
        buffer = self.buffer([name], kind)
        buffer.values[0] = to_c(kind, value)
        self.write(buffer)


def _plain_name(name: str) -> bool:
    return bool(name) and name not in (".", "..") and not any(c in name for c in "/\\:\0")


def _listing(items: dict[str, int]) -> str:
    return ", ".join(f"{k} = {v}" for k, v in items.items()) or "no items declared"
