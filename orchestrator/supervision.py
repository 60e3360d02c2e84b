"""Supervised runs: each simulation in a child process that its parent watches, so a crash is recorded.

An FMU is native code in the simulating process: a segfault, an ``abort()``, an ``exit(1)`` inside
``fmi2DoStep`` or a SIGKILL ends that process with no chance to write anything. So ``auv-cosim run`` and
``compare`` start each simulation in a child process (:class:`Supervisor`) and wait for it. The child
writes its outputs as usual; it also keeps the last recorded communication point (step and time) in a
small block of shared memory (:class:`Heartbeat`), and extracts its FMUs into a private temporary
folder its parent made. When a child ends without handing back its result, the parent

- waits for results.csv to be released (its writer process, if any, writes what reached it: see
  :mod:`orchestrator.csv_writer`), so the file ends at its last whole row;
- rewrites run.json with status ``crashed``, the signal or exit status, the last step and time reached,
  and the time of the last row on disk (:func:`record_crash`);
- removes the child's extraction folders.

Signals: the child runs in a process group of its own, so a Ctrl-C at the terminal reaches the parent
only; the parent forwards each SIGINT or SIGTERM it receives to its children (the first makes a child
stop between two steps as ``interrupted``, the second interrupts it at once), and a third kills them.
A child whose parent dies (even by SIGKILL) receives SIGTERM (Linux ``PR_SET_PDEATHSIG``), so no
simulation outlives its command.
"""

from __future__ import annotations

import contextlib
import ctypes
import datetime as _dt
import json
import multiprocessing
import multiprocessing.connection
import os
import shutil
import signal
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from . import signals
from .observers import Observer
from .outputs import write_atomic
from .signals import STOP_SIGNALS, Handlers

RELEASE_WAIT = 30.0  # seconds to wait for a crashed child's CSV writer to release results.csv


class Heartbeat(Observer):
    """The last recorded communication point (step, time) in shared memory the parent reads after a crash."""

    def __init__(self, shared) -> None:
        self.shared = shared

    def sample(self, n: int, t: float, row: Sequence[Any]) -> None:
        shared = self.shared
        shared[1] = t
        shared[0] = n


def process_context():
    """fork where it is safe (POSIX, no FMU ever loaded in this process): it starts a child in
    milliseconds; spawn otherwise, since a forked child of a process that holds FMU libraries (and, for
    pythonfmu, their Python objects) inherits them half-alive."""
    from . import fmu

    if os.name == "posix" and sys.platform != "darwin" and fmu.instances_created == 0:
        return multiprocessing.get_context("fork")
    return multiprocessing.get_context("spawn")


def _die_with_parent() -> None:
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    if os.getppid() == 1:  # the parent is already gone
        os.kill(os.getpid(), signal.SIGTERM)


def _detach_from_terminal() -> None:
    """The child in a background process group must never stop on the terminal: its standard input is
    /dev/null (an FMU that reads it gets end-of-file, not SIGTTIN), and SIGTTOU is ignored (a terminal with
    ``stty tostop`` then lets it write instead of stopping it)."""
    with contextlib.suppress(OSError):
        null = os.open(os.devnull, os.O_RDONLY)
        if null != 0:
            os.dup2(null, 0)
            os.close(null)
    with contextlib.suppress(OSError, ValueError, AttributeError):
        signals.ignore(signal.SIGTTOU)


def _child_main(target: Callable, args: tuple, shared, tmp: str, conn) -> None:
    signals.child_defaults()
    with contextlib.suppress(OSError):
        os.setpgid(0, 0)  # terminal signals go to the parent, which forwards them
    _detach_from_terminal()
    _die_with_parent()
    tempfile.tempdir = tmp
    os.environ["TMPDIR"] = tmp
    code = 1
    try:
        code, payload = target(*args, Heartbeat(shared))
        with contextlib.suppress(OSError, ValueError):  # an FMU closed the pipe: the parent reads run.json
            conn.send(payload)
    except KeyboardInterrupt:  # a signal after the run had ended (it handles those during the run itself)
        code = 130
    finally:
        with contextlib.suppress(OSError):
            conn.close()
        shutil.rmtree(tmp, ignore_errors=True)
    # The work is done and handed back: end here, without the interpreter's finalization, in which
    # pythonfmu 0.7's prebuilt library can abort (issue 13, case 12) after everything went well.
    with contextlib.suppress(Exception):
        sys.stdout.flush()
        sys.stderr.flush()
    os._exit(code)


@dataclass
class Child:
    """One supervised simulation."""

    process: Any
    conn: Any
    shared: Any
    tmp: str
    out_dir: Path | None
    record: dict[str, Any]  # what run.json says of the run if the child never wrote one
    tag: Any = None
    payload: Any = None
    received: bool = False
    exitcode: int | None = None
    crash: dict[str, Any] | None = None  # how it crashed (None: it handed back its result)
    stopped: str | None = None  # the signal that stopped it (it was then killed: a stopped child never ends)
    started: float = field(default_factory=time.monotonic)

    @property
    def pid(self) -> int:
        return self.process.pid


def signal_name(number: int) -> str:
    try:
        return signal.Signals(number).name
    except ValueError:
        return f"signal {number}"


class Supervisor:
    """Starts, watches and, on a signal, stops supervised simulations (module docstring). A context
    manager: it installs the parent's SIGINT and SIGTERM handlers (in the main thread) while open, and
    kills whatever still runs when it closes."""

    def __init__(self, context=None) -> None:
        self.context = context or process_context()
        self.running: list[Child] = []
        self.signals: list[int] = []  # the signals received, in order
        self._handlers = Handlers(dict.fromkeys(STOP_SIGNALS, self._handle))
        self._deaf: set[int] = set()  # children whose sentinel fired while they ran on (an FMU closed it)

    # ----------------------------------------------------------------------------------- signals
    def _handle(self, signum, frame) -> None:
        self.signals.append(signum)
        if len(self.signals) >= 3:
            self.kill_all()
        else:
            self.signal_all(signum)

    def __enter__(self) -> Supervisor:
        self._handlers.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self.kill_all()
        for child in list(self.running):
            self._finish(child)
        self._handlers.__exit__(*exc)

    @property
    def signum(self) -> int:
        """The first signal received (0: none)."""
        return self.signals[0] if self.signals else 0

    def signal_all(self, signum: int) -> None:
        for child in self.running:
            with contextlib.suppress(ProcessLookupError):
                os.kill(child.pid, signum)

    def kill_all(self) -> None:
        for child in self.running:
            with contextlib.suppress(ProcessLookupError):
                os.kill(child.pid, signal.SIGKILL)

    # ------------------------------------------------------------------------------------ children
    def start(self, target: Callable, args: tuple, out_dir: str | Path | None = None,
              record: dict[str, Any] | None = None, tag: Any = None) -> Child:  # fmt: skip
        """Run ``target(*args, heartbeat)`` in a child; it returns ``(exit_code, payload)``; ``heartbeat``
        is an observer to add to its run. ``record``: what the parent writes into run.json after a crash
        that came before the child wrote one."""
        shared = self.context.Array("d", 2, lock=False)
        shared[0], shared[1] = -1.0, float("nan")
        tmp = tempfile.mkdtemp(prefix="auvcosim_run_")
        receive, send = self.context.Pipe(duplex=False)
        process = self.context.Process(target=_child_main, args=(target, args, shared, tmp, send), daemon=False)
        process.start()
        send.close()
        child = Child(process, receive, shared, tmp, Path(out_dir) if out_dir is not None else None,
                      dict(record or {}), tag)  # fmt: skip
        self.running.append(child)
        return child

    def wait(self, timeout: float | None = None) -> list[Child]:
        """Wait until at least one child ends (or ``timeout``); the children that ended, their crashes
        recorded. A child's end is read from its process state, not from its pipes (a process an FMU forked
        keeps them open), every :data:`POLL` seconds; a child that is stopped (SIGSTOP, SIGTTIN ...) is
        killed, since nothing would ever continue it, and its run recorded as failed (:func:`record_crash`)."""
        end = None if timeout is None else time.monotonic() + timeout
        while self.running:
            # A sentinel is only a hint (it wakes us at once when a child ends): an FMU may have closed it
            waitables = [c.process.sentinel for c in self.running if c.pid not in self._deaf]
            waitables += [c.conn for c in self.running if c.received is False]
            left = POLL if end is None else max(0.0, min(POLL, end - time.monotonic()))
            ready = multiprocessing.connection.wait(waitables, left) if waitables else time.sleep(left) or []
            for child in self.running:
                if child.received is False and child.conn in ready:
                    try:
                        child.payload, child.received = child.conn.recv(), True
                    except (EOFError, OSError):
                        child.received = None  # it ended without a result, or an FMU closed its pipe
            ended = [c for c in self.running if _ended(c)]
            self._deaf.update(c.pid for c in self.running if c.process.sentinel in ready and c not in ended)
            for child in ended:
                self._finish(child)
            if ended or (end is not None and time.monotonic() >= end):
                return ended
        return []

    def wait_all(self) -> None:
        while self.running:
            self.wait()

    def _finish(self, child: Child) -> None:
        if not child.received and child.received is not None:
            with contextlib.suppress(EOFError, OSError):
                if child.conn.poll():
                    child.payload, child.received = child.conn.recv(), True
        with contextlib.suppress(OSError):  # what its FMUs started in its group (not yet reaped: still its own)
            os.killpg(child.pid, signal.SIGKILL)
        child.process.join()
        child.exitcode = child.process.exitcode
        child.conn.close()
        if child in self.running:
            self.running.remove(child)
        if not child.received:
            child.crash = record_crash(child, self.signals)
        shutil.rmtree(child.tmp, ignore_errors=True)


POLL = 0.25  # seconds between two looks at the children's process states


def _ended(child: Child) -> bool:
    """Whether the child has ended (it is not reaped here: its process group stays its own until then); a
    stopped child is killed and noted (``child.stopped``)."""
    try:
        info = os.waitid(os.P_PID, child.pid, os.WEXITED | os.WSTOPPED | os.WNOHANG | os.WNOWAIT)
    except (ChildProcessError, AttributeError, OSError):  # reaped already, or no waitid (not POSIX)
        return not child.process.is_alive()
    if info is None:
        return False
    if info.si_code == os.CLD_STOPPED:
        child.stopped = signal_name(info.si_status)
        with contextlib.suppress(OSError):
            os.kill(child.pid, signal.SIGKILL)
        return False  # its end is seen at the next look
    return True


def _how(exitcode: int) -> tuple[dict[str, Any], str]:
    if exitcode < 0:
        name = signal_name(-exitcode)
        return {"signal": name}, f"killed by {name}"
    return {"exit_status": exitcode}, f"exited with status {exitcode}"


def _wait_released(path: Path, timeout: float = RELEASE_WAIT) -> None:
    """Wait until no process holds results.csv (the CSV writer of a crashed child writing its last rows)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover
        return
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NOFOLLOW", 0))
    except OSError:
        return
    try:
        end = time.monotonic() + timeout
        while True:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                return
            except BlockingIOError:
                if time.monotonic() > end:
                    return
                time.sleep(0.02)
    finally:
        os.close(fd)


def last_row_time(path: Path) -> float | None:
    """The time of the last whole row of a results.csv (None if it has none)."""
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            size = f.tell()
            f.seek(max(0, size - 65536))
            tail = f.read()
    except OSError:
        return None
    lines = tail.split(b"\n")
    for line in reversed(lines[:-1]):  # the part after the last line break is not a whole row
        try:
            return float(line.split(b",", 1)[0])
        except ValueError:
            continue
    return None


INTERRUPT_ENDINGS = ({"exit_status": 130}, {"exit_status": 143}, {"signal": "SIGINT"}, {"signal": "SIGTERM"},
                     {"signal": "SIGKILL"})  # fmt: skip
"""How a child ends that a signal of the user's stopped before it could write its final status: the exit
statuses of an interrupt or a termination, or a kill of the supervisor (a third signal, the grace time)."""


def record_crash(child: Child, signals: Sequence[int] = ()) -> dict[str, Any] | None:
    """run.json of a child that ended without its result: status ``crashed`` with how and when, unless the
    child wrote a final status itself before ending (the watchdog's exit after a stuck call). ``signals``: those
    the supervisor received and forwarded; a child that then ended as an interrupt ends
    (:data:`INTERRUPT_ENDINGS`) is ``interrupted``, as the command says, with how it ended recorded the same."""
    how, text = _how(child.exitcode if child.exitcode is not None else -signal.SIGKILL)
    stopped = getattr(child, "stopped", None)
    if stopped is not None:
        how, text = (
            {"stopped_by": stopped},
            (
                f"was stopped by {stopped} (an FMU that stops its process or reads the terminal, or a terminal "
                "with `stty tostop`) and would have waited for ever: killed"
            ),
        )
    interrupted = bool(signals) and how in INTERRUPT_ENDINGS
    steps, time_reached = int(child.shared[0]), child.shared[1]
    crash: dict[str, Any] = {**how, "message": f"the simulating process (pid {child.pid}) {text}"}
    if steps >= 0:
        crash.update(steps=steps, time_reached=time_reached)
        crash["message"] += f" after t = {time_reached:.9g} s (step {steps})"
    if child.out_dir is None:
        return crash
    path = child.out_dir / "run.json"
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        record = dict(child.record)
    if record.get("status") not in (None, "running"):
        return None  # it said how it ended
    results = child.out_dir / "results.csv"
    if results.exists():
        _wait_released(results)
        saved = last_row_time(results)
        crash["time_saved"] = saved
        if saved is not None:
            crash["message"] += f"; results.csv holds the rows up to t = {saved:.9g} s"
    if interrupted:
        crash["interrupted_by"] = signal_name(signals[0])
        crash["message"] += f", stopped by {crash['interrupted_by']}"
    status, kind = ("interrupted", "InterruptedRun") if interrupted else ("crashed", "Crashed")
    if stopped is not None:
        status, kind = "failed", "StoppedProcess"
    record.update(
        status=status,
        steps=steps if steps >= 0 else 0,
        time_reached=time_reached if steps >= 0 else None,
        crash=crash,
        error={
            "type": kind,
            "message": crash["message"],
            "file": record.get("system"),
            "line": None,
            "component": None,
            "variable": None,
            "time": time_reached if steps >= 0 else None,
            "text": crash["message"],
        },  # fmt: skip
        finished=_dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    )
    with contextlib.suppress(OSError, Exception):
        child.out_dir.mkdir(parents=True, exist_ok=True)
        write_atomic(path, json.dumps(record, indent=2, default=str) + "\n")
    return crash


def recorded_outcome(out_dir: str | Path) -> tuple[str, bool]:
    """The one line a child would have handed back, read from the run.json it wrote (for a child whose pipe
    an FMU closed), and whether the run ended well (completed or terminated)."""
    try:
        record = json.loads((Path(out_dir) / "run.json").read_text())
    except (OSError, ValueError):
        return "the simulating process ended without a result or a run.json", False
    status = record.get("status", "unknown")
    line = f"{status}: {record.get('steps', 0)} steps to t = {record.get('time_reached')} s"
    if record.get("error"):
        line += f": {record['error'].get('text') or record['error'].get('message')}"
    line += " (read from run.json: an FMU closed the pipe that hands the summary back)"
    return line, status in ("completed", "terminated")
