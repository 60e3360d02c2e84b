"""The step-size study of the reproduction report (auv_cosim/verification/steps.py): where a verdict settles,
the two mechanisms of the relay, and a short run on the C twins showing the roll relay vanish at a small step."""

from __future__ import annotations

import pytest

from auv_cosim.scenarios import Scenario
from auv_cosim.verification import steps
from auv_cosim.verification.ablation import ALIKE


def test_a_verdict_settles_at_the_largest_step_from_which_it_no_longer_changes():
    s = steps.STEPS
    assert steps.settled_step(["fails", "holds", "holds", "holds", "holds"], s) == (0.005, True)
    assert steps.settled_step(["holds"] * 5, s) == (0.01, True)
    assert steps.settled_step(["holds", "holds", "holds", "fails", "holds"], s) == (0.0005, False)


def test_the_relay_facts_name_both_mechanisms():
    f = steps.relay_facts()
    assert f["ratio"]["x"] == pytest.approx(1e10) and f["loop_gain"]["x"][repr(0.0005)] > 2  # a relay at any step
    assert f["loop_gain"]["phi"][repr(0.01)] == pytest.approx(5.0)  # unstable sampled surface at 10 ms ...
    assert f["loop_gain"]["phi"][repr(0.002)] <= 2 < f["loop_gain"]["phi"][repr(0.005)]  # ... stable at 2 ms


def test_the_study_covers_the_matrix_and_the_roll_runs_at_every_step():
    runs = steps.step_runs()
    per_step = len(runs) // len(steps.STEPS)
    assert {r.step for r in runs} == set(steps.STEPS) and per_step * len(steps.STEPS) == len(runs)
    assert sum(r.study == "matrix" for r in runs) == 16 * len(steps.STEPS)  # 8 controller presets x 2 scenes


def test_the_paper_dlismc_roll_channel_stops_switching_at_a_small_step(c_fmus):
    case = Scenario(1, "dlismc", "paper", ALIKE)
    coarse = steps.run_step(steps.StepRun(0.01, "matrix", case), stop_time=10.0)
    fine = steps.run_step(steps.StepRun(0.002, "matrix", case), stop_time=10.0)
    assert coarse["samples"] == 1001 and fine["samples"] == 5001
    sat = lambda r: r["metrics"]["tau_p.saturated_fraction"]  # noqa: E731
    assert sat(coarse) > 0.5 > 0.2 > sat(fine)
    for r in (coarse, fine):  # the position loop is a relay at either step: u, v, w at the limit
        assert r["metrics"]["tau_u.saturated_fraction"] > 0.5
