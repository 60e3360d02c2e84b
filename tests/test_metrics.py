"""Metrics on signals with known answers (docs/MODEL.md section 9 definitions)."""

import math

import numpy as np
import pytest

from auv_cosim.metrics import axis_metrics, convergence_time, improvement, thrust_metrics, wrap


def test_convergence_time_is_the_first_time_after_which_the_error_stays_in_the_band():
    t = np.linspace(0.0, 10.0, 1001)
    e = 2.0 * np.exp(-t)  # |e| <= 0.1 from t = ln 20 on
    assert convergence_time(t, e, 0.1) == pytest.approx(math.log(20.0), abs=0.01)
    e2 = e.copy()
    e2[700] = 0.5  # a late excursion resets it
    assert convergence_time(t, e2, 0.1) == pytest.approx(t[701])
    assert math.isnan(convergence_time(t, np.ones_like(t), 0.1))
    assert convergence_time(t, np.zeros_like(t), 0.1) == 0.0


def test_axis_metrics_of_a_sine():
    t = np.linspace(0.0, 100.0, 100001)
    e = 0.3 * np.sin(2 * math.pi * t / 10.0)
    m = axis_metrics(t, e, band=0.5, final_window=20.0)
    assert m["iae"] == pytest.approx(100 * 0.3 * 2 / math.pi, rel=1e-6)  # mean |sin| = 2/pi
    assert m["rmse"] == pytest.approx(0.3 / math.sqrt(2), rel=1e-4)
    assert m["final_rms"] == pytest.approx(0.3 / math.sqrt(2), rel=1e-3)
    assert m["max_abs"] == pytest.approx(0.3, rel=1e-6)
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


def test_the_markdown_metrics_table_has_as_many_cells_as_headers_in_every_row():
    from auv_cosim.compare import summary_markdown

    values = {"convergence_time": 1.0, "iae": 2.0, "rmse": 3.0, "max_abs": 4.0, "final_rms": 5.0, "effort": 6.0,
              "saturated_fraction": 0.5, "chattering": 7.0}  # fmt: skip
    run = {"preset": "paper", "scene": 1, "controller": "PID", "status": "completed"}
    rows = [{**run, "quantity": q, **values} for q in ("x", "y", "z", "position", "phi", "tau_u")]
    table = [line for line in summary_markdown(rows).splitlines() if line.startswith("|")]
    assert len(table) == 3 and len({line.count("|") for line in table}) == 1
