"""FMU archives and instances, with no assumption about who wrote the FMU.

:class:`FmuArchive` treats an ``.fmu`` as untrusted input: it is checked before anything is extracted
(a zip, no entry escaping the extraction folder, no links, no encrypted entry, only the stored and
deflated methods FMI 2.0 allows, no name that is both a file and a folder, a sane uncompressed size, every
entry's CRC, a ``modelDescription.xml`` that validates (fmpy's reader and schemas), co-simulation support, a plain model
identifier and a binary for this platform inside the archive), and its files are taken from the user's
extraction cache (:mod:`orchestrator.fmu_cache`: extracted there once per archive content, checked
against the archive at every use), or, with the cache off, extracted into a private folder that
:meth:`FmuArchive.close` removes. :class:`FmuInstance` is one instance (a component) of an archive on
the raw FMI functions of :mod:`orchestrator.fmi2`: variables by name and type, typed buffers for the
master's hot path, the FMU's log captured, and every status other than OK and Warning (also one outside
the FMI enumeration) turned into :class:`~orchestrator.errors.FmuCallError` naming the component, the
function, the variable and the time, with the FMU's own last messages.

FMI 3.0 co-simulation FMUs are accepted beside FMI 2.0 ones, with every type of :mod:`orchestrator.types`
(``Float64`` and ``Int32`` presented as ``Real`` and ``Integer``, so that both versions are treated alike)
and arrays, whose elements are variables of their own (``y[1]``, ``A[1,2]``: :class:`ArrayElement`).
:func:`open_instance` makes the instance of either version: :class:`FmuInstance` (FMI 2.0) or
:class:`Fmi3Instance`, with the same methods.
Every FMI call of an instance goes through its call guard (:mod:`orchestrator.guard`: none, or the
watchdog of ``--step-timeout``).
"""

from __future__ import annotations

import ctypes
import hashlib
import itertools
import math
import re
import shutil
import stat
import tempfile
import zipfile
import zlib
from collections import deque
from collections.abc import Iterable, Sequence
from pathlib import Path, PurePosixPath
from typing import Any

from fmpy import read_model_description
from fmpy.model_description import ModelDescription, ScalarVariable

from . import fmi2, fmi3, fmu_cache, types
from .errors import FmuCallError, FmuLoadError
from .guard import NO_GUARD, CallGuard
from .private_dirs import private_tempdir
from .slave import TypedBuffer  # noqa: F401 (re-exported: the buffers of the slave protocol)
from .status import DISCARD, ERROR, FATAL, NOT_OK, OK, STATUS, WARNING  # noqa: F401 (re-exported)

MAX_UNCOMPRESSED = 1 << 30  # 1 GiB: far above any real FMU, far below a zip bomb's claim
MAX_RATIO = 1000  # uncompressed / compressed per entry
MAX_ENTRIES = 100_000
MAX_TOTAL_RATIO, TOTAL_RATIO_ABOVE = 100, 16 << 20  # the whole archive's ratio, for one that extracts to > 16 MiB
COMPRESSIONS = (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED)  # FMI 2.0 section 2.3 allows these two
instances_created = 0  # FMU instances this process has made (a process that loaded FMUs must not fork)

# The slips of older exports that leave the meaning clear: fmpy's finding, the rule, and what lenient reading
# makes of it. Anything else fmpy or the schema finds (a missing value reference, a duplicated name, an
# unknown type) stays an error: the run would be ambiguous or unsafe.
LENIENT_SLIPS = (
    (re.compile(r'The variable "(?P<name>.+)" \(line (?P<line>\d+)\) has initial="calculated" but provides a '
                r"start value\."),
     'initial="calculated" with a start value (FMI 2.0 section 2.2.7: only exact or approx have one)',
     "the FMU calculates it: the start value is not used"),
    (re.compile(r'The variable "(?P<name>.+)" \(line (?P<line>\d+)\) is of type (?P<type>\w+) and must have '
                r'variability != "continuous"\.'),
     'an {type} declared variability="continuous" (FMI 2.0 section 2.2.7: only Real may be continuous)',
     'read as variability="discrete"'),
)  # fmt: skip


def sha256_file(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def check_entries(zf: zipfile.ZipFile, path: Path, component: str | None = None,
                  required: str = "modelDescription.xml", what: str = "an FMU",
                  warnings: list[str] | None = None) -> list[zipfile.ZipInfo]:  # fmt: skip
    """The entries of an untrusted archive, checked before anything is extracted: none escapes the
    extraction folder or is a link, the count, sizes and compression ratios are sane, and the ``required``
    entry (the file that makes the zip ``what`` it claims to be) is there.

    A file packed twice with the same bytes (the Reference FMUs' CMake packs a manifest twice) is kept once,
    with a line in ``warnings``; two copies that differ are refused: which one a tool reads is undefined."""
    infos = zf.infolist()
    if len(infos) > MAX_ENTRIES:
        raise FmuLoadError(f"archive has {len(infos)} entries (limit {MAX_ENTRIES})", file=path, component=component)
    total = 0
    files: dict[PurePosixPath, zipfile.ZipInfo] = {}
    folders: set[PurePosixPath] = set()
    duplicates: list[tuple[zipfile.ZipInfo, zipfile.ZipInfo]] = []  # (first, later copy), compared below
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
            duplicates.append((files[pure], info))
        else:
            files[pure] = info
        total += info.file_size
        if info.file_size > 1 << 20 and info.compress_size and info.file_size / info.compress_size > MAX_RATIO:
            raise FmuLoadError(
                f"archive entry {name!r} claims a compression ratio of {info.file_size / info.compress_size:.0f} "
                "(a zip bomb?)",
                file=path,
                component=component,
            )
    clash = sorted(files.keys() & folders)
    if clash:
        raise FmuLoadError(f"archive entry {str(clash[0])!r} is both a file and a folder", file=path,
                           component=component)  # fmt: skip
    packed = sum(i.compress_size for i in infos)
    if total > TOTAL_RATIO_ABOVE and total > MAX_TOTAL_RATIO * max(packed, 1):  # many entries, each small
        raise FmuLoadError(
            f"archive would extract to {total / 2**20:.0f} MiB from {packed / 2**10:.0f} KiB, a compression ratio "
            f"of {total / max(packed, 1):.0f} (a zip bomb?)",
            file=path,
            component=component,
        )
    if total > MAX_UNCOMPRESSED:
        raise FmuLoadError(
            f"archive would extract to {total / 2**20:.0f} MiB (limit {MAX_UNCOMPRESSED / 2**20:.0f} MiB)",
            file=path,
            component=component,
        )
    if required not in {i.filename for i in infos}:
        raise FmuLoadError(f"archive has no {required}: not {what}", file=path, component=component)
    if not duplicates:
        return infos
    dropped: set[int] = set()
    for first, copy in duplicates:  # the sizes are checked above: reading both copies is bounded
        if first.file_size != copy.file_size or first.CRC != copy.CRC or zf.read(first) != zf.read(copy):
            raise FmuLoadError(
                f"archive entry {copy.filename!r} appears twice with different contents ({first.file_size} and "
                f"{copy.file_size} bytes): which copy a tool reads is undefined",
                file=path,
                component=component,
            )
        dropped.add(id(copy))
        if warnings is not None:
            warnings.append(f"{path.name}: archive entry {copy.filename!r} appears twice with the same bytes; "
                            "one copy is used")  # fmt: skip
    return [i for i in infos if id(i) not in dropped]


def extract_entries(zf: zipfile.ZipFile, infos: Iterable[zipfile.ZipInfo], root: Path, path: Path) -> None:
    """Extract checked entries (:func:`check_entries`) into ``root``, refusing any that would land outside."""
    root = root.resolve()
    for info in infos:
        target = (root / info.filename.replace("\\", "/")).resolve()
        if root not in target.parents and target != root:
            raise FmuLoadError(f"archive entry {info.filename!r} escapes the extraction folder", file=path)
        if info.is_dir():
            target.mkdir(parents=True, exist_ok=True)
            continue
        target.parent.mkdir(parents=True, exist_ok=True)
        with zf.open(info) as src, open(target, "wb") as dst:
            shutil.copyfileobj(src, dst, 1 << 20)


class FmuArchive:
    """One FMU file, checked, extracted once and shared by all its instances."""

    def __init__(self, path: str | Path, component: str | None = None, workdir: str | Path | None = None,
                 cache: bool = True, lenient: bool = False) -> None:  # fmt: skip
        """``workdir``: where a private extraction goes (default: the temporary folder); ``cache``: use the
        extraction cache when it is on (:mod:`orchestrator.fmu_cache`); ``lenient``: accept the model
        description slips of :data:`LENIENT_SLIPS` with a warning each (:attr:`warnings`)."""
        self.path = Path(path)
        self.lenient = lenient
        if not self.path.is_file():
            # The project's own FMUs are built, not committed: on a fresh clone, say how to get them.
            built = self.path.parent.name == "fmus" and self.path.parent.parent.name == "build"
            how = " (build the project's FMUs first: `auv-cosim build`)" if built else ""
            raise FmuLoadError(f"FMU file not found{how}", file=self.path, component=component)
        if not zipfile.is_zipfile(self.path):
            raise FmuLoadError("not a zip archive: not an FMU", file=self.path, component=component)
        self.sha256 = sha256_file(self.path)
        self.cached = False  # the files are the cache's (close leaves them), not a private folder's
        self.warnings: list[str] = []  # what the checks accepted with a warning (an entry packed twice)
        self.unzip_dir = Path()
        root = fmu_cache.usable_root() if cache else None
        where = workdir or tempfile.gettempdir()
        try:
            try:
                with zipfile.ZipFile(self.path) as zf:
                    infos = check_entries(zf, self.path, component, warnings=self.warnings)
                    # Everything the model description decides is checked before a byte is extracted: a
                    # refused archive leaves nothing behind, in the cache or elsewhere.
                    self._accept_model_description(infos, component)

                    def extract(folder: Path) -> None:
                        nonlocal where
                        where = folder
                        extract_entries(zf, infos, folder, self.path)

                    entry = None
                    if root is not None:
                        try:
                            entry = fmu_cache.cached_extraction(root, self.sha256, infos, extract)
                        except OSError as exc:  # a full or broken cache: extract privately, as without it
                            fmu_cache.log.debug("no FMU cache for %s: %s", self.path, exc)
                    if entry is not None:
                        self.unzip_dir, self.cached = entry, True
                    else:
                        # in a folder no other user can swap between extraction and load (private_dirs)
                        self.unzip_dir = private_tempdir("auvcosim_fmu_", workdir)
                        extract(self.unzip_dir)
            except (zipfile.BadZipFile, zlib.error, EOFError, NotImplementedError, RuntimeError) as exc:
                raise FmuLoadError(f"damaged archive: {exc}", file=self.path, component=component) from None
            except OSError as exc:
                raise FmuLoadError(f"cannot extract the archive into {where}: {exc.strerror or exc}",
                                   file=self.path, component=component) from None  # fmt: skip
            binary = self._adapter.library_path(self.unzip_dir, self.model_identifier)
            if not binary.is_file() or self.unzip_dir.resolve() not in binary.resolve().parents:
                raise FmuLoadError(
                    f"no binary for this platform: {binary.relative_to(self.unzip_dir)} is missing",
                    file=self.path,
                    component=component,
                )
        except BaseException:
            self.close()
            raise
        self.binary = binary
        self.variables: dict[str, ScalarVariable] = {v.name: v for v in self.md.modelVariables}
        self.scalars: list = []  # every variable, an array as its elements (name[i], name[i,j]), in order
        for var in self.md.modelVariables:
            shape = getattr(var, "shape", ()) or ()
            if not shape:
                self.scalars.append(var)
                continue
            elements = array_elements(var, shape)
            self.scalars.extend(elements)
            self.variables.update((e.name, e) for e in elements)
        # Direct feedthrough: output vr -> set of input vrs; no dependencies attribute means "all inputs".
        inputs = [v for v in self.md.modelVariables if v.causality == "input"]
        self.feedthrough: dict[str, set[str]] = {}
        for unknown in self.md.outputs:
            deps = unknown.dependencies
            names = {v.name for v in inputs} if deps is None else {d.name for d in deps if d.causality == "input"}
            self.feedthrough[unknown.variable.name] = names

    def _accept_model_description(self, infos: Sequence[zipfile.ZipInfo], component: str | None) -> None:
        """Read ``modelDescription.xml`` from the archive itself and check what it decides: the FMI version,
        co-simulation, a plain model identifier, a binary for this platform among the entries."""
        try:
            self.md: ModelDescription = read_model_description(str(self.path), validate=True)
        except (zipfile.BadZipFile, zlib.error, EOFError, NotImplementedError):
            raise  # a damaged archive, said as such by the caller
        except Exception as exc:  # fmpy raises its ValidationError or lxml errors
            problems = list(getattr(exc, "problems", []) or [])
            slips = self._slips(problems)
            if slips is not None and self.lenient:
                self._accept_slips(slips)
            else:
                detail = "; ".join(problems or [str(exc)])
                hint = ("; each of these is a slip whose meaning is clear: --lenient (lenient=True) accepts it "
                        "with a warning") if slips is not None else ""  # fmt: skip
                raise FmuLoadError(f"invalid modelDescription.xml: {detail}{hint}", file=self.path,
                                   component=component) from None  # fmt: skip
        if self.md.fmiVersion not in ("2.0", "3.0"):
            raise FmuLoadError(f"FMI version {self.md.fmiVersion} is neither 2.0 nor 3.0", file=self.path,
                               component=component)  # fmt: skip
        self.fmi_version = self.md.fmiVersion
        if self.md.coSimulation is None:
            raise FmuLoadError("the FMU does not support co-simulation", file=self.path, component=component)
        self.model_identifier = self.md.coSimulation.modelIdentifier
        if not _plain_name(self.model_identifier):
            raise FmuLoadError(
                f"modelIdentifier {self.model_identifier!r} is not a plain file name (FMI 2.0 section 2.2.1)",
                file=self.path,
                component=component,
            )
        self._adapter = fmi3 if self.fmi_version == "3.0" else fmi2
        binary = self._adapter.library_path(Path(), self.model_identifier).as_posix()
        if binary not in {i.filename.replace("\\", "/") for i in infos if not i.is_dir()}:
            raise FmuLoadError(f"no binary for this platform: {binary} is missing", file=self.path, component=component)
        if self.fmi_version == "3.0":
            self._fmi3_types(component)

    def _slips(self, problems: Sequence[str]) -> list[tuple[str, str, str, str]] | None:
        """The problems as (variable, line, rule, reading) when every one is a slip of
        :data:`LENIENT_SLIPS` and the schema found nothing (fmpy checks the rules only on a description the
        schema accepts: the same problems from its rules alone mean the schema passed); else None."""
        if not problems:
            return None
        try:
            from fmpy.validation import validate_model_description

            md = read_model_description(str(self.path), validate=False)
            if list(validate_model_description(md)) != list(problems):
                return None  # the schema's errors, or a rule fmpy checks elsewhere
        except Exception:
            return None
        slips = []
        for text in problems:
            for pattern, rule, reading in LENIENT_SLIPS:
                m = pattern.fullmatch(text)
                if m:
                    slips.append((m["name"], m["line"], rule.format(**m.groupdict()), reading))
                    break
            else:
                return None
        self._lenient_md = md
        return slips

    def _accept_slips(self, slips: Sequence[tuple[str, str, str, str]]) -> None:
        """The description read without fmpy's rules, each slip made what it clearly means, with a warning."""
        self.md = self._lenient_md
        by_name = {v.name: v for v in self.md.modelVariables}
        for name, line, rule, reading in slips:
            var = by_name[name]
            if "continuous" in rule:
                var.variability = "discrete"
            self.warnings.append(f"{self.path.name}: variable {name!r} (line {line}) has {rule}: accepted by "
                                 f"--lenient, {reading}")  # fmt: skip

    def _fmi3_types(self, component: str | None) -> None:
        """Present each FMI 3.0 variable under the type registry's name (Float64 as Real, Int32 as Integer,
        :mod:`orchestrator.types`). A Clock (or a type the master does not know) keeps its FMI 3.0 name: it
        stops nothing from loading, and is refused where a connection, a record or a parameter names it."""
        for var in self.md.modelVariables:
            known = types.of_fmi3(var.type)
            if known is not None:
                var.type = known.name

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
        """Remove a private extraction folder (a cached one stays for the next run)."""
        if not self.cached and self.unzip_dir != Path():
            shutil.rmtree(self.unzip_dir, ignore_errors=True)


class ArrayElement:
    """One element of an FMI 3.0 array variable, as a variable of its own (``y[1]``, ``A[2,3]``: indices from 1,
    row-major as FMI 3.0 serializes arrays); everything else is the array's."""

    __slots__ = ("name", "array", "index", "start")

    def __init__(self, name: str, array, index: int, start: str | None) -> None:
        self.name, self.array, self.index, self.start = name, array, index, start

    def __getattr__(self, attribute: str) -> Any:
        if attribute in ArrayElement.__slots__ or attribute.startswith("__"):
            raise AttributeError(attribute)  # not set yet (a copy being made): never ask the array
        return getattr(self.array, attribute)

    @property
    def shape(self) -> tuple:
        return ()  # an element is a scalar


def array_elements(var, shape: Sequence[int]) -> list[ArrayElement]:
    """The elements of an array variable of ``shape`` (sizes of structural parameters at their start values)."""
    starts = (var.start or "").split() if var.type not in ("String", "Binary") else []
    count = math.prod(shape)
    if starts and len(starts) == 1:
        starts = starts * count  # one start value for every element (FMI 3.0 section 2.4.7.5)
    elements = []
    for k, index in enumerate(itertools.product(*(range(1, d + 1) for d in shape))):
        start = starts[k] if k < len(starts) else None
        elements.append(ArrayElement(f"{var.name}[{','.join(map(str, index))}]", var, k, start))
    return elements


def array_size(var) -> int:
    return math.prod(getattr(var, "shape", ()) or ()) if getattr(var, "shape", ()) else 1


_C_TRUE = ctypes.c_int(1)  # fmi2True as the bare functions take it


def from_c(kind: str, raw: Any) -> Any:
    """A value read from a ctypes buffer as the Python value the master hands on (bool, str, int, float)."""
    return types.TYPES[kind].from_c(raw)


def to_c(kind: str, value: Any) -> Any:
    """A Python value as a ctypes buffer element of ``kind``; ValueError if it does not fit without loss."""
    return types.TYPES[kind].to_c(value)


INT32_MIN, INT32_MAX = types.TYPES["Integer"].low, types.TYPES["Integer"].high


class FmuInstance:
    """One instance of an FMI 2.0 FMU archive, named after its component, on the raw FMI functions.

    ``time`` is kept by the caller for error messages. The hot path uses :meth:`buffer`, :meth:`get_call`,
    :meth:`set_call` and :meth:`step_call`: each gives a bare function of the library (no argument
    conversion, :mod:`orchestrator.fmi2`) and the tuple of ctypes objects to call it with (:attr:`c_handle`,
    the buffer's arrays and count); :class:`Fmi3Instance` has the same methods for FMI 3.0.
    """

    fmi = "fmi2"  # the prefix of the FMI functions, for messages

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
        self.c_handle = ctypes.c_void_p()  # the handle as the bare functions take it
        global instances_created
        instances_created += 1  # from here on the FMU's library may be loaded in this process
        try:
            self.lib = guard.call(self, "loading the binary", self._library, archive.binary)
        except fmi2.LibraryError as exc:
            raise FmuLoadError(f"cannot load the FMU's binary: {exc}", file=archive.path, component=name) from None
        self.handle = guard.call(self, f"{self.fmi}Instantiate", self._instantiate, logging_on)
        if not self.handle:
            self.freed = True  # no instance to free
            self.lib.unload()
            fmi2.release_callbacks(self._log_key)
            raise FmuLoadError(f"{self.fmi}Instantiate failed" + self.recent_messages(), file=archive.path,
                               component=name)  # fmt: skip
        self.c_handle.value = self.handle

    @property
    def file(self) -> Path:
        return self.archive.path

    def rollback_refusal(self) -> str | None:
        """None if a discarded step can be retried from a saved state, else why not (slave protocol)."""
        cs = self.md.coSimulation
        if not cs.canGetAndSetFMUstate:
            return f"{self.name} cannot get and set its FMU state"
        if not cs.canHandleVariableCommunicationStepSize:
            return f"{self.name} cannot handle a variable communication step"
        return None

    def _library(self, path: Path) -> fmi2.FmiLibrary:
        return fmi2.Fmi2Library(path)

    def _instantiate(self, logging_on: bool):
        self._callbacks, self._log_key = fmi2.callbacks(self._log)
        resources = (self.archive.unzip_dir / "resources").as_uri()
        return fmi2.instantiate(self.lib, self.name, self.md.guid, resources, self._callbacks, logging_on)

    # ------------------------------------------------------------------------------------ logging
    def _log(self, status: int, category: str, text: str) -> None:
        self.messages.append((status, text))
        if self._log_sink is not None:
            self._log_sink(self.name, status, category, text)

    def own_error(self) -> str | None:
        """The FMU's own account of why a call failed: the first message of status Error or Fatal it logged,
        on one line, without a leading part that names this instance (or the model) and the FMI function,
        which the master's error names already; None if it logged none.

        The first, because a layer that wraps the model (pythonfmu's C++ around Python code, a tool's
        runtime around generated code) catches the model's failure after the model has said what it was,
        and logs its own, less specific, text after it.
        """
        text = next((m for s, m in self.messages if s in (ERROR, FATAL)), None)
        if text is None:
            return None
        text = " ".join(text.split())
        head, sep, rest = text.partition(": ")
        names = (self.name, f"'{self.name}'", f'"{self.name}"', self.md.modelName)
        if sep and rest and (head in names or f"'{self.name}'" in head or f'"{self.name}"' in head):
            text = rest
        function, sep, rest = text.partition(": ")
        if sep and rest and function.startswith(self.fmi) and function.isidentifier():
            text = rest
        return text

    def recent_messages(self, n: int = 3) -> str:
        """The FMU's last ``n`` messages (those of Warning or worse, if any), as ``": a | b"``, or ``""``."""
        relevant = [m for s, m in self.messages if s >= WARNING] or [m for _, m in self.messages]
        return (": " + " | ".join(relevant[-n:])) if relevant else ""

    # ----------------------------------------------------------------------------------- statuses
    def fail(self, function: str, status: int, variable: str | None = None) -> FmuCallError:
        """The error for a call that returned ``status``, in the FMU's own words where it gave them
        (:meth:`own_error`; the function and status are attributes of the error); marks the instance after
        Fatal (or after a status outside the enumeration, after which nothing the FMU says can be trusted)."""
        known = 0 <= status < len(STATUS)
        if status == FATAL or not known:
            self.fatal = True
        what = STATUS[status] if known else f"{status}, which is not an FMI {self.fmi[3]}.0 status"
        own = self.own_error() if status in (ERROR, FATAL) else None
        return FmuCallError(
            own or f"{function} returned {what}{self.recent_messages()}",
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
        status = self.guard.call(self, f"{self.fmi}SetupExperiment", self.lib.SetupExperiment, self.handle,
                                 tolerance is not None, tolerance or 0.0, start, stop is not None,
                                 stop if stop is not None else 0.0)  # fmt: skip
        self.check(f"{self.fmi}SetupExperiment", status)

    def enter_initialization_mode(self) -> None:
        name = f"{self.fmi}EnterInitializationMode"
        self.check(name, self.guard.call(self, name, self.lib.EnterInitializationMode, self.handle))

    def exit_initialization_mode(self) -> None:
        name = f"{self.fmi}ExitInitializationMode"
        self.check(name, self.guard.call(self, name, self.lib.ExitInitializationMode, self.handle))

    def terminate(self) -> None:
        name = f"{self.fmi}Terminate"
        self.check(name, self.guard.call(self, name, self.lib.Terminate, self.handle))

    def do_step(self, t: float, h: float) -> int:
        """fmi2DoStep; returns OK, Warning or Discard, raises on anything else."""
        self.time = t
        step, args = self.step_call(ctypes.c_double(t), ctypes.c_double(h))
        status = self.guard.call(self, f"{self.fmi}DoStep", step, *args)
        if status == DISCARD:
            return status
        return self.check(f"{self.fmi}DoStep", status)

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

    _fmu_state = "FMUstate"  # the spelling of the state functions: fmi2GetFMUstate, fmi3GetFMUState

    def get_state(self) -> ctypes.c_void_p:
        state = ctypes.c_void_p()
        get = getattr(self.lib, "Get" + self._fmu_state)
        name = f"{self.fmi}Get{self._fmu_state}"
        if get is None:
            raise FmuCallError(f"the FMU does not export {name}", file=self.archive.path, component=self.name)
        self.check(name, self.guard.call(self, name, get, self.handle, ctypes.byref(state)))
        return state

    def set_state(self, state: ctypes.c_void_p) -> None:
        name = f"{self.fmi}Set{self._fmu_state}"
        self.check(name, self.guard.call(self, name, getattr(self.lib, "Set" + self._fmu_state), self.handle, state))

    def free_state(self, state: ctypes.c_void_p) -> None:
        name = f"{self.fmi}Free{self._fmu_state}"
        free = getattr(self.lib, "Free" + self._fmu_state)
        self.check(name, self.guard.call(self, name, free, self.handle, ctypes.byref(state)))

    def free(self) -> None:
        """Free the instance and drop the library; after Fatal call nothing (FMI 2.0 section 2.1.3), not
        even fmi2FreeInstance. Safe to call twice."""
        if self.freed:
            return
        self.freed = True
        if not self.fatal:
            self.guard.call(self, f"{self.fmi}FreeInstance", self.lib.FreeInstance, self.handle)
            self.lib.unload()
        fmi2.release_callbacks(self._log_key)

    # ----------------------------------------------------------------------------------- variables
    def kind_of(self, name: str) -> str:
        """The carrier type of a variable: whose get and set functions move it (:func:`orchestrator.types.carrier`)."""
        var = self.variables[name]
        try:
            return types.carrier(var.type, self.fmi == "fmi3")
        except ValueError:
            raise FmuLoadError(f"{name!r} is of type {var.type}, which the master does not exchange",
                               file=self.archive.path, component=self.name, variable=name) from None  # fmt: skip

    def _ctype(self, kind: str):
        return types.TYPES[kind].ctype(self.fmi == "fmi3")

    def buffer(self, names: Sequence[str], kind: str | None = None) -> TypedBuffer:
        """A preallocated buffer for these variables, all of one carrier type (``kind``, or the first's). An
        array element brings its whole array (got and set whole), which starts from its start values."""
        kind = kind or self.kind_of(names[0])
        owners: dict[str, int] = {}  # array or scalar name -> offset among the values
        refs: list[int] = []
        positions: dict[str, int] = {}
        arrays = []
        total = 0
        for name in names:
            var = self.variables[name]
            owner = var.array if isinstance(var, ArrayElement) else var
            if owner.name not in owners:
                owners[owner.name] = total
                refs.append(owner.valueReference)
                size = array_size(owner)
                if size > 1 or isinstance(var, ArrayElement):
                    arrays.append((owner, total))
                total += size
            positions[name] = owners[owner.name] + (var.index if isinstance(var, ArrayElement) else 0)
        vrs = (ctypes.c_uint * len(refs))(*refs)
        values = [b""] * total if kind == "Binary" else (self._ctype(kind) * total)()
        t = types.TYPES[kind]
        for owner, offset in arrays:
            for element in array_elements(owner, owner.shape):
                if element.start is not None:
                    try:
                        values[offset + element.index] = t.to_c(_number(element.start, t))
                    except ValueError:
                        pass  # a start the FMU's own checks answer for; the buffer keeps zero
        return TypedBuffer(kind, tuple(names), vrs, values, total, len(refs), positions)

    def getter(self, kind: str):
        """The bare get function of the carrier type ``kind`` (no argument conversion)."""
        return self._bare("Get", kind)

    def setter(self, kind: str):
        return self._bare("Set", kind)

    def _bare(self, operation: str, kind: str):
        name = self.function_name(operation, kind)
        function = getattr(self.lib.bare, name[len(self.fmi) :])
        if function is None:
            raise FmuLoadError(f"the FMU does not export {name}", file=self.archive.path, component=self.name)
        return function

    def get_call(self, buffer: TypedBuffer) -> tuple[Any, tuple]:
        """The bare get function of the buffer's type and its arguments, all ctypes objects:
        ``function(*arguments)`` reads the buffer's variables into its values in one call (the exchange's
        hot path). The tuple holds the buffer's arrays, so it stays valid as long as it is kept."""
        return self.getter(buffer.kind), (self.c_handle, buffer.vrs, ctypes.c_size_t(buffer.n), buffer.values)

    def set_call(self, buffer: TypedBuffer) -> tuple[Any, tuple]:
        """The bare set function of the buffer's type and its arguments, as :meth:`get_call`."""
        return self.setter(buffer.kind), (self.c_handle, buffer.vrs, ctypes.c_size_t(buffer.n), buffer.values)

    def function_name(self, operation: str, kind: str) -> str:
        """The FMI function that gets or sets ``kind`` (``fmi2GetReal``), for messages."""
        return f"fmi2{operation}{kind}"

    def step_call(self, t: ctypes.c_double, h: ctypes.c_double) -> tuple[Any, tuple]:
        """doStep as the stepping loop calls it: ``step(*arguments)`` -> status, with ``t`` and ``h`` the
        caller's ``c_double`` objects, whose values it sets before each call (the bare fmi2DoStep, with
        noSetFMUStatePriorToCurrentPoint true)."""
        return self.lib.bare.DoStep, (self.c_handle, t, h, _C_TRUE)

    def read(self, buffer: TypedBuffer) -> list[Any]:
        """The buffer's variables read from the FMU, as Python values (one per name, an element by its position)."""
        get, args = self.get_call(buffer)
        name = self.function_name("Get", buffer.kind)
        self.check(name, self.guard.call(self, name, get, *args), buffer.names[0] if len(buffer.names) == 1 else None)
        t = types.TYPES[buffer.kind]
        return [t.from_c(buffer.values[buffer.positions[n]]) for n in buffer.names]

    def write(self, buffer: TypedBuffer) -> None:
        """Set the buffer's current values in the FMU."""
        put, args = self.set_call(buffer)
        name = self.function_name("Set", buffer.kind)
        self.check(name, self.guard.call(self, name, put, *args), buffer.names[0] if len(buffer.names) == 1 else None)

    def get_values(self, names: Sequence[str]) -> list[Any]:
        """The values of any variables, one call per carrier type."""
        by_kind: dict[str, list[str]] = {}
        for name in names:
            by_kind.setdefault(self.kind_of(name), []).append(name)
        values: dict[str, Any] = {}
        for kind, group in by_kind.items():
            values.update(zip(group, self.read(self.buffer(group, kind)), strict=True))
        return [values[name] for name in names]

    def set_value(self, name: str, value: Any) -> None:
        """Set one variable; an array element is set with the rest of its array as set before (or its start
        values), since FMI 3.0 sets an array whole."""
        var = self.variables[name]
        kind = self.kind_of(name)
        if isinstance(var, ArrayElement):
            arrays = self.__dict__.setdefault("_arrays", {})
            buffer = arrays.get(var.array.name)
            if buffer is None:
                buffer = arrays[var.array.name] = self.buffer([name], kind)
            buffer.values[var.index] = to_c(var.type, value)
            self.write(buffer._replace(names=(name,)))
            return
        buffer = self.buffer([name], kind)
        buffer.values[0] = to_c(var.type, value)
        self.write(buffer)


def _number(text: str, t: types.FmiType) -> Any:
    """A start value as the model description writes it, as a Python value of type ``t``."""
    if t.value == "float":
        return float(text)
    if t.value == "int":
        return int(text)
    if t.value == "bool":
        return text in ("true", "1")
    return text


class Fmi3Instance(FmuInstance):
    """One instance of an FMI 3.0 co-simulation FMU, with the methods of :class:`FmuInstance` (the same
    lifecycle method names, so whatever wraps those applies to both versions).

    Where FMI 3.0 differs (:mod:`orchestrator.fmi3`): :meth:`setup_experiment` only keeps the tolerance,
    start and stop time, which :meth:`enter_initialization_mode` passes to fmi3EnterInitializationMode; the
    getters and setters take the number of values too, which :meth:`get_call` and :meth:`set_call` put in
    their argument tuples, so the exchange still makes one bare call per buffer; and :meth:`step_call` wraps
    fmi3DoStep in the FMI 2.0 convention of the algorithms: an FMU that asks to end the simulation
    (``terminateSimulation``) answers Discard with :meth:`terminated` true and :meth:`last_successful_time`
    where it stopped, as an FMI 2.0 FMU does with fmi2Discard and fmi2Terminated. The FMU is instantiated
    without early return, so one that returns early anyway without asking to terminate breaks its contract
    and is an error.
    """

    fmi = "fmi3"
    _fmu_state = "FMUState"

    def _library(self, path: Path) -> fmi2.FmiLibrary:
        return fmi3.Fmi3Library(path)

    def _instantiate(self, logging_on: bool):
        self._log_key = fmi2.register_sink(self._log)
        self._experiment = (None, 0.0, None)
        self._terminate, self._early, self._last = ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double(math.nan)
        self._event = ctypes.c_bool()
        self._flags = (ctypes.byref(self._event), ctypes.byref(self._terminate), ctypes.byref(self._early),
                       ctypes.byref(self._last))  # fmt: skip
        self._asked_to_stop = False
        self._stepper = self._make_stepper()
        self._c_true = ctypes.c_bool(True)
        return fmi3.instantiate(self.lib, self.name, self.md.guid, self.archive.unzip_dir / "resources",
                                self._log_key, logging_on)  # fmt: skip

    # ------------------------------------------------------------------------------------ lifecycle
    def setup_experiment(self, start: float, stop: float | None = None, tolerance: float | None = None) -> None:
        """FMI 3.0 has no fmi2SetupExperiment: the values go to fmi3EnterInitializationMode."""
        self._experiment = (tolerance, start, stop)

    def enter_initialization_mode(self) -> None:
        tolerance, start, stop = self._experiment
        name = "fmi3EnterInitializationMode"
        status = self.guard.call(self, name, self.lib.EnterInitializationMode, self.handle, tolerance is not None,
                                 tolerance or 0.0, start, stop is not None,
                                 stop if stop is not None else 0.0)  # fmt: skip
        self.check(name, status)

    def _make_stepper(self):
        """fmi3DoStep in the FMI 2.0 convention (class docstring), as a closure over the bare function and the
        result pointers: the stepping loop calls it once per step, so it looks nothing up."""
        raw, flags, last, terminate, early = self.lib.bare.DoStep, self._flags, self._last, self._terminate, self._early
        nan = math.nan

        def step(handle, t: ctypes.c_double, h: ctypes.c_double, no_set_prior: ctypes.c_bool) -> int:
            last.value = nan  # an FMU that does not say how far it got must not leave an old answer
            status = raw(handle, t, h, no_set_prior, *flags)
            if terminate.value:
                self._asked_to_stop = True
                return DISCARD if status in (OK, WARNING, DISCARD) else status
            if early.value and status in (OK, WARNING):
                self.time = t = t.value
                raise FmuCallError(
                    f"fmi3DoStep returned early at t = {last.value:.9g} s, though it was instantiated with "
                    "earlyReturnAllowed = false",
                    function="fmi3DoStep", file=self.archive.path, component=self.name, time=t,
                )  # fmt: skip
            return status

        return step

    def step_call(self, t: ctypes.c_double, h: ctypes.c_double) -> tuple[Any, tuple]:
        """fmi3DoStep as ``step(*arguments)`` -> status in the FMI 2.0 convention (see the class)."""
        return self._stepper, (self.c_handle, t, h, self._c_true)

    def terminated(self) -> bool:
        """Whether the last fmi3DoStep asked to end the simulation (``terminateSimulation``)."""
        return self._asked_to_stop

    def last_successful_time(self) -> float | None:
        """``lastSuccessfulTime`` of the last fmi3DoStep, or None if it gave none."""
        value = self._last.value
        return value if math.isfinite(value) else None

    def set_state(self, state: ctypes.c_void_p) -> None:
        super().set_state(state)
        self._asked_to_stop = False

    # ----------------------------------------------------------------------------------- variables
    def get_call(self, buffer: TypedBuffer) -> tuple[Any, tuple]:
        nvr, n = ctypes.c_size_t(buffer.nvr), ctypes.c_size_t(buffer.n)  # references and values (arrays)
        if buffer.kind == "Binary":
            return _binary_getter(self.getter("Binary"), buffer.n), (self.c_handle, buffer.vrs, nvr, buffer.values, n)
        return self.getter(buffer.kind), (self.c_handle, buffer.vrs, nvr, buffer.values, n)

    def set_call(self, buffer: TypedBuffer) -> tuple[Any, tuple]:
        nvr, n = ctypes.c_size_t(buffer.nvr), ctypes.c_size_t(buffer.n)
        if buffer.kind == "Binary":
            return _binary_setter(self.setter("Binary"), buffer.n), (self.c_handle, buffer.vrs, nvr, buffer.values, n)
        return self.setter(buffer.kind), (self.c_handle, buffer.vrs, nvr, buffer.values, n)

    def function_name(self, operation: str, kind: str) -> str:
        return f"fmi3{operation}{fmi3.TYPES[kind]}"


def _binary_getter(raw, n: int):
    """fmi3GetBinary as a get function of the buffer convention: the values (pointers into the FMU's memory,
    valid until its next call) are copied into ``bytes`` at once, into the buffer's list."""
    sizes, pointers = (ctypes.c_size_t * n)(), (ctypes.c_void_p * n)()

    def get(handle, vrs, nvr, values: list, nvalues) -> int:
        status = raw(handle, vrs, nvr, sizes, pointers, nvalues)
        if not status & NOT_OK:
            values[:] = [ctypes.string_at(p, k) if p else b"" for p, k in zip(pointers, sizes, strict=True)]
        return status

    return get


def _binary_setter(raw, n: int):
    """fmi3SetBinary from the buffer's list of ``bytes``."""

    def put(handle, vrs, nvr, values: list, nvalues) -> int:
        held = [ctypes.create_string_buffer(bytes(v), len(v) or 1) for v in values]
        sizes = (ctypes.c_size_t * n)(*(len(v) for v in values))
        pointers = (ctypes.c_void_p * n)(*(ctypes.addressof(b) for b in held))
        return raw(handle, vrs, nvr, sizes, pointers, nvalues)

    return put


def open_instance(archive: FmuArchive, name: str, log_sink=None, logging_on: bool = True,
                  guard: CallGuard = NO_GUARD) -> FmuInstance:  # fmt: skip
    """An instance of the archive's FMI version: :class:`FmuInstance` (2.0) or :class:`Fmi3Instance` (3.0)."""
    kind = Fmi3Instance if archive.fmi_version == "3.0" else FmuInstance
    return kind(archive, name, log_sink=log_sink, logging_on=logging_on, guard=guard)


def _plain_name(name: str) -> bool:
    return bool(name) and name not in (".", "..") and not any(c in name for c in "/\\:\0")


def _listing(items: dict[str, int]) -> str:
    return ", ".join(f"{k} = {v}" for k, v in items.items()) or "no items declared"
