"""Reading saved runs: ``results.csv`` as a structured numpy array, ``run.json`` as a dict."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np


def read_results(path: str | Path) -> np.ndarray:
    """A run's ``results.csv`` (or the run folder) as a structured array with a field per column."""
    path = Path(path)
    if path.is_dir():
        path = path / "results.csv"
    with open(path) as f:
        header = f.readline().strip().split(",")
        data = np.loadtxt(f, delimiter=",", ndmin=2) if f else np.empty((0, len(header)))
    out = np.empty(data.shape[0], dtype=[(name, float) for name in header])
    for k, name in enumerate(header):
        out[name] = data[:, k]
    return out


def read_run_info(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    if path.is_dir():
        path = path / "run.json"
    return json.loads(path.read_text())
