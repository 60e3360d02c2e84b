"""Files shipped to the workers by content, so that a worker needs the installed package and nothing else.

A study names its FMUs by the client's paths and their sha256 (:class:`~orchestrator.sweeps.spec.Case`),
and its tasks carry the parsed system and every parameter value, so the FMU files are the only files a
worker would have to open. Instead of asking for a shared file system, the client *publishes* each file
on the cluster once (:func:`publish`): as the result of a task keyed ``auv-cosim-content-<sha256>`` (a
result, not scattered data, so that the scheduler can compute it again if the worker holding it dies),
named by a Dask ``Variable`` of the same name, which a worker can look up. A worker that needs an FMU
looks in its own content cache,
``<worker local directory>/auv-cosim-content/<sha256><suffix>`` (:class:`ContentCache`); on a miss it fetches
the bytes from the cluster, checks their sha256 and writes them there. So each file crosses the network
once per worker process, whatever the number of tasks, and a worker never opens a path of the client's.
The published files stay on the cluster (a few hundred kB per FMU build) until it restarts, so later
sweeps of the same FMUs send nothing.

Outside a Dask worker (a task run in the client's own process) the client's path is used as it is.
"""

from __future__ import annotations

import hashlib
import os
import threading
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from ..errors import CosimError, FmuLoadError

CONTENT_PREFIX = "auv-cosim-content-"
FETCH_TIMEOUT = 300.0
"""Seconds a worker waits for a published file before it gives up (the task gets status ``error``)."""


class ContentError(FmuLoadError):
    """A file that cannot be had by its content: changed since the study hashed it, or not published."""


def content_key(sha256: str) -> str:
    """The Dask key of a published file."""
    return f"{CONTENT_PREFIX}{sha256}"


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _content(data: bytes) -> bytes:
    """The task whose result is a published file (the scheduler keeps its argument, so it can rerun it)."""
    return data


def publish(client, files: Mapping[str, str]) -> list[Any]:
    """Publish each of ``files`` ({client path: sha256}) on ``client``'s cluster; return their futures. Waits
    until every file is on a worker: a task that fetches one must not wait for a computation queued behind
    it."""
    from distributed import Variable, wait

    futures = []
    for path, sha in sorted(files.items()):
        try:
            data = Path(path).read_bytes()
        except OSError as exc:
            raise ContentError(f"cannot be read to ship it to the workers: {exc.strerror or exc}", file=path) from None
        if sha256_bytes(data) != sha:
            raise ContentError(f"changed since the study was read (sha256 {sha256_bytes(data)[:12]}..., expected "
                               f"{sha[:12]}...): load the study again", file=path)  # fmt: skip
        futures.append(client.submit(_content, data, key=content_key(sha), pure=False))
    wait(futures)
    for future in futures:
        if future.status != "finished":
            raise CosimError(f"could not publish {future.key} on the cluster: {future.exception()}")
        Variable(future.key, client).set(future)
    return futures


def _fetch(sha256: str, timeout: float) -> bytes:
    """The bytes published as ``sha256``, from inside a task on a Dask worker."""
    from distributed import Variable, worker_client

    # Not seceding: the file is already in memory on some worker (publish waits for it), so this waits for a
    # transfer, not a computation; a seceded task could not rejoin while a task that started in its thread
    # slot waits for the cache lock this one holds.
    with worker_client(separate_thread=False) as client:
        try:
            future = Variable(content_key(sha256), client).get(timeout=timeout)
            try:
                return future.result(timeout=timeout)
            finally:
                future.release()
        except TimeoutError:
            raise ContentError(f"no file with sha256 {sha256[:12]}... was published on the cluster within "
                               f"{timeout:g} s") from None  # fmt: skip


def in_worker() -> bool:
    """Whether this code runs in a task on a Dask worker."""
    try:
        from distributed import get_worker

        get_worker()
    except (ImportError, ValueError):
        return False
    return True


class ContentCache:
    """One worker process's files by content: ``<folder>/<sha256><suffix>``, fetched once each."""

    def __init__(self, folder: str | Path | None = None) -> None:
        self.folder = Path(folder) if folder is not None else None
        self.fetched = 0  # files fetched from the cluster by this process
        self.bytes_fetched = 0
        self._lock = threading.Lock()

    def file(self, source: str | Path, sha256: str, timeout: float = FETCH_TIMEOUT) -> Path:
        """A local file with the content ``sha256`` of the client's ``source``: the client's path itself
        outside a Dask worker, else the cached copy (fetched on first use)."""
        if self.folder is None or not in_worker():
            return Path(source)
        suffix = Path(source).suffix
        path = self.folder / f"{sha256}{suffix}"
        with self._lock:
            if path.is_file():
                return path
            data = _fetch(sha256, timeout)
            if sha256_bytes(data) != sha256:  # never trust what came over the wire
                raise ContentError(f"the cluster sent content whose sha256 is {sha256_bytes(data)[:12]}..., not "
                                   f"{sha256[:12]}...", file=source)  # fmt: skip
            self.folder.mkdir(parents=True, exist_ok=True)
            tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
            tmp.write_bytes(data)
            os.replace(tmp, path)
            self.fetched += 1
            self.bytes_fetched += len(data)
            return path

    def stats(self) -> dict[str, Any]:
        return {"content_fetched": self.fetched, "content_bytes_fetched": self.bytes_fetched}
