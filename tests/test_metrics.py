"""Metrics on signals with known answers (docs/MODEL.md section 9 definitions)."""

import math
import re

import numpy as np
import pytest

from auv_cosim.metrics import (
    CONVERGENCE_GRID,
    DEFAULT_CONVERGENCE,
    Convergence,
    axis_metrics,
    convergence_grid,
    convergence_time,
    improvement,
    thrust_metrics,
    tracks,
    wrap,
)


def test_convergence_time_is_the_first_time_after_which_the_error_stays_in_the_band():
    t = np.linspace(0.0, 10.0, 1001)
    e = 2.0 * np.exp(-t)  # |e| <= 0.1 from t = ln 20 on
    assert convergence_time(t, e, 0.1, dwell=0.0) == pytest.approx(math.log(20.0), abs=0.01)
    e2 = e.copy()
    e2[700] = 0.5  # a late excursion resets it
    assert convergence_time(t, e2, 0.1, dwell=0.0) == pytest.approx(t[701])
    assert math.isnan(convergence_time(t, np.ones_like(t), 0.1))
    assert convergence_time(t, np.zeros_like(t), 0.1) == 0.0


def test_an_entry_into_the_band_too_late_to_stay_the_dwell_is_not_converged():
    t = np.arange(0, 10001) * 0.01  # 100 s
    e = np.where(t < 99.95, 5.0, 0.0)  # the 99.95 s "convergence" of an error that was 5 m off until then
    assert convergence_time(t, e, 0.1, dwell=0.0) == pytest.approx(99.95)
    assert math.isnan(convergence_time(t, e, 0.1, dwell=5.0))
    assert math.isnan(convergence_time(t, e, 0.1))  # the default dwell, 10 s
    e = np.where(t < 90.0, 5.0, 0.0)
    assert convergence_time(t, e, 0.1, dwell=10.0) == pytest.approx(90.0)  # exactly the dwell: converged
    assert math.isnan(convergence_time(t, e, 0.1, dwell=10.5))


def test_first_entry_takes_the_first_stay_that_lasts_the_dwell_last_entry_the_one_that_lasts_to_the_end():
    t = np.arange(0, 10001) * 0.01
    e = np.full_like(t, 1.0)
    e[(t >= 2.0) & (t < 4.0)] = 0.0  # inside for 2 s, then out again
    e[t >= 6.0] = 0.0  # inside from 6 s to the end
    assert convergence_time(t, e, 0.1, dwell=1.0, entry="first") == pytest.approx(2.0)
    assert convergence_time(t, e, 0.1, dwell=3.0, entry="first") == pytest.approx(6.0)
    assert convergence_time(t, e, 0.1, dwell=1.0, entry="last") == pytest.approx(6.0)
    assert convergence_time(t, e, 0.1, dwell=0.0, entry="first") == pytest.approx(2.0)
    with pytest.raises(ValueError, match="entry"):
        convergence_time(t, e, 0.1, entry="middle")


def test_the_grid_holds_every_band_dwell_and_entry_with_the_angular_band_paired_to_the_position_band():
    assert len(CONVERGENCE_GRID) == 24 and len({d.key for d in CONVERGENCE_GRID}) == 24
    assert {d.band for d in CONVERGENCE_GRID} == {0.05, 0.1, 0.2, 0.5}
    assert {d.dwell for d in CONVERGENCE_GRID} == {0.0, 5.0, 10.0}
    assert {d.entry for d in CONVERGENCE_GRID} == {"first", "last"}
    assert DEFAULT_CONVERGENCE in CONVERGENCE_GRID
    assert DEFAULT_CONVERGENCE.band_of("x") == 0.1 and DEFAULT_CONVERGENCE.band_of("phi") == pytest.approx(0.02)
    assert Convergence(0.5).band_of("psi") == pytest.approx(0.1)
    t = np.linspace(0.0, 50.0, 5001)
    errors = {"x": 2.0 * np.exp(-t / 4), "phi": 0.5 * np.exp(-t / 4)}
    grid = convergence_grid(t, errors)
    for d in CONVERGENCE_GRID:
        for c, e in errors.items():
            assert grid[d.key][c] == convergence_time(t, e, d.band_of(c), d.dwell, d.entry)
    # A wider band converges earlier: |e| = 2 exp(-t/4) <= b from t = 4 ln(2/b).
    assert grid[Convergence(0.5, 0.0).key]["x"] == pytest.approx(4 * math.log(4.0), abs=0.01)
    assert grid[Convergence(0.05, 0.0).key]["x"] == pytest.approx(4 * math.log(40.0), abs=0.01)


def test_a_run_tracks_when_its_final_rms_is_within_the_limit():
    assert tracks(0.02) and tracks(0.5)
    assert not tracks(15.8) and not tracks(None) and not tracks(math.nan)


def test_axis_metrics_of_a_sine():
    t = np.linspace(0.0, 100.0, 100001)
    e = 0.3 * np.sin(2 * math.pi * t / 10.0)
    m = axis_metrics(t, e, band=0.5, final_window=20.0)
    assert m["iae"] == pytest.approx(100 * 0.3 * 2 / math.pi, rel=1e-6)  # mean |sin| = 2/pi
    assert m["rmse"] == pytest.approx(0.3 / math.sqrt(2), rel=1e-4)
    assert m["final_rms"] == pytest.approx(0.3 / math.sqrt(2), rel=1e-3)
    assert m["max_abs"] == pytest.approx(0.3, rel=1e-6)
    assert m["final_max"] == pytest.approx(0.3, rel=1e-6)
    assert m["convergence_time"] == 0.0


def test_thrust_metrics_of_a_relay():
    t = np.arange(0, 1001) * 0.01
    tau = np.where(np.arange(1001) % 2 == 0, 200.0, -200.0)  # switches every sample
    m = thrust_metrics(t, tau, 200.0)
    assert m["saturated_fraction"] == pytest.approx(1.0)
    assert m["effort"] == pytest.approx(200.0 * 10.0)
    assert m["chattering"] == pytest.approx(400.0 * 1000)
    smooth = thrust_metrics(t, 50.0 * np.sin(t), 200.0)
    assert smooth["saturated_fraction"] == 0.0
    # Total variation of sin on [0, 10]: up 1, down 2, up 2, then down from 1 to sin(10).
    assert smooth["chattering"] == pytest.approx(50.0 * (6.0 - math.sin(10.0)), rel=1e-4)


def test_angle_wrapping_and_improvement():
    np.testing.assert_allclose(wrap(np.array([0.1, math.pi + 0.1, -math.pi - 0.1, 4 * math.pi])),
                               [0.1, -math.pi + 0.1, math.pi - 0.1, 0.0], atol=1e-12)  # fmt: skip
    assert improvement(3.0, 10.0) == pytest.approx(70.0)
    assert math.isnan(improvement(math.nan, 10.0))


def test_the_markdown_metrics_table_has_a_unit_in_every_header_and_marks_a_run_that_does_not_track():
    from auv_cosim.compare import SUMMARY_COLUMNS, summary_markdown

    values = {"convergence_time": 1.0, "iae": 2.0, "rmse": 3.0, "max_abs": 4.0, "final_rms": 5.0, "final_max": 6.0,
              "effort": 6.0, "saturated_fraction": 0.5, "chattering": 7.0}  # fmt: skip
    rows = []
    for controller, gains, final in (("PID", "paper", 0.1), ("DLPID", "tuned", 15.8)):
        run = {"preset": "tuned", "scene": 1, "controller": controller, "gains": gains, "status": "completed"}
        rows += [{**run, "quantity": q, **values, "final_rms": final} for q in ("x", "y", "z", "position", "phi")]
        rows += [{**run, "quantity": f"tau_{a}", **values, "effort": k, "chattering": 10 * k}
                 for k, a in enumerate("uvwpqr", start=1)]  # fmt: skip
    text = summary_markdown(rows)
    table = [line for line in text.splitlines() if line.startswith("|")]
    assert len(table) == 4 and len({line.count("|") for line in table}) == 1
    header = [h.strip() for h in table[0].strip("|").split("|")]
    textual = {"preset", "scene", "controller", "gains", "status"}
    assert all(re.search(r"\[[^\]]+\]", h) or h in textual or h.startswith("tracks") for h in header), header
    cells = {row.split("|")[3].strip(): [c.strip() for c in row.strip("|").split("|")] for row in table[2:]}
    column = {h: k for k, h in enumerate(header)}
    pid, dlpid = cells["PID"], cells["DLPID"]
    assert pid[column["gains"]] == "paper (no tuned preset)" and dlpid[column["gains"]] == "tuned"
    tracking = column["tracks (final-20 s RMS <= 0.5 m)"]
    assert pid[tracking] == "yes" and dlpid[tracking] == "**no**"
    # Forces and moments apart: effort 1+2+3 (N s) and 4+5+6 (N m s), chattering ten times that.
    assert pid[column["effort u, v, w [N s]"]] == "6" and pid[column["effort p, q, r [N m s]"]] == "15"
    assert pid[column["TV(tau) u, v, w [N]"]] == "60" and pid[column["TV(tau) p, q, r [N m]"]] == "150"
    assert pid[column["final-20 s max e_pos [m]"]] == "6.000"
    assert len(SUMMARY_COLUMNS) == len(header)


def test_the_saturation_metrics_use_the_thrust_limit_the_run_set(tmp_path, fmu_paths):
    """A run whose vehicle has a 100 N limit (plant and controller model): compare's "time at limit" counts
    the time at +-100 N, where the commands sit, not at the stand-in's 200 N, which they never reach."""
    from auv_cosim.compare import make_tasks, run_task
    from auv_cosim.metrics import thrust_limit, thrust_metrics
    from orchestrator.results import read_results

    assert thrust_limit() == 200.0 and thrust_limit({"parameters": {"plant": {"tau_max": 100.0}}}) == 100.0
    limit = {"plant.tau_max": 100.0, "controller.tau_max": 100.0}
    task = next(t for t in make_tasks(tmp_path, scenes=(1,), controllers=("dlismc",), presets=("tuned",),
                                      stop_time=5.0, parameters=limit))  # fmt: skip
    outcome = run_task(task)
    assert outcome.status == "completed"
    r = read_results(task.out_dir)
    assert np.abs(r["controller.tau_u"]).max() == pytest.approx(100.0)
    expected = thrust_metrics(r["time"], r["controller.tau_u"], 100.0)["saturated_fraction"]
    assert expected > 0.05 and outcome.metrics["tau_u"]["saturated_fraction"] == expected
