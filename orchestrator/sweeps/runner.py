"""Running a study on Dask distributed: one task per sample, rows written as tasks finish.

By default the sweep starts a :class:`distributed.LocalCluster` on 127.0.0.1 with one worker process per
core and one thread each (the FMUs run Python inside: processes, not threads, give parallelism), without
a dashboard. Its scheduler, workers and client speak TLS with credentials made for this cluster alone
(``Security.temporary()``: a fresh CA and certificate, in memory, that every member must present), so
another local user who finds the port can neither connect nor run code in the workers.
``scheduler="tls://host:port"`` (or ``tcp://``) runs it on an existing cluster instead, whose workers must
have this package installed, and need nothing else: the FMU files travel by content (:mod:`.content`,
once per worker), the system and parameter values inside the tasks; the client's TLS
credentials for it come from Dask's configuration (``distributed.comm.tls.*``, e.g. the environment
variables ``DASK_DISTRIBUTED__COMM__TLS__CA_FILE``, ``..._CLIENT__CERT``, ``..._CLIENT__KEY``;
docs/SWEEPS.md).

At most a window of tasks (twice the cluster's threads, plus a few) is submitted at a time, and more as
tasks finish: a study of a million samples does not sit in the scheduler's memory, and an interrupted
sweep wastes little work. A worker that dies takes its running and queued tasks with it; the scheduler
reruns them on the other workers (Dask's ``allowed-failures``; a task that has killed too many workers is
recorded as ``lost`` and run again on ``--resume``).
"""

from __future__ import annotations

import datetime as _dt
import logging
import os
import shutil
import signal
import sys
import time
import uuid
import weakref
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from ..errors import CosimError
from ..private_dirs import private_tempdir
from ..signals import Handlers
from .content import publish
from .spec import Sample, Study
from .store import ResultsFile
from .worker import PLUGIN_NAME, FmuCachePlugin, cache_stats, run_sample


@dataclass
class SweepSummary:
    out: Path
    total: int
    skipped: int = 0
    ran: int = 0
    completed: int = 0
    failed: int = 0
    errors: int = 0
    lost: int = 0
    wall_time_s: float = 0.0  # from the first submission to the last row (cluster start-up excluded)
    startup_s: float = 0.0  # connecting to (or starting) the cluster
    workers: int = 0
    scheduler: str = ""
    interrupted: bool = False
    signal: int = 0  # the signal that interrupted it
    worker_caches: dict[str, Any] = field(default_factory=dict)

    @property
    def finished(self) -> bool:
        """Every sample of the study has a row that is done (completed or failed)."""
        return self.skipped + self.completed + self.failed == self.total

    @property
    def samples_per_second(self) -> float:
        return self.ran / self.wall_time_s if self.wall_time_s > 0 else 0.0


def default_out(study: Study) -> Path:
    return Path("results") / "sweeps" / f"{study.name}.csv"


def local_cluster(workers: int | None = None, quiet: bool = True, local_directory: str | Path | None = None):
    """A LocalCluster on loopback: ``workers`` processes (default: one per core), one thread each, no dashboard,
    TLS with temporary credentials (module docstring). The worker processes ignore SIGINT: a Ctrl-C at the
    terminal reaches every process of its group, and it is the sweep's to handle (it stops the sweep with
    one line), not each worker's (each would print its own tracebacks). ``local_directory``: the workers'
    scratch folder, which must be private (:func:`private_scratch`); Dask's default, a fixed name in the
    temporary folder reused by whoever made it first, could be another user's."""
    from distributed import LocalCluster
    from distributed.security import Security

    if local_directory is None:  # a folder of its own, removed with the cluster object
        local_directory = private_scratch()
        made = str(local_directory)
    else:
        made = None
    # SIGINT ignored while the worker processes start: they inherit it (the sweep handles Ctrl-C)
    try:
        with Handlers({signal.SIGINT: signal.SIG_IGN}, fallback=signal.default_int_handler):
            cluster = LocalCluster(
                security=Security.temporary(),
                protocol="tls://",
                n_workers=workers or os.cpu_count() or 1,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address=None,
                # No dashboard; the scheduler's small HTTP server (health routes) on a free loopback port, not 8787
                scheduler_kwargs={
                    "dashboard": False,
                    "dashboard_address": "127.0.0.1:0",
                    "local_directory": str(local_directory),
                },
                silence_logs=logging.CRITICAL if quiet else logging.WARNING,
                local_directory=str(local_directory),
            )
    except BaseException:
        if made is not None:
            shutil.rmtree(made, ignore_errors=True)
        raise
    if made is not None:
        weakref.finalize(cluster, shutil.rmtree, made, True)
    return cluster


class _SyncCancelRace(logging.Filter):
    """Drops the one record of a harmless race in distributed's ``sync``: a Ctrl-C that arrives before the
    call it waits for has started makes its ``cancel`` callback read the unassigned ``future`` (NameError),
    which tornado logs with a traceback, although there is nothing to cancel. Every other record passes."""

    def filter(self, record: logging.LogRecord) -> bool:
        if not record.exc_info or record.exc_info[0] is not NameError:
            return True
        tb = record.exc_info[2]
        while tb is not None and tb.tb_next is not None:
            tb = tb.tb_next
        code = tb.tb_frame.f_code if tb is not None else None
        return not (
            code and code.co_name == "cancel" and code.co_filename.endswith(os.path.join("distributed", "utils.py"))
        )


_SYNC_CANCEL_RACE = _SyncCancelRace()


@contextmanager
def connect(scheduler: str | None = None, workers: int | None = None, client=None, quiet: bool = True) -> Iterator:
    """A Dask client: the one given, one of the cluster at ``scheduler``, or one of a new local cluster."""
    from distributed import Client

    logging.getLogger("tornado.application").addFilter(_SYNC_CANCEL_RACE)  # once: a set of filters
    if client is not None:
        yield client
        return
    if scheduler is not None:
        c = _client_of(scheduler)
        try:
            yield c
        finally:
            c.close()
        return
    scratch = private_scratch()
    try:
        cluster = local_cluster(workers, quiet, scratch)
    except BaseException:
        shutil.rmtree(scratch, ignore_errors=True)
        raise
    c = Client(cluster)
    try:
        yield c
    finally:
        # Closing our own cluster removes workers that still hold the files published by content: the
        # scheduler warns, for each, that it "lost already computed tasks, which will be recomputed
        # elsewhere", which is true of no task at that point. Those warnings only, and only here.
        scheduler_log = logging.getLogger("distributed.scheduler")
        level = scheduler_log.level
        scheduler_log.setLevel(logging.ERROR)
        try:
            c.close()
            cluster.close()
        finally:
            scheduler_log.setLevel(level)
            shutil.rmtree(scratch, ignore_errors=True)


def private_scratch() -> Path:
    """A fresh folder for a local cluster's workers, mode 0700, in a chain of folders no other user can
    change (:mod:`orchestrator.private_dirs`): a CosimError if the temporary folder gives none."""
    try:
        return private_tempdir("auvcosim_dask_")
    except OSError as exc:
        raise CosimError(f"no private scratch folder for the Dask workers: {exc}") from None


CONNECT_TIMEOUT = 10.0
"""Seconds a scheduler given by address has to answer (``--scheduler``): a port that accepts and never
answers must not hang the command."""
SCHEMES = ("tcp://", "tls://")


def _client_of(scheduler: str):
    """A client of the scheduler at ``scheduler``, or a CosimError in one line: an address that is not
    tcp:// or tls://, no answer within :data:`CONNECT_TIMEOUT`, or an answer that is not Dask's."""
    import threading

    from distributed import Client

    if not scheduler.startswith(SCHEMES):
        raise CosimError(f"--scheduler {scheduler!r}: the address of a Dask scheduler starts with tls:// or tcp://")
    made: dict[str, Any] = {}

    def make() -> None:  # in a thread of its own: distributed's handshake has no timeout of its own
        try:
            made["client"] = Client(scheduler, timeout=f"{CONNECT_TIMEOUT}s")
        except BaseException as exc:  # noqa: BLE001 - handed to the caller, which says it in one line
            made["error"] = exc

    thread = threading.Thread(target=make, name="auv-cosim-connect", daemon=True)
    thread.start()
    thread.join(CONNECT_TIMEOUT)
    if thread.is_alive():
        raise CosimError(f"the Dask scheduler at {scheduler} did not answer within {CONNECT_TIMEOUT:g} s (a port "
                         "that accepts but is not a Dask scheduler?)")  # fmt: skip
    exc = made.get("error")
    if isinstance(exc, (OSError, TypeError)):  # TypeError: a tls:// address without TLS credentials
        raise CosimError(f"cannot reach the Dask scheduler at {scheduler}: {exc} (for tls://, give the "
                         "credentials in Dask's configuration: docs/SWEEPS.md)") from None  # fmt: skip
    if isinstance(exc, Exception):
        raise CosimError(f"{scheduler} did not answer as a Dask scheduler does ({type(exc).__name__}: "
                         f"{str(exc)[:200]})") from None  # fmt: skip
    if exc is not None:
        raise exc
    return made["client"]


def prepare_cluster(client, files: dict[str, str]) -> None:
    """Make ``client``'s workers ready for a study's tasks: the FMU cache plugin on every worker, and ``files``
    ({client path: sha256}) published on the cluster by content (:mod:`.content`)."""
    try:
        client.register_plugin(FmuCachePlugin(), name=PLUGIN_NAME)
    except Exception as exc:
        raise CosimError(f"the Dask workers could not load the FMU cache plugin ({exc}): is auv-cosim installed "
                         "on every worker?") from None  # fmt: skip
    publish(client, files)


def submit_sample(client, study: Study, sample: Sample, session: str):
    """One sample's task on the cluster (its key unique to this session of the study)."""
    return client.submit(run_sample, study.task(sample), key=task_key(study, sample, session), pure=False)


def outcome_of(future) -> dict[str, Any]:
    """A finished task's outcome (:func:`~.worker.run_sample`); a task that killed its workers is ``lost``,
    one whose result could not be had is ``error``."""
    from distributed import KilledWorker

    try:
        return future.result()
    except KilledWorker as exc:
        return {"status": "lost", "error": f"the task killed its workers: {exc}"}
    except Exception as exc:  # e.g. a result that could not travel back
        return {"status": "error", "error": f"{type(exc).__name__}: {exc}"}


def study_files(study: Study) -> dict[str, str]:
    """Every file the study's tasks need on a worker, {client path: sha256} (its FMUs)."""
    return {path: sha for case in study.cases for path, sha in case.fmus.items()}


def task_key(study: Study, sample: Sample, session: str) -> str:
    """The Dask key of a sample's task in one session of a sweep."""
    return f"auv-cosim-{study.name}-{sample.index}-{sample.key}-{session}"


class SweepProgress:
    """The sweep's progress on stderr: a tqdm bar on a terminal; elsewhere a plain line every ``interval``
    seconds; nothing when disabled or ``quiet``."""

    def __init__(self, total: int, initial: int, label: str, enabled: bool = True, quiet: bool = False,
                 interval: float = 10.0) -> None:  # fmt: skip
        from tqdm import tqdm

        self.total, self.n, self.label, self.failed = total, initial, label, 0
        self.terminal = sys.stderr.isatty()
        self.plain = enabled and not quiet and not self.terminal
        self.interval = interval
        self._t0 = self._last = time.monotonic()
        self.bar = tqdm(total=total, initial=initial, desc=label, unit="run", file=sys.stderr, dynamic_ncols=True,
                        smoothing=0.05, disable=not (enabled and not quiet and self.terminal))  # fmt: skip

    def update(self, failed: int) -> None:
        self.n += 1
        self.bar.update(1)
        if failed != self.failed:
            self.failed = failed
            self.bar.set_postfix(failed=failed, refresh=False)
        now = time.monotonic()
        if self.plain and now - self._last >= self.interval:
            self._last = now
            print(f"{self.label}: {self.n}/{self.total} runs ({self.failed} failed) in {now - self._t0:.0f} s",
                  file=sys.stderr, flush=True)  # fmt: skip

    def close(self) -> None:
        self.bar.close()


def sample_row(sample: Sample, outcome: dict[str, Any]) -> dict[str, Any]:
    """A results row: the sample's place and inputs, then its outcome."""
    row = {"sample": sample.index, "case": sample.case, "draw": sample.draw, "point": sample.point, "key": sample.key}
    row.update(sample.inputs)
    row.update({k: v for k, v in outcome.items() if k not in ("sample", "key")})
    return row


def run_sweep(
    study: Study,
    out: str | Path | None = None,
    *,
    client=None,
    scheduler: str | None = None,
    workers: int | None = None,
    resume: bool = False,
    force: bool = False,
    progress: bool = True,
    on_row: Callable[[dict[str, Any]], None] | None = None,
    log: Callable[[str], None] | None = print,
    flush_rows: int = 64,
    flush_seconds: float = 5.0,
    max_in_flight: int | None = None,
    quiet: bool = True,
    quiet_progress: bool = False,
) -> SweepSummary:
    """Run every sample of ``study`` not yet done in ``out`` and return what happened.

    ``client`` (a ``distributed.Client``) or ``scheduler`` (its address) choose the cluster; otherwise a
    local cluster of ``workers`` processes is started and closed. ``on_row`` is called with each row as it
    is written. Ctrl-C (or a ``KeyboardInterrupt`` from ``on_row``) stops the sweep with what finished on
    disk; the summary then has ``interrupted`` set.
    """
    from distributed import as_completed

    out = Path(out) if out is not None else default_out(study)
    total = study.n_samples

    def key_of(index: int) -> str | None:
        return study.sample(index).key if 0 <= index < total else None

    created = not os.path.lexists(out)
    store, done = ResultsFile.open(out, study.columns(), study.describe(), key_of, resume=resume, force=force,
                                   flush_rows=flush_rows, flush_seconds=flush_seconds)  # fmt: skip
    todo = study.iter_samples(skip=done)  # made as they are submitted, not as a list
    summary = SweepSummary(out, total, skipped=len(done))
    started = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    t_connect = t0 = time.perf_counter()
    bar = None
    try:
        with connect(scheduler, workers, client, quiet) as c:
            prepare_cluster(c, study_files(study))
            summary.scheduler = c.scheduler.address
            summary.workers = len(c.nthreads())
            t0 = time.perf_counter()
            summary.startup_s = t0 - t_connect
            if log is not None:
                log(f"sweep {study.name!r}: {total} samples ({len(study.cases)} case(s) x "
                    f"{study.n_points} grid point(s) x {study.samples} draw(s)); {len(done)} already done, "
                    f"{total - len(done)} to run on {summary.workers} worker(s) at {summary.scheduler}; "
                    f"results: {out}")  # fmt: skip
            bar = SweepProgress(total, len(done), study.name, enabled=progress, quiet=quiet_progress)
            try:
                _drive(c, study, todo, store, summary, bar, on_row, max_in_flight, as_completed)
            finally:
                summary.wall_time_s = time.perf_counter() - t0
            try:
                summary.worker_caches = c.run(cache_stats)
            except Exception:  # statistics only; a worker may be going away
                summary.worker_caches = {}
    except KeyboardInterrupt as exc:  # Ctrl-C, or a SIGTERM the caller turned into one (with a signum)
        summary.interrupted = True
        summary.signal = getattr(exc, "signum", signal.SIGINT)
    except CosimError:
        if created and store.written == 0:  # e.g. no cluster to run on: leave no empty results behind
            store.discard()
        raise
    finally:
        if bar is not None:
            bar.close()
        session = {k: v for k, v in asdict(summary).items() if k != "out"}
        session.update(started=started, finished=_dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"))
        store.close(session)
    if log is not None:
        state = "interrupted" if summary.interrupted else "finished" if summary.finished else "incomplete"
        log(f"sweep {state}: ran {summary.ran} in {summary.wall_time_s:.1f} s ({summary.samples_per_second:.2f}/s): "
            f"{summary.completed} completed, {summary.failed} failed, {summary.errors} error(s), {summary.lost} lost; "
            f"{summary.skipped} were done before; results in {out}"
            + ("" if summary.finished else " (run again with --resume for the rest)"))  # fmt: skip
    return summary


def _drive(client, study, todo, store, summary, bar, on_row, max_in_flight, as_completed) -> None:
    pending = iter(todo)
    session = uuid.uuid4().hex[:8]  # task keys of one session: a resubmitted sample never meets its cancelled twin
    running: dict[str, Sample] = {}
    futures: dict[str, Any] = {}
    queue = as_completed()
    window_checked = 0.0
    window = max_in_flight or 8

    def refill() -> None:
        nonlocal window_checked, window
        now = time.monotonic()
        if max_in_flight is None and now - window_checked > 2.0:
            window = 2 * sum(client.nthreads().values()) + 4
            window_checked = now
        while len(running) < window:
            sample = next(pending, None)
            if sample is None:
                return
            future = submit_sample(client, study, sample, session)
            running[future.key] = sample
            futures[future.key] = future
            queue.add(future)

    try:
        refill()
        for future in queue:
            sample = running.pop(future.key)
            futures.pop(future.key, None)
            outcome = outcome_of(future)
            future.release()
            row = sample_row(sample, outcome)
            store.write(row)
            summary.ran += 1
            status = row["status"]
            if status == "completed":
                summary.completed += 1
            elif status == "failed":
                summary.failed += 1
            elif status == "lost":
                summary.lost += 1
            else:
                summary.errors += 1
            bar.update(summary.failed + summary.errors + summary.lost)
            if on_row is not None:
                on_row(row)
            refill()
    finally:
        if futures:  # interrupted: do not leave work queued on a shared cluster
            client.cancel(list(futures.values()))
