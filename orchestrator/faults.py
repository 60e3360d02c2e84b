"""What the execution does when a step goes wrong, in modules with one job each; their names stay importable
from here.

- :mod:`orchestrator.guard`: the call guard every FMI call goes through (``NO_GUARD``, or the ``Watchdog`` of
  ``--step-timeout``); :mod:`orchestrator.fmu` depends on it alone.
- :mod:`orchestrator.retry`: ``RetryOnDiscard``, a wrapper around an algorithm that retries a discarded step
  from a rolled-back state.
- :mod:`orchestrator.signals`: ``StopRequest`` (SIGINT, SIGTERM), where every signal handler is installed: the
  execution checks it between two communication steps and ends the run as ``interrupted``.
"""

from __future__ import annotations

from .guard import NO_GUARD, CallGuard, StepTimeoutInterrupt, Watchdog
from .retry import RetryOnDiscard, discard_error
from .signals import StopRequest

__all__ = ["NO_GUARD", "CallGuard", "RetryOnDiscard", "StepTimeoutInterrupt", "StopRequest", "Watchdog",
           "discard_error"]  # fmt: skip
