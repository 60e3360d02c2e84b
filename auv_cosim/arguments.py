"""Validators of command-line values (argparse ``type=`` functions and checks), one place for the rules
that make a value refused before anything runs: a number of worker processes, a time limit, a number
given with ``--set`` (accepted exactly as a parameter set's schema accepts it)."""

from __future__ import annotations

import argparse
import logging
import math
import os
import re

from orchestrator.errors import CosimError

MAX_WORKERS_PER_CORE = 4
"""``--workers`` above this many per core is refused unless ``--oversubscribe`` (each worker process
holds its own interpreter and FMUs: some 70 MB before its first sample)."""

_INTEGER = re.compile(r"[+-]?[0-9]+", re.ASCII)  # xs:int's lexical form (ASCII digits, no "_")
_REAL = re.compile(r"[+-]?([0-9]+(\.[0-9]*)?|\.[0-9]+)([eE][+-]?[0-9]+)?|[+-]?(inf|infinity|nan)",
                   re.ASCII | re.IGNORECASE)  # fmt: skip
log = logging.getLogger("auv_cosim")


def is_integer_text(text: str) -> bool:
    """Whether ``text`` is an integer as a parameter set writes one: ASCII digits with an optional sign
    (Python's ``int`` also takes ``1_000`` and other scripts' digits, which the .ssv schema refuses)."""
    return _INTEGER.fullmatch(text) is not None


def is_real_text(text: str) -> bool:
    """Whether ``text`` is a real number as a parameter set writes one (ASCII, xs:double's forms; inf and
    nan in any case, as before)."""
    return _REAL.fullmatch(text) is not None


def workers(text: str) -> int:
    """``--workers``: a whole number of at least 1."""
    if not is_integer_text(text.strip()) or int(text) < 1:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of worker processes (a whole number, at least 1)")
    return int(text)


def check_workers(count: int | None, oversubscribe: bool = False) -> None:
    """Refuse ``count`` workers above :data:`MAX_WORKERS_PER_CORE` per core unless ``oversubscribe``; warn
    above one per core (the samples then share the cores: no faster, more memory)."""
    if count is None:
        return
    cores = os.cpu_count() or 1
    if count > MAX_WORKERS_PER_CORE * cores and not oversubscribe:
        raise CosimError(
            f"--workers {count} is more than {MAX_WORKERS_PER_CORE} per core on this machine of {cores} core(s): "
            "--oversubscribe to start them all the same"
        )
    if count > cores:
        log.warning("--workers %d is more than the %d core(s) of this machine: the workers share them (no faster, "
                    "more memory)", count, cores)  # fmt: skip


def positive_seconds(text: str) -> float:
    """A time limit in seconds: a finite number above 0."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not is_real_text(text.strip()) or not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not a time limit (a finite number of seconds above 0)")
    return value


def positive_number(text: str) -> float:
    """A finite number above 0 (a relative tolerance)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not is_real_text(text.strip()) or not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number above 0")
    return value


def file_system_error(exc: OSError) -> str:
    """An OSError as one line naming the file and what the system said (a read-only folder, a name too
    long, a file that is not there), for the command's error line."""
    from orchestrator.outputs import os_error

    name = exc.filename if exc.filename is not None else "a file"
    return str(os_error(exc, name, "reading or writing"))
