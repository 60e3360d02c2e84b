"""The worker side of a sweep: one co-simulation per task, with the FMUs extracted once per worker process.

Each worker process keeps a cache of :class:`~orchestrator.fmu.FmuArchive` objects keyed by (the client's
FMU path, sha256). The FMU file itself comes by content (:mod:`.content`): fetched from the cluster once
per worker into its local directory, so a worker needs no access to the client's files. A task passes the
archives to :class:`~orchestrator.execution.Execution` (its ``archives=`` argument, keyed by the client's
paths that the system names), which uses them as they are and leaves them open, so a worker checks and
unzips each FMU once for all its tasks instead of once per task. The cache lives for the worker's life and
is removed at worker teardown by :class:`FmuCachePlugin` (a Dask worker plugin), or at interpreter exit
outside Dask.

A task never raises for a failing sample: a :class:`~orchestrator.errors.CosimError` (a rejected
parameter, a diverged run, an FMU error) becomes a row with status ``failed`` and the error's text; an
FMU file that changed under the sweep, or any other exception, a row with status ``error`` (run again on
``--resume``).
"""

from __future__ import annotations

import atexit
import os
import socket
import threading
import time
import traceback
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..errors import FmuLoadError
from ..fmu import FmuArchive
from .content import ContentCache, ContentError
from .spec import SampleTask

PLUGIN_NAME = "auv-cosim-fmu-cache"


class FmuChangedError(FmuLoadError):
    """An FMU file is not the one the sweep started with: a property of the cluster, not of the sample."""


class FmuCache:
    """The FMU archives of one process, extracted once each, keyed by (resolved path, sha256)."""

    def __init__(self) -> None:
        self._archives: dict[tuple[str, str], FmuArchive] = {}
        self._lock = threading.Lock()
        self.workdir: str | None = None
        self.content = ContentCache()
        self.extractions = 0
        self.tasks = 0

    def archive(self, path: str | Path, sha256: str) -> FmuArchive:
        """The archive of ``path`` with this content, extracted on first use."""
        key = (str(path), sha256)
        with self._lock:
            archive = self._archives.get(key)
            if archive is None:
                other = next((sha for p, sha in self._archives if p == str(path)), None)
                if other is not None:
                    # pythonfmu imports an FMU's Python modules by name, once per process: a second build of
                    # the same FMU in this process would run the first build's code.
                    raise FmuChangedError(
                        f"this worker process already runs another build of this FMU (sha256 {other[:12]}...); "
                        "restart the cluster's workers (Client.restart()) after rebuilding FMUs, then resume",
                        file=path,
                    )
                archive = FmuArchive(self.content.file(path, sha256), workdir=self.workdir)
                if archive.sha256 != sha256:
                    archive.close()
                    raise FmuChangedError(
                        f"the FMU changed since the sweep started (sha256 {archive.sha256[:12]}..., expected "
                        f"{sha256[:12]}...): rebuild, then resume the sweep",
                        file=path,
                    )
                self._archives[key] = archive
                self.extractions += 1
            return archive

    def archives(self, fmus: Mapping[str, str]) -> dict[Path, FmuArchive]:
        """``{resolved path: archive}`` for an :class:`Execution`'s ``archives=`` argument."""
        return {Path(path): self.archive(path, sha) for path, sha in fmus.items()}

    def stats(self) -> dict[str, Any]:
        with self._lock:
            return {
                "pid": os.getpid(),
                "extractions": self.extractions,
                "tasks": self.tasks,
                "archives": sorted(f"{Path(p).name}@{sha[:12]}" for p, sha in self._archives),
                **self.content.stats(),
            }

    def close(self) -> None:
        """Remove every extraction folder (the archives must no longer be in use)."""
        with self._lock:
            for archive in self._archives.values():
                archive.close()
            self._archives.clear()


_CACHE = FmuCache()
atexit.register(_CACHE.close)


def process_cache() -> FmuCache:
    """This process's FMU cache."""
    return _CACHE


def cache_stats() -> dict[str, Any]:
    """This worker's cache statistics (run it on every worker with ``client.run(cache_stats)``)."""
    return _CACHE.stats()


try:
    from distributed import WorkerPlugin
except ImportError:  # pragma: no cover - distributed is a dependency; keeps spec/worker importable without it
    WorkerPlugin = object


class FmuCachePlugin(WorkerPlugin):
    """Puts the worker's FMU files (by content) and extractions in its local directory and removes the
    extractions when the worker closes.

    Registering the plugin again (another sweep on the same cluster) replaces it: Dask then calls
    ``teardown`` on the old instance while the worker keeps running, and the cache is kept, since a task of
    another sweep may be using it. Only a closing worker removes its extractions.
    """

    def setup(self, worker) -> None:
        import signal

        from .. import signals

        signals.ignore(signal.SIGINT)  # a worker started after the sweep's (a restart) too: the sweep handles it
        if _CACHE.workdir is None:
            folder = Path(worker.local_directory) / "auv-cosim-fmus"
            folder.mkdir(parents=True, exist_ok=True)
            _CACHE.workdir = str(folder)
            _CACHE.content.folder = Path(worker.local_directory) / "auv-cosim-content"

    def teardown(self, worker) -> None:
        from distributed.core import Status

        if worker.status in (Status.closing, Status.closed, Status.closing_gracefully, Status.failed):
            _CACHE.close()


def _worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def run_sample(task: SampleTask) -> dict[str, Any]:
    """Run one sample and return its row's outcome: status, error, wall time, worker and metrics."""
    from ..execution import RunSettings, run_system

    t0 = time.perf_counter()
    outcome: dict[str, Any] = {"sample": task.index, "key": task.key, "worker": _worker_name(), "error": None}
    outcome.update(dict.fromkeys(task.metrics))
    _CACHE.tasks += 1
    try:
        run = run_system(
            task.system,
            settings=RunSettings(
                stop_time=task.stop_time, step_size=task.step, algorithm=task.algorithm, record=task.analysis.record
            ),  # fmt: skip
            overrides=task.overrides,
            archives=_CACHE.archives(task.fmus),
        )
        if run.error is not None:
            outcome.update(status="failed", error=str(run.error))
        else:
            metrics = task.analysis.metrics(run.results)
            outcome.update({m: metrics.get(m) for m in task.metrics})
            outcome["status"] = "completed"
    except (FmuChangedError, ContentError) as exc:  # from _CACHE.archives, before the run: not the sample's fault
        outcome.update(status="error", error=str(exc))
    except Exception as exc:  # a bug, not a property of the sample: recorded, rerun on --resume
        outcome.update(status="error", error=f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=6)}")
    outcome["wall_time_s"] = time.perf_counter() - t0
    return outcome
