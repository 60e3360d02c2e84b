"""The results of a sweep on disk: one row per sample, written as samples finish.

Two formats, chosen by the output name:

- ``NAME.csv`` (default): one line per sample, appended and flushed as each sample finishes, so a killed
  sweep loses nothing that finished (a line cut off by the kill is dropped when the file is read). Floats
  are written with ``repr`` and read back bit for bit; error texts are kept on one line.
- ``NAME.parquet``: a folder of Parquet files (a dataset any Parquet reader opens as one table), one file
  per flushed batch (every ``flush_rows`` rows or ``flush_seconds`` s, and at the end), each written under a
  temporary name and renamed, so a killed sweep loses at most the unflushed batch and never leaves a torn
  file. Appending is therefore O(batch), not a rewrite of the table.

Beside the rows, ``NAME.study.json`` (CSV) or ``NAME.parquet/_study.json`` records the study, the column
types and each session of the sweep. On ``--resume`` the rows that are done (status ``completed`` or
``failed``, with the key the study now gives that sample) are kept and compacted into a fresh file; the
others (``error``, ``lost``, stale keys, a cut-off line) are dropped and run again, so the file ends with
exactly one row per sample. Readers keep the last row of a sample if one appears twice.
"""

from __future__ import annotations

import csv
import datetime as _dt
import io
import json
import os
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..outputs import FolderLock, check_destination, make_folder, open_exclusive, open_text, private_name, write_atomic
from .spec import StudyError

DONE = ("completed", "failed")
FORMAT = "auv-cosim sweep results 1"
_ARROW = {"int": "int64", "float": "float64", "bool": "bool_", "str": "string"}


def is_parquet(path: str | Path) -> bool:
    return Path(path).suffix == ".parquet"


def meta_path(path: str | Path) -> Path:
    path = Path(path)
    return path / "_study.json" if is_parquet(path) else path.with_name(path.stem + ".study.json")


def read_meta(path: str | Path) -> dict[str, Any]:
    m = meta_path(path)
    if not m.is_file():
        raise StudyError(f"no {m.name} beside the results: not the output of `auv-cosim sweep`", file=path)
    try:
        meta = json.loads(m.read_text())
    except (ValueError, UnicodeDecodeError) as exc:
        raise StudyError(f"is not the study record a sweep writes ({exc}): --force to start afresh", file=m) from None
    if not isinstance(meta, dict) or not isinstance(meta.get("columns", {}), dict):
        raise StudyError("is not the study record a sweep writes: --force to start afresh", file=m)
    return meta


def _write_json(path: Path, data: Mapping[str, Any]) -> None:
    write_atomic(path, json.dumps(data, indent=2, default=str) + "\n")


def _remove_previous(path: Path) -> None:
    """What ``--force`` removes: a results file and its study.json, or the part files and _study.json of a
    Parquet folder; never a folder tree, never a file the sweep did not write."""
    if path.is_symlink() or path.is_file():
        if is_parquet(path):
            raise StudyError("is a file, not a Parquet results folder: --force does not replace it", file=path)
        path.unlink()
    elif path.is_dir():
        if not is_parquet(path):
            raise StudyError("is a folder: --force replaces a results file, never a folder (name a .csv file, or "
                             "a .parquet folder)", file=path)  # fmt: skip
        ours = [p for p in path.iterdir() if p.name == "_study.json" or (p.name.startswith(("part-", ".part-"))
                and p.suffix in (".parquet", ".tmp"))]  # fmt: skip
        others = sorted(p.name for p in path.iterdir() if p not in ours and not p.name.endswith(".lock"))
        if others:
            raise StudyError(f"holds files a sweep did not write ({', '.join(others[:3])}): --force removes only "
                             "a sweep's own files: remove them, or choose another --out", file=path)  # fmt: skip
        for part in ours:
            part.unlink()
    meta_path(path).unlink(missing_ok=True)


# ---------------------------------------------------------------------------------------------- CSV
def _csv_cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return " | ".join(value.splitlines())
    return str(value)


def _from_csv(text: str, kind: str) -> Any:
    if text == "":
        return None
    if kind == "int":
        return int(text)
    if kind == "float":
        return float(text)
    if kind == "bool":
        return text == "true"
    return text


def _csv_line(values: Sequence[Any]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([_csv_cell(v) for v in values])
    return buf.getvalue()


def _read_csv(path: Path, columns: Mapping[str, str]) -> list[dict[str, Any]]:
    text = path.read_text()
    lines = text.split("\n")
    if not text.endswith("\n"):
        lines = lines[:-1]  # the last line was cut off (the sweep was killed while writing it)
    elif lines and lines[-1] == "":
        lines = lines[:-1]
    if not lines:
        return []
    header = next(csv.reader([lines[0]]))
    if header != list(columns):
        raise StudyError(
            f"its columns ({', '.join(header)}) are not those of this study ({', '.join(columns)}): write to a new "
            "file, or use --force to overwrite it",
            file=path,
        )
    kinds = list(columns.values())
    rows = []
    for k, line in enumerate(lines[1:], start=2):
        cells = next(csv.reader([line]), [])
        if len(cells) != len(header):
            if k == len(lines):
                break  # a cut-off last line
            raise StudyError(f"line {k} has {len(cells)} fields, expected {len(header)}", file=path)
        try:
            rows.append({name: _from_csv(c, kind) for name, c, kind in zip(header, cells, kinds, strict=True)})
        except ValueError:
            bad = next(n for n, c, kind in zip(header, cells, kinds, strict=True) if not _reads_as(c, kind))
            raise StudyError(f"line {k}: {bad} = {cells[header.index(bad)]!r} is not a {columns[bad]} (was the file "
                             "edited?): --force to start afresh", file=path) from None  # fmt: skip
    return rows


def _reads_as(text: str, kind: str) -> bool:
    try:
        _from_csv(text, kind)
    except ValueError:
        return False
    return True


# ------------------------------------------------------------------------------------------ Parquet
def _schema(columns: Mapping[str, str]):
    import pyarrow as pa

    return pa.schema([(name, getattr(pa, _ARROW[kind])()) for name, kind in columns.items()])


def _parts(folder: Path) -> list[Path]:
    return sorted(folder.glob("part-*.parquet"))


def _read_parquet(folder: Path, columns: Mapping[str, str]) -> list[dict[str, Any]]:
    import pyarrow.parquet as pq

    rows = []
    import pyarrow as pa

    for part in _parts(folder):
        try:
            table = pq.read_table(part)
        except (pa.ArrowException, OSError) as exc:  # a part cut short, or not Parquet at all
            raise StudyError(f"{part.name} cannot be read as Parquet ({str(exc)[:160]}): remove it, or --force to "
                             "start afresh", file=folder) from None  # fmt: skip
        if table.column_names != list(columns):
            raise StudyError(
                f"{part.name} has columns ({', '.join(table.column_names)}) that are not those of this study: "
                "write to a new folder, or use --force to overwrite it",
                file=folder,
            )
        rows += table.to_pylist()
    return rows


def _last_per_sample(rows: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    by_sample: dict[int, dict[str, Any]] = {}
    for row in rows:
        by_sample[row["sample"]] = row
    return [by_sample[i] for i in sorted(by_sample)]


def read_rows(path: str | Path) -> tuple[dict[str, Any], list[dict[str, Any]]]:
    """A sweep's metadata and its rows (one per sample, in sample order)."""
    path = Path(path)
    meta = read_meta(path)
    columns = meta["columns"]
    if is_parquet(path):
        rows = _read_parquet(path, columns)
    else:
        rows = _read_csv(path, columns) if path.is_file() else []
    return meta, _last_per_sample(rows)


# ------------------------------------------------------------------------------------------ writing
class ResultsFile:
    """Rows of one sweep, appended as samples finish (see the module docstring for the formats)."""

    def __init__(self, path: Path, columns: Mapping[str, str], meta: dict[str, Any], flush_rows: int = 64,
                 flush_seconds: float = 5.0) -> None:  # fmt: skip
        self.path = path
        self.columns = dict(columns)
        self.meta = meta
        self.parquet = is_parquet(path)
        self.flush_rows = flush_rows
        self.flush_seconds = flush_seconds
        self._batch: list[dict[str, Any]] = []
        self._last_flush = time.monotonic()
        self._file = None
        self._seq = 0
        self.written = 0
        self._lock: FolderLock | None = None
        self._discarded = False

    @classmethod
    def open(
        cls,
        path: str | Path,
        columns: Mapping[str, str],
        study: Mapping[str, Any],
        keys: Mapping[int, str] | Callable[[int], str | None] | None,
        resume: bool = False,
        force: bool = False,
        **kw,
    ) -> tuple[ResultsFile, dict[int, dict[str, Any]]]:
        """Open for writing; with ``resume``, return the rows already done (by sample index).

        ``keys`` maps each sample index of the study to its key (or is a function that gives it, None for an
        index the study does not have): a row is done only if its key matches. ``keys=None`` keeps every
        done row whatever its key (a tuning, whose samples are known only as it replays them, checks the
        keys itself). The results' folder is locked
        (``.<name>.lock``) until :meth:`close`: a second sweep writing the same results is refused.
        """
        path = Path(path)
        check_destination(path.parent)
        if path.name in ("", ".", "..") or path.name.startswith("."):
            raise StudyError("not a file name for results: name a .csv file or a .parquet folder", file=path)
        make_folder(path.parent)
        lock = FolderLock(path.parent, "sweep", name=f".{path.name}.lock").acquire()
        try:
            self, done = cls._open(path, columns, study, keys, resume, force, **kw)
        except BaseException:
            lock.release()
            raise
        self._lock = lock
        return self, done

    @classmethod
    def _open(cls, path, columns, study, keys, resume, force, **kw):
        exists = os.path.lexists(path)
        if exists and path.is_dir() != is_parquet(path):
            kind = "folder" if path.is_dir() else "file"
            raise StudyError(f"is a {kind}: a .csv results file is a file, a .parquet one a folder", file=path)
        if exists and not (resume or force):
            raise StudyError("the results already exist: --resume to go on from them, --force to start afresh",
                             file=path)  # fmt: skip
        now = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
        done: dict[int, dict[str, Any]] = {}
        sessions: list[dict[str, Any]] = []
        if exists and resume:
            old = read_meta(path) if meta_path(path).is_file() else {}
            if old and old.get("columns") != dict(columns):
                raise StudyError(
                    "its columns are not those of this study (the metrics or the varied parameters differ): write "
                    "to a new file, or use --force to overwrite it",
                    file=path,
                )
            sessions = old.get("sessions", [])
            rows = _read_parquet(path, columns) if is_parquet(path) else _read_csv(path, columns)
            key_of = keys if callable(keys) or keys is None else keys.get
            for row in _last_per_sample(rows):
                i = row["sample"]
                if row["status"] in DONE and (key_of is None or key_of(i) == row["key"]):
                    done[i] = row
        elif exists and force:
            _remove_previous(path)
        meta = {"format": FORMAT, "created": now, "study": dict(study), "columns": dict(columns),
                "sessions": sessions}  # fmt: skip
        self = cls(path, columns, meta, **kw)
        try:
            self._start(list(done.values()))
            _write_json(meta_path(path), meta)
        except BaseException:
            self.close()
            raise
        return self, done

    def _start(self, keep: list[dict[str, Any]]) -> None:
        """A fresh file holding only ``keep`` (the compaction of a resumed sweep)."""
        if self.parquet:
            make_folder(self.path)
            old = _parts(self.path)
            self._seq = int(old[-1].stem.split("-")[1]) + 1 if old else 0
            if keep:
                self._write_part(keep)
            for part in old:  # the kept rows are safely in the new part first
                part.unlink()
            return
        make_folder(self.path.parent)
        write_atomic(self.path, "".join([_csv_line(list(self.columns))]
                                        + [_csv_line([row.get(c) for c in self.columns]) for row in keep]))  # fmt: skip
        self._file = open_text(self.path, append=True)

    def _write_part(self, rows: list[dict[str, Any]]) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        table = pa.Table.from_pylist([{c: row.get(c) for c in self.columns} for row in rows],
                                     schema=_schema(self.columns))  # fmt: skip
        final = self.path / f"part-{self._seq:06d}.parquet"
        tmp = private_name(self.path / f"part-{self._seq:06d}")
        with open_exclusive(tmp) as f:
            pq.write_table(table, f)
        os.replace(tmp, final)
        self._seq += 1

    def write(self, row: Mapping[str, Any]) -> None:
        self.written += 1
        if not self.parquet:
            self._file.write(_csv_line([row.get(c) for c in self.columns]))
            self._file.flush()
            return
        self._batch.append(dict(row))
        if len(self._batch) >= self.flush_rows or time.monotonic() - self._last_flush >= self.flush_seconds:
            self.flush()

    def flush(self) -> None:
        if self.parquet and self._batch:
            self._write_part(self._batch)
            self._batch = []
        elif self._file is not None:
            self._file.flush()
        self._last_flush = time.monotonic()

    def discard(self) -> None:
        """Close and remove what this (new, still empty) results file wrote."""
        self.close()
        self._discarded = True
        _remove_previous(self.path)
        if self.parquet and self.path.is_dir() and not any(self.path.iterdir()):
            self.path.rmdir()

    def close(self, session: Mapping[str, Any] | None = None) -> None:
        if self._discarded:
            return
        try:
            self.flush()
            if self._file is not None:
                self._file.close()
                self._file = None
            if session is not None:
                self.meta["sessions"].append(dict(session))
                _write_json(meta_path(self.path), self.meta)
        finally:
            if self._lock is not None:
                self._lock.release()
                self._lock = None
