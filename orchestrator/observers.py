"""Observers: what watches a run without taking part in it (recorders, progress).

An observer gets ``start(columns, info)`` once, ``sample(n, t, row)`` at every recorded communication
point (``row`` is reused by the caller: copy what you keep) and ``finish(status)`` once, also when the
run fails, so that whatever was recorded is on disk.
"""

from __future__ import annotations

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

    def sample(self, n: int, t: float, row: Sequence[float]) -> None:
        pass

    def finish(self, status: dict[str, Any]) -> None:
        pass


class CsvRecorder(Observer):
    """Streams ``time`` and the recorded columns to a CSV file as the run goes.

    Floats are written with ``repr``, so they read back bit for bit. Rows reach the file in blocks, at
    least every ``flush_seconds`` of wall time, so a run that fails (or a process that is killed) leaves
    everything up to the last block on disk.

    With ``process=True`` the rows go as raw float64 bytes through a pipe to a writer process
    (:mod:`orchestrator.csv_writer`) that formats them on another core: formatting costs about as much
    as a co-simulation step. Use it for a single run on a machine with a spare core; a set of runs in
    parallel workers (``compare``) formats in-process, where the cores are busy already.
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

    def start(self, columns: Sequence[str], info: dict[str, Any]) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.path, "w", newline="") as f:
            f.write(",".join(["time", *columns]) + "\n")
        self._last_flush = _time.monotonic()
        if self.process:
            writer = Path(__file__).with_name("csv_writer.py")
            self._proc = subprocess.Popen(
                [sys.executable, "-I", "-S", str(writer), str(self.path), str(len(columns) + 1)],
                stdin=subprocess.PIPE,
                bufsize=0,
            )
        else:
            self._file = open(self.path, "a", newline="", buffering=1 << 16)

    def sample(self, n: int, t: float, row: Sequence[float]) -> None:
        if self._proc is not None:
            buffer = self._buffer
            buffer.append(t)
            buffer.extend(row)
        else:
            self._lines.append(repr(t) + "," + ",".join(map(repr, row)) + "\n")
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


class MemoryRecorder(Observer):
    """Keeps the recorded rows in memory; :meth:`result` gives a structured numpy array (like fmpy's)."""

    def __init__(self) -> None:
        self.columns: list[str] = []
        self.times: list[float] = []
        self.rows: list[list[float]] = []

    def start(self, columns: Sequence[str], info: dict[str, Any]) -> None:
        self.columns = list(columns)

    def sample(self, n: int, t: float, row: Sequence[float]) -> None:
        self.times.append(t)
        self.rows.append(list(row))

    def result(self) -> np.ndarray:
        dtype = [("time", float)] + [(c, float) for c in self.columns]
        out = np.empty(len(self.times), dtype=dtype)
        out["time"] = self.times
        if self.rows:
            data = np.array(self.rows, dtype=float)
            for k, c in enumerate(self.columns):
                out[c] = data[:, k]
        return out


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
