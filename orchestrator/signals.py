"""Signal handlers, installed in one place: every part of the engine and the application that reacts to SIGINT
or SIGTERM does it through this module, so what a process does on Ctrl-C can be read here.

- :class:`Handlers`: handlers installed while a block runs, the previous ones restored after (only in the main
  thread, where Python runs handlers); what the supervisor, a sweep's cluster start and the command use.
- :class:`StopRequest`: during a run, a signal is noted, not raised; the execution stops between two
  communication steps (the FMU's own code is never interrupted: an exception raised inside a Python FMU would
  surface as an fmi2Fatal blamed on the FMU). A second signal raises :class:`KeyboardInterrupt` at once, for
  a call that does not come back.
- :func:`ignore`: a helper process (a sweep's worker) that its parent stops, not the terminal. (The CSV writer,
  :mod:`orchestrator.csv_writer`, is a script started with ``python -I -S`` that imports nothing but the
  standard library; it ignores SIGINT and SIGTERM in its own ``main``, the one handler outside this module.)
- :func:`child_defaults`: a supervised child starts with Python's defaults, whatever its parent installed.

This module imports nothing of the engine: the command line and the helper processes load it at start-up.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Mapping
from typing import Any

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)
"""The signals that ask a run, a matrix of runs or a sweep to stop."""

Handler = Callable[[int, Any], Any] | int | None


def in_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()


class Handlers:
    """``handlers`` (signal number -> handler) installed on entry in the main thread (elsewhere: nothing),
    the previous ones restored on exit (``fallback`` for one that Python did not install).

    ``over_ignored=False``: a signal the process ignores stays ignored (a worker told so);
    ``over_custom=False``: only a signal at its default disposition gets the handler (one a caller
    installed keeps it)."""

    def __init__(self, handlers: Mapping[int, Handler], *, over_ignored: bool = True, over_custom: bool = True,
                 fallback: Handler = signal.SIG_DFL) -> None:  # fmt: skip
        self.handlers = dict(handlers)
        self.over_ignored = over_ignored
        self.over_custom = over_custom
        self.fallback = fallback
        self._previous: dict[int, Handler] = {}

    def __enter__(self) -> Handlers:
        if not in_main_thread():
            return self
        for number, handler in self.handlers.items():
            try:
                previous = signal.getsignal(number)
                if previous is signal.SIG_IGN and not self.over_ignored:
                    continue
                if previous not in (signal.SIG_DFL, None) and not self.over_custom:
                    continue
                signal.signal(number, handler)
                self._previous[number] = previous
            except (ValueError, OSError):
                pass
        return self

    def __exit__(self, *exc) -> None:
        for number, previous in self._previous.items():
            signal.signal(number, previous if previous is not None else self.fallback)
        self._previous.clear()


class StopRequest(Handlers):
    """SIGINT and SIGTERM recorded, not raised, while installed (module docstring); ``signum`` is the first
    signal received (0: none). A process that ignores one (a worker told so) keeps ignoring it."""

    SIGNALS = STOP_SIGNALS

    def __init__(self) -> None:
        self.signum = 0
        super().__init__(dict.fromkeys(self.SIGNALS, self._handle), over_ignored=False)

    def _handle(self, signum, frame) -> None:
        if self.signum:
            raise KeyboardInterrupt  # the second signal: do not wait for the current call
        self.signum = signum

    def __enter__(self) -> StopRequest:
        super().__enter__()
        return self

    @property
    def name(self) -> str:
        return signal.Signals(self.signum).name if self.signum else ""


def ignore(*numbers: int) -> None:
    """Ignore ``numbers`` (default: :data:`STOP_SIGNALS`) from now on, in the main thread (elsewhere:
    nothing); a child process started later inherits it."""
    if not in_main_thread():
        return
    for number in numbers or STOP_SIGNALS:
        signal.signal(number, signal.SIG_IGN)


def child_defaults() -> None:
    """Python's own handlers in a child process (SIGINT raises KeyboardInterrupt, SIGTERM ends it), whatever
    the parent had installed when it forked."""
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
