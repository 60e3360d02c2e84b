"""FMU archives and instances on fmpy's FMI 2.0 API, with no assumption about who wrote the FMU.

:class:`FmuArchive` treats an ``.fmu`` as untrusted input: it is checked before anything is extracted
(a zip, no entry escaping the extraction folder, no links, a sane uncompressed size, a
``modelDescription.xml`` that validates, co-simulation support, a binary for this platform), extracted
once into a private folder and removed by :meth:`FmuArchive.close`. :class:`FmuInstance` is one
instance (a component) of an archive: fmpy's ``FMU2Slave`` with the FMU's log captured, variables by
name, and every FMI status above Warning turned into :class:`~orchestrator.errors.FmuCallError` naming
the component, the function and the time, with the FMU's own last messages.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import stat
import tempfile
import zipfile
from collections import deque
from collections.abc import Iterable, Sequence
from pathlib import Path, PurePosixPath
from typing import Any

import fmpy
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.model_description import ModelDescription, ScalarVariable

from .errors import FmuCallError, FmuLoadError

STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
OK, WARNING, DISCARD, ERROR, FATAL = range(5)
MAX_UNCOMPRESSED = 1 << 30  # 1 GiB: far above any real FMU, far below a zip bomb's claim
MAX_RATIO = 1000  # uncompressed / compressed per entry
MAX_ENTRIES = 100_000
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
    for info in infos:
        name = info.filename
        pure = PurePosixPath(name.replace("\\", "/"))
        if name.startswith(("/", "\\")) or (len(name) > 1 and name[1] == ":") or ".." in pure.parts:
            raise FmuLoadError(f"archive entry {name!r} escapes the extraction folder", file=path, component=component)
        mode = info.external_attr >> 16
        if stat.S_ISLNK(mode):
            raise FmuLoadError(f"archive entry {name!r} is a symbolic link", file=path, component=component)
        total += info.file_size
        if info.file_size > 1 << 20 and info.compress_size and info.file_size / info.compress_size > MAX_RATIO:
            raise FmuLoadError(
                f"archive entry {name!r} claims a compression ratio of {info.file_size / info.compress_size:.0f} "
                "(a zip bomb?)",
                file=path,
                component=component,
            )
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
            with zipfile.ZipFile(self.path) as zf:
                infos = _check_entries(zf, self.path, component)
                self._extract(zf, infos)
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
            binary = self.unzip_dir / "binaries" / fmpy.platform / (self.model_identifier + fmpy.sharedLibraryExtension)
            if not binary.is_file():
                raise FmuLoadError(
                    f"no binary for this platform ({fmpy.platform}): binaries/{fmpy.platform}/"
                    f"{self.model_identifier}{fmpy.sharedLibraryExtension} is missing",
                    file=self.path,
                    component=component,
                )
        except BaseException:
            self.close()
            raise
        self.variables: dict[str, ScalarVariable] = {v.name: v for v in self.md.modelVariables}
        # Direct feedthrough: output vr -> set of input vrs; no dependencies attribute means "all inputs".
        inputs = [v for v in self.md.modelVariables if v.causality == "input"]
        self.feedthrough: dict[str, set[str]] = {}
        for unknown in self.md.outputs:
            deps = unknown.dependencies
            names = {v.name for v in inputs} if deps is None else {d.name for d in deps if d.causality == "input"}
            self.feedthrough[unknown.variable.name] = names
        self.users = 0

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

    @property
    def can_get_set_state(self) -> bool:
        return bool(self.md.coSimulation.canGetAndSetFMUstate)

    def close(self) -> None:
        """Remove the extraction folder."""
        shutil.rmtree(self.unzip_dir, ignore_errors=True)


class FmuInstance:
    """One instance of an FMU archive, named after its component.

    ``time`` is kept by the caller for error messages (:attr:`time`).
    """

    def __init__(self, archive: FmuArchive, name: str, log_sink=None, logging_on: bool = True) -> None:
        self.archive = archive
        self.name = name
        self.md = archive.md
        self.variables = archive.variables
        self.messages: deque[tuple[int, str]] = deque(maxlen=50)
        self._log_sink = log_sink
        self.time: float | None = None
        self.fatal = False
        self.freed = False
        self._logger = fmi2CallbackLoggerTYPE(self._log)
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = self._logger
        self._callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self._callbacks.freeMemory = defaultCallbacks.freeMemory
        global instances_created
        instances_created += 1  # from here on the FMU's library may be loaded in this process
        try:
            self.slave = FMU2Slave(
                guid=self.md.guid,
                unzipDirectory=str(archive.unzip_dir),
                modelIdentifier=archive.model_identifier,
                instanceName=name,
            )
        except Exception as exc:
            raise FmuLoadError(f"cannot load the FMU's binary: {exc}", file=archive.path, component=name) from None
        try:
            self.slave.instantiate(callbacks=self._callbacks, loggingOn=logging_on)
        except Exception:
            self.fatal = True  # no instance to free
            raise FmuLoadError(
                "fmi2Instantiate failed" + self._last_messages(), file=archive.path, component=name
            ) from None
        archive.users += 1
        # The raw ctypes functions and the component handle, for the master's hot loop (status returned,
        # not raised; see get_reals/set_reals/do_step for the checked forms).
        f = self.slave._functions
        self.handle = self._component = self.slave.component
        self.raw_do_step = self._do_step = f["fmi2DoStep"]
        self.raw_get_real = self._get_real = f["fmi2GetReal"]
        self.raw_set_real = self._set_real = f["fmi2SetReal"]

    # ------------------------------------------------------------------------------------ logging
    def _log(self, env, instance, status, category, message) -> None:
        text = message.decode("utf-8", "replace") if message else ""
        self.messages.append((status, text))
        if self._log_sink is not None:
            self._log_sink(self.name, status, text)

    def _last_messages(self, n: int = 3) -> str:
        relevant = [m for s, m in self.messages if s >= WARNING] or [m for _, m in self.messages]
        return (": " + " | ".join(relevant[-n:])) if relevant else ""

    # ----------------------------------------------------------------------------------- variables
    def variable(self, name: str) -> ScalarVariable:
        return self.variables[name]

    def vr(self, name: str) -> int:
        return self.variables[name].valueReference

    def fail(self, function: str, status: int, variable: str | None = None) -> FmuCallError:
        """The error for a call that returned ``status``; marks the instance after Fatal."""
        if status == FATAL:
            self.fatal = True
        return FmuCallError(
            f"{function} returned {STATUS[status] if 0 <= status < len(STATUS) else status}{self._last_messages()}",
            status=status,
            function=function,
            file=self.archive.path,
            component=self.name,
            variable=variable,
            time=self.time,
        )

    def call(self, function: str, *args: Any, variable: str | None = None) -> Any:
        """Call an fmpy FMU2Slave method; turn a failing status into FmuCallError."""
        try:
            return getattr(self.slave, function)(*args)
        except FMICallException as exc:
            raise self.fail(exc.function, exc.status, variable) from None

    def set_value(self, name: str, value: Any) -> None:
        v = self.variables[name]
        vr = [v.valueReference]
        setter = {"Real": "setReal", "Integer": "setInteger", "Enumeration": "setInteger",
                  "Boolean": "setBoolean", "String": "setString"}[v.type]  # fmt: skip
        self.call(setter, vr, [value], variable=name)

    def get_values(self, names: Sequence[str]) -> list[Any]:
        out = []
        for name in names:
            v = self.variables[name]
            getter = {"Real": "getReal", "Integer": "getInteger", "Enumeration": "getInteger",
                      "Boolean": "getBoolean", "String": "getString"}[v.type]  # fmt: skip
            out.append(self.call(getter, [v.valueReference], variable=name)[0])
        return out

    # ------------------------------------------------------------------------------ the hot path
    def real_buffer(self, names: Sequence[str]) -> tuple[ctypes.Array, ctypes.Array, int]:
        """Preallocated (value references, values, count) for repeated get/set of these Real variables."""
        n = len(names)
        vrs = (ctypes.c_uint * n)(*(self.vr(name) for name in names))
        return vrs, (ctypes.c_double * n)(), n

    def get_reals(self, buffer: tuple[ctypes.Array, ctypes.Array, int]) -> ctypes.Array:
        status = self._get_real(self._component, buffer[0], buffer[2], buffer[1])
        if status > WARNING:
            raise self.fail("fmi2GetReal", status)
        return buffer[1]

    def set_reals(self, buffer: tuple[ctypes.Array, ctypes.Array, int]) -> None:
        status = self._set_real(self._component, buffer[0], buffer[2], buffer[1])
        if status > WARNING:
            raise self.fail("fmi2SetReal", status)

    def do_step(self, t: float, h: float) -> int:
        """fmi2DoStep; returns OK/Warning/Discard, raises on Error/Fatal."""
        self.time = t
        status = self._do_step(self._component, t, h, 1)
        if status > DISCARD:
            raise self.fail("fmi2DoStep", status)
        return status

    # --------------------------------------------------------------------------------- lifecycle
    def free(self) -> None:
        """Terminate and free the instance; after Fatal, call nothing (FMI 2.0 section 2.1.3)."""
        if self.freed:
            return
        self.freed = True
        self.archive.users -= 1
        if self.fatal:
            return
        try:
            self.slave.fmi2FreeInstance(self.slave.component)
        except Exception:
            pass
        if os.name != "nt":
            try:
                self.slave.freeLibrary()
            except Exception:
                pass
