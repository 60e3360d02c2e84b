"""Observers: what watches a run without taking part in it (recorders, progress).

An observer gets ``start(columns, info)`` once, ``sample(n, t, row)`` at every recorded communication
point (``row`` is reused by the caller: copy what you keep) and ``finish(status)`` once, also when the
run fails, so that whatever was recorded is on disk.
"""

from __future__ import annotations

import math
import sys
import time as _time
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

    Rows are written in blocks and flushed at least every ``flush_seconds`` of wall time, so a run that
    fails (or a process that is killed) leaves everything up to the last flush on disk. Floats are
    written with ``repr``: they read back bit for bit.
    """

    def __init__(self, path: str | Path, flush_seconds: float = 0.5, block: int = 200) -> None:
        self.path = Path(path)
        self.flush_seconds = flush_seconds
        self.block = block
        self._file: TextIO | None = None
        self._lines: list[str] = []
        self._last_flush = 0.0

    def start(self, columns: Sequence[str], info: dict[str, Any]) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "w", newline="", buffering=1 << 16)
        self._file.write(",".join(["time", *columns]) + "\n")
        self._file.flush()
        self._last_flush = _time.monotonic()

    def sample(self, n: int, t: float, row: Sequence[float]) -> None:
        self._lines.append(repr(t) + "," + ",".join(map(repr, row)) + "\n")
        if len(self._lines) >= self.block:
            self._write()
            now = _time.monotonic()
            if now - self._last_flush > self.flush_seconds:
                self._file.flush()
                self._last_flush = now

    def _write(self) -> None:
        self._file.write("".join(self._lines))
        self._lines.clear()

    def finish(self, status: dict[str, Any]) -> None:
        if self._file is not None:
            self._write()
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
