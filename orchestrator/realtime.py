"""Soft real-time pacing: an observer that holds each recorded sample until its wall-clock deadline.

A run paced at factor F shows the sample of simulated time t at wall time wall0 + (t - t0) / F, where wall0
is when the first sample (t0) came: F = 1 is real time, F = 2 twice as fast. It sleeps outside the
execution's stepping loop (an :class:`~orchestrator.observers.Observer`, like libcosim's real-time
observer-side target and OMSimulator's ``--realTime``): the loop computes as fast as it can and the pacer
waits at each recorded point. The deadlines are absolute, so a run that falls behind for a while catches
up when it can. One that lags more than ``tolerance`` says so once and goes on (or, ``strict``, stops with
:class:`RealTimeError`). The run record gets the target factor, the achieved one and the largest lag.

Its resolution is the recording interval (``record_every`` steps): nothing waits between recorded points.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Sequence
from typing import Any

from .errors import CosimError
from .observers import Observer

log = logging.getLogger(__name__)

DEFAULT_TOLERANCE = 0.1
"""Seconds a sample may come after its deadline before the run counts as not keeping up (a scheduler's
hiccup is not a failure of soft real time)."""


class RealTimeError(CosimError):
    """A run with ``strict`` pacing fell further behind its wall-clock deadline than the tolerance allows."""


class RealTime(Observer):
    """Pace a run at ``factor`` times real time (see the module's docstring).

    ``record``: an observer with an ``info`` dict written at the run's end (the run record,
    :class:`~orchestrator.observers.RunRecord`), placed after this one, into which ``real_time`` goes:
    ``factor``, ``strict``, ``achieved_factor`` (simulated time over wall time between the first and the last
    sample), ``largest_lag_s`` (the most a sample came after its deadline) and ``kept`` (no lag above the
    tolerance). ``clock`` and ``sleep`` are for tests.
    """

    def __init__(self, factor: float = 1.0, strict: bool = False, record: Any = None,
                 tolerance: float = DEFAULT_TOLERANCE, clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep) -> None:  # fmt: skip
        if not (math.isfinite(factor) and factor > 0):
            raise CosimError(f"real-time factor {factor!r} must be a positive number")
        self.factor, self.strict, self.record, self.tolerance = factor, strict, record, tolerance
        self.clock, self.sleep = clock, sleep
        self.summary: dict[str, Any] = {"factor": factor, "strict": strict}

    def start(self, columns: Sequence[str], info: dict[str, Any]) -> None:
        self.wall0 = self.t0 = self.t_last = self.wall_last = None
        self.largest_lag = 0.0
        self.behind = False
        if self.record is not None:
            self.record.info["real_time"] = self.summary

    def sample(self, n: int, t: float, row: Sequence[Any]) -> None:
        now = self.clock()
        if self.wall0 is None:
            self.wall0, self.t0 = now, t
        else:
            deadline = self.wall0 + (t - self.t0) / self.factor
            if now < deadline:
                self.sleep(deadline - now)
                now = self.clock()  # what the wall clock says, not the deadline: the achieved factor is measured
            else:
                self._late(now - deadline, t)
        self.t_last, self.wall_last = t, now

    def _late(self, lag: float, t: float) -> None:
        self.largest_lag = max(self.largest_lag, lag)
        if lag <= self.tolerance or self.behind and not self.strict:
            return
        what = f"cannot keep {self.factor:g} x real time: {lag:.3g} s behind the wall clock"
        if self.strict:
            raise RealTimeError(f"{what} (--real-time-strict stops the run)", time=t)
        self.behind = True
        log.warning("%s at t = %g s; going on as fast as it can (said once)", what, t)

    def finish(self, status: dict[str, Any]) -> None:
        if self.wall0 is None:
            return
        elapsed = (self.wall_last or self.wall0) - self.wall0
        simulated = (self.t_last or self.t0) - self.t0
        self.summary.update(
            achieved_factor=simulated / elapsed if elapsed > 0 else None,
            largest_lag_s=self.largest_lag,
            kept=self.largest_lag <= self.tolerance,
            simulated_s=simulated,
            wall_s=elapsed,
        )
