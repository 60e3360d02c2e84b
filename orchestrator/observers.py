"""Observers: what watches a run without taking part in it (recorders, run records, logs, progress).

The execution knows no observer by name: the caller composes them (:func:`output_observers` gives the
usual set for an output folder). An observer hears

- ``start(columns, info)`` once the FMUs are loaded and the recorded columns are known (``info`` is what
  run.json describes: the system, FMUs, parameters, experiment, ``column_types``);
- ``sample(n, t, row)`` at every recorded communication point (``row`` is reused by the caller: copy what
  you keep; its values are floats, ints, bools and strs as the columns' FMI types say);
- ``log(component, status, category, message)`` for every message an FMU logs;
- ``finish(status)`` once, however the run ends, also when it failed before ``start`` (then ``columns`` are
  unknown), so that whatever was recorded is on disk.
"""

from __future__ import annotations

import csv
import io
import json
import logging
import math
import subprocess
import sys
import time as _time
from array import array
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

import numpy as np


class Observer:
    def start(self, columns: Sequence[str], info: dict[str, Any]) -> None:
        pass

    def sample(self, n: int, t: float, row: Sequence[Any]) -> None:
        pass

    def log(self, component: str, status: int, category: str, message: str) -> None:
        pass

    def finish(self, status: dict[str, Any]) -> None:
        pass


NUMERIC = {"Real": "r", "Integer": "i", "Enumeration": "i", "Boolean": "b"}
"""Column kinds a row of float64 carries exactly (32-bit integers, booleans as 0/1) and their codes."""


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
    about as much as a co-simulation step. Use it for a single run on a machine with a spare core; a set
    of runs in parallel workers formats in-process, where the cores are busy already.
    """

    def __init__(self, path: str | Path, flush_seconds: float = 0.5, block: int = 200, process: bool = False) -> None:
        self.path = Path(path)
        self.flush_seconds = flush_seconds
        self.block = block
        self.process = process
        self._file: TextIO | None = None
        self._proc: subprocess.Popen | None = None
        self._lines: list[str] = []
        self._buffer = array("d")
        self._rows = 0
        self._last_flush = 0.0
        self._text = False  # a String column: rows go through the csv module
        self._format = repr

    def start(self, columns: Sequence[str], info: dict[str, Any]) -> None:
        kinds = info.get("column_types") or ["Real"] * len(columns)
        self._text = any(k not in NUMERIC for k in kinds)
        # repr is right for floats and ints and costs no Python frame per value; booleans need 0/1.
        self._format = format_value if "Boolean" in kinds else repr
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.path, "w", newline="") as f:
            f.write(csv_line(["time", *columns]))
        self._last_flush = _time.monotonic()
        if self.process and not self._text:
            writer = Path(__file__).with_name("csv_writer.py")
            codes = "r" + "".join(NUMERIC[k] for k in kinds)
            self._proc = subprocess.Popen(
                [sys.executable, "-I", "-S", str(writer), str(self.path), codes], stdin=subprocess.PIPE, bufsize=0
            )
        else:
            self._file = open(self.path, "a", newline="", buffering=1 << 16)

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
        if self._rows >= self.block:
            now = _time.monotonic()
            if self._proc is not None or now - self._last_flush > self.flush_seconds:
                self._send()
                self._last_flush = now
            elif len(self._lines) >= 4 * self.block:
                self._send(flush=False)

    def _send(self, flush: bool = True) -> None:
        self._rows = 0
        if self._proc is not None:
            if self._buffer:
                data, self._buffer = self._buffer, array("d")
                view = memoryview(data).cast("B")
                while view:
                    view = view[self._proc.stdin.write(view) :]
                view.release()
            return
        self._file.write("".join(self._lines))
        self._lines.clear()
        if flush:
            self._file.flush()

    def finish(self, status: dict[str, Any]) -> None:
        if self._proc is not None:
            try:
                self._send()
            finally:
                self._proc.stdin.close()
                code = self._proc.wait(timeout=120)
                self._proc = None
            if code != 0:
                raise RuntimeError(f"the CSV writer process for {self.path} exited with status {code}")
        elif self._file is not None:
            self._send()
            self._file.close()
            self._file = None


class RunRecord(Observer):
    """``run.json``: what ran and how it ended, written when the run starts (status ``running``) and again,
    atomically, when it ends."""

    def __init__(self, path: str | Path, base: dict[str, Any] | None = None) -> None:
        self.path = Path(path)
        self.info: dict[str, Any] = dict(base or {})

    def _write(self, data: dict[str, Any]) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_name(self.path.name + ".part")
        tmp.write_text(json.dumps(data, indent=2, default=str) + "\n")
        tmp.replace(self.path)

    def start(self, columns: Sequence[str], info: dict[str, Any]) -> None:
        self.info.update(info)
        self._write({**self.info, "status": "running"})

    def finish(self, status: dict[str, Any]) -> None:
        self._write({**self.info, **status})


class FmuLog(Observer):
    """``fmu.log``: every message the FMUs log, one line each, as ``[component] status N (category): text``."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file: TextIO | None = open(self.path, "w", buffering=1)

    def log(self, component: str, status: int, category: str, message: str) -> None:
        if self._file is not None:
            self._file.write(f"[{component}] status {status} ({category}): {message}\n")

    def finish(self, status: dict[str, Any]) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


def output_observers(out_dir: str | Path, csv_process: bool = False) -> list[Observer]:
    """The observers of a run that writes an output folder: ``run.json``, ``fmu.log`` and ``results.csv``."""
    out = Path(out_dir)
    return [RunRecord(out / "run.json"), FmuLog(out / "fmu.log"), CsvRecorder(out / "results.csv", process=csv_process)]


DTYPES = {"Real": np.float64, "Integer": np.int64, "Enumeration": np.int64, "Boolean": np.bool_, "String": object}
"""The numpy type of a column of each FMI type in a structured result array."""


def structured(columns: Sequence[str], kinds: Sequence[str], times: Sequence[float], rows: Sequence[Sequence]):
    """A structured numpy array with a ``time`` field and one field per column, typed by its FMI type."""
    fields = [(c, DTYPES[k]) for c, k in zip(columns, kinds, strict=True)]
    out = np.empty(len(times), dtype=[("time", np.float64), *fields])
    out["time"] = times
    if rows:
        for k, c in enumerate(columns):
            out[c] = [row[k] for row in rows] if kinds[k] == "String" else np.array([row[k] for row in rows])
    return out


class MemoryRecorder(Observer):
    """Keeps the recorded rows in memory; :meth:`result` gives a structured numpy array (like fmpy's)."""

    def __init__(self) -> None:
        self.columns: list[str] = []
        self.kinds: list[str] = []
        self.times: list[float] = []
        self.rows: list[list[Any]] = []

    def start(self, columns: Sequence[str], info: dict[str, Any]) -> None:
        self.columns = list(columns)
        self.kinds = list(info.get("column_types") or ["Real"] * len(columns))

    def sample(self, n: int, t: float, row: Sequence[Any]) -> None:
        self.times.append(t)
        self.rows.append(list(row))

    def result(self) -> np.ndarray:
        if all(k == "Real" for k in self.kinds):  # the common case, in one conversion
            out = np.empty(len(self.times), dtype=[("time", float)] + [(c, float) for c in self.columns])
            out["time"] = self.times
            if self.rows:
                data = np.array(self.rows, dtype=float)
                for k, c in enumerate(self.columns):
                    out[c] = data[:, k]
            return out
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
    """A one-line progress bar on stderr that appears only for runs longer than ``delay`` seconds."""

    def __init__(self, total_steps: int, label: str = "", stream: TextIO | None = None, delay: float = 1.0) -> None:
        self.total = max(1, total_steps)
        self.label = label
        self.stream = stream or sys.stderr
        self.delay = delay
        self._t0 = 0.0
        self._next = 0.0
        self._shown = False

    def start(self, columns: Sequence[str], info: dict[str, Any]) -> None:
        self._t0 = _time.monotonic()
        self._next = self._t0 + self.delay

    def sample(self, n: int, t: float, row: Sequence[float]) -> None:
        now = _time.monotonic()
        if now < self._next:
            return
        self._next = now + 0.1
        self._shown = True
        self._draw(n, now)

    def _draw(self, n: int, now: float) -> None:
        frac = min(1.0, n / self.total)
        width = 30
        filled = int(width * frac)
        elapsed = now - self._t0
        eta = elapsed * (1 - frac) / frac if frac > 0 else math.inf
        bar = "#" * filled + "-" * (width - filled)
        self.stream.write(f"\r{self.label} [{bar}] {100 * frac:5.1f}%  {elapsed:5.1f} s, ETA {eta:5.1f} s ")
        self.stream.flush()

    def finish(self, status: dict[str, Any]) -> None:
        if self._shown:
            self._draw(status.get("steps", self.total), _time.monotonic())
            self.stream.write("\n")
            self.stream.flush()
