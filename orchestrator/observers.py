"""Observers: what watches a run without taking part in it (recorders, run records, logs, progress).

The execution knows no observer by name: the caller composes them (:func:`output_observers` gives the
usual set for an output folder). An observer chooses what it records: ``variables``, ``--record`` patterns
(:mod:`orchestrator.recording`), or None for the run's own (``RunSettings.record``). The execution compiles
one row per distinct set of variables (:class:`~orchestrator.exchange.RowFetch`) and hands each observer
its own. An observer hears

- ``start(columns, info)`` once the FMUs are loaded and its columns are known (``info`` is what run.json
  describes: the system, FMUs, parameters, experiment; ``columns`` and ``column_types`` are this observer's);
- ``sample(n, t, row)`` at every recorded communication point (``row`` is reused by the caller: copy what
  you keep; its values are floats, ints, bools and strs as the columns' FMI types say);
- ``log(component, status, category, message)`` for every message an FMU logs;
- ``finish(status)`` once, however the run ends, also when it failed before ``start`` (then ``columns`` are
  unknown), so that whatever was recorded is on disk. Observers finish in the order they were given; one
  may add a line to ``status["notes"]`` (e.g. that fmu.log was cut at its size limit), so the run record
  comes last (:func:`output_observers` puts it there). A recorder that cannot write (a full disk) raises
  :class:`RecordingError` from ``sample`` or ``finish``, after leaving its file at a whole row.

Output files are opened through :mod:`orchestrator.outputs`: never through a symbolic link planted in
their place, run.json written to a private temporary file and renamed.
"""

from __future__ import annotations

import csv
import io
import json
import logging
import math
import os
import select
import subprocess
import sys
import time as _time
from array import array
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from . import types
from .csv_writer import RAW, TEXT, append_rows, format_rows, formatters, header
from .errors import CosimError
from .outputs import make_folder, open_new, open_text, os_error, reserve_space, write_atomic

FMU_LOG_LIMIT = 100 * 2**20
"""fmu.log stops growing at 100 MiB (an FMU that logs megabytes per step would fill a disk); run.json says so."""
RUN_RECORD_RESERVE = 64 * 1024
"""Bytes run.json holds from the start, so that its final version can be written on a full disk."""


class RecordingError(CosimError):
    """An observer could not write its file (a full disk, a file-size limit, an I/O error)."""


def _hold(fd: int) -> None:
    """An exclusive flock on results.csv while it is written (by this process or its writer process, which
    inherits the open file): a supervising parent waits for it after a crash (orchestrator.supervision)."""
    try:
        import fcntl

        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except (ImportError, OSError):
        pass


def _append(fd: int, data: bytes, path: Path) -> None:
    """Write whole rows at the end of ``fd``; on failure the file keeps every whole row (see
    :func:`orchestrator.csv_writer.append_rows`) and :class:`RecordingError` is raised."""
    error = append_rows(fd, data)
    if error is not None:
        raise RecordingError(os_error(error, path).message, file=path)


class Observer:
    variables: Sequence[str] | None = None
    """What this observer records: ``--record`` patterns (``plant.*``, ``controller.tau_x``); None: the run's."""

    def start(self, columns: Sequence[str], info: dict[str, Any]) -> None:
        pass

    def sample(self, n: int, t: float, row: Sequence[Any]) -> None:
        pass

    def log(self, component: str, status: int, category: str, message: str) -> None:
        pass

    def finish(self, status: dict[str, Any]) -> None:
        pass


NUMERIC = {name: code for name in types.TYPES if (code := types.float64_code(name))}
"""Column kinds a row of float64 carries exactly (Float32, integers up to 32 bits, booleans as 0/1) and
their codes (:func:`orchestrator.types.float64_code`)."""


def csv_line(cells: Sequence[str]) -> str:
    """One RFC 4180 record: a field with a comma, a quote or a line break is quoted, its quotes doubled.
    Records end in a line feed (RFC 4180 says CRLF; every CSV reader takes LF, and the files stay diffable)."""
    buffer = io.StringIO()
    csv.writer(buffer, lineterminator="\n").writerow(cells)
    return buffer.getvalue()


def format_value(value: Any) -> str:
    """A recorded value as results.csv writes it: repr for floats (read back bit for bit), 0/1 for booleans."""
    if isinstance(value, bool):
        return "1" if value else "0"
    if isinstance(value, float):
        return repr(value)
    return str(value)


class CsvRecorder(Observer):
    """Streams ``time`` and the recorded columns to a CSV file (RFC 4180) as the run goes.

    Floats are written with ``repr``, so they read back bit for bit; Integer columns as integers, Boolean
    ones as 0/1, String ones quoted where RFC 4180 requires it. Rows reach the file in blocks, at least
    every ``flush_seconds`` of wall time, so a run that fails (or a process that is killed) leaves
    everything up to the last block on disk.

    With ``process=True`` (and only numeric columns) the rows go as raw float64 bytes through a pipe to
    a writer process (:mod:`orchestrator.csv_writer`) that formats them on another core: formatting costs
    about as much as a co-simulation step. A block the writer has no time for yet (its pipe still holds
    the previous one) is formatted here and sent as text, so that with fast FMUs the two processes share
    the formatting instead of the run waiting for the writer. Use it for a single run on a machine with a
    spare core; a set of runs in parallel workers formats in-process, where the cores are busy already.
    """

    def __init__(self, path: str | Path, flush_seconds: float = 0.5, block: int = 200, process: bool = False,
                 variables: Sequence[str] | None = None) -> None:  # fmt: skip
        self.path = Path(path)
        self.variables = None if variables is None else tuple(variables)
        self.flush_seconds = flush_seconds
        self.block = block
        self.process = process
        self._fd: int | None = None
        self._proc: subprocess.Popen | None = None
        self._lines: list[str] = []
        self._buffer = array("d")
        self._rows = 0
        self._last_flush = 0.0
        self._text = False  # a String column: rows go through the csv module
        self._format = repr
        self._columns = 0  # per row sent to the writer process, the time included
        self._formats = None  # csv_writer.formatters of those columns

    def start(self, columns: Sequence[str], info: dict[str, Any]) -> None:
        kinds = info.get("column_types") or ["Real"] * len(columns)
        self._text = any(k not in NUMERIC for k in kinds)
        # repr is right for floats and ints and costs no Python frame per value; booleans need 0/1.
        self._format = format_value if "Boolean" in kinds else repr
        make_folder(self.path.parent)
        self._fd = open_new(self.path)
        _hold(self._fd)
        _append(self._fd, csv_line(["time", *columns]).encode("utf-8"), self.path)
        self._last_flush = _time.monotonic()
        if self.process and not self._text:
            writer = Path(__file__).with_name("csv_writer.py")
            codes = "r" + "".join(NUMERIC[k] for k in kinds)
            self._columns, self._formats = len(codes), formatters(codes)
            # Its own session: a Ctrl-C at the terminal does not reach it; it writes until its input ends.
            self._proc = subprocess.Popen(
                [sys.executable, "-I", "-S", str(writer), str(self._fd), codes], stdin=subprocess.PIPE,
                stderr=subprocess.PIPE, bufsize=0, pass_fds=(self._fd,), start_new_session=True,
            )  # fmt: skip
            os.close(self._fd)  # the writer holds the file now
            self._fd = None
            _widen_pipe(self._proc.stdin.fileno())

    def sample(self, n: int, t: float, row: Sequence[Any]) -> None:
        if self._proc is not None:
            buffer = self._buffer
            buffer.append(t)
            buffer.extend(row)
        elif self._text:
            self._lines.append(csv_line([repr(t), *map(format_value, row)]))
        else:
            self._lines.append(repr(t) + "," + ",".join(map(self._format, row)) + "\n")
        self._rows += 1
        # Rows reach the file (or the writer) every block, and at least every flush_seconds: a process that
        # dies loses at most that much. The clock costs 50 ns, a step tens of microseconds.
        now = _time.monotonic()
        if now - self._last_flush > self.flush_seconds or (self._rows >= self.block and self._proc is not None):
            self._send()
            self._last_flush = now
        elif len(self._lines) >= 4 * self.block:
            self._send()

    def _send(self) -> None:
        self._rows = 0
        if self._proc is not None:
            if self._buffer:
                data, self._buffer = self._buffer, array("d")
                if _unread(self._proc.stdin.fileno()):  # the writer is behind: format this block here
                    text = format_rows(data.tolist(), self._columns, self._formats).encode()
                    parts = [header(TEXT, len(text)), text]
                else:
                    parts = [header(RAW, 8 * len(data)), memoryview(data).cast("B")]
                try:
                    for part in parts:
                        view = memoryview(part)
                        while view:
                            view = view[self._proc.stdin.write(view) :]
                except BrokenPipeError:  # the writer stopped: it says why in finish
                    self._writer_failed()
            return
        if self._lines and self._fd is not None:
            data = "".join(self._lines).encode("utf-8")
            self._lines.clear()
            _append(self._fd, data, self.path)

    def _writer_failed(self) -> None:
        proc, self._proc = self._proc, None
        try:
            proc.stdin.close()
        except OSError:
            pass
        # Its stderr reaches end of file when it exits: waiting for that is exact, where Popen.wait with a
        # timeout polls in growing sleeps (a short run would wait tens of milliseconds for nothing).
        select.select([proc.stderr], [], [], 120)
        code = proc.wait(timeout=5)
        said = proc.stderr.read().decode("utf-8", "replace").strip()
        proc.stderr.close()
        if code == 0:
            return
        if said.startswith("errno:"):
            number = int(said.split(":")[1])
            raise RecordingError(os_error(OSError(number, os.strerror(number)), self.path).message, file=self.path)
        raise RecordingError(f"the CSV writer process exited with status {code}: {said[-500:]}", file=self.path)

    def finish(self, status: dict[str, Any]) -> None:
        if self._proc is not None:
            try:
                self._send()
            finally:
                if self._proc is not None:
                    self._writer_failed()
        elif self._fd is not None:
            try:
                self._send()
            finally:
                os.close(self._fd)
                self._fd = None


def _unread(fd: int) -> int:
    """Bytes written into a pipe and not read yet (Linux FIONREAD; 0 where it cannot say)."""
    try:
        import fcntl
        import termios

        count = array("i", [0])
        fcntl.ioctl(fd, termios.FIONREAD, count)
        return count[0]
    except (ImportError, OSError):
        return 0


def _widen_pipe(fd: int) -> None:
    """A 1 MiB pipe to the writer process where Linux allows it (64 KiB by default: less than a block)."""
    try:
        import fcntl

        fcntl.fcntl(fd, fcntl.F_SETPIPE_SZ, 1 << 20)
    except (ImportError, AttributeError, OSError):
        pass


class RunRecord(Observer):
    """``run.json``: what ran and how it ended, written when the run starts (status ``running``) and again,
    atomically, when it ends (in place if a full disk leaves no room for a new file: it holds
    :data:`RUN_RECORD_RESERVE` bytes from the start for that)."""

    def __init__(self, path: str | Path, base: dict[str, Any] | None = None) -> None:
        self.path = Path(path)
        self.info: dict[str, Any] = dict(base or {})

    def _write(self, data: dict[str, Any]) -> None:
        make_folder(self.path.parent)
        write_atomic(self.path, json.dumps(data, indent=2, default=str) + "\n")

    def start(self, columns: Sequence[str], info: dict[str, Any]) -> None:
        self.info.update(info)
        self._write({**self.info, "status": "running", "pid": os.getpid()})
        reserve_space(self.path, RUN_RECORD_RESERVE)

    def finish(self, status: dict[str, Any]) -> None:
        self._write({**self.info, **status})


PROXY_MESSAGE_LIMIT = 2047
"""Bytes of one FMU message that reach the master: fmpy's native logger proxy formats each into a buffer
of 2048 bytes and passes on what fits; a message that arrives this long was (almost surely) cut."""


class FmuLog(Observer):
    """``fmu.log``: every message the FMUs log, one line each, as ``[component] status N (category): text``,
    up to ``limit`` bytes; past it the messages are counted, not written, and the run record says so."""

    def __init__(self, path: str | Path, limit: int = FMU_LOG_LIMIT) -> None:
        self.path = Path(path)
        self.limit = limit
        self._file: TextIO | None = None
        self._size = 0
        self._dropped = 0
        self._cut_by_proxy = 0  # messages that reached the logger proxy's limit (PROXY_MESSAGE_LIMIT)
        self._failed: RecordingError | None = None

    def _open(self) -> None:
        make_folder(self.path.parent)
        self._file = open_text(self.path, buffering=1)

    def start(self, columns: Sequence[str], info: dict[str, Any]) -> None:
        if self._file is None:
            self._open()

    def log(self, component: str, status: int, category: str, message: str) -> None:
        if len(message) >= PROXY_MESSAGE_LIMIT // 4 and len(message.encode("utf-8", "replace")) >= PROXY_MESSAGE_LIMIT:
            self._cut_by_proxy += 1
        if self._failed is not None:
            return
        if self._size >= self.limit - 1:
            self._dropped += 1
            return
        line = f"[{component}] status {status} ({category}): {message}\n"
        size = len(line.encode("utf-8"))
        try:
            if self._file is None:
                self._open()
            if self._size + size > self.limit:  # the last line that fits, cut (by bytes) to the limit
                cut = line.encode("utf-8")[: max(0, self.limit - self._size - 1)]
                line = cut.decode("utf-8", "ignore") + "\n"
                size = len(line.encode("utf-8"))
                self._dropped += 1
            self._file.write(line)
        except OSError as exc:  # an FMU's message is no reason to stop the run: finish reports it
            self._failed = RecordingError(os_error(exc, self.path).message, file=self.path)
        except CosimError as exc:
            self._failed = RecordingError(exc.message, file=self.path)
        self._size += size

    def finish(self, status: dict[str, Any]) -> None:
        if self._file is not None:
            try:
                self._file.close()
            except OSError as exc:
                self._failed = self._failed or RecordingError(os_error(exc, self.path).message, file=self.path)
            self._file = None
        notes = status.setdefault("notes", [])
        if self._dropped:
            notes.append(f"fmu.log stopped at its limit of {self.limit / 2**20:g} MiB: {self._dropped} later "
                         "message(s) were cut or not written")  # fmt: skip
        if self._cut_by_proxy:
            notes.append(
                f"{self._cut_by_proxy} FMU message(s) reached {PROXY_MESSAGE_LIMIT} bytes, the most fmpy's "
                "logger proxy passes on (it formats an FMU's printf-style message in C): they were cut there"
            )
        if self._failed is not None:
            notes.append(f"fmu.log is incomplete: {self._failed}")


def output_observers(out_dir: str | Path, csv_process: bool = False) -> list[Observer]:
    """The observers of a run that writes an output folder: ``fmu.log``, ``results.csv`` and ``run.json``
    (the run record last: it hears how the others finished). Nothing is created before the run starts."""
    out = Path(out_dir)
    return [FmuLog(out / "fmu.log"), CsvRecorder(out / "results.csv", process=csv_process), RunRecord(out / "run.json")]


DTYPES = {name: t.dtype for name, t in types.TYPES.items()}
"""The numpy type of a column of each FMI type in a structured result array (:mod:`orchestrator.types`)."""


def structured(columns: Sequence[str], kinds: Sequence[str], times: Sequence[float], rows: Sequence[Sequence]):
    """A structured numpy array with a ``time`` field and one field per column, typed by its FMI type."""
    fields = [(c, DTYPES[k]) for c, k in zip(columns, kinds, strict=True)]
    out = np.empty(len(times), dtype=[("time", np.float64), *fields])
    out["time"] = times
    if rows:
        for k, c in enumerate(columns):
            out[c] = [row[k] for row in rows] if DTYPES[kinds[k]] is object else np.array([row[k] for row in rows])
    return out


class MemoryRecorder(Observer):
    """Keeps the recorded rows in memory; :meth:`result` gives a structured numpy array (like fmpy's).

    When every column is Real (the common case) the rows go into one flat ``array('d')``, time first, each
    sample one memcpy of the row (its row is an ``array('d')`` then) instead of a list of Python
    floats per row; the result is that memory read as the structured array, whose fields of float64 lie
    exactly so. Other rows are kept as lists. ``variables``: what it records (patterns; None: the run's)."""

    def __init__(self, variables: Sequence[str] | None = None) -> None:
        self.variables = None if variables is None else tuple(variables)
        self.columns: list[str] = []
        self.kinds: list[str] = []
        self.times: list[float] = []
        self.rows: list[list[Any]] = []
        self._flat: array | None = None  # time and row after row, when every column is Real

    def start(self, columns: Sequence[str], info: dict[str, Any]) -> None:
        self.columns = list(columns)
        self.kinds = list(info.get("column_types") or ["Real"] * len(columns))
        self._flat = array("d") if all(k == "Real" for k in self.kinds) else None

    def sample(self, n: int, t: float, row: Sequence[Any]) -> None:
        flat = self._flat
        if flat is not None:
            flat.append(t)
            flat.extend(row)
            return
        self.times.append(t)
        self.rows.append(list(row))

    def result(self) -> np.ndarray:
        if self._flat is not None:
            dtype = np.dtype([("time", np.float64)] + [(c, np.float64) for c in self.columns])
            return np.frombuffer(self._flat, dtype=dtype).copy()  # a copy: the array's memory stays its own
        return structured(self.columns, self.kinds, self.times, self.rows)


class FmuMessages(Observer):
    """The FMUs' messages on the ``orchestrator.fmu`` logger (fmu.log keeps them all in any case):
    Warning and worse at INFO, OK at DEBUG, so that ``-v`` shows an FMU's warnings and errors and ``-vv``
    everything it says."""

    def __init__(self, logger: logging.Logger | None = None) -> None:
        self.logger = logger or logging.getLogger("orchestrator.fmu")

    def log(self, component: str, status: int, category: str, message: str) -> None:
        self.logger.log(logging.INFO if status else logging.DEBUG, "[%s] %s: %s", component, category, message)


class ProgressBar(Observer):
    """Progress on stderr for runs longer than ``delay`` seconds: a bar redrawn in place on a terminal;
    elsewhere (a log file, a pipe) a plain line every ``interval`` seconds; nothing when ``quiet``."""

    def __init__(self, total_steps: int, label: str = "", stream: TextIO | None = None, delay: float = 1.0,
                 quiet: bool = False, interval: float = 5.0) -> None:  # fmt: skip
        self.total = max(1, total_steps)
        self.label = label
        self.stream = stream or sys.stderr
        self.delay = delay
        self.quiet = quiet
        self.terminal = _is_terminal(self.stream)
        self.interval = 0.1 if self.terminal else interval
        self._t0 = 0.0
        self._next = math.inf if quiet else 0.0
        self._shown = False

    def start(self, columns: Sequence[str], info: dict[str, Any]) -> None:
        self._t0 = _time.monotonic()
        self._next = math.inf if self.quiet else self._t0 + max(self.delay, 0.0 if self.terminal else self.interval)

    def sample(self, n: int, t: float, row: Sequence[float]) -> None:
        now = _time.monotonic()
        if now < self._next:
            return
        self._next = now + self.interval
        self._shown = True
        self._draw(n, now)

    def _draw(self, n: int, now: float, end: str = "") -> None:
        frac = min(1.0, n / self.total)
        elapsed = now - self._t0
        eta = elapsed * (1 - frac) / frac if frac > 0 else math.inf
        if self.terminal:
            width = 30
            filled = int(width * frac)
            bar = "#" * filled + "-" * (width - filled)
            text = f"\r{self.label} [{bar}] {100 * frac:5.1f}%  {elapsed:5.1f} s, ETA {eta:5.1f} s {end}"
        else:
            text = f"{self.label}: {100 * frac:.1f}% ({n}/{self.total} steps) in {elapsed:.1f} s, ETA {eta:.1f} s\n"
        try:
            self.stream.write(text)
            self.stream.flush()
        except (OSError, ValueError):  # a closed or broken stderr must not end the run
            self.quiet, self._next = True, math.inf

    def finish(self, status: dict[str, Any]) -> None:
        if self._shown and self.terminal and not self.quiet:
            self._draw(status.get("steps", self.total), _time.monotonic(), end="\n")


def _is_terminal(stream: TextIO) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError, OSError):
        return False
