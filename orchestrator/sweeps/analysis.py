"""What a sweep keeps of each run: the variables to record and the numbers (metrics) computed from them.

The engine knows no domain: an *analysis* says what to record and how to reduce a run's recorded values
(a structured numpy array, one field per column) to named numbers. A study file names one with
``analysis = "module:attribute"`` (an importable object, so that workers find it by name); the caller of
:func:`~orchestrator.sweeps.spec.load_study` may give a default. Without either, :data:`COLUMN_STATISTICS`
records every output and gives the final value, mean, minimum and maximum of each column.

An analysis has
- ``name``: how results files and errors name it;
- ``record``: the ``component.variable`` patterns to record (``--record``'s syntax);
- ``metric_names(columns)``: every metric it can give for runs that record ``columns``;
- ``metrics(results)``: those metrics of one run, ``{name: float}``.
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol


class Analysis(Protocol):
    name: str
    record: tuple[str, ...]

    def metric_names(self, columns: Sequence[str]) -> list[str]: ...

    def metrics(self, results: Any) -> dict[str, float]: ...


STATISTICS = ("final", "mean", "min", "max")


@dataclass(frozen=True)
class ColumnStatistics:
    """Every recorded column's final value, mean over the recorded points, minimum and maximum."""

    name: str = "column statistics"
    record: tuple[str, ...] = ("*",)

    def metric_names(self, columns: Sequence[str]) -> list[str]:
        return [f"{c}.{s}" for c in columns for s in STATISTICS]

    def metrics(self, results: Any) -> dict[str, float]:
        out: dict[str, float] = {}
        for column in results.dtype.names:
            if column == "time":
                continue
            values = results[column].astype(float)
            n = len(values)
            stats = (values[-1], values.mean(), values.min(), values.max()) if n else (math.nan,) * 4
            out.update({f"{column}.{s}": float(v) for s, v in zip(STATISTICS, stats, strict=True)})
        return out


COLUMN_STATISTICS = ColumnStatistics()


def resolve_analysis(reference: str) -> Analysis:
    """The analysis object named ``module:attribute``; ValueError with the reason otherwise."""
    module_name, sep, attribute = reference.partition(":")
    if not sep or not module_name or not attribute:
        raise ValueError(f"{reference!r} must name an object as module:attribute")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ValueError(f"cannot import {module_name!r}: {exc}") from None
    analysis = getattr(module, attribute, None)
    missing = [a for a in ("name", "record", "metric_names", "metrics") if not hasattr(analysis, a)]
    if analysis is None or missing:
        raise ValueError(f"{reference!r} is not an analysis (it needs {', '.join(missing or ['to exist'])})")
    return analysis
