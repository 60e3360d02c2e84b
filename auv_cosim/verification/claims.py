"""The paper's claims (docs/MODEL.md section 9, :mod:`auv_cosim.verification.paper_claims`) evaluated against
our runs: the evaluating step of the reproduction report, pure functions of numbers the runs produced.

Inputs (as ``claims.json`` keeps them): the comparison matrix's runs (their metrics as ``auv_cosim.compare``
saved them in ``metrics.csv``, a few thrust and roll figures from each ``results.csv`` (:func:`run_extras`)
and every coordinate's convergence time under every definition of the grid), the reruns of the noise
floor (:mod:`~auv_cosim.verification.noise`), the ablation's metrics and the Monte Carlo study's rows.

Verdicts (:data:`VERDICTS`):

``reproduced``
    the claim holds under every definition of convergence of the grid (docs/MODEL.md 9.1), beyond the
    noise floor;
``depends on the definition``
    it holds under some definitions and not under others; the entry says where it flips;
``not reproduced``
    it holds under none;
``within noise``
    the difference is smaller than the spread of the reruns with a perturbed initial state (under every
    definition): the runs cannot tell;
``tie``
    the difference is at most the time resolution of what is compared (one recorded sample,
    :func:`compare_times`' ``resolution``) under every definition: the sampling cannot tell;
``not comparable``
    the baseline does not track its reference at all (final-20 s RMS position error above
    :data:`auv_cosim.metrics.TRACKING_LIMIT`): converging where it does not is no win.

Degenerate definitions (:data:`DEGENERATE`: first entry with dwell 0 s, the first time the error touches
the band) are evaluated and reported beside the others (``degenerate``), never counted into a verdict.

Noise: the spread of a quantity is max - min over the nominal run and its reruns; two quantities differ
beyond noise when their difference exceeds the sum of the spreads of the runs it involves. Where a run
of the ablation has no reruns of its own, the spread of the matrix case with the same controller, preset
and scene stands in for it.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from auv_core.names import AXES
from auv_cosim.compare import RUN_COLUMNS
from auv_cosim.metrics import (
    ANGULAR_PER_METRE,
    CONVERGENCE_GRID,
    DEFAULT_CONVERGENCE,
    DEFAULT_DWELL,
    ENTRIES,
    GRID_BANDS,
    GRID_DWELLS,
    TRACKING_LIMIT,
    improvement,
    tracks,
    wrap,
)
from auv_cosim.scenarios import PAPER_CONTROLLERS as CONTROLLERS
from auv_cosim.scenarios import PRESETS, gains_run

from . import paper_claims

BASELINES = ("DLPID", "PID")
TRANSIENT_FRACTION = 0.2
"""Thrust and roll "after the transient": from t = T/5 (20 s of a 100 s run) to the end."""
JUMP_FRACTION = 0.2
"""A thrust "jump": a change between two samples of more than 20 % of the limit (40 N for 200 N)."""
CRITERIA = {
    "smooth_saturated_fraction": 0.01,  # at most 1 % of the samples after the transient at the limit ...
    "smooth_jumps_per_s": 0.1,  # ... and at most one jump per 10 s, on every channel ...
    "smooth_oscillation": 0.01,  # ... and a fast part (tau minus its 1-s running mean) of RMS <= 1 % of the limit
    "robust_final_rms_factor": 2.0,  # perturbed final-20 s RMS position error within 2x nominal
    "compensation_min_reduction": 1.0,  # compensation "improves" roll: roll RMS at least 1 % smaller
    "monte_carlo_share": 0.95,  # a Monte Carlo comparison holds when it holds in 95 % of the realisations
}
"""Our criteria for the qualitative claims (the paper states none)."""
OSCILLATION_WINDOW = 1.0
"""[s] The running mean a thrust's fast part is measured against: it passes the reference (0.08 rad/s) and the
disturbance (at most 0.6 rad/s) almost whole, and keeps most of an oscillation faster than 2 pi rad/s."""
VERDICTS = ("reproduced", "depends on the definition", "not reproduced", "within noise", "tie", "not comparable")
HOLDS, FAILS, NOISE, NEITHER, TIE = "holds", "fails", "within noise", "neither converges", "tie"
"""The outcome of a claim under one definition (or one perturbation, or one realisation)."""


def _float(text: str) -> float:
    return math.nan if text in ("", "nan") else float(text)


def _nan(value: float | None) -> float:
    """null (from claims.json) back to NaN."""
    return math.nan if value is None else value


def finite_or_none(value: float | None) -> float | None:
    """JSON has no NaN: a non-finite number is stored as null."""
    return None if value is None or not math.isfinite(value) else float(value)


NOT_METRICS = RUN_COLUMNS  # compare's own: a column it adds is never read as a metric


def read_metrics_csv(path: str | Path) -> dict[tuple[str, int, str], dict[str, float]]:
    """``metrics.csv`` of :func:`auv_cosim.compare.compare` as (preset, scene, controller) -> ``quantity.metric``."""
    out: dict[tuple[str, int, str], dict[str, float]] = {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            key = (row["preset"], int(row["scene"]), row["controller"])
            metrics = out.setdefault(key, {})
            for name, value in row.items():
                if name not in NOT_METRICS and value != "":
                    metrics[f"{row['quantity']}.{name}"] = _float(value)
    return out


def run_extras(results: np.ndarray, limit: float = paper_claims.THRUST_LIMIT) -> dict[str, float]:
    """Thrust and roll figures of a run that ``metrics.csv`` does not hold, from its recorded columns.

    Per thrust channel a: the largest applied thrust (``tau_applied_a.max_abs``), the fraction of the time
    after the transient at the limit (``tau_a.saturated_after_transient``), the number of jumps per second
    after it (``tau_a.jumps_per_s``), the RMS of its fast part after it (``tau_a.oscillation``: tau minus its
    centred running mean over :data:`OSCILLATION_WINDOW`, which sees a sustained oscillation whose steps are
    all below the jump threshold); and the largest roll error after the transient (rad).
    """
    t = results["time"]
    start = t[0] + TRANSIENT_FRACTION * (t[-1] - t[0])
    steps = t[:-1] >= start - 1e-9  # held intervals [t_n, t_n+1) after the transient
    h = np.diff(t)
    duration = float(np.sum(h[steps]))
    out: dict[str, float] = {}
    for a in AXES:
        tau = np.asarray(results[f"controller.tau_{a}"])
        held = tau[:-1][steps]
        out[f"tau_applied_{a}.max_abs"] = float(np.max(np.abs(results[f"plant.tau_applied_{a}"])))
        out[f"tau_{a}.saturated_after_transient"] = (
            float(np.sum(h[steps][np.abs(held) >= limit * (1 - 1e-9)]) / duration) if duration > 0 else math.nan
        )
        jumps = np.abs(np.diff(tau))[steps] > JUMP_FRACTION * limit
        out[f"tau_{a}.jumps_per_s"] = float(np.sum(jumps) / duration) if duration > 0 else math.nan
        out[f"tau_{a}.oscillation"] = oscillation(t, tau, start)
    e_phi = wrap(np.asarray(results["plant.phi"]) - np.asarray(results["reference.phi_d"]))
    after = t >= start - 1e-9
    out["phi.max_abs_after_transient"] = float(np.max(np.abs(e_phi[after]))) if np.any(after) else math.nan
    return out


def oscillation(t: np.ndarray, tau: np.ndarray, start: float, window: float = OSCILLATION_WINDOW) -> float:
    """RMS over t >= ``start`` of ``tau`` minus its centred running mean over ``window`` seconds (a uniform
    grid; NaN when the run is shorter than the window)."""
    if len(t) < 2:
        return math.nan
    n = int(round(window / (t[1] - t[0])))
    if n < 1 or n > len(tau):
        return math.nan
    c = np.concatenate(([0.0], np.cumsum(np.asarray(tau, dtype=float))))
    mean = (c[n:] - c[:-n]) / n  # the mean of samples i .. i+n-1, centred at i + n/2
    fast = np.asarray(tau)[n // 2 : n // 2 + len(mean)] - mean
    at = t[n // 2 : n // 2 + len(mean)] >= start - 1e-9
    return float(np.sqrt(np.mean(fast[at] ** 2))) if np.any(at) else math.nan


# ------------------------------------------------------------------------------------------ noise floor
def spread(values: Sequence[float | None]) -> float:
    """max - min of ``values`` (None and NaN: not converged): 0 when none is finite, infinite when some are
    and some are not (the reruns disagree on whether the run converges)."""
    finite = [v for v in values if v is not None and math.isfinite(v)]
    if not finite:
        return 0.0
    return math.inf if len(finite) < len(values) else max(finite) - min(finite)


class Reruns:
    """The matrix runs and their reruns with a perturbed initial state, by (controller kind, gains, scene)."""

    def __init__(self, runs: Sequence[Mapping[str, Any]], noise: Sequence[Mapping[str, Any]]) -> None:
        self.nominal = {(r["kind"], r["gains"], r["scene"]): r for r in runs}
        self.reruns: dict[tuple, list[Mapping[str, Any]]] = {}
        for n in noise:
            self.reruns.setdefault((n["controller"], n["preset"], n["scene"]), []).append(n)

    def metric(self, key: tuple, name: str) -> list[float | None]:
        """The metric ``name`` of the nominal run, then of each rerun."""
        runs = [self.nominal[key], *self.reruns.get(key, [])] if key in self.nominal else self.reruns.get(key, [])
        return [r["metrics"].get(name) for r in runs]

    def convergence(self, key: tuple, definition: str, coordinate: str) -> list[float | None]:
        runs = [self.nominal[key], *self.reruns.get(key, [])] if key in self.nominal else self.reruns.get(key, [])
        return [r["convergence"][definition][coordinate] for r in runs]

    def spread(self, key: tuple, name: str) -> float:
        return spread(self.metric(key, name))

    def fragile(self, key: tuple, definition: str, coordinate: str) -> bool:
        """Whether the reruns disagree on whether ``coordinate`` converges under ``definition``."""
        return math.isinf(spread(self.convergence(key, definition, coordinate)))


def compare_times(ours: Sequence[float | None], theirs: Sequence[float | None], resolution: float = 0.0) -> str:
    """Does ``ours`` converge first? Each argument: the nominal convergence time, then the reruns' (None:
    not converged). ``within noise`` when the reruns disagree on convergence or the difference is at most
    the sum of the two spreads (and more than ``resolution``); ``tie`` when it is at most ``resolution``
    (the time between two recorded samples: the sampling cannot order two crossings closer than that)."""
    a, b = [_nan(x) for x in ours], [_nan(x) for x in theirs]
    fa, fb = {math.isfinite(x) for x in a}, {math.isfinite(x) for x in b}
    if len(fa) > 1 or len(fb) > 1:
        return NOISE
    if fa == {False} and fb == {False}:
        return NEITHER
    if fa == {True} and fb == {True}:
        if abs(b[0] - a[0]) <= resolution * (1 + 1e-9):
            return TIE
        if abs(b[0] - a[0]) <= spread(a) + spread(b):
            return NOISE
        return HOLDS if a[0] < b[0] else FAILS
    return HOLDS if fa == {True} else FAILS


DEGENERATE = frozenset(d.key for d in CONVERGENCE_GRID if d.entry == "first" and d.dwell == 0)
"""Definitions under which "converged" means "touched the band once": reported, never counted."""


def split_degenerate(outcomes: Mapping[str, str]) -> tuple[dict[str, str], dict[str, str]]:
    """(the outcomes a verdict counts, those under the degenerate definitions)."""
    return ({k: v for k, v in outcomes.items() if k not in DEGENERATE},
            {k: v for k, v in outcomes.items() if k in DEGENERATE})  # fmt: skip


def aggregate(outcomes: Mapping[str, str]) -> str:
    """The verdict of a claim from its outcome under each definition (perturbation, realisation); outcomes
    that cannot tell (within noise, tie) neither make nor break it: ``tie`` when every one is a tie or within
    noise and one at least a tie."""
    values = set(outcomes.values())
    if values == {HOLDS}:
        return "reproduced"
    if values == {NOISE}:
        return "within noise"
    if values <= {NOISE, TIE}:
        return "tie"
    if HOLDS not in values:  # it fails wherever the runs can tell
        return "not reproduced"
    return "depends on the definition"


def counts(outcomes: Mapping[str, str]) -> dict[str, int]:
    out: dict[str, int] = {}
    for o in outcomes.values():
        out[o] = out.get(o, 0) + 1
    return dict(sorted(out.items()))


FACTORS = (("entry",), ("dwell",), ("band",), ("entry", "dwell"), ("entry", "band"), ("dwell", "band"),
           ("entry", "dwell", "band"))  # fmt: skip


def _describe(fields: Sequence[str], values: Sequence[Any], angular: bool = False) -> str:
    """``first entry, dwell 0 s, band 0.05 or 0.1 m``: the last field may hold several values; ``angular``:
    the band in rad (the angular band of each position band)."""

    def one(field: str, v: Any) -> str:
        if field == "band" and angular:
            return "band " + " or ".join(f"{b * ANGULAR_PER_METRE:g}" for b in v) + " rad"
        if field == "band":
            return "band " + " or ".join(f"{b:g}" for b in v) + " m"
        if field == "dwell":
            return "dwell " + " or ".join(f"{d:g}" for d in v) + " s"
        return " or ".join(v) + " entry"

    return ", ".join(
        one(f, v if k == len(fields) - 1 else (v,)) for k, (f, v) in enumerate(zip(fields, values, strict=True))
    )


def where_it_flips(outcomes: Mapping[str, str], angular: bool = False) -> str:
    """The definitions under which a claim does not hold, in as few words as the grid allows: the largest
    groups of definitions sharing an entry, a dwell or a band (or a pair of them) that all fail, first.
    ``angular``: name the angular bands (a claim about an angle)."""
    grid = [d for d in CONVERGENCE_GRID if d.key in outcomes]
    bad = {d for d in grid if outcomes[d.key] != HOLDS}
    groups = []
    for fields in FACTORS:
        for values in sorted({tuple(getattr(d, f) for f in fields) for d in grid}, key=str):
            members = {d for d in grid if tuple(getattr(d, f) for f in fields) == values}
            if members <= bad:
                groups.append((fields, values, members))
    chosen, covered = [], set()
    for fields, values, members in sorted(groups, key=lambda g: -len(g[2])):  # stable: FACTORS order on ties
        if members - covered:
            chosen.append((fields, values, " or ".join(sorted({outcomes[d.key] for d in members}))))
            covered |= members
        if covered == bad:
            break
    merged: dict[tuple, list] = {}  # the same fields and outcome, differing in the last field only
    for fields, values, what in chosen:
        merged.setdefault((fields, values[:-1], what), []).append(values[-1])
    return "; ".join(f"{what} with {_describe(fields, (*head, sorted(last)), angular)}"
                     for (fields, head, what), last in merged.items())  # fmt: skip


# ------------------------------------------------------------------------------------------ convergence
def _tracking(run: Mapping[str, Any]) -> tuple[bool, float | None]:
    final = run["metrics"].get("position.final_rms")
    return tracks(final), final


def convergence_claims(
    runs: Sequence[Mapping[str, Any]],
    noise: Sequence[Mapping[str, Any]],
    stop_time: float,
    presets: Sequence[str],
    resolution: float = 0.0,
) -> list[dict[str, Any]]:
    """Per preset, scene, axis and baseline: the paper's "DLISMC converges X % faster", over the grid
    (``resolution``: one recorded sample [s], the tie rule of :func:`compare_times`; the degenerate
    definitions beside the verdict).

    The magnitude ("ours") is the improvement under the default definition (docs/MODEL.md 9.1); when only
    one of the two converges, its time beyond the run is unknown and the entry gives the bound the run
    supports (``lower``/``upper``, with the latest time a convergence could still show, T - dwell).
    """
    reruns = Reruns(runs, noise)
    by_label = {(r["preset"], r["scene"], r["controller"]): r for r in runs}
    out = []
    for preset in presets:
        for (scene, axis, baseline), paper in paper_claims.CONVERGENCE_IMPROVEMENT.items():
            ours, theirs = by_label.get((preset, scene, "DLISMC")), by_label.get((preset, scene, baseline))
            if ours is None or theirs is None:
                continue
            ko, kt = (ours["kind"], ours["gains"], scene), (theirs["kind"], theirs["gains"], scene)
            every = {d.key: compare_times(reruns.convergence(ko, d.key, axis), reruns.convergence(kt, d.key, axis),
                                          resolution)
                     for d in CONVERGENCE_GRID}  # fmt: skip
            outcomes, degenerate = split_degenerate(every)
            tracks_b, final_b = _tracking(theirs)
            verdict = aggregate(outcomes) if tracks_b else "not comparable"
            default = DEFAULT_CONVERGENCE.key
            t_d, t_b = _nan(ours["convergence"][default][axis]), _nan(theirs["convergence"][default][axis])
            latest = stop_time - DEFAULT_DWELL
            if math.isfinite(t_d) and math.isfinite(t_b):
                value, bound = improvement(t_d, t_b), "exact"
            elif math.isfinite(t_d):
                value, bound = improvement(t_d, latest), "lower"
            elif math.isfinite(t_b):
                value, bound = improvement(latest, t_b), "upper"
            else:
                value, bound = math.nan, "none"
            if verdict == "not comparable":
                why = f"{baseline} does not track: final-20 s RMS position error {final_b:.3g} m > {TRACKING_LIMIT:g} m"
            elif verdict == "reproduced":
                why = "DLISMC converges first under every definition"
            elif verdict == "not reproduced":
                why = "DLISMC converges first under no definition"
            elif verdict == "within noise":
                why = "the difference is within the reruns' spread under every definition"
            elif verdict == "tie":
                why = f"at most one recorded sample ({resolution:g} s) apart, or within noise, under every definition"
            else:
                why = where_it_flips(outcomes)
            out.append({
                "preset": preset, "scene": scene, "axis": axis, "baseline": baseline, "paper": paper,
                "t_dlismc": finite_or_none(t_d), "t_baseline": finite_or_none(t_b),
                "ours": finite_or_none(value), "bound": bound, "default_outcome": every[default],
                "degenerate": degenerate, "degenerate_verdict": aggregate(degenerate),
                "baseline_tracks": tracks_b, "baseline_final_rms": final_b,
                "outcomes": outcomes, "counts": counts(outcomes), "verdict": verdict, "why": why,
            })  # fmt: skip
    return out


def thrust_claims(runs: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per run: the largest commanded and applied thrust, saturation and jumps; within the limit, smooth."""
    out = []
    for run in runs:
        metrics, ex = run["metrics"], run["extras"]
        sat = max(_nan(ex[f"tau_{a}.saturated_after_transient"]) for a in AXES)
        jumps = max(_nan(ex[f"tau_{a}.jumps_per_s"]) for a in AXES)
        fast = max(_nan(ex.get(f"tau_{a}.oscillation")) for a in AXES)
        applied = max(ex[f"tau_applied_{a}.max_abs"] for a in AXES)
        within = applied <= paper_claims.THRUST_LIMIT
        smooth = bool(
            math.isfinite(sat)
            and math.isfinite(jumps)
            and sat <= CRITERIA["smooth_saturated_fraction"]
            and jumps <= CRITERIA["smooth_jumps_per_s"]
            and math.isfinite(fast)
            and fast <= CRITERIA["smooth_oscillation"] * paper_claims.THRUST_LIMIT
        )
        out.append({
            "preset": run["preset"], "scene": run["scene"], "controller": run["controller"], "gains": run["gains"],
            "max_commanded": max(metrics[f"tau_{a}.max_abs"] for a in AXES), "max_applied": applied,
            "saturated_fraction": max(metrics[f"tau_{a}.saturated_fraction"] for a in AXES),
            "saturated_after_transient": finite_or_none(sat),
            "saturated_after_transient_by_axis": {a: finite_or_none(ex[f"tau_{a}.saturated_after_transient"])
                                                  for a in AXES},
            "jumps_per_s": finite_or_none(jumps),
            "jumps_per_s_by_axis": {a: finite_or_none(ex[f"tau_{a}.jumps_per_s"]) for a in AXES},
            "oscillation": finite_or_none(fast),
            "oscillation_by_axis": {a: finite_or_none(ex.get(f"tau_{a}.oscillation")) for a in AXES},
            "within_limit": within, "smooth": smooth,
            "verdict": "reproduced" if within and smooth else "not reproduced",
        })  # fmt: skip
    return out


def own_gains(entry: Mapping[str, Any]) -> bool:
    """Whether a per-run entry is the run of its own preset (PID's ``tuned`` row is its ``paper`` run, which a
    count of runs must not count twice)."""
    return entry["gains"] == entry["preset"]


# ------------------------------------------------------------------------------------------------- roll
def _ablation_index(ablation: Iterable[Mapping[str, Any]]) -> dict[tuple, Mapping[str, Any]]:
    index = {}
    for run in ablation:
        levels = tuple(sorted((k, v) for k, v in run["factors"].items()))
        index[run["study"], run["scene"], run["controller"], run["preset"], levels] = run
    return index


def _torque_run(index, scene: int, controller: str, preset: str, mode: str, compensate: bool):
    levels = tuple(sorted((("mode", mode), ("compensation", compensate))))
    return index.get(("reaction_torque", scene, controller, preset, levels))


def roll_claims(
    ablation: Sequence[Mapping[str, Any]], modes: Sequence[str] = ("propeller", "paper", "off")
) -> list[dict]:
    """Roll under reaction torque with compensation off and on, per controller, preset, scene and mode
    (the table of the ablation; the verdicts are :func:`roll_verdicts`'). ``stabilised``: the roll error
    converges under the default definition (docs/MODEL.md 9.1)."""
    index = _ablation_index(ablation)
    out = []
    seen = sorted({(r["controller"], r["preset"], r["scene"]) for r in ablation if r["study"] == "reaction_torque"})
    for controller, preset, scene in seen:
        for mode in modes:
            pair = {c: _torque_run(index, scene, controller, preset, mode, c) for c in (False, True)}
            if None in pair.values():
                continue
            entry = {"controller": controller, "preset": preset, "scene": scene, "mode": mode}
            for compensate, run in pair.items():
                tag, metrics = ("on" if compensate else "off"), run["metrics"]
                entry[f"roll_rms_{tag}"] = metrics["phi.rmse"]
                entry[f"roll_final_rms_{tag}"] = metrics["phi.final_rms"]
                entry[f"roll_max_{tag}"] = metrics["phi.max_abs"]
                entry[f"roll_convergence_{tag}"] = finite_or_none(run["roll_convergence"][DEFAULT_CONVERGENCE.key])
                entry[f"stabilised_{tag}"] = entry[f"roll_convergence_{tag}"] is not None
                entry[f"reaction_torque_max_{tag}"] = metrics.get("reaction_torque.max_abs")
            off, on = entry["roll_rms_off"], entry["roll_rms_on"]
            entry["compensation_change"] = finite_or_none(100.0 * (on - off) / off) if off > 0 else None
            out.append(entry)
    return out


def _converges(value: float | None, fragile: bool) -> str:
    if fragile:
        return NOISE
    return HOLDS if value is not None and math.isfinite(value) else FAILS


def roll_verdicts(
    ablation: Sequence[Mapping[str, Any]],
    runs: Sequence[Mapping[str, Any]],
    noise: Sequence[Mapping[str, Any]],
    presets: Sequence[str] = ("paper", "tuned"),
) -> list[dict[str, Any]]:
    """The paper's roll statements per preset, scene and reaction-torque mode, over the grid of definitions.

    * "DLISMC stabilises roll under reaction torque" (with its compensation): the roll error converges.
    * "DLPID cannot stabilise roll under reaction torque" (as the paper runs it, without compensation): the
      roll error does not converge with the reaction torque, and does without it (mode ``off``); a roll that
      converges in neither is not the reaction torque's doing.
    * "compensation improves the DLISMC's roll": a roll RMS error smaller by at least
      ``CRITERIA["compensation_min_reduction"]`` %, and by more than the noise floor.

    An outcome is ``within noise`` under a definition when the matrix case's reruns disagree on whether the
    roll converges under it. A controller whose run does not track is ``not comparable``.
    """
    index = _ablation_index(ablation)
    reruns = Reruns(runs, noise)
    out = []
    for preset in presets:
        for scene in sorted({r["scene"] for r in ablation}):
            for mode in ("propeller", "paper"):
                claims = (("DLISMC stabilises roll", "dlismc", True), ("DLPID cannot stabilise roll", "dlpid", False))
                for claim, controller, compensate in claims:
                    run = _torque_run(index, scene, controller, preset, mode, compensate)
                    calm = _torque_run(index, scene, controller, preset, "off", compensate)
                    if run is None or calm is None:
                        continue
                    key = (controller, preset, scene)
                    outcomes = {}
                    for d in CONVERGENCE_GRID:
                        with_torque = _converges(run["roll_convergence"][d.key], reruns.fragile(key, d.key, "phi"))
                        if controller == "dlismc":
                            outcomes[d.key] = with_torque
                            continue
                        without = _converges(calm["roll_convergence"][d.key], reruns.fragile(key, d.key, "phi"))
                        if NOISE in (with_torque, without):
                            outcomes[d.key] = NOISE
                        else:
                            outcomes[d.key] = HOLDS if with_torque == FAILS and without == HOLDS else FAILS
                    tracking, final = tracks(run["metrics"]["position.final_rms"]), run["metrics"]["position.final_rms"]
                    outcomes, degenerate = split_degenerate(outcomes)
                    verdict = aggregate(outcomes) if tracking else "not comparable"
                    out.append({
                        "claim": claim, "controller": controller, "preset": preset, "scene": scene, "mode": mode,
                        "compensation": compensate, "roll_rms": run["metrics"]["phi.rmse"],
                        "roll_final_rms": run["metrics"]["phi.final_rms"],
                        "roll_rms_without_torque": calm["metrics"]["phi.rmse"],
                        "stabilised": run["roll_convergence"][DEFAULT_CONVERGENCE.key] is not None,
                        "stabilised_without_torque": calm["roll_convergence"][DEFAULT_CONVERGENCE.key] is not None,
                        "tracks": tracking, "position_final_rms": final,
                        "outcomes": outcomes, "counts": counts(outcomes), "verdict": verdict,
                        "degenerate": degenerate, "degenerate_verdict": aggregate(degenerate),
                        "why": _roll_why(verdict, outcomes, final, controller),
                    })  # fmt: skip
                out.append(_compensation_verdict(index, reruns, scene, preset, mode))
    return [e for e in out if e is not None]


def _roll_why(verdict: str, outcomes: Mapping[str, str], final: float, controller: str) -> str:
    if verdict == "not comparable":
        return f"{controller.upper()} does not track: final-20 s RMS position error {final:.3g} m"
    if verdict == "depends on the definition":
        return where_it_flips(outcomes, angular=True)
    return {"reproduced": "under every definition", "not reproduced": "under no definition",
            "within noise": "the reruns disagree under every definition",
            "tie": "the reruns disagree under every definition"}[verdict]  # fmt: skip


def _compensation_verdict(index, reruns: Reruns, scene: int, preset: str, mode: str) -> dict[str, Any] | None:
    off = _torque_run(index, scene, "dlismc", preset, mode, False)
    on = _torque_run(index, scene, "dlismc", preset, mode, True)
    if off is None or on is None:
        return None
    a, b = off["metrics"]["phi.rmse"], on["metrics"]["phi.rmse"]
    margin = 2 * reruns.spread(("dlismc", preset, scene), "phi.rmse")
    change = 100.0 * (b - a) / a
    if abs(b - a) <= margin:
        verdict, why = "within noise", f"|change| below the noise floor of {100 * margin / a:.2g} %"
    elif change <= -CRITERIA["compensation_min_reduction"]:
        verdict, why = "reproduced", "roll RMS smaller with compensation, beyond the noise floor"
    else:
        verdict, why = "not reproduced", "roll RMS not smaller by the criterion"
    return {"claim": "compensation improves DLISMC roll", "controller": "dlismc", "preset": preset, "scene": scene,
            "mode": mode, "compensation": True, "roll_rms": b, "roll_rms_off": a, "change": change,
            "noise_margin": 100 * margin / a, "roll_final_rms": on["metrics"]["phi.final_rms"], "verdict": verdict,
            "why": why}  # fmt: skip


# ------------------------------------------------------------------------------------------ model error
def robustness_claims(ablation: Sequence[Mapping[str, Any]], runs, noise) -> list[dict[str, Any]]:
    """Every controller with a +-20 % model error: final-20 s RMS position error and roll RMS against its
    nominal run; ``reproduced``: within ``robust_final_rms_factor`` x nominal (plus the noise floor)."""
    model = [r for r in ablation if r["study"] == "model_uncertainty"]
    reruns = Reruns(runs, noise)
    nominal = {(r["scene"], r["controller"], r["preset"]): r["metrics"]
               for r in model if r["factors"]["side"] == "none"}  # fmt: skip
    out = []
    for r in model:
        f = r["factors"]
        if f["side"] == "none":
            continue
        base, m = nominal[r["scene"], r["controller"], r["preset"]], r["metrics"]
        margin = 2 * reruns.spread((r["controller"], r["preset"], r["scene"]), "position.final_rms")
        limit = CRITERIA["robust_final_rms_factor"] * base["position.final_rms"] + margin
        if not tracks(base["position.final_rms"]):
            verdict = "not comparable"
        else:
            verdict = "reproduced" if m["position.final_rms"] <= limit else "not reproduced"
        out.append({
            "scene": r["scene"], "controller": r["controller"], "preset": r["preset"], "side": f["side"],
            "group": f["group"], "factor": f["factor"], "parameters": r["parameters"],
            "position_iae": m["position.iae"], "position_iae_nominal": base["position.iae"],
            "position_final_rms": m["position.final_rms"], "position_final_rms_nominal": base["position.final_rms"],
            "ratio": m["position.final_rms"] / base["position.final_rms"], "noise_margin": margin,
            "roll_rms": m["phi.rmse"], "roll_rms_nominal": base["phi.rmse"], "verdict": verdict,
        })  # fmt: skip
    return out


PAIRINGS = {preset: {label: (kind, gains_run(kind, preset)) for kind, label in CONTROLLERS.items()}
            for preset in PRESETS}  # fmt: skip
"""Which runs the comparisons of a preset set pit against each other (PID has no hand-set ``tuned`` gains and
runs its ``paper`` ones there; every controller has its ``auto`` gains)."""


def robustness_comparisons(robustness: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """ "DLISMC is more robust to model error than the baseline": per preset set, scene and baseline, over the
    six plant perturbations, the DLISMC's final-RMS ratio (perturbed / nominal) smaller than the
    baseline's, beyond the noise floor (the two nominal-relative margins)."""
    index = {(e["controller"], e["preset"], e["scene"], e["group"], e["factor"]): e
             for e in robustness if e["side"] == "plant"}  # fmt: skip
    out = []
    for pairing, members in PAIRINGS.items():
        for scene in sorted({e["scene"] for e in robustness}):
            for baseline in BASELINES:
                outcomes, ratios, comparable = {}, {}, True
                for (kind, preset, s, group, factor), e in index.items():
                    if (kind, preset) != members["DLISMC"] or s != scene:
                        continue
                    b = index.get((*members[baseline], scene, group, factor))
                    if b is None:  # an ablation without that preset of the baseline
                        continue
                    comparable = comparable and b["verdict"] != "not comparable"
                    margin = (e["noise_margin"] / e["position_final_rms_nominal"]
                              + b["noise_margin"] / b["position_final_rms_nominal"])  # fmt: skip
                    key = f"{group} x{factor:g}"
                    ratios[key] = (e["ratio"], b["ratio"])
                    if abs(e["ratio"] - b["ratio"]) <= margin:
                        outcomes[key] = NOISE
                    else:
                        outcomes[key] = HOLDS if e["ratio"] < b["ratio"] else FAILS
                if not outcomes:
                    continue
                verdict = aggregate(outcomes) if comparable else "not comparable"
                flips = "; ".join(f"{o} at {k}" for k, o in outcomes.items() if o != HOLDS)
                out.append({"presets": pairing, "scene": scene, "baseline": baseline, "ratios": ratios,
                            "outcomes": outcomes, "counts": counts(outcomes), "verdict": verdict,
                            "why": f"{baseline} does not track at nominal" if not comparable else flips})  # fmt: skip
    return out


def eps_evidence(ablation: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The paper preset with every eps scaled: position IAE, final RMS, roll RMS, saturated fraction."""
    out = []
    for r in ablation:
        if r["study"] != "eps":
            continue
        m = r["metrics"]
        out.append({"scene": r["scene"], "factor": r["factors"]["factor"], "position_iae": m["position.iae"],
                    "position_final_rms": m["position.final_rms"], "roll_rms": m["phi.rmse"],
                    "saturated_fraction": m["saturated_fraction"]})  # fmt: skip
    return sorted(out, key=lambda e: (e["scene"], e["factor"]))


# ---------------------------------------------------------------------------------------- noise summary
NOISE_METRICS = ("position.iae", "position.final_rms", "phi.rmse", "phi.final_rms")


def noise_floor(runs: Sequence[Mapping[str, Any]], noise: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """Per matrix case with reruns: the spread of the main metrics (absolute and relative to the nominal) and
    of the convergence times of x, y, z and roll over the grid."""
    reruns = Reruns(runs, noise)
    out = []
    for key in sorted(reruns.reruns):
        if key not in reruns.nominal:
            continue
        entry = {"controller": key[0], "preset": key[1], "scene": key[2], "reruns": len(reruns.reruns[key])}
        for name in NOISE_METRICS:
            values = reruns.metric(key, name)
            nominal = values[0]
            s = spread(values)
            entry[name] = {"nominal": nominal, "spread": s, "relative": 100 * s / nominal if nominal else None}
        times = [spread(reruns.convergence(key, d.key, c)) for d in CONVERGENCE_GRID for c in ("x", "y", "z", "phi")]
        entry["convergence_fragile"] = sum(math.isinf(s) for s in times)
        entry["convergence_definitions"] = len(times)
        finite = [s for s in times if math.isfinite(s)]
        entry["convergence_max_spread"] = max(finite) if finite else None
        out.append(entry)
    return out


# ------------------------------------------------------------------------------------------ Monte Carlo
MONTE_CARLO_METRICS = ("position.iae", "position.final_rms", "phi.rmse", "phi.final_rms")


def _quartiles(values: Sequence[float]) -> dict[str, float | None]:
    if not values:
        return {"median": None, "q1": None, "q3": None, "iqr": None}
    q1, med, q3 = (float(x) for x in np.percentile(values, [25, 50, 75]))
    return {"median": med, "q1": q1, "q3": q3, "iqr": q3 - q1}


def monte_carlo_claims(
    study: Mapping[str, Any] | None, runs: Sequence[Mapping[str, Any]], noise: Sequence[Mapping[str, Any]]
) -> dict[str, Any]:
    """The Monte Carlo study (``studies/robustness.toml``): per case, the median and quartiles of each metric
    over the realisations; per baseline and metric, in how many realisations the DLISMC is better, worse or
    within the noise floor (the sum of the two cases' spreads in the matrix's Scene 1 reruns), and the
    verdict: ``reproduced`` when better in ``CRITERIA["monte_carlo_share"]`` of them, ``not reproduced``
    when worse in as many, ``within noise`` when tied in as many, ``depends on the definition`` (here: on
    the realisation) otherwise; ``not comparable`` when the baseline's median final RMS exceeds the
    tracking limit."""
    if study is None:
        return {"present": False, "cases": [], "comparisons": []}
    reruns = Reruns(runs, noise)
    cases = {c["name"]: (Path(c["system"]).stem, c["preset"]) for c in study["study"]["cases"]}
    rows = [r for r in study["rows"] if r["status"] == "completed"]
    by_case: dict[str, dict[int, Mapping[str, Any]]] = {}
    for r in rows:
        by_case.setdefault(r["case"], {})[r["draw"]] = r
    stats = []
    for case in cases:
        entry = {
            "case": case,
            "controller": cases[case][0],
            "preset": cases[case][1],
            "samples": sum(1 for r in study["rows"] if r["case"] == case),
            "completed": len(by_case.get(case, {})),
        }
        for m in MONTE_CARLO_METRICS:
            entry[m] = _quartiles([r[m] for r in by_case.get(case, {}).values() if r[m] is not None])
        stats.append(entry)  # fmt: skip
    median_final = {e["case"]: e["position.final_rms"]["median"] for e in stats}
    share = CRITERIA["monte_carlo_share"]
    comparisons = []
    for baseline in (c for c in cases if c != "DLISMC"):
        common = sorted(set(by_case.get("DLISMC", {})) & set(by_case.get(baseline, {})))
        for m in MONTE_CARLO_METRICS:
            margin = reruns.spread((*cases["DLISMC"], 1), m) + reruns.spread((*cases[baseline], 1), m)
            better = worse = tied = 0
            draws = [d for d in common if by_case["DLISMC"][d][m] is not None and by_case[baseline][d][m] is not None]
            for d in draws:
                a, b = by_case["DLISMC"][d][m], by_case[baseline][d][m]
                if abs(a - b) <= margin:
                    tied += 1
                elif a < b:
                    better += 1
                else:
                    worse += 1
            n = len(draws)
            if not tracks(median_final.get(baseline)):
                verdict = "not comparable"
            elif n and better >= share * n:
                verdict = "reproduced"
            elif n and worse >= share * n:
                verdict = "not reproduced"
            elif n and tied >= share * n:
                verdict = "within noise"
            else:
                verdict = "depends on the definition"
            comparisons.append({"baseline": baseline, "metric": m, "draws": n, "better": better, "worse": worse,
                                "tied": tied, "noise_margin": margin, "verdict": verdict})  # fmt: skip
    return {"present": True, "samples": len(study["rows"]), "completed": len(rows), "cases": stats,
            "comparisons": comparisons}  # fmt: skip


# ------------------------------------------------------------------------------- the wide Monte Carlo
WIDE_METRICS = ("position.iae", "position.final_rms", "phi.rmse", "phi.final_rms")
"""Whole-run (IAE, roll RMS) and final-window (final-20 s RMS) metrics of the wide study."""
BOOTSTRAP = 2000
"""Bootstrap resamples of the realisations for every confidence interval of the wide study."""
CONFIDENCE = 0.95
TIE_RELATIVE = 1e-9
"""Two metrics of one realisation closer than this (relative) are a tie, neither a win nor a loss."""


def _case_of(name: str) -> tuple[str, int]:
    """``DLISMC scene 2`` -> (DLISMC, 2): the wide study names each case by controller and scene."""
    import re

    m = re.fullmatch(r"(\w+) scene (\d+)", name)
    if m is None:
        raise ValueError(f"wide Monte Carlo case {name!r}: not named '<controller> scene <n>'")
    return m.group(1), int(m.group(2))


def bootstrap_ci(values: np.ndarray, statistic, rng: np.random.Generator, n: int = BOOTSTRAP,
                 confidence: float = CONFIDENCE) -> tuple[float | None, float | None]:  # fmt: skip
    """The percentile bootstrap interval of ``statistic`` (a function of a 1-D array, axis-aware) over
    ``values`` resampled with replacement ``n`` times."""
    values = np.asarray(values, dtype=float)
    if len(values) == 0:
        return None, None
    picks = rng.integers(0, len(values), size=(n, len(values)))
    stats = statistic(values[picks], axis=1)
    lo, hi = np.percentile(stats, [50 * (1 - confidence), 50 * (1 + confidence)])
    return float(lo), float(hi)


def wide_monte_carlo_claims(study: Mapping[str, Any] | None) -> dict[str, Any]:
    """The wide study (``studies/robustness_wide.toml``): per case the median of each metric with its
    bootstrap CI; per scene, baseline and metric, over the paired realisations, the DLISMC's win rate (its
    metric smaller; ties, :data:`TIE_RELATIVE`, count half) and the median ratio DLISMC / baseline, each with
    its bootstrap CI (:data:`BOOTSTRAP` resamples, :data:`CONFIDENCE`). Verdict: ``reproduced`` when the
    win rate's CI lies above 1/2, ``not reproduced`` when below, ``within noise`` when it holds 1/2 (the
    realisations cannot tell); ``not comparable`` when the baseline's median final RMS is beyond the tracking
    limit."""
    if study is None:
        return {"present": False, "cases": [], "comparisons": []}
    rng = np.random.default_rng(study["study"].get("seed") or 0)
    cases = {c["name"]: _case_of(c["name"]) for c in study["study"]["cases"]}
    by: dict[tuple[str, int], dict[int, Mapping[str, Any]]] = {}
    for r in study["rows"]:
        if r["status"] == "completed":
            by.setdefault(cases[r["case"]], {})[r["draw"]] = r
    stats = []
    for name, (controller, scene) in cases.items():
        rows = by.get((controller, scene), {})
        entry = {"case": name, "controller": controller, "scene": scene, "completed": len(rows),
                 "samples": sum(1 for r in study["rows"] if r["case"] == name)}  # fmt: skip
        for m in WIDE_METRICS:
            v = np.array([r[m] for r in rows.values() if r[m] is not None], dtype=float)
            lo, hi = bootstrap_ci(v, np.median, rng)
            entry[m] = {"median": float(np.median(v)) if len(v) else None, "ci": [lo, hi]}
        stats.append(entry)
    median_final = {(e["controller"], e["scene"]): e["position.final_rms"]["median"] for e in stats}
    comparisons = []
    for scene in sorted({s for _, s in cases.values()}):
        ours = by.get(("DLISMC", scene), {})
        for baseline in BASELINES:
            theirs = by.get((baseline, scene))
            if theirs is None:
                continue
            common = sorted(set(ours) & set(theirs))
            for m in WIDE_METRICS:
                draws = [d for d in common if ours[d][m] is not None and theirs[d][m] is not None]
                a = np.array([ours[d][m] for d in draws], dtype=float)
                b = np.array([theirs[d][m] for d in draws], dtype=float)
                tie = np.abs(a - b) <= TIE_RELATIVE * np.maximum(np.abs(a), np.abs(b))
                score = np.where(tie, 0.5, (a < b).astype(float))
                ratio = np.divide(a, b, out=np.full_like(a, np.nan), where=b != 0)
                win_lo, win_hi = bootstrap_ci(score, np.mean, rng)
                ratio_lo, ratio_hi = bootstrap_ci(ratio[np.isfinite(ratio)], np.median, rng)
                if not tracks(median_final.get((baseline, scene))):
                    verdict = "not comparable"
                elif win_lo is not None and win_lo > 0.5:
                    verdict = "reproduced"
                elif win_hi is not None and win_hi < 0.5:
                    verdict = "not reproduced"
                else:
                    verdict = "within noise"
                comparisons.append({
                    "scene": scene, "baseline": baseline, "metric": m, "draws": len(draws),
                    "better": int(np.sum(~tie & (a < b))), "worse": int(np.sum(~tie & (a > b))),
                    "tied": int(np.sum(tie)), "win_rate": float(np.mean(score)) if len(score) else None,
                    "win_rate_ci": [win_lo, win_hi],
                    "median_ratio": float(np.median(ratio[np.isfinite(ratio)])) if np.isfinite(ratio).any() else None,
                    "median_ratio_ci": [ratio_lo, ratio_hi], "verdict": verdict,
                })  # fmt: skip
    return {"present": True, "samples": len(study["rows"]),
            "completed": sum(1 for r in study["rows"] if r["status"] == "completed"), "cases": stats,
            "comparisons": comparisons, "bootstrap": BOOTSTRAP, "confidence": CONFIDENCE}  # fmt: skip


# ------------------------------------------------------------------------------------ at its best (auto)
def run_cost(cost: Mapping[str, Any], metrics: Mapping[str, float | None]) -> tuple[float | None, dict[str, float]]:
    """The tuning's cost (docs/TUNING.md) of a run from its metrics: the sum over the cost's entries of weight x
    the sum of the metrics the entry names; None when one of them is missing or not finite."""
    terms = {}
    for entry, weight in cost["weights"].items():
        values = [metrics.get(m) for m in cost["metrics"][entry]]
        if any(v is None or not math.isfinite(v) for v in values):
            return None, {}
        terms[entry] = weight * math.fsum(values)
    return math.fsum(terms.values()), terms


def best_claims(tuning: Mapping[str, Any] | None, runs: Sequence[Mapping[str, Any]]) -> dict[str, Any]:
    """Each controller at its best: the tuning's cost of every matrix run (every controller, set of gains and
    scene, all with the tuning's weights), per controller and gains the cost in each scene and the ratio
    Scene 2 / Scene 1 (the tuning saw only Scene 1: a ratio that grows from the hand-set gains to the
    ``auto`` ones is overfitting), the ranking of the controllers by the cost of their ``auto`` gains per
    scene, and the tuning's own cost of each (C twins) against the matrix run (Python FMUs)."""
    if tuning is None:
        return {"present": False, "gains": [], "ranking": {}}
    seen: dict[tuple[str, str], dict[str, Any]] = {}
    for run in runs:
        key = (run["kind"], run["gains"])
        entry = seen.setdefault(key, {"controller": run["controller"], "kind": run["kind"], "gains": run["gains"],
                                      "cost": {}, "terms": {}})  # fmt: skip
        c, terms = run_cost(tuning["cost"], run["metrics"])
        entry["cost"][str(run["scene"])] = c
        entry["terms"][str(run["scene"])] = terms
    tuned = {r["case"]: r for r in tuning["cases_result"]}
    for entry in seen.values():
        s1, s2 = entry["cost"].get("1"), entry["cost"].get("2")
        entry["ratio"] = s2 / s1 if s1 and s2 is not None else None
        result = tuned.get(entry["controller"]) if entry["gains"] == "auto" else None
        entry["tuning_cost"] = result["cost"] if result else None
        entry["tuning_difference"] = abs(result["cost"] - s1) / s1 if result and s1 else None
    ranking = {}
    for scene in sorted({str(r["scene"]) for r in runs}):
        auto = [e for e in seen.values() if e["gains"] == "auto" and e["cost"].get(scene) is not None]
        ranking[scene] = [e["controller"] for e in sorted(auto, key=lambda e: e["cost"][scene])]
    order = {"paper": 0, "tuned": 1, "auto": 2}
    gains = sorted(seen.values(), key=lambda e: (list(dict.fromkeys(r["kind"] for r in runs)).index(e["kind"]),
                                                 order.get(e["gains"], 3)))  # fmt: skip
    return {"present": True, "gains": gains, "ranking": ranking}


# ----------------------------------------------------------------------------------------------- facts
def preset_facts() -> dict[str, Any]:
    """Numbers of the presets and the stand-in vehicle the report's explanations quote (docs/MODEL.md 6, 7)."""
    from auv_core.control.presets import controller_preset
    from auv_core.params import vehicle_preset

    d, p = controller_preset("dlismc", "paper"), controller_preset("dlpid", "paper")
    v = vehicle_preset("standin")
    return {
        "dlismc_paper_alpha_ratio": {c: d[f"alpha2_{c}"] / d[f"alpha1_{c}"] for c in ("x", "y", "z")},
        "dlismc_nu_d_max_linear": d["nu_d_max_linear"],
        "dlpid_paper": {k: p[k] for k in ("Kp_u", "Kp_y", "Kp_v")},
        "vehicle": {
            "m0": v.m0,
            "zG": v.zG,
            "g": v.g,
            "torque_ratio": v.torque_ratio,
            "D_p": v.D_p,
            "tau_max": v.tau_max,
            "restoring_moment": v.weight_zG,
            "reaction_torque_bound": v.torque_ratio * v.D_p * v.tau_max,
        },  # fmt: skip
    }


def grid_description() -> dict[str, Any]:
    """The definitions of convergence the claims are evaluated over (for the report)."""
    return {"bands": list(GRID_BANDS), "dwells": list(GRID_DWELLS), "entries": list(ENTRIES),
            "default": DEFAULT_CONVERGENCE.key, "definitions": [d.key for d in CONVERGENCE_GRID],
            "tracking_limit": TRACKING_LIMIT}  # fmt: skip


# --------------------------------------------------------------------------------------------- summary
def summary(sections: Mapping[str, Any]) -> dict[str, dict[str, int]]:
    """Verdict counts per section (lists of entries with a ``verdict``)."""
    out = {}
    for name, entries in sections.items():
        if not isinstance(entries, list):
            continue
        tally: dict[str, int] = {}
        for e in entries:
            if isinstance(e, Mapping) and "verdict" in e:
                tally[e["verdict"]] = tally.get(e["verdict"], 0) + 1
        out[name] = tally
    return out


def evaluate(
    runs: Sequence[Mapping[str, Any]],
    ablation: Sequence[Mapping[str, Any]],
    noise: Sequence[Mapping[str, Any]],
    study: Mapping[str, Any] | None,
    stop_time: float,
    presets: Sequence[str],
    study_auto: Mapping[str, Any] | None = None,
    tuning: Mapping[str, Any] | None = None,
    resolution: float = 0.0,
    steps: Mapping[str, Any] | None = None,
    study_wide: Mapping[str, Any] | None = None,
    sensitivity: Mapping[str, Any] | None = None,
) -> dict[str, Any]:
    """Every claim section from the data of a report run (what ``claims.json`` keeps besides them);
    ``study_auto``: the Monte Carlo study with the ``auto`` presets, ``tuning``: the tuning's summary,
    ``resolution``: the time between two recorded samples of the matrix (the tie rule); ``steps`` and
    ``sensitivity``: the sections of the step-size and the sensitivity study as :mod:`.steps` and
    :mod:`.sensitivity` evaluate them (their caller's: both build on this module's claims)."""
    robustness = robustness_claims(ablation, runs, noise)
    sections: dict[str, Any] = {
        "convergence": convergence_claims(runs, noise, stop_time, presets, resolution),
        "thrust": thrust_claims(runs),
        "roll": roll_claims(ablation),
        "roll_verdicts": roll_verdicts(ablation, runs, noise, presets),
        "robustness": robustness,
        "robustness_comparisons": robustness_comparisons(robustness),
        "eps": eps_evidence(ablation),
        "noise_floor": noise_floor(runs, noise),
        "monte_carlo": monte_carlo_claims(study, runs, noise),
        "monte_carlo_auto": monte_carlo_claims(study_auto, runs, noise),
        "monte_carlo_wide": wide_monte_carlo_claims(study_wide),
        "best": best_claims(tuning, runs),
        "steps": steps,
        "sensitivity": sensitivity,
    }
    sections["summary"] = summary({**sections, "thrust": [e for e in sections["thrust"] if own_gains(e)]})
    for name in ("monte_carlo", "monte_carlo_auto", "monte_carlo_wide"):
        sections["summary"][name] = summary({"c": sections[name]["comparisons"]})["c"]
    return sections
