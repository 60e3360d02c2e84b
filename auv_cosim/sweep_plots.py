"""Box plots and the median / IQR table of a sweep's metrics, one box per case and grid point, from its
results file."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from orchestrator.sweeps.spec import StudyError
from orchestrator.sweeps.store import read_rows

LABELS = {
    "position.iae": "IAE of the position error [m s]",
    "position.rmse": "RMS position error [m]",
    "position.final_rms": "final-20 s RMS position error [m]",
    "position.final_max": "final-20 s max position error [m]",
    "phi.rmse": "roll RMS error [rad]",
    "phi.max_abs": "max |roll error| [rad]",
    "phi.final_rms": "final-20 s RMS roll error [rad]",
}


def groups(study: Mapping[str, Any], rows: Sequence[Mapping[str, Any]]) -> list[tuple[str, int, str]]:
    """(case, grid point, label) of every box, in the study's order: the case name, and the grid values of
    the point when the study has a grid (``DLISMC, controller.alpha2_x=0.3``)."""
    grid = study.get("grid") or {}
    points = sorted({int(r["point"]) for r in rows})
    out = []
    for case in (c["name"] for c in study["cases"]):
        for point in points:
            row = next((r for r in rows if r["case"] == case and int(r["point"]) == point), None)
            values = ", ".join(f"{name}={row[name]:g}" if isinstance(row[name], float) else f"{name}={row[name]}"
                               for name in grid) if row is not None else ""  # fmt: skip
            out.append((case, point, f"{case}, {values}" if values else case))
    return out


def metric_values(rows: Sequence[Mapping[str, Any]], case: str, point: int, metric: str) -> np.ndarray:
    """The finite values of ``metric`` over the completed samples of one case and grid point."""
    values = [r.get(metric) for r in rows if r["case"] == case and int(r["point"]) == point
              and r["status"] == "completed"]  # fmt: skip
    return np.array([v for v in values if v is not None and math.isfinite(v)], dtype=float)


def summary_rows(study: Mapping[str, Any], rows: Sequence[Mapping[str, Any]], metrics: Sequence[str]) -> list[dict]:
    """Per metric, case and grid point: samples, completed (finite) values, median, quartiles and IQR."""
    out = []
    for metric in metrics:
        for case, point, label in groups(study, rows):
            v = metric_values(rows, case, point, metric)
            q1, med, q3 = np.percentile(v, [25, 50, 75]) if len(v) else (math.nan,) * 3
            n = sum(1 for r in rows if r["case"] == case and int(r["point"]) == point)
            out.append({"metric": metric, "case": label, "n": n, "completed": len(v), "median": float(med),
                        "q1": float(q1), "q3": float(q3), "iqr": float(q3 - q1)})  # fmt: skip
    return out


def summary_markdown(table: Sequence[Mapping[str, Any]]) -> str:
    lines = ["| metric | case | samples | completed | median | Q1 | Q3 | IQR |", "|---|---|---|---|---|---|---|---|"]
    for r in table:
        lines.append(f"| {r['metric']} | {r['case']} | {r['n']} | {r['completed']} | {r['median']:.4g} | "
                     f"{r['q1']:.4g} | {r['q3']:.4g} | {r['iqr']:.4g} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def box_plots(results: str | Path, out: str | Path | None = None, metrics: Sequence[str] | None = None,
              log=print) -> tuple[Path, Path]:  # fmt: skip
    """Draw one box plot per metric (a box per case and grid point) and write the summary table beside it.

    Returns the PNG and the Markdown summary paths: ``<out>/<results stem>_boxplots.png`` and
    ``_summary.md`` (``out`` defaults to the results' folder).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from orchestrator.outputs import write_atomic

    from .plots import save_figure

    results = Path(results)
    meta, rows = read_rows(results)
    study = meta["study"]
    metrics = list(metrics or study["plot"]["metrics"])
    unknown = [m for m in metrics if m not in meta["columns"]]
    if unknown:
        raise StudyError(f"the results have no column {unknown[0]!r} (metrics: {', '.join(study['metrics'])})",
                         file=results)  # fmt: skip
    if not rows:
        raise StudyError("no rows yet: nothing to plot", file=results)
    folder = Path(out) if out is not None else results.parent
    folder.mkdir(parents=True, exist_ok=True)
    png = folder / f"{results.stem}_boxplots.png"
    md = folder / f"{results.stem}_summary.md"

    boxes = groups(study, rows)
    counts = []
    fig, axes = plt.subplots(1, len(metrics), figsize=(max(4.2, 1.3 * len(boxes)) * len(metrics), 4.6),
                             squeeze=False)  # fmt: skip
    for ax, metric in zip(axes[0], metrics, strict=True):
        values = [metric_values(rows, case, point, metric) for case, point, _ in boxes]
        counts += [len(v) for v in values]
        ax.boxplot([v if len(v) else np.array([np.nan]) for v in values], showfliers=True,
                   flierprops={"markersize": 3, "alpha": 0.5}, medianprops={"color": "black"})  # fmt: skip
        ax.set_xticks(
            range(1, len(boxes) + 1),
            [f"{label.replace(', ', chr(10))}\n(n={len(v)})" for (_, _, label), v in zip(boxes, values, strict=True)],
        )
        finite = np.concatenate([v for v in values if len(v)]) if any(len(v) for v in values) else np.array([])
        if len(finite) and np.all(finite > 0) and np.max(finite) / np.min(finite) > 50:
            ax.set_yscale("log")
        ax.set_ylabel(LABELS.get(metric, metric))
        ax.set_title(metric)
        ax.grid(alpha=0.3, axis="y")
    low, high = min(counts), max(counts)
    n = f"n = {low}" if low == high else f"n = {low} to {high}"
    per = "case and grid point" if study.get("grid") else "case"
    fig.suptitle(f"{study['plot'].get('title') or study['name']}: one box per {per}, {n} completed sample(s) each")
    fig.tight_layout()
    save_figure(fig, png, dpi=90)

    table = summary_rows(study, rows, metrics)
    text = (f"# {study['name']}: {len(rows)} samples\n\n{study.get('description', '')}\n\nCompleted samples only; "
            "median and quartiles (Q1, Q3) per case and grid point; IQR = Q3 - Q1.\n\n"
            + summary_markdown(table))  # fmt: skip
    write_atomic(md, text)
    if log is not None:
        log(summary_markdown(table))
        log(f"wrote {png}\nwrote {md}")
    return png, md
