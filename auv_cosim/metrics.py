"""Tracking metrics of a closed-loop run (MODEL.md section 9 and issue 4's table).

Errors follow the paper's Figures 8-11: position and attitude errors e = eta - eta_d in the inertial
frame (attitude wrapped to (-pi, pi]), and velocity errors nu - nu_ref in the body frame with
nu_ref = J(eta)^-1 eta_d_dot, the body velocity that tracks the reference exactly. (Each controller's
own virtual velocity nu_d is internal to it, and the PID has none; nu_ref is the same yardstick for all.)
The thrust is the controller's commanded output, which the plant holds over each step; with the same
limit in both it is also what the plant applies.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from auv_core.kinematics import body_velocity
from auv_core.names import ANGLES, AXES, COORDINATES

DEFAULT_BANDS = {"x": 0.1, "y": 0.1, "z": 0.1, "phi": 0.02, "theta": 0.02, "psi": 0.02}
FINAL_WINDOW = 20.0


@dataclass(frozen=True)
class Errors:
    time: np.ndarray
    eta: dict[str, np.ndarray]  # position/attitude error per coordinate
    nu: dict[str, np.ndarray]  # velocity error per body axis
    tau: dict[str, np.ndarray]  # commanded thrust per axis
    reaction_torque: np.ndarray | None


def wrap(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped to (-pi, pi]."""
    return -np.remainder(-np.asarray(angle) + math.pi, 2 * math.pi) + math.pi


def tracking_errors(results: Mapping[str, np.ndarray] | np.ndarray, plant: str = "plant", reference: str = "reference",
                    controller: str = "controller") -> Errors:  # fmt: skip
    """Errors of a run from its recorded columns (``plant.x``, ``reference.x_d``, ``controller.tau_u`` ...)."""
    col = results.__getitem__
    t = np.asarray(col("time"))
    eta = np.column_stack([col(f"{plant}.{c}") for c in COORDINATES])
    eta_d = np.column_stack([col(f"{reference}.{c}_d") for c in COORDINATES])
    eta_d_dot = np.column_stack([col(f"{reference}.{c}_d_dot") for c in COORDINATES])
    nu = np.column_stack([col(f"{plant}.{a}") for a in AXES])
    e = eta - eta_d
    for k, c in enumerate(COORDINATES):
        if c in ANGLES:
            e[:, k] = wrap(e[:, k])
    nu_ref = np.array([body_velocity(eta[i], eta_d_dot[i]) for i in range(len(t))])
    e_nu = nu - nu_ref if len(t) else nu
    tau = {a: np.asarray(col(f"{controller}.tau_{a}")) for a in AXES}
    names = results.dtype.names if hasattr(results, "dtype") else tuple(results)
    rt = np.asarray(col(f"{plant}.reaction_torque")) if f"{plant}.reaction_torque" in names else None
    return Errors(
        t, {c: e[:, k] for k, c in enumerate(COORDINATES)}, {a: e_nu[:, k] for k, a in enumerate(AXES)}, tau, rt
    )


def convergence_time(t: np.ndarray, error: np.ndarray, band: float) -> float:
    """The first time after which |error| stays within ``band`` to the end of the run (MODEL.md 9).

    NaN when the last sample is outside the band (never converged).
    """
    outside = np.flatnonzero(np.abs(error) > band)
    if len(outside) == 0:
        return float(t[0])
    last = outside[-1]
    return float(t[last + 1]) if last + 1 < len(t) else math.nan


def integral(t: np.ndarray, y: np.ndarray) -> float:
    """Trapezoidal integral."""
    return float(np.trapezoid(y, t)) if len(t) > 1 else 0.0


def axis_metrics(t: np.ndarray, e: np.ndarray, band: float, final_window: float = FINAL_WINDOW) -> dict[str, float]:
    final = t >= t[-1] - final_window
    return {
        "convergence_time": convergence_time(t, e, band),
        "iae": integral(t, np.abs(e)),
        "rmse": float(np.sqrt(np.mean(e**2))),
        "max_abs": float(np.max(np.abs(e))),
        "final_rms": float(np.sqrt(np.mean(e[final] ** 2))),
    }


def thrust_metrics(t: np.ndarray, tau: np.ndarray, limit: float) -> dict[str, float]:
    """Effort, saturation and chattering of one thrust channel, held over each step (ZOH)."""
    h = np.diff(t)
    held = tau[:-1]
    duration = t[-1] - t[0] if len(t) > 1 else 0.0
    return {
        "effort": float(np.sum(np.abs(held) * h)),  # integral of |tau| dt, exact for a held signal
        "saturated_fraction": float(np.sum(h[np.abs(held) >= limit * (1 - 1e-9)]) / duration) if duration else 0.0,
        "chattering": float(np.sum(np.abs(np.diff(tau)))),  # total variation of tau
        "max_abs": float(np.max(np.abs(tau))),
    }


def run_metrics(
    results, tau_max: float = 200.0, bands: Mapping[str, float] | None = None, final_window: float = FINAL_WINDOW
) -> dict[str, dict[str, float]]:
    """Every metric of a run: ``{"x": {...}, ..., "psi": {...}, "tau_u": {...}, ..., "position": {...}}``."""
    bands = {**DEFAULT_BANDS, **(bands or {})}
    err = tracking_errors(results)
    t = err.time
    out: dict[str, dict[str, float]] = {}
    for c in COORDINATES:
        out[c] = axis_metrics(t, err.eta[c], bands[c], final_window)
    for a in AXES:
        out[f"tau_{a}"] = thrust_metrics(t, err.tau[a], tau_max)
    distance = np.sqrt(err.eta["x"] ** 2 + err.eta["y"] ** 2 + err.eta["z"] ** 2)
    out["position"] = axis_metrics(t, distance, bands["x"], final_window)
    if err.reaction_torque is not None:
        out["reaction_torque"] = {"max_abs": float(np.max(np.abs(err.reaction_torque)))}
    return out


def flatten(metrics: Mapping[str, Mapping[str, float]]) -> dict[str, float]:
    return {f"{group}.{name}": value for group, values in metrics.items() for name, value in values.items()}


def improvement(ours: float, theirs: float) -> float:
    """How much faster (%) a convergence time ``ours`` is than ``theirs``: 100 (theirs - ours) / theirs."""
    if not (math.isfinite(ours) and math.isfinite(theirs)) or theirs == 0:
        return math.nan
    return 100.0 * (theirs - ours) / theirs


def markdown_table(rows: Sequence[Mapping[str, object]], columns: Sequence[tuple[str, str, str]]) -> str:
    """A Markdown table; ``columns`` = (key, header, format)."""
    lines = ["| " + " | ".join(h for _, h, _ in columns) + " |", "|" + "---|" * len(columns)]
    for row in rows:
        cells = []
        for key, _, fmt in columns:
            value = row.get(key, "")
            if isinstance(value, float):
                cells.append("n/c" if math.isnan(value) else format(value, fmt))
            else:
                cells.append(str(value))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


@dataclass(frozen=True)
class TrackingAnalysis:
    """The sweeps' analysis of a closed loop (:mod:`orchestrator.sweeps.analysis`): records what
    :func:`run_metrics` needs and gives its metrics flattened (``position.iae``, ``phi.rmse``, ...), with
    the thrust limit read from the run's own ``plant.tau_max``."""

    name: str = "auv-cosim tracking metrics"
    record: tuple[str, ...] = (
        *(f"plant.{n}" for n in (*COORDINATES, *AXES, "reaction_torque", "tau_max")),
        "reference.*_d", "reference.*_d_dot", "controller.tau_*",
    )  # fmt: skip

    def metric_names(self, columns: Sequence[str] = ()) -> list[str]:
        names = [*(f"plant.{c}" for c in (*COORDINATES, *AXES, "reaction_torque")), "time"]
        names += [f"reference.{c}_d{s}" for c in COORDINATES for s in ("", "_dot")]
        names += [f"controller.tau_{a}" for a in AXES]
        probe = np.zeros(3, dtype=[(n, float) for n in names])
        probe["time"] = [0.0, 1.0, 2.0]
        return list(flatten(run_metrics(probe)))

    def metrics(self, results) -> dict[str, float]:
        return flatten(run_metrics(results, tau_max=float(results["plant.tau_max"][0])))


TRACKING = TrackingAnalysis()
