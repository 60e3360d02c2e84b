"""The verdicts of the reproduction report (auv_cosim/verification/claims.py) on runs with known answers: a
claim is evaluated over the grid of convergence definitions, a baseline that does not track is not a loss,
and a difference within the reruns' spread is no verdict."""

from __future__ import annotations

import math

import numpy as np
import pytest

from auv_cosim.metrics import CONVERGENCE_GRID, Convergence, convergence_grid
from auv_cosim.verification import claims

T = np.arange(0, 10001) * 0.01  # 100 s at 10 ms


def error(*stays: tuple[float, float]) -> np.ndarray:
    """1 m off the reference, except inside the given (start, end) intervals."""
    e = np.ones_like(T)
    for start, end in stays:
        e[(T >= start) & (T < end)] = 0.0
    return e


def run(controller: str, e: np.ndarray, final_rms: float = 0.05, kind: str | None = None) -> dict:
    grid = convergence_grid(T, {a: e for a in ("x", "y", "z")})
    return {"preset": "paper", "scene": 1, "controller": controller, "kind": kind or controller.lower(),
            "gains": "paper", "metrics": {"position.final_rms": final_rms}, "convergence": grid}  # fmt: skip


def rerun(of: dict, e: np.ndarray) -> dict:
    return {"controller": of["kind"], "preset": of["gains"], "scene": of["scene"], "metrics": of["metrics"],
            "convergence": convergence_grid(T, {a: e for a in ("x", "y", "z")})}  # fmt: skip


def verdicts(runs, noise=()) -> dict[str, dict]:
    return {e["baseline"]: e for e in claims.convergence_claims(runs, list(noise), 100.0, ("paper",))
            if e["axis"] == "x"}  # fmt: skip


def test_a_claim_that_holds_under_every_definition_is_reproduced():
    runs = [run("DLISMC", error((10, 101))), run("PID", error((20, 101))), run("DLPID", error((30, 101)))]
    for e in verdicts(runs).values():
        assert e["verdict"] == "reproduced" and set(e["outcomes"].values()) == {"holds"}
        assert len(e["outcomes"]) + len(e["degenerate"]) == len(CONVERGENCE_GRID) == 24
        assert len(e["degenerate"]) == 4 and e["degenerate_verdict"] == "reproduced"  # first entry, dwell 0
    e = verdicts(runs)["PID"]
    assert e["t_dlismc"] == pytest.approx(10.0) and e["t_baseline"] == pytest.approx(20.0)
    assert e["ours"] == pytest.approx(50.0) and e["bound"] == "exact"


def test_a_baseline_that_enters_the_band_first_but_leaves_again_makes_the_verdict_depend_on_the_definition():
    # PID is inside from 2 to 8 s, then out until 20 s: it enters first, but stays only 6 s.
    runs = [run("DLISMC", error((10, 101))), run("PID", error((2, 8), (20, 101))), run("DLPID", error((30, 101)))]
    e = verdicts(runs)["PID"]
    assert e["verdict"] == "depends on the definition"
    every = {**e["outcomes"], **e["degenerate"]}
    first = {(d.dwell, d.entry): every[d.key] for d in CONVERGENCE_GRID}
    assert first[0.0, "first"] == first[5.0, "first"] == "fails"  # the 6-s stay counts ...
    assert first[10.0, "first"] == "holds"  # ... but is shorter than a 10-s dwell
    assert all(first[dwell, "last"] == "holds" for dwell in (0.0, 5.0, 10.0))
    assert e["why"] == "fails with first entry, dwell 5 s"  # the degenerate dwell 0 is reported, not counted
    assert e["counts"] == {"fails": 4, "holds": 16} and e["degenerate_verdict"] == "not reproduced"


def test_a_claim_that_fails_only_under_the_degenerate_definitions_is_reproduced():
    # PID touches the band for 0.5 s at 2 s: under "first entry, dwell 0" it converges first.
    runs = [run("DLISMC", error((10, 101))), run("PID", error((2, 2.5), (20, 101))), run("DLPID", error((30, 101)))]
    e = verdicts(runs)["PID"]
    assert e["verdict"] == "reproduced" and set(e["degenerate"].values()) == {"fails"}


def test_convergence_times_one_recorded_sample_apart_are_a_tie_not_a_verdict():
    runs = [run("DLISMC", error((7.53, 101))), run("PID", error((7.54, 101))), run("DLPID", error((30, 101)))]
    assert verdicts(runs)["PID"]["verdict"] == "reproduced"  # without a resolution, 10 ms is a difference
    by = {e["baseline"]: e for e in claims.convergence_claims(runs, [], 100.0, ("paper",), resolution=0.01)
          if e["axis"] == "x"}  # fmt: skip
    assert by["PID"]["verdict"] == "tie" and set(by["PID"]["outcomes"].values()) == {"tie"}
    assert by["DLPID"]["verdict"] == "reproduced"  # 22 s apart
    assert claims.compare_times([1.0], [1.02], 0.01) == "holds"  # two samples apart
    assert claims.aggregate({"a": "tie", "b": "within noise"}) == "tie"
    assert claims.aggregate({"a": "tie", "b": "holds"}) == "depends on the definition"


def test_the_smoothness_criterion_sees_a_sustained_oscillation_below_the_jump_threshold():
    t = np.arange(0, 10001) * 0.01
    slow = 100 * np.sin(0.08 * t) + 10 * np.sin(0.6 * t)  # the reference's and the disturbance's pace
    fast = slow + 20 * np.sin(11 * t)  # 11 rad/s, at most 2.2 N per 10-ms sample: never a "jump"
    assert claims.oscillation(t, slow, 20.0) < 0.2
    assert claims.oscillation(t, fast, 20.0) == pytest.approx(20 / math.sqrt(2), rel=0.15)
    assert np.max(np.abs(np.diff(fast))) < claims.JUMP_FRACTION * 200
    # the same oscillation at 0.5 ms gives the same figure: the criterion does not depend on the step
    t2 = np.arange(0, 200001) * 0.0005
    assert claims.oscillation(t2, 20 * np.sin(11 * t2), 20.0) == pytest.approx(
        claims.oscillation(t, fast - slow, 20.0), rel=0.02
    )


def test_converging_against_a_baseline_that_does_not_track_is_not_a_win():
    runs = [run("DLISMC", error((10, 101))), run("PID", error((20, 101))),
            run("DLPID", error(), final_rms=15.8)]  # fmt: skip
    e = verdicts(runs)["DLPID"]
    assert e["verdict"] == "not comparable" and not e["baseline_tracks"]
    assert "does not track" in e["why"] and "15.8 m" in e["why"]
    assert set(e["outcomes"].values()) == {"holds"}  # DLISMC converges and DLPID never does: still no verdict
    assert e["bound"] == "lower" and e["ours"] == pytest.approx(100 * (90 - 10) / 90)  # T - dwell = 90 s


def test_the_end_of_run_artefact_converges_only_without_a_dwell():
    runs = [run("DLISMC", error((10, 101))), run("PID", error((99.95, 101))), run("DLPID", error((30, 101)))]
    e = verdicts(runs)["PID"]
    assert e["t_baseline"] is None  # not 99.95 s under the default definition (10-s dwell)
    assert e["outcomes"][Convergence(0.1, 0.0, "last").key] == "holds"  # both converge, DLISMC first
    assert e["verdict"] == "reproduced"


def test_a_difference_within_the_reruns_spread_is_within_noise():
    dlismc, pid = run("DLISMC", error((10, 101))), run("PID", error((10.2, 101)))
    runs = [dlismc, pid, run("DLPID", error((30, 101)))]
    assert verdicts(runs)["PID"]["verdict"] == "reproduced"  # 0.2 s apart, no reruns: a difference
    noise = [rerun(pid, error((9.9, 101))), rerun(dlismc, error((10, 101)))]
    e = verdicts(runs, noise)["PID"]
    assert e["verdict"] == "within noise" and e["why"].startswith("the difference is within")
    # A rerun that does not converge at all where the nominal run does: every definition is unresolved.
    noise = [rerun(pid, error()), rerun(dlismc, error((10, 101)))]
    assert verdicts(runs, noise)["PID"]["verdict"] == "within noise"


def test_compare_times_and_the_spread():
    assert claims.compare_times([1.0], [2.0]) == "holds"
    assert claims.compare_times([2.0], [1.0]) == "fails"
    assert claims.compare_times([1.0, 1.4], [2.0, 2.5]) == "holds"  # 1 s apart, spreads 0.4 + 0.5
    assert claims.compare_times([1.0, 1.6], [2.0, 2.5]) == "within noise"
    assert claims.compare_times([1.0], [None]) == "holds" and claims.compare_times([None], [1.0]) == "fails"
    assert claims.compare_times([None], [None]) == "neither converges"
    assert claims.compare_times([1.0, None], [5.0, 5.0]) == "within noise"
    assert claims.spread([1.0, 3.0, 2.0]) == 2.0 and claims.spread([None, None]) == 0.0
    assert math.isinf(claims.spread([1.0, None]))
    assert claims.aggregate({"a": "holds", "b": "within noise"}) == "depends on the definition"
    assert claims.aggregate({"a": "fails", "b": "neither converges"}) == "not reproduced"


def test_the_monte_carlo_verdict_counts_paired_realisations_beyond_the_noise_floor():
    rows = []
    for draw in range(20):
        values = {"DLISMC": 0.1, "PID": 0.2 if draw < 19 else 0.05, "DLPID": 0.1 + 1e-12}
        for case, v in values.items():
            rows.append({"case": case, "draw": draw, "status": "completed", **dict.fromkeys(
                claims.MONTE_CARLO_METRICS, v)})  # fmt: skip
    study = {"study": {"cases": [{"name": c, "system": f"{c.lower()}.ssd", "preset": "tuned"}
                                 for c in ("DLISMC", "PID", "DLPID")]}, "rows": rows}  # fmt: skip
    out = claims.monte_carlo_claims(study, [], [])
    by = {(c["baseline"], c["metric"]): c for c in out["comparisons"]}
    pid, dlpid = by["PID", "position.iae"], by["DLPID", "position.iae"]
    assert (pid["better"], pid["worse"], pid["tied"]) == (19, 1, 0) and pid["verdict"] == "reproduced"  # 95 %
    assert dlpid["better"] == 20 and dlpid["verdict"] == "reproduced"  # no noise floor measured: 1e-12 counts
    metrics = dict.fromkeys(claims.MONTE_CARLO_METRICS, 0.1)
    nominal = [{"kind": "dlismc", "gains": "tuned", "scene": 1, "metrics": metrics}]
    reruns = [{"controller": "dlismc", "preset": "tuned", "scene": 1,
               "metrics": {m: v + 1e-9 for m, v in metrics.items()}}]  # fmt: skip
    dlpid = {c["baseline"]: c for c in claims.monte_carlo_claims(study, nominal, reruns)["comparisons"]}["DLPID"]
    assert dlpid["tied"] == 20 and dlpid["verdict"] == "within noise"  # 1e-12 is below the 1e-9 spread
    assert out["cases"][0]["position.iae"]["median"] == 0.1
    for row in rows:  # a baseline whose median final RMS is beyond the tracking limit: not comparable
        if row["case"] == "PID":
            row["position.final_rms"] = 2.0
    assert all(c["verdict"] == "not comparable" for c in claims.monte_carlo_claims(study, [], [])["comparisons"]
               if c["baseline"] == "PID")  # fmt: skip


def test_the_wide_monte_carlo_gives_win_rates_with_bootstrap_intervals_per_scene():
    rows = []
    for draw in range(40):
        for scene in (1, 2):
            # scene 1: the DLISMC better in 36 of 40 draws; scene 2: a coin toss
            ours = 0.1 if (scene == 1 and draw % 10) or (scene == 2 and draw % 2) else 0.3
            for case, v in (("DLISMC", ours), ("PID", 0.2), ("DLPID", 0.2)):
                rows.append({"case": f"{case} scene {scene}", "draw": draw, "status": "completed",
                             **dict.fromkeys(claims.WIDE_METRICS, v)})  # fmt: skip
    study = {"study": {"seed": 7, "cases": [{"name": f"{c} scene {s}"} for s in (1, 2) for c in ("DLISMC", "PID",
                                                                                                  "DLPID")]},
             "rows": rows}  # fmt: skip
    out = claims.wide_monte_carlo_claims(study)
    by = {(c["scene"], c["baseline"], c["metric"]): c for c in out["comparisons"]}
    one, two = by[1, "PID", "position.iae"], by[2, "PID", "position.iae"]
    assert one["win_rate"] == pytest.approx(36 / 40) and one["win_rate_ci"][0] > 0.5 and one["verdict"] == "reproduced"
    assert two["win_rate"] == pytest.approx(0.5) and two["win_rate_ci"][0] < 0.5 < two["win_rate_ci"][1]
    assert two["verdict"] == "within noise"
    assert one["median_ratio"] == pytest.approx(0.5) and one["median_ratio_ci"][0] <= 0.5 <= one["median_ratio_ci"][1]
    assert claims.wide_monte_carlo_claims(study) == out  # the bootstrap is seeded by the study's seed
    with pytest.raises(ValueError, match="not named"):
        claims.wide_monte_carlo_claims({"study": {"cases": [{"name": "DLISMC"}]}, "rows": []})
