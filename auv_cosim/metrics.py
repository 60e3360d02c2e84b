"""Tracking metrics of a closed-loop run (docs/MODEL.md section 9).

Errors follow the paper's Figures 8-11:

* position and attitude errors e = eta - eta_d in the inertial frame (attitude wrapped to (-pi, pi]);
* the velocity-loop error nu - nu_d in the body frame, nu_d the controller's own virtual velocity (its
  outputs ``u_d ... r_d``; the paper's "speed loop ... stable at zero"). Only the dual-loop controllers
  have one: for the PID it is ``None``;
* the velocity error against the reference, nu - nu_ref with nu_ref = J(eta)^-1 eta_d_dot, the body
  velocity that follows the reference exactly: the same yardstick for every controller.

The thrust is the controller's commanded output, which the plant holds over each step; with the same
limit in both it is also what the plant applies.

Convergence (docs/MODEL.md section 9.1): the time from which |e| stays within a band, and stays there
for at least a dwell time before the end of the run; otherwise the run has not converged (NaN), never
an end-of-run time. :data:`CONVERGENCE_GRID` is the set of definitions every convergence claim is
evaluated over.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from auv_core.kinematics import body_velocity
from auv_core.names import ANGLES, AXES, COORDINATES

DEFAULT_BANDS = {"x": 0.1, "y": 0.1, "z": 0.1, "phi": 0.02, "theta": 0.02, "psi": 0.02}
"""The band |e| must stay inside (m, rad), docs/MODEL.md section 9."""
ANGULAR_PER_METRE = 0.2
"""The angular band that goes with a position band (rad per m): 0.02 rad with 0.1 m, as docs/MODEL.md pairs them."""
DEFAULT_DWELL = 10.0
"""The time (s) the error must stay within the band before the end of the run to count as converged."""
ENTRIES = ("last", "first")
"""``last``: the entry into the band after which the error never leaves it again; ``first``: the first
entry after which it stays inside for at least the dwell."""
FINAL_WINDOW = 20.0
"""The last 20 s of a run: its steady tracking (final RMS and final max)."""
TRACKING_LIMIT = 0.5
"""A run tracks its reference when its final-20 s RMS position error is at most 0.5 m (the widest band of
the convergence grid); a controller that does not track has no convergence time worth comparing."""


@dataclass(frozen=True)
class Convergence:
    """One definition of convergence: a position band (m; the angular band follows), a dwell (s), an entry."""

    band: float = DEFAULT_BANDS["x"]
    dwell: float = DEFAULT_DWELL
    entry: str = "last"

    def band_of(self, coordinate: str) -> float:
        """The band of ``coordinate`` (m, or rad for the angles)."""
        return self.band * ANGULAR_PER_METRE if coordinate in ANGLES else self.band

    @property
    def key(self) -> str:
        return f"band={self.band:g},dwell={self.dwell:g},entry={self.entry}"

    @property
    def label(self) -> str:
        return f"{self.band:g} m / {self.band * ANGULAR_PER_METRE:g} rad, dwell {self.dwell:g} s, {self.entry} entry"


DEFAULT_CONVERGENCE = Convergence()
GRID_BANDS = (0.05, 0.1, 0.2, 0.5)
GRID_DWELLS = (0.0, 5.0, 10.0)
CONVERGENCE_GRID = tuple(Convergence(b, d, e) for e in ENTRIES for d in GRID_DWELLS for b in GRID_BANDS)
"""Every definition a convergence claim is evaluated over: bands 0.05, 0.1, 0.2, 0.5 m (0.01 ... 0.1 rad),
dwell 0, 5, 10 s, last and first entry (24 definitions)."""


@dataclass(frozen=True)
class Errors:
    time: np.ndarray
    eta: dict[str, np.ndarray]  # position/attitude error per coordinate (m, rad)
    nu: dict[str, np.ndarray]  # nu - J(eta)^-1 eta_d_dot per body axis (m/s, rad/s)
    tau: dict[str, np.ndarray]  # commanded thrust per axis (N, N m)
    reaction_torque: np.ndarray | None  # N m
    nu_d: dict[str, np.ndarray] | None = None  # nu - nu_d per body axis; None: the controller has no nu_d


def wrap(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped to (-pi, pi]."""
    return -np.remainder(-np.asarray(angle) + math.pi, 2 * math.pi) + math.pi


def _names(results) -> tuple[str, ...]:
    return results.dtype.names if hasattr(results, "dtype") else tuple(results)


def tracking_errors(results: Mapping[str, np.ndarray] | np.ndarray, plant: str = "plant", reference: str = "reference",
                    controller: str = "controller") -> Errors:  # fmt: skip
    """Errors of a run from its recorded columns (``plant.x``, ``reference.x_d``, ``controller.tau_u`` ...).

    ``nu_d`` (nu - nu_d) needs the controller's virtual velocities ``controller.u_d ... r_d`` in the results.
    """
    col = results.__getitem__
    names = _names(results)
    t = np.asarray(col("time"))
    eta = np.column_stack([col(f"{plant}.{c}") for c in COORDINATES])
    eta_d = np.column_stack([col(f"{reference}.{c}_d") for c in COORDINATES])
    eta_d_dot = np.column_stack([col(f"{reference}.{c}_d_dot") for c in COORDINATES])
    nu = np.column_stack([col(f"{plant}.{a}") for a in AXES])
    e = eta - eta_d
    for k, c in enumerate(COORDINATES):
        if c in ANGLES:
            e[:, k] = wrap(e[:, k])
    # On rows of Python floats: the same IEEE operations as on numpy's scalars, at a third of the cost.
    nu_ref = np.array([body_velocity(a, b) for a, b in zip(eta.tolist(), eta_d_dot.tolist(), strict=True)])
    e_nu = nu - nu_ref if len(t) else nu
    tau = {a: np.asarray(col(f"{controller}.tau_{a}")) for a in AXES}
    rt = np.asarray(col(f"{plant}.reaction_torque")) if f"{plant}.reaction_torque" in names else None
    virtual = None
    if all(f"{controller}.{a}_d" in names for a in AXES):
        virtual = {a: nu[:, k] - np.asarray(col(f"{controller}.{a}_d")) for k, a in enumerate(AXES)}
    return Errors(
        t, {c: e[:, k] for k, c in enumerate(COORDINATES)}, {a: e_nu[:, k] for k, a in enumerate(AXES)}, tau, rt,
        virtual,
    )  # fmt: skip


def _stays(inside: np.ndarray) -> Iterator[tuple[int, int]]:
    """The stretches of consecutive True samples, as (first index, index after the last)."""
    edges = np.diff(np.concatenate(([0], inside.astype(np.int8), [0])))
    return zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1), strict=True)


def convergence_time(
    t: np.ndarray, error: np.ndarray, band: float, dwell: float = DEFAULT_DWELL, entry: str = "last"
) -> float:
    """When |error| entered ``band`` for good (docs/MODEL.md 9.1); NaN: not converged.

    ``entry="last"``: the time after which |error| stays within the band to the end of the run, provided
    it stays for at least ``dwell`` seconds (a run that enters the band 0.05 s before its end has not
    converged). ``entry="first"``: the first time |error| enters the band and then stays inside for at
    least ``dwell`` seconds (it may leave again later). A stay of samples k..j-1 lasts until t[j] when the
    error leaves at sample j, until t[-1] when it never leaves.
    """
    if entry not in ENTRIES:
        raise ValueError(f"convergence entry {entry!r} is not one of {', '.join(ENTRIES)}")
    t = np.asarray(t)
    inside = np.abs(np.asarray(error)) <= band
    stays = list(_stays(inside))
    if entry == "last":
        stays = stays[-1:] if stays and stays[-1][1] == len(t) else []
    for start, stop in stays:
        until = t[stop] if stop < len(t) else t[-1]
        if until - t[start] >= dwell:
            return float(t[start])
    return math.nan


def convergence_grid(
    t: np.ndarray, errors: Mapping[str, np.ndarray], grid: Sequence[Convergence] = CONVERGENCE_GRID
) -> dict[str, dict[str, float]]:
    """Convergence time of each coordinate under each definition: ``{definition key: {coordinate: t}}``."""
    return {d.key: {c: convergence_time(t, e, d.band_of(c), d.dwell, d.entry) for c, e in errors.items()}
            for d in grid}  # fmt: skip


def integral(t: np.ndarray, y: np.ndarray) -> float:
    """Trapezoidal integral."""
    return float(np.trapezoid(y, t)) if len(t) > 1 else 0.0


def axis_metrics(
    t: np.ndarray, e: np.ndarray, band: float, final_window: float = FINAL_WINDOW, dwell: float = DEFAULT_DWELL
) -> dict[str, float]:
    """Convergence time (last entry, ``dwell``), IAE, RMS, max |e|, and RMS and max |e| of the final window."""
    final = t >= t[-1] - final_window
    return {
        "convergence_time": convergence_time(t, e, band, dwell),
        "iae": integral(t, np.abs(e)),
        "rmse": float(np.sqrt(np.mean(e**2))),
        "max_abs": float(np.max(np.abs(e))),
        "final_rms": float(np.sqrt(np.mean(e[final] ** 2))),
        "final_max": float(np.max(np.abs(e[final]))),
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


def thrust_limit(info: Mapping[str, Any] | None = None) -> float:
    """The thrust limit [N, N m] a run's plant used: ``plant.tau_max`` as its run record (run.json, a
    ``RunResult``'s ``info``) says it was set, else the plant's default, the stand-in vehicle's."""
    from auv_core.params import vehicle_preset

    given = ((info or {}).get("parameters") or {}).get("plant", {}).get("tau_max")
    return float(given) if given is not None else vehicle_preset().tau_max


def run_metrics(
    results, tau_max: float | None = None, bands: Mapping[str, float] | None = None,
    final_window: float = FINAL_WINDOW,
) -> dict[str, dict[str, float]]:  # fmt: skip
    """Every metric of a run: ``{"x": {...}, ..., "psi": {...}, "tau_u": {...}, ..., "position": {...}}``.
    ``tau_max``: the plant's thrust limit for the saturation metrics; default: ``plant.tau_max`` where the run
    recorded it, else the plant's default (:func:`thrust_limit`; pass ``thrust_limit(run.info)`` for a run
    that may have set it)."""
    if tau_max is None:
        names = getattr(getattr(results, "dtype", None), "names", None) or ()
        tau_max = float(results["plant.tau_max"][0]) if "plant.tau_max" in names else thrust_limit()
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


def tracks(position_final_rms: float | None) -> bool:
    """Whether a run tracks its reference (:data:`TRACKING_LIMIT`); a missing value does not."""
    return position_final_rms is not None and math.isfinite(position_final_rms) and position_final_rms <= TRACKING_LIMIT


def flatten(metrics: Mapping[str, Mapping[str, float]]) -> dict[str, float]:
    return {f"{group}.{name}": value for group, values in metrics.items() for name, value in values.items()}


def improvement(ours: float, theirs: float) -> float:
    """How much faster (%) a convergence time ``ours`` is than ``theirs``: 100 (theirs - ours) / theirs."""
    if not (math.isfinite(ours) and math.isfinite(theirs)) or theirs == 0:
        return math.nan
    return 100.0 * (theirs - ours) / theirs


def markdown_table(rows: Sequence[Mapping[str, object]], columns: Sequence[tuple[str, str, str]]) -> str:
    """A Markdown table; ``columns`` = (key, header, format). A NaN shows as ``n/c`` (not converged)."""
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
