"""Box plots and the median / IQR table of a sweep's metrics per case, from its results file."""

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
    "phi.rmse": "roll RMS error [rad]",
    "phi.max_abs": "max |roll error| [rad]",
}


def metric_values(rows: Sequence[Mapping[str, Any]], cases: Sequence[str], metric: str) -> dict[str, np.ndarray]:
    """The finite values of ``metric`` over the completed samples of each case."""
    out = {}
    for case in cases:
        values = [r.get(metric) for r in rows if r["case"] == case and r["status"] == "completed"]
        out[case] = np.array([v for v in values if v is not None and math.isfinite(v)], dtype=float)
    return out


def summary_rows(rows: Sequence[Mapping[str, Any]], cases: Sequence[str], metrics: Sequence[str]) -> list[dict]:
    """Per case and metric: samples, completed, median, quartiles and IQR."""
    out = []
    for metric in metrics:
        values = metric_values(rows, cases, metric)
        for case in cases:
            v = values[case]
            q1, med, q3 = np.percentile(v, [25, 50, 75]) if len(v) else (math.nan,) * 3
            out.append({
                "metric": metric, "case": case, "n": sum(1 for r in rows if r["case"] == case), "completed": len(v),
                "median": float(med), "q1": float(q1), "q3": float(q3), "iqr": float(q3 - q1),
            })  # fmt: skip
    return out


def summary_markdown(table: Sequence[Mapping[str, Any]]) -> str:
    lines = ["| metric | case | samples | completed | median | Q1 | Q3 | IQR |", "|---|---|---|---|---|---|---|---|"]
    for r in table:
        lines.append(f"| {r['metric']} | {r['case']} | {r['n']} | {r['completed']} | {r['median']:.4g} | "
                     f"{r['q1']:.4g} | {r['q3']:.4g} | {r['iqr']:.4g} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def box_plots(results: str | Path, out: str | Path | None = None, metrics: Sequence[str] | None = None,
              log=print) -> tuple[Path, Path]:  # fmt: skip
    """Draw one box plot per metric (a box per case) and write the summary table beside it.

    Returns the PNG and the Markdown summary paths: ``<out>/<results stem>_boxplots.png`` and
    ``_summary.md`` (``out`` defaults to the results' folder).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    results = Path(results)
    meta, rows = read_rows(results)
    study = meta["study"]
    cases = [c["name"] for c in study["cases"]]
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

    fig, axes = plt.subplots(1, len(metrics), figsize=(4.2 * len(metrics), 4.2), squeeze=False)
    for ax, metric in zip(axes[0], metrics, strict=True):
        values = metric_values(rows, cases, metric)
        data = [values[c] if len(values[c]) else np.array([np.nan]) for c in cases]
        ax.boxplot(data, showfliers=True, flierprops={"markersize": 3, "alpha": 0.5},
                   medianprops={"color": "black"})  # fmt: skip
        ax.set_xticks(range(1, len(cases) + 1), [f"{c}\n(n={len(values[c])})" for c in cases])
        finite = np.concatenate([v for v in values.values() if len(v)]) if any(len(v) for v in values.values()) else []
        positive = len(finite) and np.all(finite > 0)
        if positive and np.max(finite) / np.min(finite) > 50:
            ax.set_yscale("log")
        ax.set_ylabel(LABELS.get(metric, metric))
        ax.set_title(metric)
        ax.grid(alpha=0.3, axis="y")
    n_draws = len({r["draw"] for r in rows})
    fig.suptitle(f"{study['plot'].get('title') or study['name']}: {n_draws} realisation(s) per case")
    fig.tight_layout()
    fig.savefig(png, dpi=90)
    plt.close(fig)

    table = summary_rows(rows, cases, metrics)
    text = (f"# {study['name']}: {len(rows)} samples\n\n{study.get('description', '')}\n\nCompleted samples only; "
            "median and quartiles (Q1, Q3) per case; IQR = Q3 - Q1.\n\n" + summary_markdown(table))  # fmt: skip
    md.write_text(text)
    if log is not None:
        log(summary_markdown(table))
        log(f"wrote {png}\nwrote {md}")
    return png, md
