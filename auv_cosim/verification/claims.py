"""The paper's claims (docs/MODEL.md section 9, :mod:`auv_cosim.verification.paper_claims`) evaluated against our runs.

Everything here is a pure function of numbers that a run produced: the metrics of the comparison matrix
as ``auv_cosim.compare`` saved them in ``metrics.csv``, a few thrust and roll figures computed from
each run's ``results.csv`` (:func:`run_extras`), and the ablation's metrics. The verdicts follow stated
criteria (:data:`CRITERIA`); where a number cannot be had (a controller that never converges) the entry
says so, and gives the bound the run does support.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from auv_core.names import AXES
from auv_cosim.metrics import improvement, wrap

from . import paper_claims

BASELINES = ("DLPID", "PID")
TRANSIENT_FRACTION = 0.2
"""Thrust and roll "after the transient": from t = T/5 (20 s of a 100 s run) to the end."""
JUMP_FRACTION = 0.2
"""A thrust "jump": a change between two samples of more than 20 % of the limit (40 N for 200 N)."""
CRITERIA = {
    "smooth_saturated_fraction": 0.01,  # at most 1 % of the samples after the transient at the limit ...
    "smooth_jumps_per_s": 0.1,  # ... and at most one jump per 10 s, on every channel
    "robust_final_rms_factor": 2.0,  # perturbed final-20 s RMS position error within 2x nominal
    "compensation_min_reduction": 1.0,  # compensation "improves" roll: roll RMS at least 1 % smaller
}
"""Our criteria for the qualitative claims (the paper states none)."""


def _float(text: str) -> float:
    return math.nan if text in ("", "nan") else float(text)


def _nan(value: float | None) -> float:
    """null (from claims.json) back to NaN."""
    return math.nan if value is None else value


def finite_or_none(value: float | None) -> float | None:
    """JSON has no NaN: a non-finite number is stored as null."""
    return None if value is None or not math.isfinite(value) else float(value)


def read_metrics_csv(path: str | Path) -> dict[tuple[str, int, str], dict[str, float]]:
    """``metrics.csv`` of :func:`auv_cosim.compare.compare` as (preset, scene, controller) -> ``quantity.metric``."""
    out: dict[tuple[str, int, str], dict[str, float]] = {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            key = (row["preset"], int(row["scene"]), row["controller"])
            metrics = out.setdefault(key, {})
            for name, value in row.items():
                if name not in ("preset", "scene", "controller", "status", "quantity") and value != "":
                    metrics[f"{row['quantity']}.{name}"] = _float(value)
    return out


def run_extras(results: np.ndarray, limit: float = paper_claims.THRUST_LIMIT) -> dict[str, float]:
    """Thrust and roll figures of a run that ``metrics.csv`` does not hold, from its recorded columns.

    Per thrust channel a: the largest applied thrust (``tau_applied_a.max_abs``), the fraction of the time
    after the transient at the limit (``tau_a.saturated_after_transient``), the number of jumps per second
    after it (``tau_a.jumps_per_s``); and the largest roll error after the transient (rad).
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
    e_phi = wrap(np.asarray(results["plant.phi"]) - np.asarray(results["reference.phi_d"]))
    after = t >= start - 1e-9
    out["phi.max_abs_after_transient"] = float(np.max(np.abs(e_phi[after]))) if np.any(after) else math.nan
    return out


# ---------------------------------------------------------------------------------------- claims
def convergence_claims(
    runs: Mapping[tuple[str, int, str], Mapping[str, float]], stop_time: float, presets: Sequence[str]
) -> list[dict[str, Any]]:
    """Per preset, scene, axis and baseline: the paper's improvement of DLISMC over it, and ours.

    ``runs`` maps (preset, scene, controller label) to ``quantity.metric`` values (``x.convergence_time``...).
    When only one of the two converges within the run, its convergence time beyond the run is unknown, so the
    entry gives the bound the run supports (``bound`` = ``lower`` or ``upper``) computed with the stop time.
    """
    out = []
    for preset in presets:
        for (scene, axis, baseline), paper in paper_claims.CONVERGENCE_IMPROVEMENT.items():
            ours = runs.get((preset, scene, "DLISMC"))
            theirs = runs.get((preset, scene, baseline))
            if ours is None or theirs is None:
                continue
            t_d, t_b = _nan(ours[f"{axis}.convergence_time"]), _nan(theirs[f"{axis}.convergence_time"])
            entry = {"preset": preset, "scene": scene, "axis": axis, "baseline": baseline, "paper": paper,
                     "t_dlismc": finite_or_none(t_d), "t_baseline": finite_or_none(t_b)}  # fmt: skip
            if math.isfinite(t_d) and math.isfinite(t_b):
                value, bound = improvement(t_d, t_b), "exact"
                verdict = "reproduced" if value > 0 else "not reproduced"
                why = "DLISMC converges first" if value > 0 else "DLISMC converges later"
            elif math.isfinite(t_d):
                value, bound = improvement(t_d, stop_time), "lower"
                verdict, why = "reproduced", f"{baseline} never stays within the band in {stop_time:g} s"
            elif math.isfinite(t_b):
                value, bound = improvement(stop_time, t_b), "upper"
                verdict, why = "not reproduced", f"DLISMC never stays within the band in {stop_time:g} s"
            else:
                value, bound = math.nan, "none"
                verdict, why = "undetermined", f"neither stays within the band in {stop_time:g} s"
            entry.update(ours=finite_or_none(value), bound=bound, verdict=verdict, why=why)
            out.append(entry)
    return out


def thrust_claims(
    runs: Mapping[tuple[str, int, str], Mapping[str, float]],
    extras: Mapping[tuple[str, int, str], Mapping[str, float]],
) -> list[dict[str, Any]]:
    """Per run: the largest commanded and applied thrust, saturation and jumps; within the limit, smooth."""
    out = []
    for key, metrics in runs.items():
        ex = extras[key]
        sat = max(_nan(ex[f"tau_{a}.saturated_after_transient"]) for a in AXES)
        jumps = max(_nan(ex[f"tau_{a}.jumps_per_s"]) for a in AXES)
        commanded = max(metrics[f"tau_{a}.max_abs"] for a in AXES)
        applied = max(ex[f"tau_applied_{a}.max_abs"] for a in AXES)
        within = applied <= paper_claims.THRUST_LIMIT
        smooth = bool(
            math.isfinite(sat)
            and math.isfinite(jumps)
            and sat <= CRITERIA["smooth_saturated_fraction"]
            and jumps <= CRITERIA["smooth_jumps_per_s"]
        )
        out.append({
            "preset": key[0], "scene": key[1], "controller": key[2],
            "max_commanded": commanded, "max_applied": applied,
            "saturated_fraction": max(metrics[f"tau_{a}.saturated_fraction"] for a in AXES),
            "saturated_after_transient": finite_or_none(sat),
            "saturated_after_transient_by_axis": {a: finite_or_none(ex[f"tau_{a}.saturated_after_transient"])
                                                  for a in AXES},
            "jumps_per_s": finite_or_none(jumps),
            "jumps_per_s_by_axis": {a: finite_or_none(ex[f"tau_{a}.jumps_per_s"]) for a in AXES},
            "within_limit": within, "smooth": smooth,
            "verdict": "reproduced" if within and smooth else "not reproduced",
        })  # fmt: skip
    return out


def _ablation_index(ablation: Iterable[Mapping[str, Any]]) -> dict[tuple, Mapping[str, Any]]:
    index = {}
    for run in ablation:
        levels = tuple(sorted((k, v) for k, v in run["factors"].items()))
        index[run["study"], run["scene"], run["controller"], run["preset"], levels] = run
    return index


def roll_claims(
    ablation: Sequence[Mapping[str, Any]], modes: Sequence[str] = ("propeller", "paper", "off")
) -> list[dict]:
    """Roll under reaction torque with compensation off and on, per controller, preset, scene and mode.

    "Stabilised": the roll error stays within the band of docs/MODEL.md section 9 (0.02 rad) from some time on
    (a finite ``phi.convergence_time``).
    """
    index = _ablation_index(ablation)
    out = []
    seen = sorted({(r["controller"], r["preset"], r["scene"]) for r in ablation if r["study"] == "reaction_torque"})
    for controller, preset, scene in seen:
        for mode in modes:
            pair = {}
            for compensate in (False, True):
                levels = tuple(sorted((("mode", mode), ("compensation", compensate))))
                run = index.get(("reaction_torque", scene, controller, preset, levels))
                if run is not None:
                    pair[compensate] = run["metrics"]
            if len(pair) != 2:
                continue
            entry = {"controller": controller, "preset": preset, "scene": scene, "mode": mode}
            for compensate, metrics in pair.items():
                tag = "on" if compensate else "off"
                entry[f"roll_rms_{tag}"] = metrics["phi.rmse"]
                entry[f"roll_final_rms_{tag}"] = metrics["phi.final_rms"]
                entry[f"roll_max_{tag}"] = metrics["phi.max_abs"]
                entry[f"roll_convergence_{tag}"] = finite_or_none(metrics["phi.convergence_time"])
                entry[f"stabilised_{tag}"] = entry[f"roll_convergence_{tag}"] is not None
                entry[f"reaction_torque_max_{tag}"] = metrics.get("reaction_torque.max_abs")
            off, on = entry["roll_rms_off"], entry["roll_rms_on"]
            entry["compensation_change"] = finite_or_none(100.0 * (on - off) / off) if off > 0 else None
            out.append(entry)
    return out


def roll_verdicts(roll: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """The paper's roll statements, per scene and reaction-torque mode, on its own presets (``paper``).

    * "DLPID cannot stabilise roll under reaction torque" (as the paper runs it, without compensation):
      reproduced if its roll is not stabilised with the reaction torque and is without it (mode ``off``);
      a roll that is not stabilised either way is not the reaction torque's doing.
    * "DLISMC stabilises roll" (with its compensation).
    * "compensation improves the DLISMC's roll": a roll RMS error smaller by at least
      ``CRITERIA["compensation_min_reduction"]`` %.
    """
    index = {(e["controller"], e["preset"], e["scene"], e["mode"]): e for e in roll}
    out = []
    for entry in roll:
        if entry["preset"] != "paper" or entry["mode"] == "off":
            continue
        none = index.get((entry["controller"], entry["preset"], entry["scene"], "off"))
        base = {"scene": entry["scene"], "mode": entry["mode"], "change": entry["compensation_change"],
                "roll_rms_without_torque": none["roll_rms_off"] if none else None,
                "stabilised_without_torque": none["stabilised_off"] if none else None}  # fmt: skip
        if entry["controller"] == "dlpid":
            if entry["stabilised_off"]:
                verdict, why = "not reproduced", "DLPID's roll error settles within the band"
            elif none is not None and not none["stabilised_off"]:
                verdict, why = "not reproduced", "not stabilised without reaction torque either: not its doing"
            else:
                verdict, why = "reproduced", "not stabilised with the reaction torque, stabilised without it"
            out.append({
                **base, "claim": "DLPID cannot stabilise roll", "compensation": False,
                "roll_rms": entry["roll_rms_off"], "roll_final_rms": entry["roll_final_rms_off"],
                "stabilised": entry["stabilised_off"], "verdict": verdict, "why": why,
            })  # fmt: skip
        if entry["controller"] == "dlismc":
            ok = entry["stabilised_on"]
            out.append({
                **base, "claim": "DLISMC stabilises roll", "compensation": True,
                "roll_rms": entry["roll_rms_on"], "roll_final_rms": entry["roll_final_rms_on"],
                "stabilised": ok, "verdict": "reproduced" if ok else "not reproduced",
                "why": "its roll error settles within the band" if ok else "its roll error does not settle",
            })  # fmt: skip
            change = entry["compensation_change"]
            better = change is not None and change <= -CRITERIA["compensation_min_reduction"]
            out.append({
                **base, "claim": "compensation improves DLISMC roll", "compensation": True,
                "roll_rms": entry["roll_rms_on"], "roll_final_rms": entry["roll_final_rms_on"],
                "stabilised": entry["stabilised_on"], "verdict": "reproduced" if better else "not reproduced",
                "why": "roll RMS smaller with compensation" if better else "roll RMS not smaller by the criterion",
            })  # fmt: skip
    return out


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


def robustness_claims(ablation: Sequence[Mapping[str, Any]]) -> list[dict[str, Any]]:
    """DLISMC with its model parameters off by +-20 %: position IAE, final RMS and roll RMS against nominal."""
    runs = [r for r in ablation if r["study"] == "model_uncertainty"]
    nominal = {(r["scene"], r["preset"]): r["metrics"] for r in runs if r["factors"]["group"] == "none"}
    out = []
    for r in runs:
        if r["factors"]["group"] == "none":
            continue
        base = nominal[r["scene"], r["preset"]]
        m = r["metrics"]
        limit = CRITERIA["robust_final_rms_factor"] * base["position.final_rms"]
        out.append({
            "scene": r["scene"], "preset": r["preset"], "group": r["factors"]["group"],
            "factor": r["factors"]["factor"], "parameters": r["parameters"],
            "position_iae": m["position.iae"], "position_iae_nominal": base["position.iae"],
            "position_final_rms": m["position.final_rms"], "position_final_rms_nominal": base["position.final_rms"],
            "roll_rms": m["phi.rmse"], "roll_rms_nominal": base["phi.rmse"],
            "iae_change": 100.0 * (m["position.iae"] - base["position.iae"]) / base["position.iae"],
            "verdict": "reproduced" if m["position.final_rms"] <= limit else "not reproduced",
        })  # fmt: skip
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


def summary(sections: Mapping[str, Sequence[Mapping[str, Any]]]) -> dict[str, dict[str, int]]:
    """Verdict counts per section."""
    out = {}
    for name, entries in sections.items():
        counts: dict[str, int] = {}
        for e in entries:
            if "verdict" in e:
                counts[e["verdict"]] = counts.get(e["verdict"], 0) + 1
        out[name] = counts
    return out
