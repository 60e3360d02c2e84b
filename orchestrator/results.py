"""Reading saved runs: ``results.csv`` as a structured numpy array, ``run.json`` as a dict.

results.csv is RFC 4180 CSV (:mod:`orchestrator.observers`): a header of ``time`` and the column names
(quoted where a name holds a comma, a quote or a line break, as Modelica names such as ``y[1,2]`` do),
then one record per recorded communication point. The column types come from ``run.json``
(``column_types``) beside it: Real columns read back bit for bit, Integer ones as integers, Boolean ones
from 0/1, String ones as text. Without a run.json every column is read as Real.
"""

from __future__ import annotations

import csv
import json
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from . import types
from .errors import CosimError
from .observers import structured


def read_results(path: str | Path) -> np.ndarray:
    """A run's ``results.csv`` (or the run folder) as a structured array with a field per column."""
    path = Path(path)
    if path.is_dir():
        path = path / "results.csv"
    info_path = path.with_name("run.json")
    kinds: list[str] | None = None
    if info_path.is_file():
        try:
            info = json.loads(info_path.read_text())
        except ValueError:
            info = {}
        kinds = info.get("column_types")
    with open(path, newline="") as f:
        text = f.readline()
        while text.count('"') % 2:  # a quoted name with a line break in it: the header goes on
            more = f.readline()
            if not more:
                break
            text += more
        try:
            header = next(csv.reader([text]), None)
        except csv.Error as exc:
            raise CosimError(f"results.csv has no valid header: {exc}", file=path) from None
        if not header or header[0] != "time":
            raise CosimError(f"results.csv does not start with a time column: {(header or [])[:3]}", file=path)
        columns = header[1:]
        if kinds is None or len(kinds) != len(columns):
            kinds = ["Real"] * len(columns)
        start = f.tell()
        if all(k == "Real" for k in kinds):  # the common case: numpy's parser, several times faster
            try:
                with warnings.catch_warnings():  # a header-only file (a run that failed in initialization)
                    warnings.simplefilter("ignore", UserWarning)
                    data = np.loadtxt(f, delimiter=",", ndmin=2, dtype=np.float64)
            except ValueError:
                data = None  # e.g. a last record cut off by a killed run: the careful path below
            if data is not None and data.shape[1] in (0, len(header)):
                out = np.empty(data.shape[0], dtype=[(name, np.float64) for name in header])
                for k, name in enumerate(header):
                    out[name] = data[:, k]
                return out
            f.seek(start)
        try:
            records = [r for r in csv.reader(f) if r]
        except csv.Error as exc:
            raise CosimError(f"results.csv is not valid CSV: {exc}", file=path) from None
    width = len(header)
    for number, record in enumerate(records, start=2):
        if len(record) != width:
            if number == len(records) + 1:
                records.pop()  # a last record cut off by a killed run
                break
            raise CosimError(f"record {number} has {len(record)} fields, expected {width}", file=path)
    try:
        times = [float(r[0]) for r in records]
        rows = [[_parse(kind, cell) for kind, cell in zip(kinds, r[1:], strict=True)] for r in records]
    except ValueError as exc:
        raise CosimError(f"results.csv holds a value that does not fit its column's type: {exc}", file=path) from None
    return structured(columns, kinds, times, rows)


def _parse(kind: str, cell: str) -> Any:
    """A cell as its column's type reads it back (:meth:`orchestrator.types.FmiType.parse`)."""
    known = types.TYPES.get(kind)
    return known.parse(cell) if known is not None else cell


def read_run_info(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    if path.is_dir():
        path = path / "run.json"
    return json.loads(path.read_text())
