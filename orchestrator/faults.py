"""What the execution does when a step goes wrong, in three modules with one job each, and stop requests.

- :mod:`orchestrator.guard`: the call guard every FMI call goes through (``NO_GUARD``, or the
  ``Watchdog`` of ``--step-timeout``); :mod:`orchestrator.fmu` depends on it alone.
- :mod:`orchestrator.retry`: ``RetryOnDiscard``, a wrapper around an algorithm that retries a discarded
  step from a rolled-back state.
- here, :class:`StopRequest`: SIGINT and SIGTERM. While a run goes, a signal handler only records the
  request; the execution checks it between two communication steps (and between the phases of
  initialization) and ends the run there as ``interrupted``, with everything recorded flushed. The FMU's
  own code is never interrupted (an exception raised inside a Python FMU would surface as an fmi2Fatal
  blamed on the FMU). A second signal raises :class:`KeyboardInterrupt` at once, for a call that does not
  come back.

The names of the first two stay importable from here.
"""

from __future__ import annotations

import signal
import threading
from typing import Any

from .guard import NO_GUARD, CallGuard, StepTimeoutInterrupt, Watchdog
from .retry import RetryOnDiscard, discard_error


class StopRequest:
    """SIGINT and SIGTERM recorded, not raised, while installed (module docstring); ``signum`` is the
    first signal received (0: none). Installs itself only in the main thread."""

    SIGNALS = (signal.SIGINT, signal.SIGTERM)

    def __init__(self) -> None:
        self.signum = 0
        self._previous: dict[int, Any] = {}

    def _handle(self, signum, frame) -> None:
        if self.signum:
            raise KeyboardInterrupt  # the second signal: do not wait for the current call
        self.signum = signum

    def __enter__(self) -> StopRequest:
        if threading.current_thread() is threading.main_thread():
            for number in self.SIGNALS:
                try:
                    previous = signal.getsignal(number)
                    if previous is signal.SIG_IGN:
                        continue  # a process that ignores it (a worker told so) keeps ignoring it
                    signal.signal(number, self._handle)
                    self._previous[number] = previous
                except (ValueError, OSError):
                    pass
        return self

    def __exit__(self, *exc) -> None:
        for number, previous in self._previous.items():
            signal.signal(number, previous if previous is not None else signal.SIG_DFL)
        self._previous.clear()

    @property
    def name(self) -> str:
        return signal.Signals(self.signum).name if self.signum else ""


__all__ = ["NO_GUARD", "CallGuard", "RetryOnDiscard", "StepTimeoutInterrupt", "StopRequest", "Watchdog",
           "discard_error"]  # fmt: skip
